"""Run one of the paper's studies for every controller and analyse it (``scripts/run_study``).

Graph mode (default): every case of ``fost_study.simulator.study_cases(study)`` and every
controller runs through the lockstep node graph (``scripts/run_graph ... --record BAG``, in
run_graph's default deployment, :mod:`fost_study.deployment`), one bag per run in
``OUT/bags/<case_id>__<controller>``; a run is finished when its bag is complete and its
``.done`` marker exists, so an interrupted study resumes where it stopped. ``--offline``: the
same cases through ``simulate(..., engine='kernel')``, with a chaos ensemble per cell
(:func:`chaos_ensemble`: :data:`ENSEMBLE` - 1 copies of the gains scaled by ``1 + 1e-12 s``; a
cell whose OBF moves by more than :data:`CHAOS_THRESHOLD` relative is flagged ``chaotic`` and
reported by its median). Controllers: the built-in ones of :mod:`fost_controller.registry`
unless ``--controllers`` names others. Gains: the named set ``--gain-set``
(:data:`GAIN_SETS`: ``paper`` or ``delay``, :func:`load_gains`).

Both then write ``OUT/summary.csv``, ``summary.md``, ``summary.json`` and ``OUT/figures``
(:mod:`fost_study.analysis.figures`), starting with the ranking of the controllers and its
verdict (:mod:`fost_study.analysis.ranking`; a controller whose tuning did not converge,
:func:`tuning_converged`, gets no ranking claim). Entry points: :func:`run_study`,
:func:`parse_args`, ``main``. Resuming, the ensemble, the gain sets and the outputs in full:
``docs/reproduction.md``, "One study, every controller".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from fost_controller import registry

from fost_study.provenance import revision

#: The case the paper details with per-case figures (Sections 6-7).
TYPICAL = {'tracking': 0.0, 'input_disturbance': 5.0, 'output_disturbance': 0.5,
           'noise': 0.01, 'mass': 0.125, 'loop_delay': 1.0}

#: The named gain sets and the file of each under the params directory.
GAIN_SETS = {'paper': '{controller}.yaml', 'delay': '{controller}_delay.yaml'}
#: Default size of the chaos ensemble: the gains and ``ENSEMBLE - 1`` perturbed copies.
ENSEMBLE = 7
#: Relative perturbation of every gain of an ensemble copy.
ENSEMBLE_REL = 1e-12
#: Seed of ``numpy.random.default_rng`` drawing the copies' sign patterns.
ENSEMBLE_SEED = 0
#: Relative OBF spread ``(max - min) / OBF`` above which a cell is chaotic.
CHAOS_THRESHOLD = 1e-6


def shipped_params_dir() -> Path:
    """Return ``share/fost_controller/config`` (the shipped gains) of the installed package."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory('fost_controller')) / 'config'


class StudyError(RuntimeError):
    """A failure the user must see as one message (no traceback)."""


def load_gains(controller: str, params_dir: Path,
               gain_set: str = 'paper') -> tuple[tuple[Any, ...], str]:
    """Gains of ``controller`` in the named ``gain_set`` (:data:`GAIN_SETS`) of ``params_dir``.

    ``paper``: ``<params_dir>/<controller>.yaml``, else DEFAULT_GAINS (fuzzy controllers;
    a baseline without its file is an error). ``delay``: ``<params_dir>/<controller>_delay.yaml``,
    an error when missing. The file is read by
    :func:`fost_controller.params_file.read_params_file` (its ``controller_type``, when given,
    must be ``controller``). Returns ``(gains, source)``; ``source`` is the file or
    ``'simulator.DEFAULT_GAINS'``.
    """
    from fost_controller.params_file import (
        ParamsFileError,
        check_params_file,
        read_params_file,
    )

    from fost_study.simulator import DEFAULT_GAINS

    if gain_set not in GAIN_SETS:
        raise StudyError(f'gain set {gain_set!r} is unknown; choose from {list(GAIN_SETS)}')
    path = params_dir / GAIN_SETS[gain_set].format(controller=controller)
    if not path.is_file():
        if gain_set != 'paper':
            raise StudyError(f'{path} does not exist: --gain-set {gain_set} needs a '
                             f'{GAIN_SETS[gain_set].format(controller="<controller>")} for '
                             f'every controller run ({controller} has none in {params_dir})')
        spec = registry.get(controller)
        if spec.family == 'fuzzy':
            return tuple(DEFAULT_GAINS), 'simulator.DEFAULT_GAINS'
        if registry.is_builtin(controller):
            raise StudyError(f'{path} does not exist: the baselines have no built-in gains')
        defaults = spec.default_gains(3)
        return (tuple(tuple(g.values()) for g in defaults),
                f'the defaults of its registry spec ({registry.origin(controller)})')
    try:
        check_params_file(path, controller)  # as the node reads it (key, YAML, types)
        params = read_params_file(path, controller)  # every gain (the simulator needs them)
        if registry.get(controller).family != 'fuzzy':  # (3, F), the order of the spec's fields
            return tuple(tuple(g.values()) for g in params.gains), str(path)
        gains = params.joint_gains()
    except ParamsFileError as exc:
        raise StudyError(f'{exc}; expected fost_controller: ros__parameters: joint1: {{kp, kd, '
                         'kupd, kupi, mu, lambda}') from None
    return gains, str(path)


