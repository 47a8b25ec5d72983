"""The machine's floor under ``scripts/bench_graph``'s figures: the transport and the wake-up.

* ``transport_*``: empty Python nodes passing a 3-value command as raw CDR through rclpy + Fast
  DDS (EventsExecutor, reliable): a two-process ping-pong (round trips per second, wall time
  per hop, CPU per message) and ``transport_ring5_rtf``, the real-time factor a lockstep ring
  of five such processes reaches (laps per second / 1000);
* ``wakeup_*``: one thread of a fresh process waiting for 1 ms slots with the plant loop's wait
  (``arm_sim.plant_timing.wait_until``): sleeping, spinning the last :data:`SPIN_PROBE` s, and
  sleeping at ``SCHED_FIFO`` :data:`FIFO_PROBE`; lateness p50 / p99 / p99.9 (us) and the share
  of slots more than the plant's ``late_threshold`` late.

Each probe runs in child processes of this file (``--ring-member``, ``--wakeup-member``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ['FIFO_PROBE', 'SPIN_PROBE', 'ring', 'ring_member', 'transport', 'wakeup',
           'wakeup_member']

#: The active wait (s) of the runs that try the plant's ``realtime_spin``.
SPIN_PROBE = 2e-4
#: The SCHED_FIFO priority of the wake-up floor's privileged probe (``wakeup_fifo_*``).
FIFO_PROBE = 50


def wakeup_member(seconds: float, spin: float, priority: int = 0) -> int:
    """Wait for 1 ms slots for ``seconds`` (a child process of :func:`wakeup`); print JSON.

    The plant's realtime wait (:func:`arm_sim.plant_timing.wait_until`, 1 ns timer slack), alone
    in its process, at the plant's default ``h``: lateness of each slot's start past the slot
    (us), and the share later than the plant's default ``late_threshold``. ``priority`` > 0:
    first switch to ``SCHED_FIFO`` at that priority; where that is not permitted, print
    ``{"unavailable": reason}`` instead and exit 0 (a finding about the machine, not a failure).
    """
    import numpy as np
    from arm_sim.plant_params import PARAMETERS
    from arm_sim.plant_timing import percentile_us, reduce_timer_slack, wait_until

    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as exc:
            print(json.dumps({'unavailable': f'SCHED_FIFO {priority} not permitted here: {exc}'}),
                  flush=True)
            return 0
    reduce_timer_slack()
    h, threshold = float(PARAMETERS['h'][0]), float(PARAMETERS['late_threshold'][0])
    n = max(int(seconds / h), 1)
    late = np.empty(n)
    t0 = time.perf_counter() + 0.01
    for k in range(n):
        due = t0 + k * h
        late[k] = wait_until(due, spin) - due
    print(json.dumps({'p50': percentile_us(late, 50.0), 'p99': percentile_us(late, 99.0),
                      'p999': percentile_us(late, 99.9),
                      'late_pct': round(100.0 * float(np.mean(late > threshold)), 3)}),
          flush=True)
    return 0


def wakeup(seconds: float, timeout: float) -> dict[str, Any]:
    """Measure the ``wakeup_*`` figures: a lone thread's slot lateness, three ways.

    Sleeping, spinning the last :data:`SPIN_PROBE`, and sleeping at ``SCHED_FIFO``
    :data:`FIFO_PROBE` (``wakeup_fifo_unavailable`` with the reason where it is refused).
    """
    fig: dict[str, Any] = {}
    for label, spin, priority in (('sleep', 0.0, 0), ('spin', SPIN_PROBE, 0),
                                  ('fifo', 0.0, FIFO_PROBE)):
        cmd = [sys.executable, str(Path(__file__).resolve()), '--wakeup-member', repr(seconds),
               repr(spin), str(priority)]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
            res = json.loads(out.stdout.strip().splitlines()[-1])
        except (subprocess.TimeoutExpired, IndexError, json.JSONDecodeError):
            fig['wakeup_failure'] = f'{label}: no result'
            continue
        if 'unavailable' in res:
            fig[f'wakeup_{label}_unavailable'] = res['unavailable']
            continue
        fig.update({f'wakeup_{label}_late_us_p50': res['p50'],
                    f'wakeup_{label}_late_us_p99': res['p99'],
                    f'wakeup_{label}_late_us_p999': res['p999'],
                    f'wakeup_{label}_late_pct': res['late_pct']})
    print(f'[bench_graph] wake-up floor: {fig}', file=sys.stderr)
    return fig


def ring_member(i: int, size: int, laps: int) -> int:
    """One process of the transport ring (a child process of :func:`transport`).

    Member ``i`` takes raw CDR on ``/bench_ring_<i>`` and publishes it on
    ``/bench_ring_<i+1 mod size>`` (EventsExecutor, reliable, as the graph's nodes). Member 0
    sends the token of lap ``j`` (a command tagged ``j``) and the next one when it returns,
    until ``laps``; a token lost in a link that was not matched yet is sent again after 2 s
    (a late duplicate has an old tag and is dropped). The others forward until no token came
    for 2 s. Each prints ``{"cpu_us_per_message"}``, member 0 also ``laps_per_s``.
    """
    import resource

    import rclpy
    from fost_ros.cdr import encode_command_cdr
    from fost_ros.runtime import make_executor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    rclpy.init()
    node = rclpy.create_node(f'bench_ring_{i}')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Float64MultiArray, f'/bench_ring_{(i + 1) % size}', qos)
    count = [0]
    last = [time.monotonic()]

    tokens = [encode_command_cdr([1.0, 2.0, 3.0], lap) for lap in range(laps if i == 0 else 0)]

    def forward(msg: bytes) -> None:
        last[0] = time.monotonic()
        if i != 0:
            count[0] += 1
            pub.publish(msg)
            return
        if msg != tokens[count[0]]:
            return  # a duplicate of a lap that already went round
        count[0] += 1
        if count[0] < laps:
            pub.publish(tokens[count[0]])

    node.create_subscription(Float64MultiArray, f'/bench_ring_{i}', forward, qos, raw=True)
    ex = make_executor('events')
    ex.add_node(node)

    def cpu() -> float:
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime

    deadline = time.monotonic() + 60.0
    try:
        links = [f'/bench_ring_{j}' for j in range(size)]
        if i == 0:  # every link has its reader and writer
            while not all(node.count_subscribers(t) and node.count_publishers(t) for t in links) \
                    and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            time.sleep(0.5)
        c0, t0 = cpu(), time.perf_counter()
        if i == 0:
            pub.publish(tokens[0])
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            if i == 0:
                if count[0] >= laps:
                    break
                if count[0] == 0 and time.perf_counter() - t0 > 2.0:
                    c0, t0 = cpu(), time.perf_counter()
                    pub.publish(tokens[0])
            elif count[0] and time.monotonic() - last[0] > 2.0:
                break
        dt, c = time.perf_counter() - t0, cpu() - c0
        if i == 0 and count[0] < laps:
            print(json.dumps({'error': f'ring member {i}: {count[0]} of {laps} laps in 60 s'}))
            return 1
        out: dict[str, float] = {'cpu_us_per_message': 1e6 * c / max(count[0], 1)}
        if i == 0:
            out['laps_per_s'] = laps / dt
        print(json.dumps(out), flush=True)
        return 0
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


def ring(size: int, laps: int, timeout: float) -> dict[str, Any]:
    """Run a ring of ``size`` pass-through processes for ``laps``; ``laps_per_s``, CPU per hop."""
    me = [sys.executable, str(Path(__file__).resolve()), '--ring-member']
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    others = [subprocess.Popen([*me, str(i), str(size), str(laps)], stdout=subprocess.PIPE,
                               text=True, env=env) for i in range(1, size)]
    outs: list[str] = []
    try:
        first = subprocess.run([*me, '0', str(size), str(laps)], capture_output=True, text=True,
                               timeout=timeout, env=env)
        outs.append(first.stdout)
        for p in others:
            outs.append(p.communicate(timeout=70)[0])
    except subprocess.TimeoutExpired:
        for p in others:
            p.kill()
            p.communicate()
        return {'error': 'timeout'}
    try:
        res = [json.loads(o.strip().splitlines()[-1]) for o in outs]
    except (IndexError, json.JSONDecodeError):
        return {'error': 'no output'}
    errors = [r['error'] for r in res if 'error' in r]
    if errors:
        return {'error': errors[0]}
    # each member takes one message and publishes one per lap (the others' CPU includes their
    # 2 s idle wait at the end: negligible, the executor sleeps)
    return {'laps_per_s': res[0]['laps_per_s'],
            'cpu_us_per_message': sum(r['cpu_us_per_message'] for r in res) / size}


def transport(laps: int, timeout: float) -> dict[str, Any]:
    """Measure the ``transport_*`` figures: 2-process ping-pong, 5-process lockstep ring."""
    fig: dict[str, Any] = {}
    two = ring(2, laps, timeout)
    five = ring(5, max(laps // 2, 1), timeout)
    if 'error' in two or 'error' in five:
        fig['transport_failure'] = two.get('error') or five.get('error')
    if 'error' not in two:
        fig.update({
            'transport_round_trips_per_s': round(two['laps_per_s']),
            'transport_us_per_hop': round(1e6 / (2.0 * two['laps_per_s']), 1),
            'transport_cpu_us_per_message': round(two['cpu_us_per_message'], 1),
        })
    if 'error' not in five:
        # what a lockstep chain of five empty Python nodes reaches: 1 lap = 1 step of 1 ms
        fig['transport_ring5_rtf'] = round(five['laps_per_s'] / 1000.0, 3)
    print(f'[bench_graph] transport: {fig}', file=sys.stderr)
    return fig


def main(argv: list[str] | None = None) -> int:
    """Run one member process: ``--ring-member I SIZE LAPS`` or ``--wakeup-member S SPIN [P]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ['--ring-member']:
        return ring_member(int(argv[1]), int(argv[2]), int(argv[3]))
    if argv[:1] == ['--wakeup-member']:
        return wakeup_member(float(argv[1]), float(argv[2]), int(argv[3]) if argv[3:] else 0)
    print('bench_floor: run through scripts/bench_graph (--ring-member or --wakeup-member)',
          file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
