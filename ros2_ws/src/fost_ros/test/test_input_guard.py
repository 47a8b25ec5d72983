"""fost_ros.input_guard on a real rclpy node: parameters, tags, policies, counters.

Each test builds a plain node in a private context with the guard's parameters as overrides
and feeds :meth:`InputGuard.admit` the bytes a writer would send; the rogue of the last tests is
a real publisher in another context, found through the graph.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip('rclpy')
from fost_ros.cdr import encode_command_cdr  # noqa: E402
from fost_ros.command_auth import Signer, new_run_key, writer_key  # noqa: E402
from fost_ros.counters import Counters  # noqa: E402
from fost_ros.input_guard import InputGuard, write_private  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

TOPIC = '/guard_test/commands'
CMD = encode_command_cdr([1.0, 2.0, 3.0], 5_000_000)


class _Node:
    """A node with a guarded command subscription, and what its guard did."""

    def __init__(self, context: Any, overrides: list[Parameter]) -> None:
        self.node = rclpy.create_node('guard_test_plant', context=context,
                                      parameter_overrides=overrides)
        self.counters = Counters(self.node.get_logger())
        self.stops: list[str] = []
        self.sub = self.node.create_subscription(Float64MultiArray, TOPIC, lambda m: None, 10,
                                                 raw=True)
        self.guard = InputGuard(self.node, self.counters, self.stops.append)
        self.guard.watch('commands', TOPIC, self.sub, 'command')


@pytest.fixture
def context() -> Iterator[Any]:
    """Yield a private rclpy context."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    """Return a run key file, mode 0600."""
    path = tmp_path / 'run.key'
    write_private(path, new_run_key())
    return path


def _signer(key_file: Path, writer: str) -> Signer:
    return Signer(writer_key(bytes.fromhex(key_file.read_text()), writer))


def test_no_allowed_writers_means_no_check(context: Any) -> None:
    """Default parameters: the guard is off and admit returns the very object it got."""
    n = _Node(context, [])
    assert not n.guard.enabled
    assert n.guard.admit('commands', CMD) is CMD
    assert n.guard.signer.command(CMD) is CMD


def test_tagged_by_allowed_writer_admitted_untagged_rejected(context: Any,
                                                             key_file: Path) -> None:
    """With a key: the allowed writer's tag passes (untagged bytes out), the rest is counted."""
    n = _Node(context, [Parameter('allowed_writers', value=['ctrl']),
                        Parameter('auth_key_file', value=str(key_file))])
    assert n.guard.policy == 'reject'
    assert n.guard.admit('commands', _signer(key_file, 'ctrl').command(CMD)) == CMD
    assert n.guard.admit('commands', CMD) is None
    assert n.guard.admit('commands', _signer(key_file, 'rogue').command(CMD)) is None
    assert n.counters.get('rejected_unauthenticated') == 2
    assert n.counters.last_rejection.startswith('rejected_unauthenticated: commands')
    assert n.stops == []


def test_policy_stop_with_key_stops_at_first_untagged(context: Any, key_file: Path) -> None:
    """writer_policy stop: the first unauthenticated command stops the node; then all drop."""
    n = _Node(context, [Parameter('allowed_writers', value=['ctrl']),
                        Parameter('auth_key_file', value=str(key_file)),
                        Parameter('writer_policy', value='stop')])
    assert n.guard.admit('commands', CMD) is None
    assert len(n.stops) == 1 and 'stopped by writer_policy = stop' in n.stops[0]
    assert n.guard.admit('commands', _signer(key_file, 'ctrl').command(CMD)) is None


def test_invalid_policy_refused(context: Any) -> None:
    """writer_policy outside auto/reject/stop is a configuration error naming the value."""
    with pytest.raises(ValueError, match="writer_policy = 'maybe'"):
        _Node(context, [Parameter('writer_policy', value='maybe')])


