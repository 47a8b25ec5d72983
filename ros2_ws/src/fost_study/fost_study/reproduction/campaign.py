"""Running a campaign: the units in order, resumable, through an executor, with progress.

For each reading: tune every controller on tracking (tune units, shared between readings
with the same tracking physics), then run every study with those gains (eval units,
submitted together to the executor). After the listed readings, the *best combination*
(every single-key ablation that lowered the median ``|log10(ours / paper)|`` below the
as-printed reading's, combined) is run as one more reading when it combines two or more
keys. Finished units are stored (:class:`~.units.UnitStore`) and skipped on a restart.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fost_study.readings import AS_PRINTED, Reading
from fost_study.reproduction.compare import attach_paper, cell_pairs, reading_stats
from fost_study.reproduction.plan import (
    DEFAULT_CONTROLLERS,
    CampaignSettings,
    select_cases,
    spec_hash,
    tuning_reading,
)
from fost_study.reproduction.units import UnitStore, run_eval_unit, run_tune_unit

__all__ = ['Campaign', 'CampaignOutcome', 'Progress', 'fmt_duration']


def fmt_duration(s: float) -> str:
    """``'1h02m'``, ``'3m05s'`` or ``'12s'`` (``'?'`` if unknown)."""
    if not math.isfinite(s):
        return '?'
    s = int(round(s))
    if s >= 3600:
        return f'{s // 3600}h{(s % 3600) // 60:02d}m'
    return f'{s // 60}m{s % 60:02d}s' if s >= 60 else f'{s}s'


def tune_spec(settings: CampaignSettings, reading: Reading, controller: str) -> dict[str, Any]:
    """Return the spec of the tune unit of ``controller`` under ``reading``.

    The spec holds everything the tuning depends on, the search box included, so that a
    stored unit is reused only for the same question.
    """
    from fost_study.tuning.space import build_space

    box = build_space(controller).csa_bounds()
    return {'kind': 'tune', 'controller': controller,
            'reading': tuning_reading(reading, controller),
            'duration': settings.duration, 'optimizer': settings.optimizer_dict(),
            'seeds': list(settings.seeds),
            'bounds': {'names': list(box.names), 'lower': list(box.lower),
                       'upper': list(box.upper)}}


def tune_label(controller: str, digest: str) -> str:
    """File label of the tune unit of ``controller`` with spec hash ``digest``."""
    return f'tune-{controller}-{digest}'


def eval_label(reading: Reading, controller: str, study: str) -> str:
    """File label of the eval unit of ``controller`` in ``study`` under ``reading``."""
    return f'eval-{reading.name}-{controller}-{study}'


def tune_episodes(settings: CampaignSettings, controller: str) -> float:
    """Return the upper bound of the episodes of one tune unit (every seed)."""
    from fost_study.reproduction.units import optimizer_spec
    from fost_study.tuning.space import build_space

    dim = len(build_space(controller).csa_bounds().names)
    spec = optimizer_spec(settings.optimizer_dict())
    return float(spec.evaluations_per_seed(dim) * len(settings.seeds))


class Progress:
    """One progress line on stderr: units, episodes, elapsed time and ETA.

    The ETA extrapolates the episodes per second of this session (units loaded from a
    previous run count as done but not into the rate).
    """

    def __init__(self, quiet: bool = False, min_interval: float = 2.0) -> None:
        self.quiet, self.min_interval = quiet, min_interval
        self.total_units = self.done_units = 0
        self.total_eps = self.done_eps = 0.0
        self.skipped_eps = 0.0
        self.partial = 0.0
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def plan(self, units: int, episodes: float) -> None:
        """Add units (and their episodes) to the total."""
        self.total_units += units
        self.total_eps += episodes

    def finish(self, episodes: float, label: str, skipped: bool = False) -> None:
        """Count a finished unit (``skipped``: loaded from the store)."""
        self.done_units += 1
        self.done_eps += episodes
        self.partial = 0.0
        if skipped:
            self.skipped_eps += episodes
        self.show(label, force=True)

    def step(self, episodes: float, label: str) -> None:
        """Episodes done inside the running unit (e.g. after a generation)."""
        self.partial = episodes
        self.show(label)

    def show(self, label: str, force: bool = False) -> None:
        """Print the line (at most every ``min_interval`` s unless forced)."""
        now = time.perf_counter()
        if self.quiet or (not force and now - self.last < self.min_interval):
            return
        self.last = now
        el = now - self.t0
        done = self.done_eps + self.partial
        run = done - self.skipped_eps
        rate = run / el if el > 0 and run > 0 else math.nan
        eta = (self.total_eps - done) / rate if math.isfinite(rate) else math.nan
        pct = 100.0 * done / self.total_eps if self.total_eps else 100.0
        print(f'[reproduce] units {self.done_units}/{self.total_units}  episodes '
              f'{done:.0f}/{self.total_eps:.0f} ({pct:.0f}%)  elapsed {fmt_duration(el)}  '
              f'ETA {fmt_duration(eta)}  {label}', file=sys.stderr, flush=True)


@dataclass
class CampaignOutcome:
    """Everything the report needs."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    readings: dict[str, Reading] = field(default_factory=dict)
    stats: dict[str, dict[str, Any]] = field(default_factory=dict)
    cells: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    tuning: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


