"""fost_ros.writers: who writes an input topic, from the graph and the matched-publisher count.

The unit tests give :class:`WriterWatch` a stand-in graph (publishers with node names, a matched
count) so each case is exact; the last test puts a second publisher in another rclpy context on
the topic and checks that the real graph names it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import pytest
from fost_ros.writers import WriterWatch, normalize_writer


@dataclass
class _Info:
    node_name: str
    node_namespace: str = '/'


@dataclass
class _Graph:
    infos: list[_Info] = field(default_factory=list)
    reads: int = 0

    def get_publishers_info_by_topic(self, topic: str) -> list[_Info]:
        self.reads += 1
        return list(self.infos)

    def count_publishers(self, topic: str) -> int:
        return len(self.infos)


@dataclass
class _Sub:
    matched: int = 0

    def get_publisher_count(self) -> int:
        return self.matched


def test_normalize_writer() -> None:
    """Plain names get the root namespace; qualified names stay."""
    assert normalize_writer('plant') == '/plant'
    assert normalize_writer('/arm/plant') == '/arm/plant'


def test_only_allowed_writers_is_clean() -> None:
    """The wired writer alone: clean, and the graph is read once, not per message."""
    graph, sub = _Graph([_Info('fost_controller')]), _Sub(1)
    w = WriterWatch(graph, '/fost_controller/commands', ['fost_controller'], sub)
    assert w.clean()
    assert all(w.clean() for _ in range(100))
    assert graph.reads == 1
    assert w.report.allowed == ('/fost_controller',)


def test_unexpected_writer_is_named() -> None:
    """A second publisher of another node: not clean, and the report names it."""
    graph, sub = _Graph([_Info('fost_controller'), _Info('rogue', '/lab')]), _Sub(2)
    w = WriterWatch(graph, '/fost_controller/commands', ['fost_controller'], sub)
    assert not w.clean()
    assert w.report.unexpected == ('/lab/rogue',)
    assert '/lab/rogue' in w.report.describe()
    assert w.seen_unexpected == {'/lab/rogue'}


def test_matched_but_unnamed_writer_is_not_clean() -> None:
    """The reader matched two writers but the graph names one: the other is unidentified."""
    graph, sub = _Graph([_Info('fost_controller')]), _Sub(1)
    w = WriterWatch(graph, '/c', ['fost_controller'], sub)
    assert w.clean()
    sub.matched = 2  # a new writer matched; its node name has not arrived yet
    time.sleep(0.011)
    assert not w.clean()
    assert w.report.unidentified == 1 and not w.report.unexpected
    graph.infos.append(_Info('_NODE_NAME_UNKNOWN_'))
    assert w.refresh().unidentified == 1


def test_count_change_rereads_the_graph() -> None:
    """A writer that leaves again makes the topic clean again, after one graph read."""
    graph, sub = _Graph([_Info('fost_controller'), _Info('rogue')]), _Sub(2)
    w = WriterWatch(graph, '/c', ['fost_controller'], sub)
    assert not w.clean()
    graph.infos.pop()
    sub.matched = 1
    time.sleep(0.011)
    assert w.clean()
    assert graph.reads == 2


def test_poll_lists_the_graph_only_when_a_count_changes() -> None:
    """A clean, unchanged topic costs the timer no listing; a new publisher is listed and named."""
    graph, sub = _Graph([_Info('fost_controller')]), _Sub(1)
    w = WriterWatch(graph, '/c', ['fost_controller'], sub)
    w.poll()
    reads = graph.reads
    for _ in range(5):
        assert w.poll().clean
    assert graph.reads == reads
    graph.infos.append(_Info('rogue'))  # not matched yet (e.g. discovery), already in the graph
    assert w.poll().unexpected == ('/rogue',)
    assert graph.reads == reads + 1


def test_in_process_input_is_clean_and_poll_still_reports() -> None:
    """Without a subscription only the wired producer calls the handler; poll still names."""
    graph = _Graph([_Info('rogue')])
    w = WriterWatch(graph, '/c', ['fost_controller'], None)
    assert w.clean()
    assert w.poll().unexpected == ('/rogue',)


def test_real_graph_names_a_second_publisher() -> None:
    """rclpy: a publisher of node 'rogue' in another context appears by name in the report."""
    rclpy = pytest.importorskip('rclpy')
    from std_msgs.msg import Float64MultiArray

    ctx_a, ctx_b = rclpy.Context(), rclpy.Context()
    rclpy.init(context=ctx_a)
    rclpy.init(context=ctx_b)
    try:
        node = rclpy.create_node('writers_test_reader', context=ctx_a)
        sub = node.create_subscription(Float64MultiArray, '/writers_test/cmd', lambda m: None, 10)
        ctrl = rclpy.create_node('writers_test_ctrl', context=ctx_a)
        ctrl.create_publisher(Float64MultiArray, '/writers_test/cmd', 10)
        w = WriterWatch(node, '/writers_test/cmd', ['writers_test_ctrl'], sub)
        rogue = rclpy.create_node('writers_test_rogue', context=ctx_b)
        rogue.create_publisher(Float64MultiArray, '/writers_test/cmd', 10)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and '/writers_test_rogue' not in w.refresh().unexpected:
            time.sleep(0.05)
        assert w.report.unexpected == ('/writers_test_rogue',)
        assert w.report.allowed == ('/writers_test_ctrl',)
        assert not w.clean()
    finally:
        rclpy.shutdown(context=ctx_a)
        rclpy.shutdown(context=ctx_b)
