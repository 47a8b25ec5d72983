"""The sim-to-real measurement: how much of the gap the live tuner closes on a mismatched arm.

``python -m fost_study.live_tuning.measure --out DIR`` (see ``--help``). The arm: the MuJoCo
driver's engine with :class:`~.mismatch.Mismatch` (m3 = 0.125 kg, joint friction, a one-cycle
command delay), stepped with the controller by :class:`~.direct_arm.DirectArm` (the
``driver_host`` loop without the middleware, faster than real time). Start: a shipped gain set
tuned offline on the nominal model. The best reachable OBF on the mismatched model
(:mod:`.reference`): offline CMA-ES on the project's simulator with m3 and the delay
(``--reference-episodes`` episodes, a wider step) from the same start, its gains checked by one
live episode on the mismatched arm; then ``--refine-episodes`` of CMA-ES on the mismatched arm
itself from the best gains of the first live run (``cma``, seed 0). OBF_ref = the best of the
check, the best live result and the refinement (the share is of the gap to the best known OBF).
For each search and seed the live tuner runs ``--episodes`` episodes; the gap closed after ``n``
episodes is ``(OBF_start - OBF_best(n)) / (OBF_start - OBF_ref)``. Every run is a live tuning
record (resumable: a rerun continues it); ``summary.json``, ``summary.md`` and
``gap_closed.png`` are written from the records.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['gap_closed', 'main']

_Q0 = (0.0, -0.7071067811865476, -1.0)


def _start_gains(path: Path) -> tuple[list[float], str]:
    from fost_controller.params_file import read_params_file

    from fost_study.tuning.records import gains_vector

    p = read_params_file(path, 'fostfpid')
    return gains_vector(p.gains), p.alpha_integral or 'inside'


def _one(job: dict[str, Any]) -> str:
    """Run (or resume) one record; return its path."""
    from fost_study.live_tuning.config import EpisodeConfig, Limits, SearchConfig
    from fost_study.live_tuning.mismatch import Mismatch
    from fost_study.live_tuning.runner import LiveError, run_live
    from fost_study.tuning.space import build_space

    try:
        os.nice(10)
    except OSError:
        pass
    mm = Mismatch(**job['mismatch'])
    x, alpha = _start_gains(Path(job['gains']))
    if 'reference' in job:
        return _reference_job(job, mm, x, alpha)
    if 'recheck' in job:
        return _recheck_job(job, mm, alpha)
    arm = _arm(job, mm, x, alpha)
    out = Path(job['record'])
    try:
        run_live(arm, build_space('fostfpid'), x,
                 EpisodeConfig(duration=job['duration'], lead=0.05),
                 Limits(), SearchConfig(**job['search']), out,
                 arm_info={'backend': 'direct', 'mismatch': mm.to_dict(),
                           'gains_file': Path(job['gains']).name},
                 log=lambda s: None)
    except LiveError as exc:  # the run stopped safely: its record ends there
        return f'{out} stopped: {exc}'
    return str(out)


def _arm(job: dict[str, Any], mm: Any, x: Sequence[float], alpha: str) -> Any:
    """Return the mismatched arm of ``job`` with the controller at gains ``x``."""
    import tempfile

    from arm_sim.mujoco_arm import MujocoArmConfig

    from fost_study.live_tuning.direct_arm import DirectArm
    from fost_study.live_tuning.mismatch import payload_urdf

    urdf = payload_urdf(Path(job['urdf']), mm.m3, Path(tempfile.mkdtemp()) / 'arm_m3.urdf')
    return DirectArm('fostfpid', x, MujocoArmConfig(str(urdf), friction=mm.friction),
                     command_delay=mm.command_delay, q0=_Q0, alpha_integral=alpha)


def _reference_job(job: dict[str, Any], mm: Any, x: Sequence[float], alpha: str) -> str:
    """Offline CMA-ES on the simulator's mismatched model, then one live episode (the check)."""
    from fost_study.live_tuning.config import EpisodeConfig, Limits
    from fost_study.live_tuning.record import write_record
    from fost_study.live_tuning.reference import offline_reference
    from fost_study.live_tuning.runner import episodes_on

    out = Path(job['record'])
    if out.exists():
        return str(out)
    ref = offline_reference(x, mm.m3, mm.command_delay, **job['reference'])
    arm = _arm(job, mm, ref['gains'], alpha)
    res = episodes_on(arm, EpisodeConfig(duration=job['duration'], lead=0.05), Limits(),
                      ref['gains'])
    write_record(out, {'format': 'fost_live_tuning_reference/1', **ref,
                       'check_on_arm': res, 'mismatch': mm.to_dict()})
    return str(out)


