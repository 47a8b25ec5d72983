"""The base of the graph's nodes: in-process wiring, counters, exit request, closing.

Every node of the graph (the arm_sim nodes and the controller) takes the same few things from
here, so that each node module holds only its own parameters and message handling
(parameters are declared with :func:`fost_ros.params.declare`, QoS from :mod:`fost_ros.qos`):

* ``wired_inputs``: the input roles a composing container delivers in-process (the node makes
  no subscription for them); anything outside the class's :attr:`GraphNode.wirable` is a
  ``ValueError``.
* :attr:`GraphNode.exit_request` (:class:`fost_ros.runtime.ExitRequest`), which
  :func:`fost_ros.runtime.run_nodes` polls.
* Counters (:class:`fost_ros.counters.Counters` of :attr:`GraphNode.counter_names`), published
  on ``~/counters`` once per second of wall time, at start and at :meth:`GraphNode.close`.
* :meth:`GraphNode.close`: let the readers of :meth:`GraphNode.outlets` catch up (at most
  0.5 s), then publish the final counters.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from typing import Any, ClassVar

from rclpy.node import Node

from fost_ros.composition import Outlet
from fost_ros.counters import Counters, CountersPublisher, wait_acked
from fost_ros.runtime import ExitRequest

__all__ = ['GraphNode']


class GraphNode(Node):
    """An rclpy node of the arm graph (subclasses set the class attributes).

    Parameters
    ----------
    wired_inputs : collection of str
        Inputs a container delivers in-process (a subset of :attr:`wirable`).
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to :attr:`default_name`).

    """

    #: The input handlers accept CDR bytes as well as message objects.
    cdr_inputs: ClassVar[bool] = True
    #: Input roles a container may deliver in-process.
    wirable: ClassVar[tuple[str, ...]] = ()
    #: Node name when the caller gives none.
    default_name: ClassVar[str] = ''
    #: Counters of the node, in ``~/counters`` order.
    counter_names: ClassVar[Sequence[str]] = ()

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        wired = set(wired_inputs)
        if wired - set(self.wirable):
            raise ValueError(f'wired_inputs {sorted(wired - set(self.wirable))} not in '
                             f'{self.wirable}')
        super().__init__(node_kwargs.pop('node_name', self.default_name), **node_kwargs)
        self.wired: frozenset[str] = frozenset(wired)
        self.exit_request = ExitRequest()
        self._counters = Counters(self.get_logger(), self.counter_names)
        self.counters_publisher: CountersPublisher | None = None

    def start_counters(self, extra: Callable[[], dict[str, int]] | None = None,
                       before: Callable[[], None] | None = None) -> None:
        """Publish ``~/counters`` now and every second (call once the node is constructed).

        ``extra`` and ``before``: see :class:`fost_ros.counters.CountersPublisher`.
        """
        self.counters_publisher = CountersPublisher(self, self._counters, 1.0, extra=extra,
                                                    before=before)

    def publish_counters(self) -> None:
        """Publish ``~/counters`` now."""
        if self.counters_publisher is not None:
            self.counters_publisher.publish()

    @property
    def counters(self) -> dict[str, int]:
        """A snapshot of the node's counters."""
        return self._counters.as_dict()

    def outlets(self) -> tuple[Outlet | None, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return ()

    def close(self) -> None:
        """Let the readers catch up (at most 0.5 s), then publish the final counters."""
        wait_acked(self.outlets(), 0.5)
        if self.counters_publisher is not None:
            self.counters_publisher.publish_final(0.5)