def tuning_converged(source: str) -> bool | None:
    """Whether the tuning behind a gains file converged, from its record.

    ``source`` is a gains file ``<dir>/<name>.yaml`` (or ``'simulator.DEFAULT_GAINS'``);
    the record is ``<dir>/tuning/<name>.json`` (``scripts/tune --record``; ``<name>`` is
    ``<controller>`` for the paper set, ``<controller>_delay`` for the delay set), its
    ``convergence.converged``. A record without ``convergence`` is the record of one seed
    (``seed``), which cannot be converged (>= 3 seeds within 5 %): False; so is one of a
    local search (``convergence.scope`` local: every seed from one start). Returns None when
    there is no readable record.
    """
    path = Path(source)
    if path.suffix != '.yaml':
        return None
    record = path.parent / 'tuning' / f'{path.stem}.json'
    try:
        doc = json.loads(record.read_text(encoding='utf8'))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict):
        return None
    conv = doc.get('convergence')
    if conv is None and 'seed' in doc:
        return False
    if isinstance(conv, dict) and conv.get('scope') == 'local':
        return False  # seeds of a local search from one start (scripts/tune --start)
    value = conv.get('converged') if isinstance(conv, dict) else None
    return value if isinstance(value, bool) else None


def gain_array(gains: Sequence[Any]) -> np.ndarray:
    """``(3, F)`` float array of one gain set (3 JointGains, or a baseline's 3 rows)."""
    return np.array([dataclasses.astuple(g) if dataclasses.is_dataclass(g) else tuple(g)
                     for g in gains], dtype=np.float64)


def perturbed_copies(controller: str, gains: Sequence[Any], n: int, *,
                     rel: float = ENSEMBLE_REL, seed: int = ENSEMBLE_SEED) -> np.ndarray:
    """``n`` copies of ``gains`` (``(n, 3, F)``), every gain scaled by ``1 + rel s``.

    ``s`` is +-1 per copy, joint and field, drawn by ``numpy.random.default_rng(seed)``; the
    fractional orders ``mu``, ``lam`` of the fuzzy controllers keep their value (IOSTFPID's
    are 1 by definition). The copies are clipped to the valid gain ranges
    (:func:`fost_study.simulator.gain_bounds`).
    """
    from fost_study.simulator import gain_bounds

    g = gain_array(gains)
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(n, *g.shape))
    if registry.get(controller).family == 'fuzzy':
        signs[:, :, 4:6] = 0.0
    return np.clip(g[None] * (1.0 + rel * signs), 0.0, gain_bounds(controller))


def chaos_summary(values: Sequence[float], *,
                  threshold: float = CHAOS_THRESHOLD) -> dict[str, Any]:
    """Median, range, spread and chaos flag of an ensemble's OBFs (``values[0]``: the gains).

    ``spread = (max - min) / values[0]``; ``chaotic`` when it exceeds ``threshold`` or some
    member diverged (``inf``).
    """
    v = [float(x) for x in values]
    finite = all(math.isfinite(x) for x in v)
    spread = (max(v) - min(v)) / v[0] if finite and v[0] > 0.0 else math.inf
    return {'size': len(v), 'obf': v, 'median': statistics.median(v), 'min': min(v),
            'max': max(v), 'spread': spread, 'chaotic': bool(spread > threshold),
            'rel': ENSEMBLE_REL, 'seed': ENSEMBLE_SEED, 'threshold': threshold}


