"""What a reproduction campaign computes: readings, controllers, studies, cases, budgets, units.

A campaign is a list of *units*, each a deterministic function of its JSON-able spec:

* a **tune unit** tunes one controller under one reading on the tracking case (several
  seeds, :func:`fost_study.tuning.converged.tune_converged`). Only the reading keys that act
  on the tracking episode enter it (:func:`tuning_reading`), so readings that differ only in
  a study's metric or noise share their tuning (the paper tunes once, on tracking);
* an **eval unit** runs every case of one study with one controller's tuned gains under one
  reading.

Each unit's spec hashes to :func:`spec_hash`; a finished unit whose stored hash matches is
never recomputed (the campaign resumes where it stopped).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fost_study.readings import AS_PRINTED, SIMULATOR_OPTIONS, Reading, ReadingError, unsupported

__all__ = [
    'ABLATIONS',
    'DEFAULT_CONTROLLERS',
    'CampaignSettings',
    'campaign_reading_problems',
    'default_readings',
    'probe_baselines',
    'select_cases',
    'spec_hash',
    'tuning_reading',
]

#: The paper's fuzzy controllers, always in a campaign.
DEFAULT_CONTROLLERS: tuple[str, ...] = ('fostfpid', 'fofpid', 'iostfpid')

#: One-at-a-time ablations from the as-printed reading: ``name -> changed keys`` (one line
#: each; a reading the simulator cannot compute yet is left out of the default list).
ABLATIONS: dict[str, dict[str, Any]] = {
    'as_printed': {},
    'gl_memory_1000': {'gl_memory': 1000},
    'gl_memory_full': {'gl_memory': 'full'},
    'alpha_integral_inside': {'alpha_integral': 'inside'},
    'output_metric_true': {'output_metric': 'true'},
    'noise_hold_0.01': {'noise_hold': 0.01},
    'noise_hold_0.1': {'noise_hold': 0.1},
    'noise_law_uniform_01': {'noise_law': 'uniform_01'},
    'initial_state_zero': {'initial_state': 'zero'},
}
#: Ablations left out of the default list although computable (cost): full GL memory keeps
#: N = 10,000 samples per operator, ~100x the GL work of L = 100.
COSTLY: frozenset[str] = frozenset({'gl_memory_full'})

#: Metric keys the campaign computes itself from an episode's logs when the simulator has no
#: field for them (the physics is the same; only the scored signal differs).
METRIC_KEYS: tuple[str, ...] = ('output_metric',)


def ablation(name: str) -> Reading:
    """Return the named ablation reading (:data:`ABLATIONS`); ReadingError if unknown."""
    if name not in ABLATIONS:
        raise ReadingError(f'unknown reading {name!r}; known: {sorted(ABLATIONS)}')
    return AS_PRINTED.with_values(name=name, **ABLATIONS[name])


def campaign_reading_problems(reading: Reading, studies: Sequence[str]) -> dict[str, str]:
    """Keys of ``reading`` the campaign cannot compute in ``studies`` (``{key: reason}``).

    The simulator's gaps (:func:`fost_study.readings.unsupported`) except :data:`METRIC_KEYS`,
    which the campaign scores from the logs.
    """
    out: dict[str, str] = {}
    for study in studies:
        for key, why in unsupported(reading, study).items():
            if key not in METRIC_KEYS:
                out.setdefault(key, why)
    return out


def default_readings(studies: Sequence[str]) -> tuple[Reading, ...]:
    """Return the ablations the campaign can compute in every study, cheap ones only."""
    out = []
    for name in ABLATIONS:
        r = ablation(name)
        if name not in COSTLY and not campaign_reading_problems(r, studies):
            out.append(r)
    return tuple(out)


#: Reading keys of the fuzzy controllers' structure (the baselines have no GL operators).
FUZZY_KEYS: tuple[str, ...] = ('gl_memory', 'alpha_integral')


def tuning_reading(reading: Reading, controller: str = 'fostfpid') -> dict[str, Any]:
    """Return the reading keys that act on ``controller``'s tracking episode (its tuning)."""
    from fost_controller import registry

    baseline = controller in registry.baseline_names()
    d = reading.to_dict()
    return {k: d[k] for k, opt in SIMULATOR_OPTIONS.items()
            if (not opt.studies or 'tracking' in opt.studies)
            and not (baseline and k in FUZZY_KEYS)}


def spec_hash(spec: Mapping[str, Any]) -> str:
    """SHA-256 (hex, 16 digits) of the canonical JSON of a unit spec."""
    text = json.dumps(spec, sort_keys=True, separators=(',', ':'), allow_nan=False)
    return hashlib.sha256(text.encode('utf8')).hexdigest()[:16]


