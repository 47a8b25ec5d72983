"""The tuning protocol: many independent runs per controller and reading, each with its record.

Optimizer benchmarking practice (COCO, IOHprofiler): every *group* (controller, reading,
objective) gets ``runs`` independent runs of the same optimizer at the same episode budget;
each run keeps its anytime record (best objective against episodes). A finished run is one
JSON file ``<out>/runs/<group>/run<seed>.json`` written atomically, so a killed campaign
resumes at the first missing run and a campaign can be spread over several sittings
(``--max-minutes``). The verdicts (convergence, rankings, readings) are computed from the
stored runs by :mod:`fost_study.tuning.protocol_report`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fost_study.provenance import machine, revision
from fost_study.readings import AS_PRINTED, DEFAULT, Reading
from fost_study.tuning.converged import OptimizerSpec, run_optimizer
from fost_study.tuning.objective import (
    OBJECTIVES,
    make_chatter_objective,
    make_delay_objective,
    make_space_objective,
)
from fost_study.tuning.records import json_dump
from fost_study.tuning.space import build_space, natural_vector

__all__ = ['READINGS', 'Group', 'parse_groups', 'run_group', 'run_path', 'load_runs']

#: The readings a group may name: the project's default and the paper as printed.
READINGS: dict[str, Reading] = {'default': DEFAULT, 'as_printed': AS_PRINTED}


@dataclass(frozen=True)
class Group:
    """One cell of the protocol: a controller tuned on one objective under one reading."""

    controller: str
    reading: str = 'default'
    objective: str = 'paper'

    def __post_init__(self) -> None:
        from fost_controller import registry

        names = registry.names()
        if self.controller not in names:
            raise ValueError(f'controller {self.controller!r} is not one of {names}')
        if self.reading not in READINGS:
            raise ValueError(f'reading {self.reading!r} is not one of {tuple(READINGS)}')
        if self.objective not in OBJECTIVES:
            raise ValueError(f'objective {self.objective!r} is not one of {OBJECTIVES}')

    @property
    def label(self) -> str:
        """Directory and table label, e.g. ``fostfpid-default-paper``."""
        return f'{self.controller}-{self.reading}-{self.objective}'

    @classmethod
    def parse(cls, text: str) -> Group:
        """Parse ``controller[:reading[:objective]]``."""
        parts = text.strip().split(':')
        if not 1 <= len(parts) <= 3 or not parts[0]:
            raise ValueError(f'group {text!r}: expected controller[:reading[:objective]]')
        return cls(*parts)


def parse_groups(text: str) -> tuple[Group, ...]:
    """Parse a comma list of groups; ValueError naming the bad one."""
    groups = tuple(Group.parse(t) for t in text.split(',') if t.strip())
    if not groups or len({g.label for g in groups}) != len(groups):
        raise ValueError(f'groups {text!r}: need distinct groups')
    return groups


def run_path(out: Path, group: Group, seed: int) -> Path:
    """File of run ``seed`` of ``group``."""
    return out / 'runs' / group.label / f'run{seed:02d}.json'


def load_runs(out: Path, group: Group) -> list[dict[str, Any]]:
    """Every stored run of ``group``, by seed."""
    d = out / 'runs' / group.label
    return [json.loads(p.read_text(encoding='utf8')) for p in sorted(d.glob('run*.json'))]


def _objective(group: Group, duration: float) -> tuple[Any, Any, Any]:
    from fost_study.readings import simulation_config
    from fost_study.simulator import StudyCase, make_objective

    case = StudyCase('tracking', 0.0, 0, duration)
    config = simulation_config(READINGS[group.reading], study='tracking', duration=duration,
                               h=case.h, controller=group.controller)
    if group.objective == 'paper':
        inner = make_objective(group.controller, case, config)
    elif group.objective == 'delay':
        inner = make_delay_objective(group.controller, case, config)
    else:
        inner = make_chatter_objective(group.controller, case, config)
    return inner, case, config


def _late(case: Any) -> Any:
    from fost_study.simulator import StudyCase
    from fost_study.tuning.objective import OBJECTIVE_DELAY

    return StudyCase('loop_delay', float(OBJECTIVE_DELAY), case.seed, case.duration, case.h)


def run_one(group: Group, seed: int, spec: OptimizerSpec, duration: float, *,
            executor: Any = None, chunks: int = 1,
            callback: Callable[[int, float, Any], None] | None = None) -> dict[str, Any]:
    """Run seed ``seed`` of ``group``; return its record (JSON-ready)."""
    from fost_study.pinned_numerics import pinned_state
    from fost_study.tuning.records import resimulate

    if group.controller not in ('fostfpid', 'fofpid', 'iostfpid'):
        raise ValueError('the protocol tunes the fuzzy controllers; baselines: scripts/tune')
    space = build_space(group.controller)
    inner, case, config = _objective(group, duration)
    objective = make_space_objective(space, inner)
    t0 = time.perf_counter()
    res = run_optimizer(spec, objective, space.csa_bounds(), seed, executor=executor,
                        chunks=chunks, callback=callback)
    x18 = [float(v) for v in natural_vector(space, res.best_x)]
    d = res.to_dict()
    return {
        'format': 'fost-protocol-run', 'version': 1,
        'group': group.label, 'controller': group.controller, 'reading': group.reading,
        'reading_values': READINGS[group.reading].to_dict(), 'objective': group.objective,
        'seed': int(seed), 'optimizer': spec.to_dict(), 'duration': duration,
        'dimension': space.csa_bounds().dim,
        'best_f': d['best_f'], 'best_vector': x18,
        'best': resimulate(group.controller, x18, case, config),
        'best_delayed': (resimulate(group.controller, x18, _late(case), config)
                         if group.objective == 'delay' else None),
        'anytime': d.get('anytime') or [[i + 1, f] for i, f in enumerate(d['history'])],
        'restarts': d.get('restarts'), 'evaluations': res.n_evaluations,
        'wall_time_s': time.perf_counter() - t0, 'machine': machine(),
        'numerics': pinned_state(), 'revision': revision(),
        'created': time.strftime('%Y-%m-%dT%H:%M:%S%z'),
    }


def run_group(out: Path, group: Group, seeds: Sequence[int], spec: OptimizerSpec,
              duration: float, *, executor: Any = None, chunks: int = 1,
              deadline: float = math.inf, quiet: bool = False) -> tuple[int, int]:
    """Run the missing seeds of ``group`` until ``deadline`` (``time.monotonic``).

    Returns ``(runs done now, runs still missing)``. A run is started only before the
    deadline; it is never cut short (the record of a run is whole or absent).
    """
    done = 0
    missing = [s for s in seeds if not run_path(out, group, s).exists()]
    for i, seed in enumerate(missing):
        if time.monotonic() >= deadline:
            return done, len(missing) - i
        t0 = time.perf_counter()
        last = [0.0]

        def cb(n: int, f: float, x: Any, seed: int = seed, t0: float = t0,
               last: list[float] = last) -> None:
            now = time.perf_counter()
            if not quiet and now - last[0] >= 10.0:
                last[0] = now
                print(f'[tune_campaign {group.label} run {seed}] {n} episodes, best {f:.6g}, '
                      f'{n / max(now - t0, 1e-9):.1f} episodes/s', file=sys.stderr, flush=True)

        rec = run_one(group, seed, spec, duration, executor=executor, chunks=chunks,
                      callback=cb)
        json_dump(run_path(out, group, seed), rec)
        done += 1
        if not quiet:
            print(f'[tune_campaign {group.label} run {seed}] done: best {rec["best_f"]:.6g} '
                  f'after {rec["evaluations"]} episodes, {rec["wall_time_s"]:.0f} s',
                  file=sys.stderr, flush=True)
    return done, 0