def chaos_ensemble(controller: str, gains: Sequence[Any], case: Any, config: Any, obf: float,
                   *, size: int = ENSEMBLE, n_threads: int = 1) -> dict[str, Any]:
    """Run the chaos ensemble of one (controller, case): :func:`chaos_summary` of its OBFs.

    ``obf`` is the OBF of ``gains`` themselves (the plain ``simulate`` run); the ``size - 1``
    :func:`perturbed_copies` run in one :func:`fost_study.simulator.simulate_batch` call of
    ``case`` under ``config``.
    """
    from fost_study.simulator import simulate_batch

    copies = perturbed_copies(controller, gains, size - 1)
    res = simulate_batch(controller, copies, case, config, n_threads=n_threads)
    return chaos_summary([obf, *(float(v) for v in res.obf)])


def write_params(gains: tuple[Any, ...], controller: str, path: Path,
                 source: str = 'simulator.DEFAULT_GAINS') -> Path:
    """Write a controller params file (controller type and joint gains) for ``gains``."""
    from fost_controller.params_file import ControllerParams, write_params_file

    header = (f'{controller} gains used by scripts/run_study ({source}).',)
    if registry.get(controller).family != 'fuzzy':  # rows -> {field: value}
        fields = registry.get(controller).fields
        gains = tuple(dict(zip(fields, g, strict=True)) for g in gains)
    return write_params_file(path, ControllerParams(controller, tuple(gains), header=header))


class Progress:
    """One stderr line per update: ``[run_study] i/n <what> elapsed, ETA`` (CR on a tty)."""

    def __init__(self, total: int, label: str) -> None:
        self.total, self.label = total, label
        self.t0 = time.monotonic()
        self.done_timed = 0
        self.tty = sys.stderr.isatty()

    def update(self, i: int, what: str, *, timed: bool = True) -> None:
        """Report that item ``i`` (1-based) is starting; ``timed`` counts it in the ETA."""
        el = time.monotonic() - self.t0
        rate = el / self.done_timed if self.done_timed else math.nan
        eta = rate * (self.total - i + 1) if self.done_timed else math.nan
        width = 20
        fill = int(width * (i - 1) / max(self.total, 1))
        bar = '#' * fill + '.' * (width - fill)
        eta_s = '?' if math.isnan(eta) else f'{eta:.0f} s'
        msg = (f'[{self.label}] [{bar}] case {i}/{self.total} {what}  '
               f'elapsed {el:.0f} s, ETA {eta_s}')
        print(('\r' + msg.ljust(110)) if self.tty else msg, end='' if self.tty else '\n',
              file=sys.stderr, flush=True)

    def tick(self) -> None:
        """One timed item finished."""
        self.done_timed += 1

    def close(self) -> None:
        """End the line."""
        el = time.monotonic() - self.t0
        print(('\n' if self.tty else '') + f'[{self.label}] done {self.total} runs in {el:.0f} s',
              file=sys.stderr, flush=True)


def _fill(run: Any, case: Any, controller: str) -> Any:
    """Fill the case fields of a bag's run that its run_config did not carry."""
    if run.study is None:
        run.study = case.study
    if run.magnitude is None:
        run.magnitude = case.magnitude
    if run.case_id is None:
        run.case_id = case.case_id
    if run.seed is None:
        run.seed = case.seed
    if run.controller in ('', 'unknown'):
        run.controller = controller
    if not run.arm:
        run.arm = dataclasses.asdict(case.arm_params())
    return run


def _same_run(done: Path, config: dict[str, Any]) -> bool:
    """Whether a done marker records the same gains, duration and seed as ``config``."""
    try:
        old = json.loads(done.read_text(encoding='utf8'))
    except (OSError, json.JSONDecodeError):
        return False
    same = all(old.get(k) == config[k] for k in ('gains', 'duration', 'seed', 'h', 'reading'))
    if not same:
        print(f'\n[run_study] {done.name}: gains/duration/seed/reading changed since it was '
              'recorded; recording it again', file=sys.stderr)
    return same


