"""The plant's run status: RUNNING, FINISHED or FAILED on ``/plant/status``, and the exit.

:class:`RunStatusMixin` is the part of :class:`arm_sim.plant_node.PlantNode` that publishes
``fost_msgs/RunStatus`` (latched), ends the run FINISHED (with the run's figures in the detail)
or FAILED (recording exit code 1), and requests the process exit (``exit_on_finish``, or after
a failure once the latched status had time to reach the subscribers).
"""

from __future__ import annotations

import math
import os
import threading
import time

from fost_msgs.msg import RunStatus
from fost_ros.stamps import ns_to_stamp, step_ns

from arm_sim.plant_timing import not_held

__all__ = ['RunStatusMixin']


class RunStatusMixin:
    """Run status publishing and the end of the run of the plant node (a mixin)."""

    def _publish_status(self, state: int, detail: str) -> None:
        msg = RunStatus(state=state, steps=self._plant.k, sim_time=self._plant.t, detail=detail)
        msg.header.stamp = ns_to_stamp(step_ns(self._plant.k, self._h))
        self._status_pub.publish(msg)

    def _finish(self) -> None:
        self._done = True
        self._rt_stop.set()
        self._state = RunStatus.FINISHED
        if self._wall_run_end is None:
            self._wall_run_end = time.perf_counter()
        wall = self._wall_run_end - (self._wall_run_start or self._wall_run_end)
        detail = (f'{self._plant.k} steps, {self._plant.t:.6g} s simulated in {wall:.3f} s wall '
                  f'(real-time factor {self._plant.t / wall if wall > 0 else math.inf:.3f})')
        if self._mode == 'realtime':
            s = self.realtime_stats()
            detail += (f'; realtime {s["rate_hz"]:.1f} Hz, late {s["late_pct"]:.2f} % '
                       f'(> {self._late_threshold * 1e6:.0f} us), overruns {s["overruns"]}, '
                       f'jitter p99 {s["jitter_us_p99"]} us, latency p50 {s["latency_us_p50"]} '
                       f'/ p99 {s["latency_us_p99"]} us, stale commands {s["stale_commands"]}')
            missed = not_held(s)
            if missed:
                load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else math.nan
                self.get_logger().warning(
                    'real time not held: ' + '; '.join(missed) + f' (load average {load:.2f} on '
                    f'{os.cpu_count()} CPUs: the loop was starved of CPU or of its GIL; '
                    'scripts/run_graph --pin-cpus, fewer other processes, or --rt-priority)')
                detail += '; not held: ' + '; '.join(missed)
        if self._t_first_state is not None and self._wall_run_start is not None:
            detail += (f'; state 0 answered {self._wall_run_start - self._t_first_state:.3f} s '
                       'after it was first published')
        self._publish_status(RunStatus.FINISHED, detail)
        self.publish_counters()
        self.get_logger().info(f'FINISHED: {detail}; counters {self.counters}')
        if self._exit_on_finish:
            self._exit_later(0.5, 0, 'finished')

    def _fail(self, detail: str) -> None:
        if self._done:
            return
        self._done = True
        self._state = RunStatus.FAILED
        self._wall_run_end = time.perf_counter()
        detail += self._guard.summary()  # names the unexpected writers, if any
        self._publish_status(RunStatus.FAILED, detail)
        self.publish_counters()
        self.get_logger().error(f'FAILED at step {self._plant.k}: {detail}')
        self.exit_request.set_code(1, detail)  # the process ends non-zero, whoever stops it
        # linger briefly so that the latched FAILED status reaches the subscribers
        self._exit_later(0.3, 1, detail)

    def _exit_later(self, delay: float, code: int, reason: str) -> None:
        """Request the exit after ``delay`` s (from any thread; the spin loop polls it)."""
        timer = threading.Timer(delay, self.exit_request.request, (code, reason))
        timer.daemon = True
        timer.start()