class Campaign:
    """A campaign over ``readings`` with ``settings``, stored under ``out``.

    Parameters
    ----------
    out : Path
        Output directory (``units/`` inside it).
    settings : CampaignSettings
    readings : sequence of Reading
        Distinct names; computable by the campaign in every study.
    executor : object with ``submit``
        Where population blocks and eval units run.
    workers : int
        Blocks per population.
    best_combination : bool
        Run the best combination after the listed readings.
    progress : Progress
    stored_only : bool
        Compute nothing: report the readings whose units are all stored, note the others
        (``scripts/reproduce --report-only``, e.g. on a campaign that is still running).
    on_reading : callable, optional
        Called with the outcome after each reading (the CLI rewrites the report, so that a
        campaign stopped between readings leaves a report of those finished).

    """

    def __init__(self, out: Path, settings: CampaignSettings, readings: Sequence[Reading],
                 executor: Any, workers: int, *, best_combination: bool = True,
                 progress: Progress | None = None, stored_only: bool = False,
                 on_reading: Callable[[CampaignOutcome], None] | None = None) -> None:
        self.out = Path(out)
        self.settings = settings
        self.readings = list(readings)
        self.executor = executor
        self.workers = workers
        self.best_combination = best_combination
        self.store = UnitStore(self.out)
        self.progress = progress or Progress()
        self.tuned: dict[str, dict[str, Any]] = {}
        self.stored_only = stored_only
        self.on_reading = on_reading

    # -- specs -------------------------------------------------------------------------------

    def tune_spec(self, reading: Reading, controller: str) -> dict[str, Any]:
        """Spec of the tune unit of ``controller`` under ``reading``."""
        return tune_spec(self.settings, reading, controller)

    def eval_spec(self, reading: Reading, controller: str, study: str,
                  tuned: dict[str, Any]) -> dict[str, Any]:
        """Spec of the eval unit of ``controller`` in ``study`` under ``reading``."""
        values = {k: v for k, v in reading.to_dict().items() if k != 'name'}
        return {'kind': 'eval', 'controller': controller, 'study': study, 'reading': values,
                'duration': self.settings.duration,
                'magnitudes': list(select_cases(study, self.settings.cases_per_study)),
                'gains': tuned['best_vector'], 'tune_hash': tuned['hash']}

    def tune_episodes(self, controller: str) -> float:
        """Upper bound of the episodes of one tune unit."""
        return tune_episodes(self.settings, controller)

    # -- running -----------------------------------------------------------------------------

    def _plan(self, reading: Reading) -> None:
        s = self.settings
        n_tune = sum(self.tune_episodes(c) for c in s.controllers
                     if spec_hash(self.tune_spec(reading, c)) not in self.tuned)
        n_eval = len(s.controllers) * sum(len(select_cases(st, s.cases_per_study))
                                          for st in s.studies)
        new_tunes = sum(spec_hash(self.tune_spec(reading, c)) not in self.tuned
                        for c in s.controllers)
        self.progress.plan(new_tunes + len(s.controllers) * len(s.studies), n_tune + n_eval)

    def _tune(self, reading: Reading, controller: str) -> dict[str, Any]:
        spec = self.tune_spec(reading, controller)
        digest = spec_hash(spec)
        if digest in self.tuned:
            return self.tuned[digest]
        label = tune_label(controller, digest)
        doc = self.store.load(label, digest)
        episodes = self.tune_episodes(controller)
        what = f'tune {controller} ({reading.name})'
        if doc is None:
            per_seed = episodes / len(self.settings.seeds)
            done: dict[int, float] = {}

            def callback_for(seed: int) -> Any:
                idx = list(self.settings.seeds).index(seed)

                def cb(k: int, best_f: float, best_x: Any) -> None:
                    frac = min(1.0, (k + 1) / (self._generations() + 1))
                    done[seed] = frac
                    self.progress.step(per_seed * (idx + frac), f'{what} seed {seed}')
                return cb

            chunks = self.workers
            seeds = self.store.seeds(label, digest)
            payload = run_tune_unit(spec, self.executor, chunks, callback_for, seeds)
            doc = self.store.save(label, digest, spec, payload)
            seeds.clear()
            self.progress.finish(episodes, what)
        else:
            self.progress.finish(episodes, what + ' (stored)', skipped=True)
        self.tuned[digest] = doc
        return doc

    def _generations(self) -> int:
        from fost_study.reproduction.units import optimizer_spec

        spec = optimizer_spec(self.settings.optimizer_dict())
        return spec.settings.maxiter if spec.name == 'de' else spec.settings.max_iter

    def run_reading(self, reading: Reading, outcome: CampaignOutcome) -> list[dict[str, Any]]:
        """Tune (or load) every controller, run (or load) every study; return the rows."""
        s = self.settings
        self._plan(reading)
        tuned = {c: self._tune(reading, c) for c in s.controllers}
        jobs = []
        for c in s.controllers:
            for st in s.studies:
                spec = self.eval_spec(reading, c, st, tuned[c])
                digest = spec_hash(spec)
                label = eval_label(reading, c, st)
                doc = self.store.load(label, digest)
                fut = None if doc is not None else self.executor.submit(run_eval_unit, spec)
                jobs.append((c, st, spec, digest, label, doc, fut))
        rows: list[dict[str, Any]] = []
        for c, st, spec, digest, label, doc, fut in jobs:
            what = f'{st} {c} ({reading.name})'
            if doc is None:
                doc = self.store.save(label, digest, spec, fut.result())
                self.progress.finish(len(spec['magnitudes']), what)
            else:
                self.progress.finish(len(spec['magnitudes']), what + ' (stored)', skipped=True)
            conv = tuned[c]['convergence']
            for r in doc['rows']:
                iae = [math.inf if v is None else v for v in r['iae']]
                rows.append(attach_paper({
                    'reading': reading.name, 'study': st, 'case': r['case_id'],
                    'magnitude': r['magnitude'], 'controller': c,
                    'iae1': iae[0], 'iae2': iae[1], 'iae3': iae[2],
                    'iacco': math.inf if r['iacco'] is None else r['iacco'],
                    'obf': math.inf if r['obf'] is None else r['obf'],
                    'diverged': r['diverged'], 'scored_on': r['scored_on'],
                    'optimizer': s.optimizer, 'tuning_converged': conv['converged'],
                    'tuning_spread': conv['spread'], 'tuning_seeds': len(conv['seeds'])}))
        outcome.readings[reading.name] = reading
        outcome.rows.extend(rows)
        paper_ctrls = [c for c in DEFAULT_CONTROLLERS if c in s.controllers]
        outcome.stats[reading.name] = reading_stats(rows, paper_ctrls)
        outcome.cells[reading.name] = cell_pairs(rows)
        for c in s.controllers:
            t = tuned[c]
            if not any(x['hash'] == t['hash'] for x in outcome.tuning):
                label = ''
                if s.optimizer == 'cuckoo':
                    cv = t['convergence']
                    label = 'paper-budget CSA' if s.paper_budget else 'reduced-budget CSA'
                    if cv['mean'] is not None and cv['sd'] is not None:
                        label += (f', mean {cv["mean"]:.4g} +- sd {cv["sd"]:.2g} over '
                                  f'{len(cv["seeds"])} seeds')
                outcome.tuning.append({'hash': t['hash'], 'controller': c,
                                       'reading_label': reading.name,
                                       'convergence': t['convergence'], 'label': label})
        return rows

    def best_reading(self, outcome: CampaignOutcome) -> Reading | None:
        """Return the combination of the single-key ablations that beat the as-printed reading.

        Per key, the value whose ablation came closest (lowest median ``|log10|``): of
        ``noise_hold = 0.01`` and ``0.1`` only the better one enters.
        """
        base = outcome.stats.get(AS_PRINTED.name)
        if base is None or not math.isfinite(base['median_abs_log10']):
            outcome.notes.append('best combination not formed: no as-printed result')
            return None
        best: dict[str, tuple[float, Any]] = {}
        for name, r in outcome.readings.items():
            diff = r.changes_from(AS_PRINTED)
            score = outcome.stats[name]['median_abs_log10']
            if len(diff) == 1 and score < base['median_abs_log10']:
                key, value = next(iter(diff.items()))
                if key not in best or score < best[key][0]:
                    best[key] = (score, value)
        changes = {k: v for k, (_, v) in best.items()}
        if len(changes) < 2:
            text = ', '.join(f'{k} = {v}' for k, v in changes.items()) or 'none'
            outcome.notes.append(f'best combination = the single improving change(s) ({text}); '
                                 'already run, not repeated')
            return None
        return AS_PRINTED.with_values(name='best_combination', **changes)

    def missing_units(self, reading: Reading) -> list[str]:
        """Return the labels of ``reading``'s units that are not stored (yet)."""
        s = self.settings
        missing = []
        for c in s.controllers:
            spec = self.tune_spec(reading, c)
            digest = spec_hash(spec)
            label = tune_label(c, digest)
            tuned = self.store.load(label, digest)
            if tuned is None:
                missing.append(label)
                missing += [eval_label(reading, c, st) for st in s.studies]
                continue
            for st in s.studies:
                e = self.eval_spec(reading, c, st, tuned)
                e_label = eval_label(reading, c, st)
                if self.store.load(e_label, spec_hash(e)) is None:
                    missing.append(e_label)
        return missing

    def _reading(self, reading: Reading, outcome: CampaignOutcome) -> None:
        if self.stored_only:
            missing = self.missing_units(reading)
            if missing:
                outcome.notes.append(f'reading {reading.name} not reported: {len(missing)} '
                                     'unit(s) not computed yet (first: ' + missing[0] + ')')
                return
        self.run_reading(reading, outcome)
        if self.on_reading is not None:
            self.on_reading(outcome)

    def run(self) -> CampaignOutcome:
        """Run every reading, then the best combination; return the outcome."""
        outcome = CampaignOutcome()
        for reading in self.readings:
            self._reading(reading, outcome)
        if self.best_combination and 'best_combination' not in outcome.readings:
            best = self.best_reading(outcome)
            if best is not None:
                self._reading(best, outcome)
        return outcome

    def totals(self) -> dict[str, float]:
        """Episodes and wall time (s) of the stored units (over every run of the campaign)."""
        eps = wall = 0.0
        for p in self.store.dir.glob('*.json'):
            if '.seed' in p.name:
                continue
            try:
                doc = json.loads(p.read_text(encoding='utf8'))
            except (OSError, ValueError):
                continue
            if doc.get('spec', {}).get('kind') == 'tune':
                eps += float(doc.get('evaluations', 0))
            else:
                eps += len(doc.get('rows', ()))
            wall += float(doc.get('wall_time_s', 0.0) or 0.0)
        return {'episodes': eps, 'unit_wall_time_s': wall}


