"""``scripts/run_graph``'s own rclpy node: the run's status and every node's counters.

:class:`Monitor` subscribes the latched ``/plant/status`` (``fost_msgs/RunStatus``) and each
node's ``~/counters`` (``fost_msgs/NodeCounters``), and holds the "go" subscription of
``/joint_states``: the last subscriber the plant waits for before it publishes state 0. rclpy is
imported when a monitor is made, so ``run_graph --help`` and ``--dry-run`` start fast.
"""

from __future__ import annotations

import os
import time
from typing import Any

__all__ = ['Monitor']


class Monitor:
    """run_graph's own rclpy node: /plant/status and every node's ~/counters."""

    def __init__(self, node_names: list[str]) -> None:
        import rclpy
        from fost_msgs.msg import NodeCounters, RunStatus
        from fost_ros.qos import QOS_LATCHED
        from fost_ros.runtime import make_executor
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f'run_graph_{os.getpid()}', context=self.context)
        self.executor = make_executor(context=self.context)
        self.executor.add_node(self.node)
        self.status: tuple[int, int, float, str] | None = None
        self.started = False
        self._go: Any = None
        self.status_wall: dict[int, float] = {}
        self.counters: dict[str, dict[str, int]] = {}
        self.last_rejection: dict[str, str] = {}
        self.node.create_subscription(RunStatus, '/plant/status', self._on_status, QOS_LATCHED)
        for name in node_names:
            self.node.create_subscription(
                NodeCounters, f'/{name}/counters',
                lambda m, n=name: self._on_counters(n, m), QOS_LATCHED)

    def _on_status(self, msg: Any) -> None:
        self.status = (int(msg.state), int(msg.steps), float(msg.sim_time), str(msg.detail))
        self.status_wall.setdefault(int(msg.state), time.monotonic())

    def _on_counters(self, name: str, msg: Any) -> None:
        self.counters[name] = dict(zip(msg.names, (int(v) for v in msg.values), strict=True))
        self.last_rejection[name] = str(msg.last_rejection)

    def spin(self, seconds: float) -> None:
        """Process callbacks for about ``seconds``."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def go(self) -> None:
        """Subscribe /joint_states (best effort): the plant, waiting for it, starts the run."""
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self._go = self.node.create_subscription(
            JointState, '/joint_states', self._on_go,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)

    def _on_go(self, data: bytes) -> None:
        self.started = True

    def ungo(self) -> None:
        """Drop the go subscription once the run has started (it only gated the start)."""
        if self._go is not None:
            self.node.destroy_subscription(self._go)
            self._go = None

    def subscribers(self, topic: str) -> int:
        """Subscriptions of ``topic`` in the graph (discovery)."""
        return self.node.count_subscribers(topic)

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001
            pass
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
