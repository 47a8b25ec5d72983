"""Test support for nodes of the arm graph: nodes and a helper node in a private Context.

Used by the packages' tests (and usable by anyone testing a node of their own against the
graph's): :class:`NodeHarness` owns an rclpy Context, an EventsExecutor and a helper node;
:meth:`NodeHarness.add` creates a node under test with parameter overrides and spins it with
the helper; :meth:`NodeHarness.close` calls each node's ``close()`` (final counters), destroys
everything and shuts the context down.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.parameter import Parameter

from fost_ros.runtime import make_executor

__all__ = ['NodeHarness']


class NodeHarness:
    """Nodes under test plus a helper node on one executor in a private Context.

    Parameters
    ----------
    helper_name : str
        Name of the helper node (publishers and subscriptions of the test go there).
    executor : str
        ``'events'`` (what the nodes' ``main`` spins) or ``'single'``
        (:func:`fost_ros.runtime.make_executor`).

    """

    def __init__(self, helper_name: str = 'test_helper', executor: str = 'events') -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.helper = rclpy.create_node(helper_name, context=self.context)
        self.executor = make_executor(executor, context=self.context)
        self.executor.add_node(self.helper)
        self.nodes: list[Any] = []

    def add(self, cls: type, overrides: dict[str, Any] | None = None, **kw: Any) -> Any:
        """Create a node of ``cls`` with parameter overrides (name -> value) and spin it."""
        params = [Parameter(k, value=v) for k, v in (overrides or {}).items()]
        node = cls(context=self.context, parameter_overrides=params, **kw)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, done: Callable[[], bool], timeout: float = 5.0) -> bool:
        """Spin until ``done()`` or ``timeout`` s of wall time; return ``done()``."""
        deadline = time.monotonic() + timeout
        while not done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)
        return done()

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        """Close and destroy the nodes, the helper and the executor; shut the context down."""
        for n in self.nodes:
            close = getattr(n, 'close', None)
            if close is not None:
                close()
        self.executor.shutdown(timeout_sec=1.0)
        for n in self.nodes:
            n.destroy_node()
        self.helper.destroy_node()
        rclpy.shutdown(context=self.context)
