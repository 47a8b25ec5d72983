"""Benchmark the ROS 2 node graph (``scripts/bench_graph``).

Every figure comes from ``scripts/run_graph --json`` runs (the same launcher as the studies),
each arrangement run ``--repeats`` times (default 3, 1 with ``--quick``): a figure's key holds
the median of the repeats, ``<key>_worst`` the worst (the lowest rate or real-time factor, the
highest late share, latency, jitter or stale share), ``repeat_values`` every repeat's value.

* ``lockstep_rtf_tracking``: plant + controller (+ the reference node), separate processes
  (``--deployment separate``); ``lockstep_rtf_full``: all five nodes (``--all-stages``:
  disturbance on both paths and noise, here with ``per = 0.005``), separate processes; the same
  ``_split`` (run_graph's default deployment: the plant, reference, disturbance and noise in one
  process wired in-process, the controller in its own; two DDS hops a step), ``_composed`` (one
  process, DDS between the nodes) and ``_intra`` (``--composed --intra-process``); and
  ``lockstep_rtf_full_driver`` (``--deployment driver``: the plant alone, the stages wired
  in-process with the controller), ``lockstep_rtf_tracking_in_driver`` /
  ``lockstep_rtf_full_in_driver`` (``--deployment in_driver``: the controller inside the plant's
  process with the stages, the whole loop in-process). Real-time
  factor = simulated time / wall time from the first answered state to FINISHED.
* realtime (tracking graph, separate processes; ``--realtime-duration``, default 30 s):
  ``realtime_rate_hz`` (cycles / wall), ``realtime_late_pct`` (cycles started more than 0.5 ms
  after their slot), ``realtime_stale_commands_pct`` (cycles whose command did not answer the
  latest state), ``period_jitter_us_p99`` (|period - 1 ms|), ``latency_us_p50`` /
  ``latency_us_p99`` (wall time from publishing state k to receiving the command tagged t_k at
  the plant). The same figures ``realtime_split_*`` for the tracking graph and (except with
  ``--quick``) ``realtime_full_split_*`` for the full graph in the split deployment (and
  ``realtime_full_driver_*`` in the driver deployment), ``realtime_in_driver_*`` and
  ``realtime_full_in_driver_*`` (``--deployment in_driver``, each run right after its split
  run in every repeat, so the two are interleaved), and
  (except with ``--quick``) both again with ``run_graph --no-pin-cpus`` (the split runs are
  pinned by default in realtime, each of the two processes on a CPU of its own; unpinned the
  scheduler places every thread): ``realtime_split_unpinned_*``,
  ``realtime_full_split_unpinned_*``;
  the tracking split run with the controller's process polling for messages on its core
  (``run_graph --busy-poll``): ``realtime_split_poll_*``;
  and the tracking split run with the plant's loop waiting actively for the last 0.2 ms of
  each slot instead of sleeping to it (``--realtime-spin 0.0002``): ``realtime_split_spin_*``.
* the live view's cost (``run_graph --view``: ``viz_node``, a Foxglove WebSocket server on any
  free port, decimated to 30 Hz per topic, no client connected): the realtime run again with
  the view (``realtime_view_*``, the same figures) and, except with ``--quick``, the lockstep
  tracking run with the view (``lockstep_rtf_tracking_view``); ``view_effect`` puts each
  figure without and with the view side by side, with their ratio (with / without).
* ``cpu_pct_per_node``: CPU of each process (psutil, user + system) over the full lockstep run,
  in % of one core; ``cpu_pct_per_node_realtime`` over the realtime run.

* ``transport_*``: the floor under all of it, measured in the same run with empty Python
  nodes passing a 3-value command as raw CDR through rclpy + Fast DDS (EventsExecutor,
  reliable): a two-process ping-pong (round trips per second, wall time per hop, CPU per
  message handled: take, callback, publish) and ``transport_ring5_rtf``, the real-time factor a
  lockstep ring of five such processes would reach (laps per second / 1000): the ceiling of
  ``lockstep_rtf_full`` in separate processes, before the nodes do any work.

* ``wakeup_*``: the machine's own floor under the realtime figures, in the same run: one thread
  of a fresh process waiting for 1 ms slots for ``--wakeup-duration`` s (default 10, 2 with
  ``--quick``) with the plant loop's wait (``arm_sim.plant_timing.wait_until``), sleeping to
  each slot (``wakeup_sleep_*``) and with 0.2 ms of active waiting (``--realtime-spin 0.0002``,
  ``wakeup_spin_*``): lateness p50 / p99 / p99.9 (us) and the share of slots more than 0.5 ms
  late (the plant's late threshold); and sleeping at ``SCHED_FIFO`` priority
  :data:`FIFO_PROBE` (``wakeup_fifo_*``, the best a privileged deployment gets from this
  machine), or, where this user may not use ``SCHED_FIFO``, ``wakeup_fifo_unavailable`` with the
  reason. A machine whose lone sleeping thread already misses 1 % of its slots cannot hold the
  graph's budget by any change to the graph; one whose lone ``SCHED_FIFO`` thread does cannot
  hold it with real-time privileges either.

Also reported: the machine's load average and CPU count (the figures are lower bounds on a
shared machine), the round-trip latency in lockstep, and with ``--variants``: the full graph
with the ``SingleThreadedExecutor`` in the arm_sim nodes and without ``use_sim_time``;
realtime with the timer loop and intra-process.
``--rt-priority P`` runs the graph processes SCHED_FIFO (as a robot would): on a shared machine
it separates the graph's own cost from the wait for a CPU.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
RUN_GRAPH = ROOT / 'scripts' / 'run_graph'

#: Figures compared without and with the live view: (without, with).
VIEW_PAIRS = {
    'lockstep_rtf_tracking': ('lockstep_rtf_tracking', 'lockstep_rtf_tracking_view'),
    'realtime_rate_hz': ('realtime_rate_hz', 'realtime_view_rate_hz'),
    'realtime_late_pct': ('realtime_late_pct', 'realtime_view_late_pct'),
    'realtime_stale_commands_pct': ('realtime_stale_commands_pct',
                                    'realtime_view_stale_commands_pct'),
    'latency_us_p50': ('latency_us_p50', 'realtime_view_latency_us_p50'),
    'latency_us_p99': ('latency_us_p99', 'realtime_view_latency_us_p99'),
    'period_jitter_us_p99': ('period_jitter_us_p99', 'realtime_view_jitter_us_p99'),
}
#: run_graph options of the live view in the bench (any free port: runs may overlap).
VIEW_ARGS = ['--view', '--view-port', '0']

#: The machine's floor (transport ring, wake-up lateness): a module of its own beside this one.
_FLOOR_SPEC = importlib.util.spec_from_file_location(
    'bench_floor', Path(__file__).resolve().with_name('bench_floor.py'))
assert _FLOOR_SPEC is not None and _FLOOR_SPEC.loader is not None
bench_floor = importlib.util.module_from_spec(_FLOOR_SPEC)
_FLOOR_SPEC.loader.exec_module(bench_floor)
SPIN_PROBE = bench_floor.SPIN_PROBE
FIFO_PROBE = bench_floor.FIFO_PROBE
ring_member = bench_floor.ring_member
transport = bench_floor.transport
wakeup = bench_floor.wakeup
wakeup_member = bench_floor.wakeup_member

#: key -> (comparison, target)
TARGETS = {
    'lockstep_rtf_tracking': ('>=', 1.0),
    'lockstep_rtf_full': ('>=', 1.0),
    # the same target for the deployments that compose the nodes in one process
    'lockstep_rtf_tracking_composed': ('>=', 1.0),
    'lockstep_rtf_full_composed': ('>=', 1.0),
    'lockstep_rtf_tracking_intra': ('>=', 1.0),
    'lockstep_rtf_full_intra': ('>=', 1.0),
    'lockstep_rtf_tracking_split': ('>=', 1.0),
    'lockstep_rtf_full_split': ('>=', 1.0),
    'realtime_rate_hz': ('>=', 990.0),
    'realtime_late_pct': ('<=', 1.0),
    'latency_us_p99': ('<=', 1000.0),
    'realtime_split_rate_hz': ('>=', 990.0),
    'realtime_split_late_pct': ('<=', 1.0),
    'realtime_split_latency_us_p99': ('<=', 1000.0),
    'realtime_full_split_rate_hz': ('>=', 990.0),
    'realtime_full_split_late_pct': ('<=', 1.0),
    'realtime_full_split_latency_us_p99': ('<=', 1000.0),
    # the controller inside the plant's process (--deployment in_driver, issue 28's deployment)
    'lockstep_rtf_tracking_in_driver': ('>=', 1.0),
    'lockstep_rtf_full_in_driver': ('>=', 1.0),
    'realtime_in_driver_rate_hz': ('>=', 990.0),
    'realtime_in_driver_late_pct': ('<=', 1.0),
    'realtime_in_driver_latency_us_p99': ('<=', 1000.0),
}
#: Figures where more is better (the worst repeat is the lowest); for all others the highest.
HIGHER_IS_BETTER = ('rtf', 'rate_hz')


def higher_is_better(key: str) -> bool:
    """Return True for a figure whose worst repeat is its lowest value (rates, rtf)."""
    return any(part in key for part in HIGHER_IS_BETTER)


def aggregate(values: dict[str, list[float | None]]) -> dict[str, Any]:
    """Return each figure's median over its repeats, ``<key>_worst`` and ``repeat_values``.

    A repeat without a value (a failed run) is left out; a figure no repeat measured is None.
    The median of an even number of repeats is the mean of the middle two.
    """
    import statistics

    out: dict[str, Any] = {'repeat_values': {}}
    for key, vals in values.items():
        got = [v for v in vals if v is not None]
        out['repeat_values'][key] = vals
        if not got:
            out[key] = out[f'{key}_worst'] = None
            continue
        median = statistics.median(got)
        worst = min(got) if higher_is_better(key) else max(got)
        exact = all(isinstance(v, int) for v in got) and median == int(median)
        out[key] = int(median) if exact else round(float(median), 4)
        out[f'{key}_worst'] = worst if isinstance(worst, int) else round(float(worst), 4)
    return out


def run_graph(args: list[str], timeout: float, rt_priority: int) -> dict[str, Any]:
    """One ``run_graph --json`` run; its summary (``ok`` false and ``failure`` on error)."""
    cmd = [str(RUN_GRAPH), '--json', '--quiet', *args]
    if rt_priority:
        cmd += ['--rt-priority', str(rt_priority)]
    t0 = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              env=os.environ)
    except subprocess.TimeoutExpired:
        return {'ok': False, 'failure': f'timeout after {timeout:g} s: {" ".join(cmd)}'}
    lines = proc.stdout.strip().splitlines()
    try:
        summary = json.loads(lines[-1]) if lines else {}
    except json.JSONDecodeError:
        summary = {}
    if not summary:
        summary = {'ok': False, 'failure': proc.stderr[-1500:]}
    summary['elapsed_s'] = time.monotonic() - t0
    summary['cmd'] = ' '.join(cmd[1:])
    return summary


def _cpu(summary: dict[str, Any]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for name, n in summary.get('nodes', {}).items():
        key = n['process'] if n['process'] != name and n['process'] == 'graph_container' else name
        cpu = n.get('cpu_pct')
        out[key] = None if cpu is None else round(cpu, 1)
    return out


def lockstep_figures(name: str, s: dict[str, Any]) -> dict[str, float | None]:
    """Return the figures of one lockstep run of arrangement ``name``."""
    fig: dict[str, float | None] = {
        f'lockstep_rtf_{name}': round(s['rtf'], 4) if s.get('ok') else None}
    if name == 'full':
        plant = s.get('nodes', {}).get('plant', {}).get('counters', {}) if s.get('ok') else {}
        fig['lockstep_round_trip_us_p50'] = plant.get('latency_us_p50')
        fig['lockstep_round_trip_us_p99'] = plant.get('latency_us_p99')
    return fig


def realtime_figures(name: str, s: dict[str, Any]) -> dict[str, float | None]:
    """Return the figures of one realtime run of arrangement ``name`` (None where it failed)."""
    c = s.get('nodes', {}).get('plant', {}).get('counters', {})
    ok = bool(s.get('ok')) and c.get('cycles', 0) > 0
    rate = c['cycles'] / (c['wall_us'] / 1e6) if ok and c.get('wall_us') else None
    fig: dict[str, float | None] = {
        f'{name}_rate_hz': None if rate is None else round(rate, 1),
        f'{name}_late_pct': round(100.0 * c['late_cycles'] / c['cycles'], 3) if ok else None,
        f'{name}_overruns': c.get('overruns') if ok else None,
        f'{name}_stale_commands_pct': (round(100.0 * c['stale_commands'] / c['cycles'], 2)
                                       if ok else None),
    }
    # the separate-process tracking run keeps its historical key names
    jitter, p50, p99 = (('period_jitter_us_p99', 'latency_us_p50', 'latency_us_p99')
                        if name == 'realtime' else (f'{name}_jitter_us_p99',
                                                    f'{name}_latency_us_p50',
                                                    f'{name}_latency_us_p99'))
    fig.update({jitter: c.get('jitter_us_p99') if ok else None,
                p50: c.get('latency_us_p50') if ok else None,
                p99: c.get('latency_us_p99') if ok else None})
    return fig


def arrangements(ns: argparse.Namespace, d: float,
                 rd: float) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Return the lockstep and the realtime arrangements: name -> run_graph options."""
    sep, split = ['--deployment', 'separate'], ['--deployment', 'split']
    in_driver = ['--deployment', 'in_driver']
    track = ['--study', 'tracking', '--duration', repr(d)]
    full = ['--study', 'noise', '--magnitude', '0.005', '--all-stages', '--duration', repr(d)]
    lock: dict[str, list[str]] = {'tracking': [*track, *sep]}
    if not ns.quick:  # right after the run it is compared with (--quick: realtime only)
        lock['tracking_view'] = [*track, *sep, *VIEW_ARGS]
    lock.update({
        'full': [*full, *sep],
        'tracking_split': [*track, *split], 'tracking_in_driver': [*track, *in_driver],
        'full_split': [*full, *split], 'full_in_driver': [*full, *in_driver],
        'full_driver': [*full, '--deployment', 'driver'],
        'tracking_composed': [*track, '--composed'], 'full_composed': [*full, '--composed'],
        'tracking_intra': [*track, '--composed', '--intra-process'],
        'full_intra': [*full, '--composed', '--intra-process'],
    })
    if ns.variants:
        lock['full_single_executor'] = [*full, *sep, '--executor', 'single']
        lock['full_no_sim_time'] = [*full, *sep, '--no-sim-time']
    rt_track = ['--study', 'tracking', '--mode', 'realtime', '--duration', repr(rd)]
    rt_full = ['--study', 'noise', '--magnitude', '0.005', '--all-stages', '--mode', 'realtime',
               '--duration', repr(rd)]
    rt: dict[str, list[str]] = {'realtime': [*rt_track, *sep],
                                'realtime_view': [*rt_track, *sep, *VIEW_ARGS],
                                'realtime_split': [*rt_track, *split],
                                # beside split, in every repeat: the controller in the plant's
                                # process, the whole loop in-process
                                'realtime_in_driver': [*rt_track, *in_driver]}
    if not ns.quick:
        rt['realtime_full_split'] = [*rt_full, *split]
        rt['realtime_full_in_driver'] = [*rt_full, *in_driver]
        rt['realtime_full_driver'] = [*rt_full, '--deployment', 'driver']
        # the plant's loop waiting actively the last SPIN_PROBE of each slot (it sleeps by
        # default)
        rt['realtime_split_spin'] = [*rt_track, *split, '--realtime-spin', repr(SPIN_PROBE)]
        # the split runs without run_graph's default pinning (each process on a CPU of its own)
        rt['realtime_split_unpinned'] = [*rt_track, *split, '--no-pin-cpus']
        # the controller's process polling on its core instead of sleeping (--busy-poll)
        rt['realtime_split_poll'] = [*rt_track, *split, '--busy-poll']
        rt['realtime_full_split_unpinned'] = [*rt_full, *split, '--no-pin-cpus']
    if ns.variants:
        rt['realtime_full'] = [*rt_full, *sep]
        rt['realtime_timer_loop'] = [*rt_track, *sep, '--realtime-loop', 'timer']
        rt['realtime_intra'] = [*rt_track, '--composed', '--intra-process']
    return lock, rt


