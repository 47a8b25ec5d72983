"""Per-node accepted/rejected counters and their ``~/counters`` publisher.

:class:`Counters` counts and logs (throttled) the reasons; :class:`CountersPublisher` sends
``fost_msgs/NodeCounters`` once per second of wall time and on demand; :func:`wait_acked` lets
reliable readers catch up before a node closes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from builtin_interfaces.msg import Time

from fost_ros.composition import Outlet
from fost_ros.qos import QOS_LATCHED
from fost_ros.runtime import steady_clock


class Counters:
    """Named counters of a node, with a throttled log of rejection reasons.

    Parameters
    ----------
    logger
        The node's logger (``node.get_logger()``).
    names
        Counter names known from the start (published even while zero).
    throttle_s
        At most one warning per counter key per ``throttle_s`` seconds of wall time; the count
        of suppressed messages is included in the next warning.

    """

    def __init__(self, logger: Any, names: Sequence[str] = (), throttle_s: float = 1.0) -> None:
        self._logger = logger
        self._values: dict[str, int] = {n: 0 for n in names}
        self._last_log: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._throttle = float(throttle_s)
        self.last_rejection = ''

    def inc(self, name: str, by: int = 1) -> None:
        """Add ``by`` to counter ``name`` (created at zero if new)."""
        self._values[name] = self._values.get(name, 0) + by

    def get(self, name: str) -> int:
        """Return counter ``name`` (0 if never counted)."""
        return self._values.get(name, 0)

    def reject(self, key: str, reason: str) -> None:
        """Count a rejection under ``key`` and log ``reason`` (throttled per key)."""
        self.inc(key)
        self.last_rejection = f'{key}: {reason}'
        now = time.monotonic()
        last = self._last_log.get(key)
        if last is not None and now - last < self._throttle:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        extra = self._suppressed.pop(key, 0)
        more = f' (+{extra} similar since last report)' if extra else ''
        self._logger.warning(f'rejected input [{key}]: {reason}{more}')
        self._last_log[key] = now

    def as_dict(self) -> dict[str, int]:
        """Return a copy of all counters."""
        return dict(self._values)

    def to_msg(self, node_name: str, stamp: Time | None = None) -> Any:
        """Return a ``fost_msgs/NodeCounters`` message of the current values."""
        from fost_msgs.msg import NodeCounters

        msg = NodeCounters(node=node_name, names=list(self._values),
                           values=[int(v) for v in self._values.values()],
                           last_rejection=self.last_rejection)
        if stamp is not None:
            msg.header.stamp = stamp
        return msg


class CountersPublisher:
    """``~/counters`` (``fost_msgs/NodeCounters``, latched) at a wall-clock period and on demand.

    Parameters
    ----------
    node
        The rclpy node.
    counters
        Its :class:`Counters`.
    period
        Publishing period (s of steady wall time); 0 publishes only on demand.
    extra
        Optional callable returning more ``{name: value}`` pairs (e.g. latency percentiles),
        merged into the message.
    before
        Optional callable run before every message is built (a node bringing counters it
        derives up to date, e.g. the controller's ``param_rejections``).

    """

    def __init__(self, node: Any, counters: Counters, period: float = 1.0,
                 extra: Callable[[], dict[str, int]] | None = None,
                 before: Callable[[], None] | None = None) -> None:
        from fost_msgs.msg import NodeCounters

        self._node = node
        self._counters = counters
        self._extra = extra
        self._before = before
        self._pub = node.create_publisher(NodeCounters, '~/counters', QOS_LATCHED)
        self.timer = (node.create_timer(period, self.publish, clock=steady_clock())
                      if period > 0 else None)
        self.publish()  # latched: also tells a supervisor that the node is up

    def publish_final(self, timeout: float = 0.5) -> None:
        """Publish now and wait (at most ``timeout`` s) until the readers have it (at exit)."""
        self.publish()
        from rclpy.duration import Duration

        try:
            self._pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
        except Exception:  # noqa: BLE001 - context already shut down
            pass

    def publish(self) -> None:
        """Publish the current values now (no-op once the node's context is shut down)."""
        if not self._node.context.ok():
            return
        if self._before is not None:
            self._before()
        msg = self._counters.to_msg(self._node.get_fully_qualified_name(),
                                    self._node.get_clock().now().to_msg())
        if self._extra is not None:
            for name, value in self._extra().items():
                msg.names.append(name)
                msg.values.append(max(0, int(value)))
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001 - context torn down between the check and the call
            pass


def wait_acked(outlets: Iterable[Outlet | None], timeout: float = 2.0) -> bool:
    """Wait until every reliable reader acknowledged all data of ``outlets`` (``timeout`` s).

    A node calls it before declaring a run over (or exiting), so that a slow passive reader (a
    recorder) is not left without the tail of the run when the writer goes away.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    ok = True
    for o in outlets:
        if o is None:
            continue
        left = max(0.0, deadline - time.monotonic())
        try:
            ok = o.publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        except Exception:  # noqa: BLE001 - context already shut down
            return False
    return ok
