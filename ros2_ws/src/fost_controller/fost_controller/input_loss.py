"""The controller node's side of input loss: the timer, the trip, the loss commands, the end.

:class:`InputLossMixin` is the part of :class:`fost_controller.controller_node.ControllerNode`
that acts on the verdicts of :class:`fost_controller.input_watchdog.InputWatchdog`: a steady
wall-clock timer at ``timeout_rate`` (0 = 1/h) checks the inputs; on a loss it trips (counted
``watchdog_trips``, inputs waiting for a partner discarded, the reason logged, then once a
second), publishes the untagged command of ``timeout_policy`` (counted ``timeout_commands``)
and reports it on ``~/state`` (``header.frame_id = 'timeout_policy <policy>: <reason>'``,
system-clock stamp, ``effort`` the command, loop internals NaN); the next normal command
resumes control (:meth:`InputLossMixin._resume`). :meth:`InputLossMixin.close` publishes one
final untagged zero command (SIGINT/SIGTERM in ``main``, a composing container's close). The
node provides the lock, the watchdog, the outlets, the counters and the options.
"""

from __future__ import annotations

import math
import time

from fost_msgs.msg import ControllerState
from fost_ros.cdr import encode_command_cdr

from fost_controller.input_watchdog import policy_command

__all__ = ['InputLossMixin']


class InputLossMixin:
    """Input-loss handling of the controller node (a mixin)."""

    def _start_watchdog(self) -> None:
        """(Re)create the input-loss timer: ``timeout_rate`` (0: 1/h), steady wall clock."""
        if self._watchdog_timer is not None:
            self.destroy_timer(self._watchdog_timer)
            self._watchdog_timer = None
        with self._lock:
            self._watch.timeout = self._state_timeout
        if self._state_timeout > 0.0 and not self._closed:
            self._watchdog_timer = self.create_timer(1.0 / self._loss_rate(), self._on_watchdog,
                                                     clock=self._steady)

    def _loss_rate(self) -> float:
        """Rate (Hz) of the input-loss timer and of the commands of ``timeout_policy``."""
        return self._timeout_rate if self._timeout_rate > 0.0 else 1.0 / self._h

    def _resume(self, now: float) -> None:
        """Fresh input while tripped: back to normal control (logged after the lock)."""
        if self._tripped:
            self._tripped = False
            self._note = (f'inputs are back after {now - self._trip_wall:.3f} s '
                          f'({self._trip_sent} {self._timeout_policy} commands sent); resuming '
                          'control')

    def _on_watchdog(self) -> None:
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
        msg = self._loss_msg
        msg.header.stamp = self._system_clock.now().to_msg()
        msg.header.frame_id = f'timeout_policy {self._timeout_policy}: {self._trip_reason}'
        msg.cycle = self._cycle_index
        nan = math.nan
        for jm, u in zip(self._loss_joints, values, strict=True):
            (jm.reference, jm.measured, jm.error, jm.error_derivative, jm.fuzzy_e, jm.fuzzy_de,
             jm.layer1_output, jm.alpha, jm.integral) = (nan,) * 9
            jm.effort_unsaturated = jm.effort = u
        return msg

    def close(self) -> None:
        """Stop the watchdog, publish one final untagged zero command, then close the base."""
        if not self._closed:
            self._closed = True
            if self._watchdog_timer is not None:
                self.destroy_timer(self._watchdog_timer)
                self._watchdog_timer = None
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