def selected(plan: tuple[dict[str, list[str]], dict[str, list[str]]],
             only: str | None) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Keep the arrangements named in ``only`` (comma-separated; None: all).

    ValueError names the unknown ones and the valid ones.
    """
    if only is None:
        return plan
    names = [n.strip() for n in only.split(',') if n.strip()]
    lock, rt = plan
    unknown = [n for n in names if n not in lock and n not in rt]
    if unknown or not names:
        raise ValueError(f'--only {only!r}: unknown arrangement(s) {unknown or [only]}; valid: '
                         f'{", ".join([*lock, *rt])}')
    return ({k: v for k, v in lock.items() if k in names},
            {k: v for k, v in rt.items() if k in names})


#: Result key of the CPU split -> the arrangement it is taken from (its last good repeat).
CPU_KEYS = {'cpu_pct_per_node': 'full', 'cpu_pct_per_node_split': 'full_split',
            'cpu_pct_per_node_realtime': 'realtime',
            'cpu_pct_per_node_realtime_split': 'realtime_split',
            'cpu_pct_per_node_realtime_in_driver': 'realtime_in_driver',
            'cpu_pct_per_node_realtime_view': 'realtime_view'}


def bench(ns: argparse.Namespace) -> dict[str, Any]:
    """Run the arrangements ``repeats`` times; return the result object (figures, failures)."""
    d = ns.duration if ns.duration is not None else (0.3 if ns.quick else 3.0)
    rd = ns.realtime_duration if ns.realtime_duration is not None else (
        1.0 if ns.quick else 30.0)
    repeats = ns.repeats if ns.repeats is not None else (1 if ns.quick else 3)
    timeout = 120.0 + 60.0 * max(d, rd)
    lock, rt = selected(arrangements(ns, d, rd), ns.only)
    out: dict[str, Any] = {
        'quick': bool(ns.quick), 'lockstep_duration_s': d, 'realtime_duration_s': rd,
        'repeats': repeats, 'cpu_count': os.cpu_count(),
        'load_average_1min_start': round(os.getloadavg()[0], 2), 'rt_priority': ns.rt_priority,
        'only': ns.only,
    }
    failures: dict[str, str] = {}
    summaries: dict[str, Any] = {}
    values: dict[str, list[float | None]] = {}
    cpus: dict[str, Any] = {}
    # repeat after repeat (not all repeats of one arrangement in a row): a load that comes and
    # goes spreads over all the arrangements instead of spoiling one
    for r in range(repeats):
        tag = f' (repeat {r + 1}/{repeats})' if repeats > 1 else ''
        for name, args in [*lock.items(), *rt.items()]:
            s = run_graph(args, timeout, ns.rt_priority)
            summaries[name] = s
            realtime = name in rt
            fig = realtime_figures(name, s) if realtime else lockstep_figures(name, s)
            ok = fig[f'{name}_rate_hz'] is not None if realtime else bool(s.get('ok'))
            if ok:
                cpus[name] = _cpu(s)
            else:
                failures[f'{name}#{r + 1}' if repeats > 1 else name] = s.get('failure',
                                                                            'no cycles')
            for k, v in fig.items():
                values.setdefault(k, []).append(v)
            if realtime:
                line = str(fig)
            elif ok:
                line = f"rtf {s['rtf']:.3f} ({s['steps']} steps in {s['wall_s']:.2f} s)"
            else:
                line = f"FAILED {s.get('failure', '')[:300]}"
            print(f"[bench_graph] {'realtime' if realtime else 'lockstep'} {name}{tag}: {line}",
                  file=sys.stderr)
    out.update(aggregate(values))
    out.update({key: cpus[name] for key, name in CPU_KEYS.items() if name in cpus})
    out.update(transport(200 if ns.quick else 5000, timeout))
    wd = ns.wakeup_duration if ns.wakeup_duration is not None else (2.0 if ns.quick else 10.0)
    out.update(wakeup(wd, timeout))
    out['view_effect'] = view_effect(out)
    # a realtime run that FAILED (the arm diverged when the loop starved) has no figures
    if 'realtime' in summaries and 'realtime_view' in summaries:
        out['view_effect']['realtime_status'] = {
            'without': summaries['realtime'].get('status'),
            'with': summaries['realtime_view'].get('status'), 'ratio': None}
    out['load_average_1min_end'] = round(os.getloadavg()[0], 2)
    # the targets of the arrangements that ran (all of them without --only)
    ran = {k: t for k, t in TARGETS.items() if k in out}
    out['targets_met'] = {k: _met(out.get(k), *t) for k, t in ran.items()}
    out['targets_met_worst'] = {k: _met(out.get(f'{k}_worst'), *t) for k, t in ran.items()}
    out['failures'] = failures
    out['runs'] = {k: {'cmd': v.get('cmd'), 'elapsed_s': round(v.get('elapsed_s', 0.0), 2),
                       'detail': v.get('detail', '')} for k, v in summaries.items()}
    return out


def view_effect(r: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Return each :data:`VIEW_PAIRS` figure without and with the view, and with / without."""
    out: dict[str, dict[str, Any]] = {}
    for label, (without_key, with_key) in VIEW_PAIRS.items():
        if with_key not in r:
            continue  # not run (--quick: no lockstep run with the view)
        without, with_view = r.get(without_key), r.get(with_key)
        ratio = None
        if without is not None and with_view is not None and without != 0:
            ratio = round(with_view / without, 3)
        out[label] = {'without': without, 'with': with_view, 'ratio': ratio}
    return out