def select_cases(study: str, per_study: int | None) -> tuple[float, ...]:
    """Magnitudes of ``study``'s cases: all, or ``per_study`` evenly spread over the sweep.

    For the input-disturbance study the spread is taken over each sign's half (so both signs
    are kept), e.g. ``per_study = 2`` gives +5 and -5 N·m, the paper's headline case.
    """
    from fost_study.simulator import STUDY_MAGNITUDES

    mags = STUDY_MAGNITUDES[study]
    if per_study is None or per_study >= len(mags):
        return tuple(mags)

    def spread(values: Sequence[float], k: int) -> list[float]:
        if k == 1:
            return [values[-1]]
        idx = np.linspace(0, len(values) - 1, k).round().astype(int)
        return [values[i] for i in sorted(set(idx.tolist()))]

    if study == 'input_disturbance':
        pos = [m for m in mags if m > 0]
        neg = [m for m in mags if m < 0]
        k_pos = max(1, per_study // 2)
        return tuple(spread(pos, k_pos) + spread(neg, max(1, per_study - k_pos)))
    return tuple(spread(list(mags), per_study))


def probe_baselines() -> dict[str, str]:
    """Return ``{baseline: reason}`` for the baselines the campaign cannot tune (yet).

    A baseline of :func:`fost_controller.registry.baseline_names` joins the campaign when the
    simulator's ``make_objective`` accepts it *and* the tuner has a search space for it.
    """
    from fost_controller import registry

    from fost_study.simulator import StudyCase, make_objective
    from fost_study.tuning.errors import TuneError
    from fost_study.tuning.space import build_space

    out: dict[str, str] = {}
    case = StudyCase('tracking', duration=0.002)
    for name in registry.baseline_names():
        try:
            make_objective(name, case)
        except (ValueError, TypeError, KeyError) as exc:
            out[name] = f'fost_study.simulator.make_objective does not accept it ({exc})'
            continue
        try:
            build_space(name)
        except TuneError as exc:
            out[name] = f'the tuner has no search space for it ({exc})'
    return out


@dataclass(frozen=True)
class CampaignSettings:
    """Budget and scope of a campaign (everything that enters the units' hashes).

    Parameters
    ----------
    duration : float
        Episode length (s) of tuning and studies (paper: 10).
    cases_per_study : int or None
        Cases per study (None: the paper's full sweeps, 1/20/10/10/5).
    optimizer : {'de', 'cuckoo'}
        Converged tuning with differential evolution, or the paper-budget cuckoo search.
    popsize, generations : int
        Differential-evolution budget (population ``popsize * D``).
    nests, iterations : int
        Cuckoo-search budget (the paper's Table 4: 25 nests, 100 iterations).
    seeds : tuple of int
        Tuning seeds (>= 3 for a convergence verdict; >= 5 for the cuckoo search's
        mean +- sd).
    controllers, studies : tuple of str
    quick : bool
        The reduced ``--quick`` budget (stated in ``summary.md``).

    """

    duration: float = 10.0
    cases_per_study: int | None = None
    optimizer: str = 'de'
    popsize: int = 5
    generations: int = 60
    nests: int = 25
    iterations: int = 100
    seeds: tuple[int, ...] = (0, 1, 2)
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    studies: tuple[str, ...] = ()
    quick: bool = False

    def __post_init__(self) -> None:
        from fost_study.simulator import STUDIES

        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f'duration = {self.duration!r} must be finite > 0 (s)')
        if self.cases_per_study is not None and self.cases_per_study < 1:
            raise ValueError(f'cases_per_study = {self.cases_per_study!r} must be >= 1')
        if self.optimizer not in ('de', 'cuckoo'):
            raise ValueError(f"optimizer = {self.optimizer!r} is not 'de' or 'cuckoo'")
        for name in ('popsize', 'generations', 'nests', 'iterations'):
            if getattr(self, name) < 1:
                raise ValueError(f'{name} = {getattr(self, name)!r} must be >= 1')
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f'seeds = {self.seeds!r} must be distinct and non-empty')
        if not self.controllers:
            raise ValueError('controllers must name at least one controller')
        studies = self.studies or STUDIES
        bad = [s for s in studies if s not in STUDIES]
        if bad:
            raise ValueError(f'studies {bad} are not in {STUDIES}')
        object.__setattr__(self, 'studies', tuple(studies))

    @classmethod
    def quick_preset(cls, **overrides: Any) -> CampaignSettings:
        """Return the ``--quick`` budget: 2.5 s episodes, 2 cases per study, DE popsize 1 x 1.

        2.5 s keeps every study acting (the input disturbance starts at 2 s, the output
        disturbance at 1 s); one generation of a population of ``D`` is a smoke test of the
        tuning, not a tuning.
        """
        base = {'duration': 2.5, 'cases_per_study': 2, 'popsize': 1, 'generations': 1,
                'nests': 4, 'iterations': 1, 'quick': True}
        base.update(overrides)
        return cls(**base)

    def optimizer_dict(self) -> dict[str, Any]:
        """Return the optimizer part of a tune unit's spec."""
        if self.optimizer == 'de':
            return {'name': 'de', 'popsize': self.popsize, 'generations': self.generations}
        return {'name': 'cuckoo', 'nests': self.nests, 'iterations': self.iterations}

    @property
    def paper_budget(self) -> bool:
        """Whether the cuckoo search runs at the paper's budget (25 nests, 100 iterations)."""
        return self.optimizer == 'cuckoo' and (self.nests, self.iterations) == (25, 100)

    def to_dict(self) -> dict[str, Any]:
        """Plain values (for ``campaign.json``)."""
        return {'duration': self.duration, 'cases_per_study': self.cases_per_study,
                'optimizer': self.optimizer_dict(), 'seeds': list(self.seeds),
                'controllers': list(self.controllers), 'studies': list(self.studies),
                'quick': self.quick}
