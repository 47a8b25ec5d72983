"""Who writes a node's input topics: graph introspection of the publishers of a subscription.

rclpy 7.1 does not say which publisher sent a message (no ``publisher_gid`` in its
``MessageInfo``), but it says who *could* have: the DDS reader's matched-publisher count
(:meth:`rclpy.subscription.Subscription.get_publisher_count`, a counter read, about a
microsecond) and the graph's publishers of the topic with their node names
(:meth:`rclpy.node.Node.get_publishers_info_by_topic`). A DDS reader matches a writer before it
receives any sample from it, so a message handled while the matched count equals the number of
identified allowed writers comes from an allowed writer. :class:`WriterWatch` checks that count
on every message (:meth:`WriterWatch.clean`) and re-reads the graph only when it changes; a
steady timer (:meth:`WriterWatch.poll`) finds an unexpected writer even while it is silent.

A writer whose endpoint the DDS reader matched before the ROS graph names its node (discovery
of the node name lags the endpoint by a few milliseconds) is *unidentified*: not clean, until
the graph names it.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from typing import Protocol

    class _MatchedCount(Protocol):
        """What a watch reads of its subscription (an rclpy ``Subscription`` has it)."""

        def get_publisher_count(self) -> int: ...

__all__ = ['WriterReport', 'WriterWatch', 'normalize_writer']

_UNKNOWN = '_NODE_NAME_UNKNOWN_'
#: Re-read the graph at most this often (s) while the writers are not all identified.
_REFRESH_MIN_S = 0.01


def normalize_writer(name: str) -> str:
    """Return a node name as ``/namespace/name`` (``'plant'`` -> ``'/plant'``)."""
    name = name.strip()
    return name if name.startswith('/') else '/' + name


@dataclass(frozen=True)
class WriterReport:
    """The publishers of a topic as the graph shows them.

    ``allowed`` and ``unexpected`` are fully qualified node names; ``unidentified`` counts the
    matched publishers the graph does not (yet) name.
    """

    topic: str
    matched: int
    allowed: tuple[str, ...]
    unexpected: tuple[str, ...]
    unidentified: int

    @property
    def clean(self) -> bool:
        """True when every publisher of the topic is an allowed, identified writer."""
        return not self.unexpected and self.unidentified == 0

    def describe(self) -> str:
        """One line naming the unexpected writers (for logs and the FAILED detail)."""
        parts = []
        if self.unexpected:
            parts.append(f'unexpected writer(s) {list(self.unexpected)}')
        if self.unidentified:
            parts.append(f'{self.unidentified} matched writer(s) the graph does not name yet')
        return (f"{' and '.join(parts) or 'only allowed writers'} on '{self.topic}' (allowed: "
                f'{list(self.allowed) or "none seen"})')


class WriterWatch:
    """The writers of one input topic against a set of allowed node names.

    Parameters
    ----------
    node
        The rclpy node (its graph API).
    topic : str
        The subscription's resolved topic name.
    allowed : iterable of str
        Node names (``name`` or ``/namespace/name``) allowed to publish on it.
    subscription
        The subscription (its matched-publisher count), or None for an input delivered
        in-process (only the graph is read, by :meth:`poll`).

    """

    def __init__(self, node: object, topic: str, allowed: Iterable[str],
                 subscription: _MatchedCount | None = None) -> None:
        self._node = node
        self.topic = topic
        self.allowed = frozenset(normalize_writer(a) for a in allowed)
        self.subscription = subscription
        self._known = -1  # matched count the last clean report was made for
        self._graph_count = -1  # the graph's publisher count at the last refresh
        self._last_refresh = -1.0
        self.report = WriterReport(topic, 0, (), (), 0)
        self.seen_unexpected: set[str] = set()

    def refresh(self) -> WriterReport:
        """Re-read the graph's publishers of the topic; return (and keep) the report."""
        matched = (self.subscription.get_publisher_count()
                   if self.subscription is not None else 0)
        node: Any = self._node
        self._graph_count = node.count_publishers(self.topic)
        infos = node.get_publishers_info_by_topic(self.topic)
        allowed: list[str] = []
        unexpected: list[str] = []
        unknown = 0
        for info in infos:
            if info.node_name == _UNKNOWN or not info.node_name:
                unknown += 1
                continue
            ns = info.node_namespace.rstrip('/')
            name = f'{ns}/{info.node_name}'
            (allowed if name in self.allowed else unexpected).append(name)
        unidentified = max(unknown, matched - len(allowed) - len(unexpected))
        self.report = WriterReport(self.topic, matched, tuple(sorted(set(allowed))),
                                   tuple(sorted(set(unexpected))), unidentified)
        self.seen_unexpected.update(unexpected)
        self._last_refresh = time.monotonic()
        self._known = matched if self.report.clean else -1
        return self.report

    def clean(self) -> bool:
        """Return True when a message received now comes from an allowed writer (per message).

        Reads the matched count (about a microsecond) and re-reads the graph only when it
        differs from the last clean report's (at most every 10 ms while not clean).
        """
        sub = self.subscription
        if sub is None:
            return True  # in-process delivery: only the wired producer calls the handler
        n = sub.get_publisher_count()
        if n == self._known:
            return True
        if time.monotonic() - self._last_refresh >= _REFRESH_MIN_S:
            self.refresh()
        return self.report.clean and self.report.matched == n

    def poll(self) -> WriterReport:
        """Refresh from a timer: the report, which names a silent unexpected writer too.

        The graph's publishers are listed again only when their count or the matched count
        changed, or while the report is not clean (a name may still be unknown).
        """
        node: Any = self._node
        matched = (self.subscription.get_publisher_count()
                   if self.subscription is not None else 0)
        if (self.report.clean and matched == self.report.matched
                and node.count_publishers(self.topic) == self._graph_count):
            return self.report
        return self.refresh()
