"""The plant's wall-clock timing: the real-time loop, its statistics and the latency ring.

:class:`TimingMixin` is the part of :class:`arm_sim.plant_node.PlantNode` that runs the
``realtime`` mode's steady 1 kHz loop (a thread with ``time.perf_counter`` deadlines that
sleeps to each slot, or to ``realtime_spin`` before it and waits actively from there; or a 1 ms
steady rclpy timer), holds the latest valid command (zero-order hold, ``command_timeout_policy``
once it is older than ``stale_command_timeout``), and measures, in both modes, the latency from
publishing state ``k`` to the arrival of the command tagged ``t_k``, plus in realtime the late
cycles, overruns, re-synchronisations and the period jitter (``docs/design.md``, "Lockstep").
The node provides ``_step``, ``_plant``, ``_h``, the options and the counters.
"""

from __future__ import annotations

import ctypes
import sys
import threading
import time
from typing import Any

import numpy as np
from fost_ros.runtime import steady_clock
from fost_ros.stamps import NS_PER_S, step_ns
from fost_ros.validation import Rejected, check_values

__all__ = ['BUDGET', 'FUTURE_SLACK', 'RING', 'TimingMixin', 'not_held', 'percentile_us',
           'reduce_timer_slack', 'wait_until']

RING = 1 << 16  # wall publish times kept for the latency measurement (states)
#: What a realtime run must hold (the README's targets): late cycles (%), latency p99 (us),
#: commands applied to a later step than the one they answer (%).
BUDGET = {'late_pct': 1.0, 'latency_us_p99': 1000.0, 'stale_pct': 1.0}
FUTURE_SLACK = 100  # realtime: tags up to this many steps beyond the latest state pass
_PR_SET_TIMERSLACK = 29


def reduce_timer_slack() -> None:
    """Ask Linux for 1 ns timer slack on this thread (default 50 us): tighter sleeps."""
    if sys.platform.startswith('linux'):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)
        except (OSError, AttributeError):
            pass


def wait_until(due: float, spin: float) -> float:
    """Return ``time.perf_counter()`` at or after ``due`` (s): sleep to ``due - spin``, then spin.

    The sleep releases the GIL; the active wait holds it only between the interpreter's switch
    checks (``sys.setswitchinterval``), so the executor thread still takes commands meanwhile.
    A thread woken from a sleep runs late by the scheduler's wake-up latency (tens of
    microseconds on an idle machine, up to milliseconds on a loaded or virtual one); a thread
    already running at ``due`` does not wait for it.
    """
    now = time.perf_counter()
    delay = due - spin - now
    if delay > 0.0:
        time.sleep(delay)
        now = time.perf_counter()
    while now < due:
        now = time.perf_counter()
    return now


def percentile_us(values: np.ndarray, q: float) -> int:
    """Return percentile ``q`` of ``values`` (s) in whole microseconds (0 when empty)."""
    return int(round(float(np.percentile(values, q)) * 1e6)) if values.size else 0


def not_held(stats: dict[str, Any]) -> list[str]:
    """Return what a realtime run did not hold of :data:`BUDGET`, one phrase each ([]: held)."""
    out = []
    cycles = stats['cycles']
    stale_pct = 100.0 * stats['stale_commands'] / cycles if cycles else 0.0
    if stats['late_pct'] > BUDGET['late_pct']:
        out.append(f'{stats["late_pct"]:.2f} % late cycles (budget {BUDGET["late_pct"]:g} %; '
                   f'worst {stats["worst_late_us"]} us late, {stats["resyncs"]} re-anchored)')
    if stats['latency_us_p99'] > BUDGET['latency_us_p99']:
        out.append(f'latency p99 {stats["latency_us_p99"]} us (budget '
                   f'{BUDGET["latency_us_p99"]:g} us)')
    if stale_pct > BUDGET['stale_pct']:
        out.append(f'{stale_pct:.2f} % of the cycles applied a stale command (budget '
                   f'{BUDGET["stale_pct"]:g} %)')
    return out