def _recheck_job(job: dict[str, Any], mm: Any, alpha: str) -> str:
    """Re-run a record's best gains ``repeat`` times (each after a return to the start)."""
    from fost_study.live_tuning.config import EpisodeConfig, Limits
    from fost_study.live_tuning.record import write_record
    from fost_study.live_tuning.runner import episodes_on

    out = Path(job['record'])
    if out.exists():
        return str(out)
    best = json.loads(Path(job['recheck']).read_text())['best']
    arm = _arm(job, mm, best['gains'], alpha)
    res = episodes_on(arm, EpisodeConfig(duration=job['duration'], lead=0.05), Limits(),
                      best['gains'], repeat=job['repeat'])
    write_record(out, {'format': 'fost_live_tuning_recheck/1', 'of': Path(job['recheck']).name,
                       'recorded_obf': best['obf'], 'obf_repeats': res['obf_repeats']})
    return str(out)


def gap_closed(record: dict[str, Any], obf_ref: float,
               at: Sequence[int]) -> dict[int, float]:
    """``{n: (OBF_0 - best of episodes 0..n) / (OBF_0 - obf_ref)}`` of a live record."""
    eps = record['episodes']
    obf0 = eps[0]['obf']
    out = {}
    for n in at:  # a run stopped early keeps its best
        best = min(e['obf'] for e in eps[:n + 1] if e['obf'] is not None)
        out[n] = (obf0 - best) / (obf0 - obf_ref)
    return out


def refine_job(base: dict[str, Any], runs: dict[str, list[Path]], refine: Path,
               args: argparse.Namespace) -> dict[str, Any]:
    """Return the refinement's job: CMA-ES on the arm from the first live run's best gains.

    (The first run, ``cma`` seed 0, so that the refinement can start as soon as it is done.)
    """
    first = json.loads(next(iter(runs.values()))[0].read_text())
    gains = refine.with_name('refine_start_gains.yaml')
    _write_gains(gains, first['best']['gains'], Path(args.gains))
    return {**base, 'gains': str(gains), 'record': str(refine),
            'search': {'search': 'cma', 'episodes': args.refine_episodes, 'seed': 0,
                       'sigma': 0.05, 'order_sigma': 0.025}}


def _write_gains(path: Path, x18: Sequence[float], like: Path) -> None:
    """Write ``x18`` as a controller params file with the settings of ``like``."""
    import dataclasses

    from fost_controller.params_file import read_params_file, write_params_file

    from fost_study.tuning.records import vector_gains

    p = read_params_file(like, 'fostfpid')
    write_params_file(path, dataclasses.replace(
        p, gains=vector_gains(x18), header=('The best gains of the live runs (measure.py)',)))