def _wait(cond: Any, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_without_key_rogue_on_topic_stops_naming_it(context: Any) -> None:
    """No key: a message while node 'guard_rogue' publishes on the topic stops, naming it."""
    n = _Node(context, [Parameter('allowed_writers', value=['guard_test_ctrl'])])
    assert n.guard.policy == 'stop'
    ctrl = rclpy.create_node('guard_test_ctrl', context=context)
    ctrl.create_publisher(Float64MultiArray, TOPIC, 10)
    assert _wait(lambda: n.sub.get_publisher_count() == 1)
    assert _wait(lambda: n.guard.admit('commands', CMD) == CMD)
    other = rclpy.Context()
    rclpy.init(context=other)
    try:
        rogue = rclpy.create_node('guard_rogue', context=other)
        rogue.create_publisher(Float64MultiArray, TOPIC, 10)
        assert _wait(lambda: n.sub.get_publisher_count() == 2)
        assert _wait(lambda: n.guard.admit('commands', CMD) is None and bool(n.stops))
        assert n.counters.get('rejected_unattributed') >= 1
        assert '/guard_rogue' in n.stops[0]
    finally:
        rclpy.shutdown(context=other)


def test_without_key_policy_reject_drops_while_rogue_present(context: Any) -> None:
    """No key, writer_policy reject: nothing is admitted while a rogue is on the topic."""
    n = _Node(context, [Parameter('allowed_writers', value=['guard_test_ctrl']),
                        Parameter('writer_policy', value='reject')])
    other = rclpy.Context()
    rclpy.init(context=other)
    try:
        rogue = rclpy.create_node('guard_rogue', context=other)
        rogue.create_publisher(Float64MultiArray, TOPIC, 10)
        assert _wait(lambda: n.sub.get_publisher_count() == 1)
        time.sleep(0.02)
        assert n.guard.admit('commands', CMD) is None
        n.guard.poll()
        assert _wait(lambda: (n.guard.poll(), n.counters.get('unexpected_writers'))[1] == 1)
        assert n.stops == []
    finally:
        rclpy.shutdown(context=other)


def test_in_process_input_admitted_untagged_topic_input_still_verified(context: Any,
                                                                        key_file: Path) -> None:
    """An input registered without a subscription (a container's call) skips tag checks only."""
    n = _Node(context, [Parameter('allowed_writers', value=['ctrl']),
                        Parameter('auth_key_file', value=str(key_file))])
    n.guard.watch('wired', '/guard_test/wired', None, 'command')
    assert n.guard.admit('wired', CMD) is CMD
    assert n.guard.admit('commands', CMD) is None  # the subscribed input: untagged rejected
    assert n.counters.get('rejected_unauthenticated') == 1
    n.guard._stop('test')  # after a stop nothing is admitted, in-process neither
    assert n.guard.admit('wired', CMD) is None


class _FakePublisher:
    """What an Outlet needs of a publisher: writes recorded, a settable subscriber count."""

    msg_type = Float64MultiArray

    def __init__(self, subscribers: int) -> None:
        self.subscribers = subscribers
        self.written: list[Any] = []

    def get_subscription_count(self) -> int:
        return self.subscribers

    def publish(self, msg: Any) -> None:
        self.written.append(msg)


def test_outlet_signs_only_the_topic_copy(key_file: Path) -> None:
    """publish_cdr(sign=): the topic gets the tagged CDR, raw sinks the untagged, no extra MAC."""
    from fost_ros.command_auth import Verifier
    from fost_ros.composition import Outlet

    signer = _signer(key_file, 'ctrl')
    calls: list[bytes] = []

    def sign(data: bytes) -> bytes:
        calls.append(data)
        return signer.command(data)

    pub = _FakePublisher(subscribers=1)
    out = Outlet(pub)
    got: list[Any] = []
    out.connect(got.append, raw=True)
    out.publish_cdr(CMD, sign=sign)
    assert got == [CMD]
    key = bytes.fromhex(key_file.read_text())
    assert Verifier({'ctrl': writer_key(key, 'ctrl')}).command(pub.written[0]) == (CMD, 'ctrl')
    pub.subscribers = 0  # sinks only: the topic copy (and its MAC) is skipped
    out.publish_cdr(CMD, sign=sign)
    assert len(pub.written) == 1 and len(calls) == 1 and got == [CMD, CMD]
    alone = Outlet(_FakePublisher(subscribers=0))  # no sinks: always written, tagged
    alone.publish_cdr(CMD, sign=sign)
    assert alone.publisher.written == [signer.command(CMD)]