class TimingMixin:
    """Real-time loop, zero-order hold and timing statistics of the plant node (a mixin)."""

    def _init_timing(self) -> None:
        """Create the timing state (called once by the node's constructor)."""
        self._pub_wall = np.zeros(RING)
        self._pub_k = np.full(RING, -1, dtype=np.int64)
        self._latencies: list[float] = []
        self._jitter: list[float] = []
        self._latest: tuple[np.ndarray, int | None, float] | None = None
        self._rt_thread: threading.Thread | None = None
        self._rt_stop = threading.Event()
        self._rt_timer: Any = None
        self._rt_n = 0
        self._rt_prev_start: float | None = None
        self._rt_t0 = 0.0
        self._rt_worst = 0.0  # the worst lateness of a cycle (s)

    def _mark_published(self, k: int) -> None:
        """Remember the wall time state ``k`` is published at (for the latency)."""
        i = k % RING
        self._pub_k[i] = k
        self._pub_wall[i] = time.perf_counter()

    def _record_latency(self, tag: int, now: float) -> None:
        k = round(tag / (self._h * NS_PER_S))
        i = k % RING
        if self._pub_k[i] == k:
            self._latencies.append(now - self._pub_wall[i])
            if len(self._latencies) > 400_000:
                del self._latencies[:200_000]

    def _on_realtime_command(self, values: tuple[float, ...], tag: int | None,
                             now: float) -> None:
        latest = self._latest
        if tag is not None and latest is not None and latest[1] is not None and tag <= latest[1]:
            self._counters.reject('rejected_stale', f'command tagged {tag} ns is not newer than '
                                  f'the held one ({latest[1]} ns)')
            return
        newest = step_ns(self._plant.k + FUTURE_SLACK, self._h)
        if tag is not None and tag > newest:  # would hold off every genuine command after it
            self._counters.reject('rejected_future', f'command tagged {tag} ns answers no '
                                  'published state (the latest is '
                                  f'{step_ns(self._plant.k, self._h)} ns)')
            return
        try:
            cmd = np.array(check_values(values, 3))
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self._counters.inc('accepted')
        if tag is None:
            self._counters.inc('untagged_commands')
        else:
            self._record_latency(tag, now)
            if tag < step_ns(self._plant.k, self._h):
                self._counters.inc('late_commands')
        self._latest = (cmd, tag, now)
        self._answered = True
        if self._started and not self._started_loop():
            self._start_realtime()

    def _started_loop(self) -> bool:
        return self._rt_thread is not None or self._rt_timer is not None

    def _start_realtime(self) -> None:
        self._rt_t0 = time.perf_counter()
        self._wall_run_start = self._rt_t0
        self._last_progress = time.monotonic()
        if self._realtime_loop == 'timer':
            self._rt_timer = self.create_timer(self._h, self._rt_timer_cb, clock=steady_clock())
        else:
            # a thread woken at its deadline waits for the GIL at most this long (and so does a
            # command arriving on the executor thread while the loop holds it)
            sys.setswitchinterval(min(sys.getswitchinterval(), 5e-5))
            self._rt_thread = threading.Thread(target=self._rt_thread_main, name='plant-1kHz',
                                               daemon=True)
            self._rt_thread.start()

    def _rt_thread_main(self) -> None:
        reduce_timer_slack()
        h, spin = self._h, self._spin
        while not self._rt_stop.is_set() and not self._done:
            self._rt_cycle(time.perf_counter())
            wait_until(self._rt_t0 + self._rt_n * h, spin)

    def _rt_timer_cb(self) -> None:
        h = self._h
        now = time.perf_counter()
        # catch up every slot that is due (the rcl timer skips missed periods)
        while not self._done and self._rt_t0 + self._rt_n * h <= now + 1e-6:
            self._rt_cycle(now)
            now = time.perf_counter()

    def _rt_cycle(self, now: float) -> None:
        """One real-time cycle ``n``: step ``k = n`` with the held command, publish ``k + 1``."""
        h = self._h
        n = self._rt_n
        lateness = now - (self._rt_t0 + n * h)
        if lateness > self._rt_worst:
            self._rt_worst = lateness
        if lateness > self._late_threshold:
            self._counters.inc('late_cycles')
        if lateness > h:
            self._counters.inc('overruns')
            if lateness > 0.05:  # more than 50 slots behind: re-anchor instead of bursting
                self._counters.inc('resyncs')
                self._rt_t0 = now - n * h
        prev = self._rt_prev_start
        if prev is not None:
            self._jitter.append(abs(now - prev - h))
            if len(self._jitter) > 400_000:
                del self._jitter[:200_000]
        self._rt_prev_start = now
        latest = self._latest
        if latest is None or time.perf_counter() - latest[2] > self._stale_timeout:
            self._counters.inc('timeout_cycles')
            cmd = np.zeros(3) if self._policy == 'zero' or latest is None else latest[0]
        else:
            cmd = latest[0]
        if latest is None or (latest[1] is not None
                              and latest[1] != step_ns(self._plant.k, self._h)):
            self._counters.inc('stale_commands')
        self._rt_n = n + 1
        self._step(cmd)

    def _extra_counters(self) -> dict[str, int]:
        """Return the run's figures for the counters message.

        Wall time (us, from the first answer), latency percentiles (state published -> its
        command received, us) and, in realtime, cycles and the period jitter p99.
        """
        s = self.realtime_stats()
        out = {'wall_us': int(round(s['wall_s'] * 1e6)), 'latency_us_p50': s['latency_us_p50'],
               'latency_us_p99': s['latency_us_p99']}
        if self._mode == 'realtime':
            out.update(cycles=s['cycles'], jitter_us_p99=s['jitter_us_p99'])
        return out

    def realtime_stats(self) -> dict[str, Any]:
        """Real-time figures so far: cycles, rate, late %, jitter p99, latency p50/p99."""
        cycles = self._rt_n
        start = self._wall_run_start
        end = self._wall_run_end if self._wall_run_end is not None else time.perf_counter()
        wall = (end - start) if start is not None else 0.0
        lat = np.asarray(self._latencies[-200000:])
        jit = np.asarray(self._jitter[-200000:])
        late = self._counters.get('late_cycles')
        return {
            'cycles': cycles,
            'wall_s': wall,
            'rate_hz': cycles / wall if wall > 0 else 0.0,
            'late_cycles': late,
            'late_pct': 100.0 * late / cycles if cycles else 0.0,
            'overruns': self._counters.get('overruns'),
            'resyncs': self._counters.get('resyncs'),
            'worst_late_us': int(round(self._rt_worst * 1e6)),
            'stale_commands': self._counters.get('stale_commands'),
            'jitter_us_p99': percentile_us(jit, 99.0),
            'latency_us_p50': percentile_us(lat, 50.0),
            'latency_us_p99': percentile_us(lat, 99.0),
        }
