"""The controller node's side of input loss: the timer, the trip, the loss commands, the end.

:class:`InputLossMixin` is the part of :class:`fost_controller.controller_node.ControllerNode`
that acts on the verdicts of :class:`fost_controller.input_watchdog.InputWatchdog`: a steady
wall-clock timer checks the inputs every :func:`check_period` (at most 10 ms, never faster than
``timeout_rate``; 0 = 1/h): a timer at the full control rate would wake the process once more
every cycle for a verdict that only changes after ``state_timeout``. On a loss it trips (counted
``watchdog_trips``, inputs waiting for a partner discarded, the reason logged, then once a
second), publishes the untagged command of ``timeout_policy`` at ``timeout_rate`` (counted
``timeout_commands``; a second timer when the check runs slower than that rate)
and reports it on ``~/state`` (``header.frame_id = 'timeout_policy <policy>: <reason>'``,
system-clock stamp, ``effort`` the command, loop internals NaN); the next normal command
resumes control (:meth:`InputLossMixin._resume`). :meth:`InputLossMixin.close` publishes one
final untagged zero command (SIGINT/SIGTERM in ``main``, a composing container's close). The
node provides the lock, the watchdog, the outlets, the counters and the options.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from fost_msgs.msg import ControllerState
from fost_ros.cdr import encode_command_cdr

from fost_controller.input_watchdog import policy_command

if TYPE_CHECKING:
    import threading

    from fost_ros.composition import Outlet
    from fost_ros.graph_node import GraphNode
    from fost_ros.pairing import StampPairer
    from rclpy.clock import Clock
    from rclpy.timer import Timer

    from fost_controller.controller_state import StateMessages
    from fost_controller.input_watchdog import InputWatchdog

    # for mypy the mixin is the node it is mixed into; at run time it stays a plain class
    _MixinBase = GraphNode
else:
    _MixinBase = object

__all__ = ['CHECK_PERIOD_MAX', 'InputLossMixin', 'check_period']

#: The longest interval between two input checks while the inputs are healthy (s).
CHECK_PERIOD_MAX = 0.01


def check_period(state_timeout: float, loss_rate: float) -> float:
    """Return the interval (s) of the input check: ``max(1/loss_rate, min(T/10, 10 ms))``.

    A loss is declared at most one interval after ``state_timeout`` ``T`` expired; the check
    never runs faster than the loss commands would (``loss_rate``, Hz).
    """
    return max(1.0 / loss_rate, min(0.1 * state_timeout, CHECK_PERIOD_MAX))


class InputLossMixin(_MixinBase):
    """Input-loss handling of the controller node (a mixin)."""

    if TYPE_CHECKING:  # what the node provides (set in ControllerNode.__init__)
        _lock: threading.RLock
        _watch: InputWatchdog
        _pairer: StampPairer[Any, Any]
        _steady: Clock
        _system_clock: Clock
        _watchdog_timer: Timer | None
        _loss_timer: Timer | None
        state_out: Outlet
        _state_msgs: StateMessages
        _joints: tuple[str, ...]
        _h: float
        _state_timeout: float
        _timeout_policy: str
        _timeout_rate: float
        _publish_state: bool
        _cycle_index: int
        _cmd: tuple[bytes, list[float], int | None] | None
        _closed: bool
        _tripped: bool
        _trip_reason: str
        _trip_wall: float
        _trip_sent: int
        _trip_logged: float
        _note: str | None

        def _emit(self, out: tuple[ControllerState | None,
                                   tuple[bytes, list[float], int | None] | None]) -> None: ...

    def _start_watchdog(self) -> None:
        """(Re)create the input-loss timers (steady wall clock).

        The check runs every :func:`check_period`; when that is slower than the loss commands'
        rate, a second timer at ``timeout_rate`` (0: 1/h), idle until a trip, sends them.
        """
        for timer in (self._watchdog_timer, self._loss_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._watchdog_timer = self._loss_timer = None
        with self._lock:
            self._watch.timeout = self._state_timeout
        if self._state_timeout > 0.0 and not self._closed:
            rate = self._loss_rate()
            period = check_period(self._state_timeout, rate)
            self._watchdog_timer = self.create_timer(period, self._on_watchdog,
                                                     clock=self._steady)
            if period > 1.0 / rate:
                self._loss_timer = self.create_timer(1.0 / rate, self._on_loss_timer,
                                                     clock=self._steady)
                if not self._tripped:
                    self._loss_timer.cancel()

    def _loss_rate(self) -> float:
        """Rate (Hz) of the input-loss timer and of the commands of ``timeout_policy``."""
        return self._timeout_rate if self._timeout_rate > 0.0 else 1.0 / self._h

    def _resume(self, now: float) -> None:
        """Fresh input while tripped: back to normal control (logged after the lock)."""
        if self._tripped:
            self._tripped = False
            if self._loss_timer is not None:
                self._loss_timer.cancel()
            self._note = (f'inputs are back after {now - self._trip_wall:.3f} s '
                          f'({self._trip_sent} {self._timeout_policy} commands sent); resuming '
                          'control')

    def _on_loss_timer(self) -> None:
        """While tripped, publish the command of ``timeout_policy`` (the second timer)."""
        if self._tripped:
            self._watchdog_tick()

    def _on_watchdog(self) -> None:
        """Check the inputs (the check timer); the loss timer, if any, sends while tripped."""
        if not (self._tripped and self._loss_timer is not None):
            self._watchdog_tick()

    def _watchdog_tick(self) -> None:
        """Check the inputs; while they are lost, publish the command of ``timeout_policy``."""
        now = time.monotonic()
        log = None
        out = None
        with self._lock:
            if not self._tripped:
                reason = self._watch.verdict(now)
                if reason is None:
                    return
                self._tripped = True
                self._trip_reason, self._trip_wall, self._trip_sent = reason, now, 0
                self._trip_logged = now
                self._counters.inc('watchdog_trips')
                self._pairer.clear()
                if self._loss_timer is not None:
                    self._loss_timer.reset()  # the next loss commands at timeout_rate
                policy = self._timeout_policy
                log = (f'{reason}: ' + (
                    f'publishing {policy} commands at {self._loss_rate():g} Hz until fresh input '
                    'returns' if policy != 'none' else 'not commanding (timeout_policy none: '
                    'unsafe with an effort interface that keeps applying its last command)'))
            elif now - self._trip_logged >= 1.0:
                self._trip_logged = now
                log = (f'inputs still lost ({self._trip_reason}); {self._trip_sent} '
                       f'{self._timeout_policy} commands sent')
            values = policy_command(self._timeout_policy,
                                    self._cmd[1] if self._cmd is not None else None,
                                    len(self._joints))
            if values is not None:
                self._trip_sent += 1
                self._counters.inc('timeout_commands')
                cdr = encode_command_cdr(values, None)
                out = (self._loss_state(values), (cdr, values, None))
        if log is not None:
            self.get_logger().warning(log)
        if out is not None:
            self._emit(out)

    def _loss_state(self, values: list[float]) -> ControllerState | None:
        """Fill ``~/state`` for a command of ``timeout_policy`` (None: nobody reads it)."""
        if not (self._publish_state and self.state_out.observed):
            return None
        return self._state_msgs.loss(
            self._system_clock.now().to_msg(),
            f'timeout_policy {self._timeout_policy}: {self._trip_reason}', self._cycle_index,
            values)

    def close(self) -> None:
        """Stop the watchdog, publish one final untagged zero command, then close the base."""
        if not self._closed:
            self._closed = True
            for timer in (self._watchdog_timer, self._loss_timer):
                if timer is not None:
                    self.destroy_timer(timer)
            self._watchdog_timer = self._loss_timer = None
            values = [0.0] * len(self._joints)
            if self.context.ok():
                try:
                    cdr = encode_command_cdr(values, None)
                    self._emit((None, (cdr, values, None)))
                    self.get_logger().info('stopping: published a final zero command')
                except Exception as exc:  # noqa: BLE001 - context torn down meanwhile
                    self.get_logger().warning(f'stopping: final zero command not sent: {exc}')
        super().close()

    def _sign(self, data: bytes) -> bytes:
        """Return the command CDR with this node's authentication tag, when it signs.

        Applied by the commands outlet to what it writes on the topic only: in-process sinks
        get the untagged CDR (nothing outside the process can inject a function call).
        """
        guard = getattr(self, '_guard', None)
        return data if guard is None else guard.signer.command(data)