def quick_seconds_per_episode(memory: int, duration: float, controller: str = 'fostfpid',
                              batch: int = 8) -> float:
    """Measured wall time (s) of one episode of ``duration`` s at GL memory ``memory``.

    A batch of ``batch`` hand-picked-gain episodes of 1 s on one thread, scaled linearly in
    the duration (the step cost does not depend on ``t``).
    """
    import numpy as np
    from fost_controller.core.controllers import ControllerConfig

    from fost_study.simulator import (
        DEFAULT_GAINS,
        SimulationConfig,
        StudyCase,
        gains_to_vector,
        simulate_batch,
    )

    cfg = SimulationConfig(controller=ControllerConfig(memory=memory))
    case = StudyCase('tracking', duration=1.0)
    G = np.tile(gains_to_vector(DEFAULT_GAINS).reshape(1, 3, 6), (batch, 1, 1))
    simulate_batch(controller, G[:1], StudyCase('tracking', duration=0.01), cfg)  # compile
    t0 = time.perf_counter()
    simulate_batch(controller, G, case, cfg)
    return (time.perf_counter() - t0) / batch * duration


def estimate(settings: CampaignSettings, readings: Sequence[Reading], workers: int,
             best_combination: bool) -> dict[str, Any]:
    """Episodes of a campaign and its wall time from the measured cost per episode."""
    costs: dict[int, float] = {}
    tunes: dict[str, float] = {}
    evals = 0.0
    n_eval = sum(len(select_cases(st, settings.cases_per_study)) for st in settings.studies)
    seconds = 0.0
    plan = list(readings)
    if best_combination and len(plan) > 2:
        plan.append(AS_PRINTED.with_values(name='best_combination', **{
            k: v for r in plan for k, v in r.changes_from(AS_PRINTED).items()
            if k in ('gl_memory', 'initial_state')}))
    for r in plan:
        mem = r.memory_samples(int(round(settings.duration / 1e-3)))
        if mem not in costs:
            costs[mem] = quick_seconds_per_episode(mem, settings.duration)
        for ctrl in settings.controllers:
            key = spec_hash(tune_spec(settings, r, ctrl))
            if key not in tunes:
                tunes[key] = tune_episodes(settings, ctrl)
                seconds += tunes[key] * costs[mem]
            evals += n_eval
            seconds += n_eval * costs[mem]
    return {'readings': [r.name for r in plan], 'tune_episodes': sum(tunes.values()),
            'eval_episodes': evals, 'seconds_per_episode': costs,
            'wall_time_s': seconds / max(1, workers), 'workers': workers}