def _met(value: Any, op: str, target: float) -> bool | None:
    if value is None:
        return None
    return value >= target if op == '>=' else value <= target


def _cell(v: Any) -> str:
    return '-' if v is None else (f'{v:.3f}' if isinstance(v, float) else str(v))


def _verdict(met: bool | None) -> str:
    return 'ok' if met else ('MISSED' if met is False else '-')


def print_table(r: dict[str, Any], file: Any = sys.stdout) -> None:
    """Print the figures as a table (median and worst of the repeats), with the targets."""
    quick = 'quick, ' if r['quick'] else ''
    print(f"node graph benchmark ({quick}lockstep {r['lockstep_duration_s']:g} s, "
          f"realtime {r['realtime_duration_s']:g} s, {r['repeats']} repeat(s); "
          f"{r['cpu_count']} CPUs, load average "
          f"{r['load_average_1min_start']} -> {r['load_average_1min_end']}"
          f"{', SCHED_FIFO ' + str(r['rt_priority']) if r['rt_priority'] else ''})", file=file)
    print(f"  {'figure':40s} {'median':>10s} {'worst':>10s}  target: median; worst",
          file=file)
    prefixes = ('lockstep_', 'realtime', 'period_', 'latency_', 'transport_', 'wakeup_')
    for k, v in r.items():
        if (not k.startswith(prefixes) or isinstance(v, (dict, list)) or k.endswith('_worst')
                or k in ('lockstep_duration_s', 'realtime_duration_s')):
            continue
        t = TARGETS.get(k)
        target = ''
        if t is not None:
            target = (f"{t[0]} {t[1]:g}  {_verdict(r['targets_met'][k])}; "
                      f"{_verdict(r['targets_met_worst'][k])}")
        worst = _cell(r[f'{k}_worst']) if f'{k}_worst' in r else ''
        print(f'  {k:40s} {_cell(v):>10s} {worst:>10s}  {target}', file=file)
    if r.get('view_effect'):
        print('  live view (run_graph --view, no client) on the tracking graph, separate '
              'processes (medians):', file=file)
        print(f"    {'figure':30s} {'without':>10s} {'with view':>10s} {'with/without':>13s}",
              file=file)
        for k, v in r['view_effect'].items():
            cells = [_cell(v[c]) for c in ('without', 'with', 'ratio')]
            print(f'    {k:30s} {cells[0]:>10s} {cells[1]:>10s} {cells[2]:>13s}', file=file)
    for label, key in (('CPU % per node (lockstep full, separate)', 'cpu_pct_per_node'),
                       ('CPU % per process (lockstep full, split)', 'cpu_pct_per_node_split'),
                       ('CPU % per node (realtime, separate)', 'cpu_pct_per_node_realtime'),
                       ('CPU % per process (realtime, split)',
                        'cpu_pct_per_node_realtime_split'),
                       ('CPU % per process (realtime, in_driver)',
                        'cpu_pct_per_node_realtime_in_driver'),
                       ('CPU % per node (realtime with the view)',
                        'cpu_pct_per_node_realtime_view')):
        if r.get(key):
            print(f'  {label}: ' + ', '.join(f'{n} {c}' for n, c in r[key].items()), file=file)
    for k, v in r['failures'].items():
        print(f'  FAILED {k}: {v[:400]}', file=file)


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/bench_graph; exit 1 if a run failed (not for missed targets)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['--ring-member']:
        return ring_member(int(argv[1]), int(argv[2]), int(argv[3]))
    if argv[:1] == ['--wakeup-member']:
        return wakeup_member(float(argv[1]), float(argv[2]), int(argv[3]) if argv[3:] else 0)
    p = argparse.ArgumentParser(prog='bench_graph', description=__doc__.split('\n')[0])
    p.add_argument('--quick', action='store_true',
                   help='short runs (0.3 s lockstep, 1 s realtime)')
    p.add_argument('--json', action='store_true', help='one JSON object on the last line')
    p.add_argument('--duration', type=float, default=None, help='lockstep run length (s)')
    p.add_argument('--realtime-duration', type=float, default=None,
                   help='realtime run length (s; default 30, 1 with --quick)')
    p.add_argument('--repeats', type=int, default=None, metavar='N',
                   help='runs of each arrangement (default 3, 1 with --quick): the median and '
                        'the worst are reported')
    p.add_argument('--wakeup-duration', type=float, default=None, metavar='S',
                   help="seconds of each run of the machine's wake-up floor (default 10, 2 "
                        'with --quick)')
    p.add_argument('--rt-priority', type=int, default=0,
                   help='SCHED_FIFO priority of the graph processes (0: normal scheduling)')
    p.add_argument('--variants', action='store_true',
                   help='also: single-threaded executor, no use_sim_time, realtime timer loop '
                        'and realtime intra-process')
    p.add_argument('--only', default=None, metavar='NAMES',
                   help='run only these arrangements (comma-separated names, as printed: e.g. '
                        'realtime_split,realtime_in_driver); the floor is always measured')
    ns = p.parse_args(argv)
    if ns.only is not None:
        try:
            selected(arrangements(ns, 1.0, 1.0), ns.only)
        except ValueError as exc:
            p.error(str(exc))
    if ns.repeats is not None and not 1 <= ns.repeats <= 100:
        p.error(f'--repeats {ns.repeats} is out of range: valid range 1..100')
    for flag, value in (('--duration', ns.duration), ('--realtime-duration',
                                                      ns.realtime_duration),
                        ('--wakeup-duration', ns.wakeup_duration)):
        if value is not None and not (math.isfinite(value) and value > 0):
            p.error(f'{flag} {value} must be finite and > 0 (s)')
    result = bench(ns)
    print_table(result, sys.stdout if not ns.json else sys.stderr)
    if ns.json:
        print(json.dumps(result, sort_keys=True))
    return 1 if result['failures'] else 0


if __name__ == '__main__':
    sys.exit(main())