def _graph_run(case: Any, controller: str, params: Path, bag: Path, args: argparse.Namespace,
               log: Path) -> None:
    cmd = [sys.executable, '-m', 'fost_study.run_graph', '--study', case.study, '--magnitude',
           repr(case.magnitude), '--controller', controller, '--params-file', str(params),
           '--record', str(bag)]
    if args.duration is not None:
        cmd += ['--duration', repr(args.duration)]
    if args.seed:
        cmd += ['--seed', str(args.seed)]
    if args.reading:
        cmd += ['--reading', str(Path(args.reading).resolve())]
    for item in args.reading_set:
        cmd += ['--set', item]
    cmd += args.graph_arg
    with log.open('w', encoding='utf8') as f:
        f.write(' '.join(cmd) + '\n')
        f.flush()
        proc = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT,
                              timeout=args.timeout)
    if proc.returncode != 0:
        tail = log.read_text(encoding='utf8', errors='replace').splitlines()[-15:]
        raise StudyError(f'run_graph failed (exit {proc.returncode}) for {case.case_id} '
                         f'{controller}; log {log}:\n  ' + '\n  '.join(tail))


def run_study(args: argparse.Namespace) -> int:
    """Run the study (graph or offline), then write the analysis; returns the exit status."""
    from fost_study import simulator
    from fost_study.analysis.bag import BagError, read_bag, resolve_bag
    from fost_study.analysis.cli import analyze_runs
    from fost_study.analysis.report import print_table
    from fost_study.analysis.run import run_from_episode
    from fost_study.readings import (
        AS_PRINTED,
        ReadingError,
        reading_from_args,
        simulation_config,
    )

    try:
        reading = reading_from_args(args)
    except ReadingError as exc:
        raise StudyError(str(exc)) from None
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    kw: dict[str, Any] = {'seed': args.seed}
    if args.duration is not None:
        kw['duration'] = args.duration
    try:
        cases = simulator.study_cases(args.study, **kw)
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    if args.cases:
        cases = cases[:args.cases]
    controllers = [c.strip().lower() for c in args.controllers.split(',') if c.strip()]
    known = registry.names()
    bad = [c for c in controllers if c not in known]
    if bad:
        raise StudyError(f'--controllers: unknown {bad}; choose from {list(known)}')
    rev = revision()
    gains: dict[str, tuple[Any, ...]] = {}
    sources: dict[str, str] = {}
    params: dict[str, Path] = {}
    if args.params_dir is not None and not args.params_dir.is_dir():
        raise StudyError(f'--params-dir {args.params_dir} is not a directory')
    ensemble = args.ensemble if args.offline and not args.no_ensemble else 0
    if args.offline and not args.no_ensemble and ensemble < 2:
        raise StudyError(f'--ensemble {args.ensemble} is out of range; valid range: >= 2 (the '
                         'gains and at least one perturbed copy), or --no-ensemble')
    n_threads = min(2, os.cpu_count() or 1)
    for c in controllers:
        gains[c], sources[c] = load_gains(c, args.params_dir or shipped_params_dir(),
                                          args.gain_set)
        params[c] = (Path(sources[c]) if sources[c].endswith('.yaml')
                     else write_params(gains[c], c, out / 'params' / f'{c}.yaml', sources[c]))
        print(f'[run_study] {c} gains ({args.gain_set} set): {sources[c]}: ' + '; '.join(
            f'joint{i + 1}: ' + ' '.join(f'{v:.10g}' for v in (
                dataclasses.astuple(g) if dataclasses.is_dataclass(g) else g))
            for i, g in enumerate(gains[c])), file=sys.stderr, flush=True)
    mode = 'offline' if args.offline else 'graph'
    jobs = [(case, c) for case in cases for c in controllers]
    progress = Progress(len(jobs), f'run_study {args.study} ({mode})')
    runs = []
    base_cfg = simulator.SimulationConfig()
    for i, (case, c) in enumerate(jobs, 1):
        what = f'{case.case_id} {c}'
        config = {'controller': c, 'study': case.study, 'magnitude': case.magnitude,
                  'case_id': case.case_id, 'seed': case.seed, 'duration': case.duration,
                  'h': case.h, 'gains': [dataclasses.asdict(g) if dataclasses.is_dataclass(g)
                                         else list(g) for g in gains[c]],
                  'gains_source': sources[c], 'gain_set': args.gain_set, 'revision': rev,
                  'mode': mode,
                  'arm': dataclasses.asdict(case.arm_params(base_cfg.arm)),
                  'effort_limit': base_cfg.effort_limit, 'reading': reading.to_dict()}
        if args.offline:
            progress.update(i, what)
            try:
                cfg = simulation_config(reading, study=case.study, duration=case.duration,
                                        h=case.h, controller=c, base=base_cfg)
                res = simulator.simulate(gains[c], case, cfg, engine='kernel',
                                         controller_type=c)
                if ensemble:
                    config['ensemble'] = chaos_ensemble(c, gains[c], case, cfg, res.obf,
                                                        size=ensemble, n_threads=n_threads)
            except Exception as exc:  # noqa: BLE001 - a diverged run is reported, not fatal
                print(f'\n[run_study] {what}: {type(exc).__name__}: {exc}', file=sys.stderr)
                progress.tick()
                continue
            runs.append(run_from_episode(res, controller=c, case=case, config=config))
            progress.tick()
            continue
        bags = out / 'bags'
        bags.mkdir(exist_ok=True)
        bag = bags / f'{case.case_id}__{c}'
        done = bags / f'{case.case_id}__{c}.done'
        run = None
        if done.is_file() and (bag / 'metadata.yaml').is_file() and _same_run(done, config):
            progress.update(i, what + ' (done, skipped)', timed=False)
        else:
            progress.update(i, what)
            if bag.exists():  # an interrupted run of ours: record it again
                shutil.rmtree(bag)
            done.unlink(missing_ok=True)
            _graph_run(case, c, params[c], bag, args, bags / f'{case.case_id}__{c}.log')
            try:
                resolve_bag(bag)
                run = read_bag(bag)
            except BagError as exc:
                raise StudyError(f'{what}: the recorded bag is unusable: {exc}') from None
            if run.status != 'FINISHED':
                raise StudyError(f'{what}: plant status {run.status} ({"; ".join(run.notes)})')
            done.write_text(json.dumps({'finished': time.strftime('%Y-%m-%dT%H:%M:%S'),
                                        'steps': run.n, **config}, indent=1) + '\n')
            progress.tick()
        try:
            runs.append(_fill(run if run is not None else read_bag(bag), case, c))
        except BagError as exc:
            raise StudyError(f'{what}: {exc}') from None
    progress.close()
    if not runs:
        raise StudyError('no run finished')
    chaotic = [r for r in runs if (r.config.get('ensemble') or {}).get('chaotic')]
    for r in chaotic:
        e = r.config['ensemble']
        print(f'[run_study] chaotic: {r.case_id} {r.controller}: OBF {e["obf"][0]:.6g}, '
              f'ensemble of {e["size"]} median {e["median"]:.6g} [{e["min"]:.6g} .. '
              f'{e["max"]:.6g}] (spread {e["spread"]:.3g} > {CHAOS_THRESHOLD:g})',
              file=sys.stderr)
    if args.no_figures:
        figures: bool | list[str] = False
    elif args.all_figures:
        figures = True
    else:
        typ = [cs for cs in cases if math.isclose(cs.magnitude, TYPICAL[args.study])]
        figures = [typ[0].case_id] if typ else [cases[-1].case_id]
    how = ('simulate(engine=kernel)' if args.offline
           else 'lockstep node graph, one bag per run in bags/')
    changed = reading.changes_from(AS_PRINTED)
    pre = (f'Study **{args.study}**, {len(cases)} case(s) x {len(controllers)} controller(s), '
           f'mode **{mode}** ({how}), '
           f'revision `{rev}`. Gain set **{args.gain_set}** '
           f'(`{GAIN_SETS[args.gain_set].format(controller="<controller>")}`): '
           + ', '.join(f'{c} from {sources[c]}' for c in controllers)
           + f'. Reading of the paper: **{reading.name}** '
           + (f'(changes from the paper as printed: `{json.dumps(changed)}`).' if changed
              else '(the paper as printed).'))
    if ensemble:
        pre += (f' Chaos ensemble: each cell also ran {ensemble - 1} copies of its gains with '
                f'every gain scaled by 1 + {ENSEMBLE_REL:g} s (s random signs, seed '
                f'{ENSEMBLE_SEED}; mu, lambda kept); {len(chaotic)} of {len(runs)} cell(s) moved '
                f'the OBF by more than {CHAOS_THRESHOLD:g} relative and are flagged chaotic '
                '(OBF: the ensemble median [min .. max]).')
    else:
        pre += (' No chaos ensemble (' + ('--no-ensemble' if args.offline else 'graph mode')
                + '): no cell is checked for chaos.')
    converged = {c: tuning_converged(sources[c]) for c in controllers}
    rows, rankings = analyze_runs(
        runs, out, title=f'{args.study} study ({mode})', figures=figures, preamble=pre,
        extra={'study': args.study, 'mode': mode, 'revision': rev, 'gain_set': args.gain_set,
               'gains_sources': sources, 'tuning_converged': converged,
               'reading': reading.to_dict(),
               'ensemble': ({'size': ensemble, 'rel': ENSEMBLE_REL, 'seed': ENSEMBLE_SEED,
                             'threshold': CHAOS_THRESHOLD, 'chaotic_cells': len(chaotic)}
                            if ensemble else None)},
        animate=bool(args.animate and figures is not False), converged=converged)
    print(print_table(rows, rankings))
    print(f'[run_study] gain set {args.gain_set}: ' + ', '.join(
        f'{c} {sources[c]}' for c in controllers), file=sys.stderr)
    print(f'[run_study] wrote {out}/summary.csv, summary.md, summary.json, figures/',
          file=sys.stderr)
    return 0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command line of ``scripts/run_study``."""
    from fost_study.readings import add_reading_arguments

    ap = argparse.ArgumentParser(prog='run_study', description=__doc__.split('\n\n')[0])
    from fost_study.simulator import ALL_STUDIES

    ap.add_argument('study', choices=ALL_STUDIES,
                    help='a study of the paper, or loop_delay (d = 0, 1, 2, 5 steps of delay '
                         'between a command and the plant applying it; not in the paper)')
    builtin = [c for c in registry.names() if registry.is_builtin(c)]
    ap.add_argument('--controllers', default=','.join(builtin),
                    help=f'comma-separated list of {",".join(registry.names())} (default: the '
                         f'{len(builtin)} built-in ones)')
    ap.add_argument('--offline', action='store_true',
                    help='run the cases with the offline simulator instead of the node graph')
    ap.add_argument('--params-dir', type=Path, default=None,
                    help='directory of the gains files (default: the package config dir, the '
                         'shipped gains); for the paper set a missing <controller>.yaml -> '
                         'simulator.DEFAULT_GAINS for the fuzzy controllers, an error for '
                         'the built-in baselines, its spec\'s defaults for a plugin\'s '
                         'controller')
    ap.add_argument('--gain-set', choices=tuple(GAIN_SETS), default='paper',
                    help='named gain set: paper (default, tuned on the delay-free loop) loads '
                         '<params-dir>/<controller>.yaml; delay (tuned for one step of loop '
                         'delay) loads <params-dir>/<controller>_delay.yaml, an error when '
                         'missing; the tuning record is tuning/<that name>.json')
    ap.add_argument('--ensemble', type=int, default=ENSEMBLE, metavar='N',
                    help=f'--offline: chaos ensemble of N (default {ENSEMBLE}) per controller '
                         f'and case, the gains and N - 1 copies with every gain perturbed by '
                         f'{ENSEMBLE_REL:g} relative (random signs, seed {ENSEMBLE_SEED}; mu, '
                         'lambda kept), one simulate_batch call; a cell whose OBF spread '
                         f'exceeds {CHAOS_THRESHOLD:g} relative is reported as the ensemble '
                         'median [min .. max], flagged chaotic, and ranked by that median')
    ap.add_argument('--no-ensemble', action='store_true',
                    help='--offline without the chaos ensemble: every cell is the one run of '
                         'its gains, none flagged (the graph path never runs one)')
    ap.add_argument('--out', type=Path, required=True, help='output directory')
    ap.add_argument('--duration', type=float, default=None,
                    help='run length (s); default the paper\'s 10 s')
    ap.add_argument('--seed', type=int, default=0, help='sensor-noise seed (default 0)')
    ap.add_argument('--cases', type=int, default=None, help='only the first N cases (smoke runs)')
    ap.add_argument('--all-figures', action='store_true',
                    help='per-case figures for every case (default: the paper\'s typical case)')
    ap.add_argument('--no-figures', action='store_true', help='tables only')
    ap.add_argument('--animate', action='store_true',
                    help='also write a GIF of the arm, the controllers side by side (figures/)')
    ap.add_argument('--timeout', type=float, default=900.0, help='per-run timeout (s)')
    ap.add_argument('--graph-arg', action='append', default=[],
                    help='extra argument passed to scripts/run_graph (repeatable), e.g. '
                         '--graph-arg=--deployment --graph-arg=separate (default: split)')
    add_reading_arguments(ap)
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run, and turn expected failures into one message and exit status 2."""
    args = parse_args(argv)
    os.environ.setdefault('MPLBACKEND', 'Agg')
    try:
        return run_study(args)
    except StudyError as exc:
        print(f'\nrun_study: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('\nrun_study: interrupted; finished runs are kept, re-run to resume',
              file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
