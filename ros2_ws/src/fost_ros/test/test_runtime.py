"""run_nodes: polling (busy_poll) never waits in the executor, and timers still fire in it."""

from __future__ import annotations

import time
from typing import Any

import pytest
import rclpy
from fost_ros.runtime import ExitRequest, make_executor, run_nodes


class _Recording:
    """An executor that records the timeout of every ``spin_once``."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.timeouts: list[float | None] = []

    def add_node(self, node: Any) -> None:
        self.inner.add_node(node)

    def remove_node(self, node: Any) -> None:
        self.inner.remove_node(node)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self.timeouts.append(timeout_sec)
        self.inner.spin_once(timeout_sec=timeout_sec)


@pytest.mark.parametrize('poll', [False, True])
def test_poll_spins_without_waiting_and_timers_still_fire(poll: bool) -> None:
    """Timers fire as when sleeping; polling never waits, sleeping waits slice_s.

    A 20 ms timer (as the input-loss watchdog) fires 5 times, then the node's exit request ends
    the loop.
    """
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('runtime_poll_probe', context=context)
        node.exit_request = ExitRequest()  # type: ignore[attr-defined]
        fired: list[float] = []

        def tick() -> None:
            fired.append(time.monotonic())
            if len(fired) == 5:
                node.exit_request.request(0)  # type: ignore[attr-defined]

        node.create_timer(0.02, tick)
        ex = _Recording(make_executor('events', context=context))
        t0 = time.monotonic()
        code = run_nodes([node], executor=ex, slice_s=0.05, handle_signals=False, poll=poll)
        elapsed = time.monotonic() - t0
        assert code == 0 and len(fired) == 5
        assert elapsed < 5.0
        if poll:
            assert set(ex.timeouts) == {0.0}
            assert len(ex.timeouts) > 5 * len(fired)  # it kept spinning between the ticks
        else:
            assert set(ex.timeouts) == {0.05}
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
