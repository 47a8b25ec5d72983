"""The plant's lockstep stepping: the awaited command, the step loop, recorder flow control.

:class:`LockstepMixin` is the part of :class:`arm_sim.plant_node.PlantNode` that implements
the ``lockstep`` mode (``docs/design.md``, "Lockstep"): state ``k`` is published, only the
command tagged ``t_k`` is kept (untagged, malformed and otherwise tagged commands are rejected
and counted), and the step is taken by :meth:`LockstepMixin._lockstep_loop`, never inside the
node's own publish (a composed process delivers the answer synchronously inside it); the loop
yields to the executor every ``slice_s`` of wall time and, with ``recorder_window``, waits
for the recorder's progress. The node provides ``_step``, ``_plant``, ``_h`` and the counters.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from fost_ros.cdr import header_stamp_ns
from fost_ros.stamps import NS_PER_S, step_ns
from fost_ros.validation import Rejected, check_values

__all__ = ['LockstepMixin']


class LockstepMixin:
    """Lockstep command acceptance and stepping of the plant node (a mixin)."""

    def _init_lockstep(self) -> None:
        """Create the lockstep state (called once by the node's constructor)."""
        self._pending: np.ndarray | None = None
        self._in_loop = False
        self._rec_k = -1  # the last step the recorder reported written
        self._rec_wall = time.monotonic()
        self._held_since: float | None = None
        self._rec_sub = None

    def _on_lockstep_command(self, values: tuple[float, ...], tag: int | None,
                             now: float) -> None:
        """Keep the command if it answers the awaited state; step unless nested."""
        if tag is None:
            self._counters.reject('rejected_untagged', 'lockstep command without the '
                                  "'joints@<sec>.<nanosec>' tag of the state it answers")
            return
        awaited = step_ns(self._plant.k, self._h)
        if tag != awaited or self._pending is not None:
            why = 'again' if tag == awaited else f'while waiting for {awaited} ns'
            self._counters.reject('rejected_stale', f'command tagged {tag} ns {why}')
            return
        try:
            cmd = np.array(check_values(values, 3))
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self._counters.inc('accepted')
        self._record_latency(tag, now)
        self._pending = cmd
        if not self._answered:
            self._answered = True
            self._wall_run_start = now
        if not self._in_loop:
            self._lockstep_loop()

    def on_recorder_progress(self, msg: Any) -> None:
        """Note that the recorder wrote the state stamped ``msg`` (``builtin_interfaces/Time``).

        ``msg`` is CDR bytes or a message; steps held by ``recorder_window`` may go on.
        """
        msg = self._guard.admit('recorder_progress', msg)
        if msg is None:
            return
        try:
            ns = (header_stamp_ns(msg) if isinstance(msg, (bytes, bytearray, memoryview))
                  else msg.sec * NS_PER_S + msg.nanosec)
        except Rejected as exc:
            self._counters.reject(exc.key, f'recorder progress: {exc}')
            return
        k = round(ns / (self._h * NS_PER_S))
        if k > self._rec_k:
            self._rec_k = k
            self._rec_wall = time.monotonic()
        if self._pending is not None and not self._in_loop and not self._held():
            self._lockstep_loop()

    def _held(self) -> bool:
        """Return True while the recorder is over ``recorder_window`` steps behind."""
        if self._rec_window and self._mode == 'lockstep' and (
                self._plant.k - self._rec_k > self._rec_window):
            if self._held_since is None:
                self._held_since = time.monotonic()
                self._counters.inc('recorder_waits')
            return True
        self._held_since = None
        return False

    def _lockstep_loop(self) -> None:
        """Take every step whose command is there; yield after ``slice_s`` of wall time."""
        self._in_loop = True
        deadline = time.perf_counter() + self._slice
        try:
            while self._pending is not None and not self._done:
                if self._held():  # on_recorder_progress resumes
                    return
                cmd, self._pending = self._pending, None
                if not self._step(cmd):
                    return
                if self._pending is not None and time.perf_counter() > deadline:
                    self._continue_timer.reset()  # continue from the executor, not recursively
                    return
        finally:
            self._in_loop = False

    def _continue_loop(self) -> None:
        self._continue_timer.cancel()
        if self._pending is not None and not self._in_loop:
            self._lockstep_loop()