def _summarize(out: Path, runs: dict[str, list[Path]], ref: Path, at: Sequence[int],
               refine: Path | None) -> None:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    rref = json.loads(ref.read_text())
    live = {name: [json.loads(p.read_text()) for p in paths] for name, paths in runs.items()}
    obf0 = next(iter(live.values()))[0]['episodes'][0]['obf']
    obf_check = rref['check_on_arm']['obf']
    best_live = min(r['best']['obf'] for recs in live.values() for r in recs)
    obf_refine = json.loads(refine.read_text())['best']['obf'] if refine else None
    obf_ref = min(x for x in (obf_check, best_live, obf_refine) if x is not None)
    table: dict[str, Any] = {'obf_start': obf0, 'obf_ref': obf_ref, 'obf_offline_check': obf_check,
                             'obf_best_live': best_live, 'obf_refine': obf_refine,
                             'offline': {
                                 k: rref[k] for k in ('reading', 'episodes', 'obf_sim_start',
                                                      'obf_sim', 'sigma', 'popsize')},
                             'searches': {}}
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for name, recs in live.items():
        per = [gap_closed(r, obf_ref, at) for r in recs]
        aborts = sum(1 for r in recs for e in r['episodes'] if e['abort'] is not None)
        rechecks = [json.loads(p.read_text()) for p in
                    (out / 'records' / f'{name}_seed{i}_recheck.json' for i in range(len(recs)))
                    if p.exists()]
        again = [v for c in rechecks for v in c['obf_repeats'] if v is not None]
        table['searches'][name] = {
            'recheck_obf': {'n': len(again), 'aborted': sum(
                1 for c in rechecks for v in c['obf_repeats'] if v is None),
                'median': float(np.median(again)) if again else None,
                'min': min(again, default=None), 'max': max(again, default=None)},
            'seeds': len(recs),
            'median': {n: float(np.median([g[n] for g in per])) for n in at},
            'min': {n: float(np.min([g[n] for g in per])) for n in at},
            'max': {n: float(np.max([g[n] for g in per])) for n in at},
            'aborts': aborts,
            'episodes': sum(len(r['episodes']) - 1 for r in recs),
            'best_obf_median': float(np.median([r['best']['obf'] for r in recs])),
        }
        n_max = max(len(r['episodes']) for r in recs) - 1
        curves = np.array([[list(gap_closed(r, obf_ref, [n]).values())[0]
                            for n in range(n_max + 1)] for r in recs])
        line, = ax.plot(np.arange(n_max + 1), np.median(curves, axis=0), label=name)
        ax.fill_between(np.arange(n_max + 1), curves.min(axis=0), curves.max(axis=0),
                        color=line.get_color(), alpha=0.2)
    ax.axhline(0.5, color='k', lw=0.6, ls='--')
    ax.set_xlabel('live episodes')
    ax.set_ylabel('share of the gap closed')
    ax.set_title('Live tuning on the mismatched arm (median, min-max of seeds)', fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / 'gap_closed.png', dpi=120)
    (out / 'summary.json').write_text(json.dumps(table, indent=1) + '\n')
    lines = [f'OBF of the start gains on the mismatched arm: {obf0:.6g}; far end of the gap '
             f'{obf_ref:.6g} = the best of: the offline gains checked on the arm '
             f'({obf_check}; {rref["reading"]}, {rref["episodes"]} episodes, simulator OBF '
             f'{rref["obf_sim_start"]:.4g} -> {rref["obf_sim"]:.4g}), the best live result '
             f'({best_live:.6g}) and offline CMA-ES on the arm from it ({obf_refine})', '',
             '| search | seeds | ' + ' | '.join(f'{n} episodes' for n in at)
             + ' | aborts / episodes |',
             '|---|---|' + '---|' * len(at) + '---|']
    for name, s in table['searches'].items():
        cells = ' | '.join(f'{100 * s["median"][n]:.0f} % ({100 * s["min"][n]:.0f}-'
                           f'{100 * s["max"][n]:.0f})' for n in at)
        lines.append(f'| {name} | {s["seeds"]} | {cells} | {s["aborts"]} / {s["episodes"]} |')
    lines.append('')
    for name, s in table['searches'].items():
        c = s['recheck_obf']
        if c['n']:
            lines.append(f'{name}: best OBF median {s["best_obf_median"]:.4g}; the best gains '
                         f'of each seed run again ({c["n"]} episodes, {c["aborted"]} aborted): '
                         f'OBF median {c["median"]:.4g} ({c["min"]:.4g}-{c["max"]:.4g})')
    (out / 'summary.md').write_text('\n'.join(lines) + '\n')
    print('\n'.join(lines))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the measurement (see the module docstring); returns the exit status."""
    from fost_study.live_tuning.mismatch import Mismatch

    root = Path(__file__).resolve().parents[5]
    ap = argparse.ArgumentParser(prog='measure', description=__doc__.split('\n')[0])
    ap.add_argument('--out', type=Path, required=True)
    ap.add_argument('--gains', type=Path,
                    default=root / 'ros2_ws/src/fost_controller/config/fostfpid_delay.yaml')
    ap.add_argument('--urdf', type=Path,
                    default=root / 'ros2_ws/src/arm_sim/urdf/three_link_arm.urdf')
    ap.add_argument('--seeds', type=int, default=5)
    ap.add_argument('--episodes', type=int, default=100)
    ap.add_argument('--duration', type=float, default=10.0, help='tuning trajectory (s)')
    ap.add_argument('--reference-episodes', type=int, default=3000,
                    help='episodes of the offline CMA-ES on the simulator')
    ap.add_argument('--searches', default='cma,bayes')
    ap.add_argument('--refine-episodes', type=int, default=200,
                    help='episodes of the offline CMA-ES on the mismatched arm from the best '
                         'gains of the first live run (0: none)')
    ap.add_argument('--recheck', type=int, default=3,
                    help="episodes re-running each run's best gains (0: none)")
    ap.add_argument('--jobs', type=int, default=3)
    ap.add_argument('--summary-only', action='store_true')
    args = ap.parse_args(argv)
    mm = Mismatch()
    rec_dir = args.out / 'records'
    base = {'urdf': str(args.urdf), 'gains': str(args.gains), 'duration': args.duration,
            'mismatch': {'m3': mm.m3, 'friction': mm.friction,
                         'command_delay': mm.command_delay}}
    ref = rec_dir / 'reference_offline.json'
    jobs = [{**base, 'record': str(ref),
             'reference': {'budget': args.reference_episodes, 'sigma': 0.1, 'popsize': 24,
                           'seed': 0, 'duration': args.duration}}]
    runs: dict[str, list[Path]] = {}
    for name in args.searches.split(','):
        for seed in range(args.seeds):
            p = rec_dir / f'{name}_seed{seed}.json'
            runs.setdefault(name, []).append(p)
            jobs.append({**base, 'record': str(p),
                         'search': {'search': name, 'episodes': args.episodes, 'seed': seed}})
    refine = rec_dir / 'reference_refine.json'
    if not args.summary_only:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            for path in pool.map(_one, jobs):
                print(f'[measure] done {path}', flush=True)
        if args.refine_episodes:
            print(f'[measure] done {_one(refine_job(base, runs, refine, args))}', flush=True)
        if args.recheck:  # the best gains of every run again, from other starting histories
            checks = [{**base, 'recheck': str(p), 'repeat': args.recheck,
                       'record': str(p.with_name(p.stem + '_recheck.json'))}
                      for ps in runs.values() for p in ps]
            with ProcessPoolExecutor(max_workers=args.jobs) as pool:
                for path in pool.map(_one, checks):
                    print(f'[measure] done {path}', flush=True)
    _summarize(args.out, runs, ref, [n for n in (25, 50, 100) if n <= args.episodes],
               refine if refine.exists() else None)
    return 0


if __name__ == '__main__':
    sys.exit(main())
