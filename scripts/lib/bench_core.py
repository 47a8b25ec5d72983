"""Benchmark of the numerical core (run through ``scripts/bench_core``).

Measures, in one process:

* ``FostController.step`` of all three joints (FOSTFPID: both fuzzy layers, both GL operators),
  timed per call with ``perf_counter_ns`` after a warm-up, kernel backend and the numpy backend
  (the naive baseline), on the measured signals of a recorded closed-loop run;
* one 10 s tracking episode, ``simulate(engine='kernel', record=True)`` (signal precompute
  included: the cache is cleared before every timed run) and ``engine='classes'`` (baseline);
* ``simulate_batch`` throughput for populations of 25 and 100 over ``os.cpu_count()`` threads
  (and 25 on one thread), in episode-seconds simulated per wall-clock second;
* numba compile time: the first call in this process (cache load, or compile on a cold cache)
  and, in the full run, a cold compile in a subprocess with an empty ``NUMBA_CACHE_DIR``;
* peak RSS (``resource.getrusage``), numba version, CPU count, load average, BLAS thread env.

Prints a table; with ``--json`` one JSON object on the last line. ``--quick`` shortens every
measurement (batch and baseline episodes are shorter; per-second figures stay comparable).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

TARGETS = {
    'controller_step_us_p50': ('<=', 20.0),
    'episode_realtime_factor': ('>=', 100.0),
    'batch_episode_seconds_per_s': ('>=', 500.0),
    'tuner_over_batch': ('>=', 0.8),
}

_COLD = r"""
import json, time
t0 = time.perf_counter()
from fost_study.simulator import DEFAULT_GAINS, StudyCase, simulate, simulate_batch
import numpy as np
t1 = time.perf_counter()
case = StudyCase('tracking', duration=0.01)
simulate(DEFAULT_GAINS, case)
t2 = time.perf_counter()
simulate_batch('fostfpid', np.array([[g.as_tuple() for g in DEFAULT_GAINS]]), case)
t3 = time.perf_counter()
print(json.dumps({'import': t1 - t0, 'simulate': t2 - t1, 'batch': t3 - t2}))
"""


def _percentiles(ns: np.ndarray) -> tuple[float, float, float]:
    us = ns / 1e3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), float(us.mean())


def _time_steps(ctrl: Any, r: np.ndarray, y: np.ndarray, n_calls: int, warmup: int) -> np.ndarray:
    n = r.shape[0]
    for k in range(warmup):
        ctrl.step(r[k % n], y[k % n])
    ctrl.reset()
    out = np.empty(n_calls, dtype=np.int64)
    clock = time.perf_counter_ns
    step = ctrl.step
    for k in range(n_calls):
        rk, yk = r[k % n], y[k % n]
        t0 = clock()
        step(rk, yk)
        out[k] = clock() - t0
    return out


def _kernel_breakdown(n: int) -> dict[str, float]:
    """Per closed-loop-step cost (us) of the two kernels the fused loop calls, timed in numba."""
    from arm_sim._jit import njit, rk4_step
    from arm_sim.dynamics import ArmParams
    from fost_controller.core.controllers import ControllerConfig, FostController, pack
    from fost_controller.core.kernels_controller import controller_step
    from fost_study.simulator import DEFAULT_GAINS

    @njit(cache=True, nogil=True)
    def ctrl_loop(
        n, r, y, kind, gains, wd, wi, hd, hi, ebuf, ubuf, pos, work, a, b, c, d, e, f, g, out
    ):  # noqa: ANN001, ANN202
        s = 0.0
        for k in range(n):
            for j in range(3):
                s += controller_step(
                    j,
                    r[k % r.shape[0], j],
                    y[k % y.shape[0], j],
                    kind,
                    gains,
                    wd,
                    wi,
                    hd,
                    hi,
                    ebuf,
                    ubuf,
                    pos,
                    work,
                    a,
                    b,
                    c,
                    d,
                    e,
                    f,
                    g,
                    out,
                )
        return s

    @njit(cache=True, nogil=True)
    def rk_loop(n, x, tau, prm, xn):  # noqa: ANN001, ANN202
        for _ in range(n):
            rk4_step(x, tau, 1e-3, prm, xn)
            for m in range(6):
                x[m] = 0.999 * xn[m]

    t = np.linspace(0.0, 10.0, 1000)
    r = np.ascontiguousarray(np.sin(0.2 * np.pi * t[:, None] + np.array([0.0, -0.8, -1.6])))
    y = r - 0.003 * np.cos(7.0 * t[:, None])
    pk = pack(FostController(ControllerConfig(), DEFAULT_GAINS))
    out = np.zeros((8, 3))
    ctrl_loop(10, r, y, *pk, out)
    t0 = time.perf_counter()
    ctrl_loop(n, r, y, *pk, out)
    ctrl_us = (time.perf_counter() - t0) / n * 1e6
    x, xn = np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0]), np.zeros(6)
    tau, prm = np.array([3.0, 1.0, 0.2]), ArmParams().as_array()
    rk_loop(10, x, tau, prm, xn)
    t0 = time.perf_counter()
    rk_loop(n, x, tau, prm, xn)
    rk_us = (time.perf_counter() - t0) / n * 1e6
    return {'kernel_controller_step_3joints_us': ctrl_us, 'kernel_rk4_step_us': rk_us}


def _cold_compile() -> dict[str, float] | None:
    with tempfile.TemporaryDirectory(prefix='fost-numba-cold-') as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        proc = subprocess.run(
            [sys.executable, '-c', _COLD],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
            check=False,
        )
    if proc.returncode != 0:
        print(f'cold-compile run failed:\n{proc.stderr}', file=sys.stderr)
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _tuner_figures(sim: Any, bcase: Any, cpus: int, quick: bool) -> dict[str, Any]:
    """Measure the tuner's own path beside the batch, and the saving of early stopping.

    The tuner's path: CMA-ES, the objective and the thread executor. Early stopping:
    differential evolution and the cuckoo search with and without it, the same seed
    (their results must be equal bit for bit), interleaved.
    """
    from fost_study.cma_es import CMAES, CMASettings
    from fost_study.cuckoo_search import CuckooSearch, CuckooSettings
    from fost_study.differential_evolution import DESettings, DifferentialEvolution
    from fost_study.executors import open_executor
    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.tuning.objective import make_space_objective
    from fost_study.tuning.space import build_space

    space = build_space('fofpid')
    cfg = simulation_config(DEFAULT, study='tracking', duration=bcase.duration,
                            controller='fofpid')
    obj = make_space_objective(space, sim.make_objective('fofpid', bcase, cfg))
    box = space.csa_bounds()
    out: dict[str, Any] = {}
    with open_executor('thread', cpus) as ex:
        budget = 96 if quick else 480
        es = CMAES(obj, box, CMASettings(popsize=24, max_evaluations=budget), executor=ex,
                   chunks=cpus)
        es.evaluate(np.tile(0.5 * (box.lower_array() + box.upper_array()), (cpus, 1)))
        t0 = time.perf_counter()
        r = es.run(0)
        wall = time.perf_counter() - t0
        out['tuner_episode_seconds_per_s'] = r.n_evaluations * bcase.duration / wall
        out['tuner_episodes'] = r.n_evaluations
        out['tuner_optimizer'] = 'cma (population 24, 2 blocks through the thread executor)'
        for name, make in (
            ('de', lambda es_: DifferentialEvolution(
                obj, box, DESettings(popsize=2, maxiter=3 if quick else 8), executor=ex,
                chunks=cpus, early_stop=es_).run(0)),
            ('cuckoo', lambda es_: CuckooSearch(
                obj, box, CuckooSettings(n_nests=12, max_iter=3 if quick else 10, seed=0),
                executor=ex, chunks=cpus, early_stop=es_).run()),
        ):
            walls = {}
            results = {}
            for es_ in (False, True, False, True):  # interleaved pairs
                t0 = time.perf_counter()
                results[es_] = make(es_)
                walls.setdefault(es_, []).append(time.perf_counter() - t0)
            same = (results[True].history == results[False].history
                    and results[True].best_x == results[False].best_x)
            out[f'early_stop_{name}_wall_s'] = min(walls[True])
            out[f'early_stop_{name}_wall_s_without'] = min(walls[False])
            out[f'early_stop_{name}_saving'] = 1.0 - min(walls[True]) / min(walls[False])
            out[f'early_stop_{name}_identical'] = bool(same)
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; return the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--quick', action='store_true', help='short smoke run')
    ap.add_argument('--json', action='store_true', help='print one JSON object on the last line')
    ap.add_argument('--no-cold', action='store_true', help='skip the cold-compile subprocess')
    args = ap.parse_args(argv)
    quick = bool(args.quick)

    t_imp = time.perf_counter()
    import numba
    from fost_controller.core.controllers import ControllerConfig, ControllerType, FostController
    from fost_study import simulator as sim

    import_s = time.perf_counter() - t_imp
    cpus = os.cpu_count() or 1
    res: dict[str, Any] = {
        'quick': quick,
        'numba_version': numba.__version__,
        'numpy_version': np.__version__,
        'python_version': platform.python_version(),
        'cpu_count': cpus,
        'cpu_model': platform.processor() or platform.machine(),
        'load_average_start': list(os.getloadavg()),
        'openblas_num_threads': os.environ.get('OPENBLAS_NUM_THREADS'),
        'openblas_note': (
            'OPENBLAS_NUM_THREADS='
            + repr(os.environ.get('OPENBLAS_NUM_THREADS'))
            + '; no BLAS call is on the hot path (scalar numba loops), set it to 1 when '
            'combining n_threads > 1 with numpy-heavy work to avoid oversubscription'
        ),
        'import_s': import_s,
    }

    # -- first calls (numba cache load, or compile when the cache is cold) -------------------
    tracking = sim.StudyCase('tracking')
    g_arr = np.array([[g.as_tuple() for g in sim.DEFAULT_GAINS]])
    t0 = time.perf_counter()
    sim.simulate(sim.DEFAULT_GAINS, sim.StudyCase('tracking', duration=0.01))
    res['jit_first_call_simulate_s'] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim.simulate_batch('fostfpid', g_arr, sim.StudyCase('tracking', duration=0.01))
    res['jit_first_call_batch_s'] = time.perf_counter() - t0
    if not quick and not args.no_cold:
        cold = _cold_compile()
        if cold is not None:
            res['jit_compile_cold_simulate_s'] = cold['simulate']
            res['jit_compile_cold_batch_s'] = cold['batch']
            res['jit_compile_cold_total_s'] = cold['simulate'] + cold['batch']

    # -- controller step -------------------------------------------------------------------
    ref_run = sim.simulate(sim.DEFAULT_GAINS, tracking)
    r_log, y_log = np.ascontiguousarray(ref_run.r), np.ascontiguousarray(ref_run.y)
    cfg = ControllerConfig(ControllerType.FOSTFPID)
    n_kernel = 10_000 if quick else 100_000
    n_numpy = 2_000 if quick else 10_000
    ns = _time_steps(FostController(cfg, sim.DEFAULT_GAINS), r_log, y_log, n_kernel, 2_000)
    p50, p99, mean = _percentiles(ns)
    res.update(
        controller_step_us_p50=p50,
        controller_step_us_p99=p99,
        controller_step_us_mean=mean,
        controller_step_calls=n_kernel,
    )
    ns = _time_steps(
        FostController(cfg, sim.DEFAULT_GAINS, backend='numpy'), r_log, y_log, n_numpy, 200
    )
    p50n, p99n, meann = _percentiles(ns)
    res.update(
        controller_step_us_p50_numpy=p50n,
        controller_step_us_p99_numpy=p99n,
        controller_step_us_mean_numpy=meann,
        controller_step_calls_numpy=n_numpy,
    )
    res['speedup_step'] = p50n / p50

    res.update(_kernel_breakdown(20_000 if quick else 100_000))

    # -- one episode -------------------------------------------------------------------------
    walls: list[float] = []
    cpu: list[float] = []
    for _ in range(3 if quick else 7):
        sim.clear_signal_cache()
        c0 = time.process_time()
        t0 = time.perf_counter()
        ep = sim.simulate(sim.DEFAULT_GAINS, tracking, engine='kernel', record=True)
        walls.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    ep_wall = float(np.median(walls))
    res['episode_cpu_s'] = float(np.median(cpu))
    res['episode_realtime_factor_cpu'] = tracking.duration / res['episode_cpu_s']
    res.update(
        episode_duration_s=tracking.duration,
        episode_wall_s=ep_wall,
        episode_wall_s_min=float(min(walls)),
        episode_realtime_factor=tracking.duration / ep_wall,
        episode_us_per_step=ep_wall / tracking.n_steps * 1e6,
        episode_obf=ep.obf,
    )
    base_case = sim.StudyCase('tracking', duration=1.0) if quick else tracking
    t0 = time.perf_counter()
    ep_c = sim.simulate(sim.DEFAULT_GAINS, base_case, engine='classes')
    wall_c = time.perf_counter() - t0
    ep_k = sim.simulate(sim.DEFAULT_GAINS, base_case, engine='kernel')
    res.update(
        episode_classes_duration_s=base_case.duration,
        episode_wall_s_classes=wall_c * tracking.duration / base_case.duration,
        episode_realtime_factor_classes=base_case.duration / wall_c,
        kernel_vs_classes_max_abs_theta_rad=float(np.max(np.abs(ep_k.theta - ep_c.theta))),
        kernel_vs_classes_max_abs_tau_nm=float(np.max(np.abs(ep_k.tau - ep_c.tau))),
    )
    res['speedup_episode'] = res['episode_wall_s_classes'] / ep_wall

    # -- batch -------------------------------------------------------------------------------
    rng = np.random.default_rng(0)
    bcase = sim.StudyCase('tracking', duration=1.0) if quick else tracking

    def population(p: int) -> np.ndarray:
        g = np.repeat(g_arr, p, axis=0)
        g[:, :, :4] *= rng.uniform(0.9, 1.1, (p, 3, 4))
        return g

    def throughput(p: int, threads: int, reps: int) -> tuple[float, float, float]:
        g = population(p)
        sim.simulate_batch('fostfpid', g[:threads], bcase, n_threads=threads)  # warm-up
        best, best_cpu = math.inf, math.inf
        for _ in range(reps):
            c0 = time.process_time()
            t0 = time.perf_counter()
            sim.simulate_batch('fostfpid', g, bcase, n_threads=threads)
            best = min(best, time.perf_counter() - t0)
            best_cpu = min(best_cpu, time.process_time() - c0)
        return p * bcase.duration / best, best, p * bcase.duration / best_cpu

    reps = 1 if quick else 2
    eps25, w25, eps25_cpu = throughput(25, cpus, reps)
    eps100, w100, _ = throughput(100, cpus, reps)
    eps1, w1, eps1_cpu = throughput(25, 1, reps)
    res.update(
        batch_episode_duration_s=bcase.duration,
        batch_threads=cpus,
        batch_episode_seconds_per_s=eps25,
        batch_wall_s=w25,
        batch_episode_seconds_per_s_100=eps100,
        batch_wall_s_100=w100,
        batch_episode_seconds_per_s_1thread=eps1,
        batch_parallel_efficiency=(eps25 / (eps1 * cpus)),
        batch_episode_seconds_per_cpu_s=eps25_cpu,
        batch_us_per_closed_loop_step_1thread=w1 / (25 * bcase.n_steps) * 1e6,
        batch_us_per_closed_loop_step_cpu_1thread=1e6
        / (eps1_cpu / bcase.duration * bcase.n_steps),
    )

    res.update(_tuner_figures(sim, bcase, cpus, quick))
    res['tuner_over_batch'] = res['tuner_episode_seconds_per_s'] / eps25

    res['peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res['load_average_end'] = list(os.getloadavg())
    res['targets'] = {k: f'{op} {v:g}' for k, (op, v) in TARGETS.items()}
    res['targets_met'] = {
        k: (res[k] <= v if op == '<=' else res[k] >= v) for k, (op, v) in TARGETS.items()
    }
    _print_table(res)
    if args.json:
        print(json.dumps(res, sort_keys=True))
    return 0


def _print_table(r: dict[str, Any]) -> None:
    def tgt(key: str) -> str:
        if key not in TARGETS:
            return ''
        op, v = TARGETS[key]
        return f'target {op} {v:g}  ' + ('MET' if r['targets_met'][key] else 'NOT MET')

    rows = [
        (
            'controller step p50 (us, 3 joints, kernel)',
            r['controller_step_us_p50'],
            'controller_step_us_p50',
        ),
        ('controller step p99 (us, kernel)', r['controller_step_us_p99'], ''),
        ('controller step p50 (us, numpy backend)', r['controller_step_us_p50_numpy'], ''),
        ('  speedup step (numpy / kernel)', r['speedup_step'], ''),
        ('in numba: controller_step x 3 joints (us)', r['kernel_controller_step_3joints_us'], ''),
        ('in numba: rk4_step (us)', r['kernel_rk4_step_us'], ''),
        ('episode 10 s, kernel, record (s)', r['episode_wall_s'], ''),
        ('  real-time factor', r['episode_realtime_factor'], 'episode_realtime_factor'),
        ('  us per closed-loop step', r['episode_us_per_step'], ''),
        ('  real-time factor per CPU second', r['episode_realtime_factor_cpu'], ''),
        ('episode 10 s, classes (s)', r['episode_wall_s_classes'], ''),
        ('  speedup episode (classes / kernel)', r['speedup_episode'], ''),
        ('  kernel vs classes max |dtheta| (rad)', r['kernel_vs_classes_max_abs_theta_rad'], ''),
        (
            f'batch P=25, {r["batch_threads"]} threads (episode-s/s)',
            r['batch_episode_seconds_per_s'],
            'batch_episode_seconds_per_s',
        ),
        (
            f'batch P=100, {r["batch_threads"]} threads (episode-s/s)',
            r['batch_episode_seconds_per_s_100'],
            '',
        ),
        ('batch P=25, 1 thread (episode-s/s)', r['batch_episode_seconds_per_s_1thread'], ''),
        ('  parallel efficiency', r['batch_parallel_efficiency'], ''),
        ('  episode-s per CPU second (P=25)', r['batch_episode_seconds_per_cpu_s'], ''),
        ('  us per closed-loop step (1 thread)', r['batch_us_per_closed_loop_step_1thread'], ''),
        (f'tuner path, CMA-ES, {r["tuner_episodes"]} episodes (episode-s/s)',
         r['tuner_episode_seconds_per_s'], ''),
        ('  tuner / batch P=25', r['tuner_over_batch'], 'tuner_over_batch'),
        ('early stopping: DE wall saving (fraction)', r['early_stop_de_saving'], ''),
        ('  DE identical with and without (1 = yes)', float(r['early_stop_de_identical']), ''),
        ('early stopping: cuckoo wall saving (fraction)', r['early_stop_cuckoo_saving'], ''),
        ('  cuckoo identical with and without (1 = yes)',
         float(r['early_stop_cuckoo_identical']), ''),
        ('jit first call: simulate (s)', r['jit_first_call_simulate_s'], ''),
        ('jit first call: batch (s)', r['jit_first_call_batch_s'], ''),
    ]
    if 'jit_compile_cold_total_s' in r:
        rows += [
            ('jit cold compile: simulate (s)', r['jit_compile_cold_simulate_s'], ''),
            ('jit cold compile: batch (s)', r['jit_compile_cold_batch_s'], ''),
        ]
    rows.append(('peak RSS (MB)', r['peak_rss_mb'], ''))
    print(
        f'bench_core{" (quick)" if r["quick"] else ""}: numba {r["numba_version"]}, '
        f'{r["cpu_count"]} CPUs, load {r["load_average_start"][0]:.2f} -> '
        f'{r["load_average_end"][0]:.2f}'
    )
    print(f'{"measure":48s} {"value":>12s}  target')
    print('-' * 88)
    for name, value, key in rows:
        print(f'{name:48s} {value:12.4g}  {tgt(key)}')
    print(r['openblas_note'])


if __name__ == '__main__':
    sys.exit(main())
