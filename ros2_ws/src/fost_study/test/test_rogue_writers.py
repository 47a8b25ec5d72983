"""A rogue publisher on each input of the plant and the controller: nothing it sends is applied.

The graph runs as one ``graph_container`` process (its nodes talk over DDS, as separate
processes do; one process keeps the runs short on a loaded machine) and this test process is
the unrelated second process of the issue: a node named ``rogue`` on the domain (from the start;
in the policy-stop cases it joins in the middle of the run) that answers every state the plant
publishes from step 20 on, racing the genuine writer, on every input at once (one publisher per
input; the policy-stop cases attack one input):

* on the plant's commands: ``[50, -50, 20]`` N·m, tagged with the stamp of the state it answers
  (the lockstep tag), with a forged ``hmac128`` tag or with no tag at all;
* on the controller's ``joint_states`` / ``reference``: a plausible message for the *next* stamp
  with positions off by 0.5 rad, with a forged tag or none.

What must hold, per case (``--mode lockstep`` and ``realtime``):

* default policy (a run key, ``writer_policy`` auto = reject): the run FINISHES; each node
  counts every message the rogue sent to its inputs as ``rejected_unauthenticated`` (exactly:
  none was acted on; the plant counts those after the end as ``after_finish``) and names
  ``/rogue`` as an unexpected writer once per input attacked; the lockstep run equals the
  offline simulator (1e-9 rad, the run without the rogue) and the plant accepted exactly the
  controller's N commands; in realtime (readers keep the last 10 messages: a backlog is stale
  data, and part of a flood is lost there, never applied) at least one rogue message was
  rejected, never more than were sent, and no applied torque is the rogue's;
* ``writer_policy:=stop``: the run stops safely, FAILED (or the controller exits 1) naming
  ``/rogue``, and every state before the stop equals the offline run;
* no run key (``auth_key_file:=''``, attribution by graph introspection only, policy stop): the
  plant ends the run FAILED naming ``/rogue`` when it matches.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from fost_msgs.msg import NodeCounters, RunStatus  # noqa: E402
from fost_ros.cdr import JointStateCodec, decode_joint_state, encode_command_cdr  # noqa: E402
from fost_ros.qos import QOS_LATCHED  # noqa: E402
from fost_study.simulator import DEFAULT_GAINS, StudyCase, simulate  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[4]
CONTAINER = ROOT / 'ros2_ws' / 'install' / 'fost_study' / 'lib' / 'fost_study' / 'graph_container'
JOINTS = ('joint1', 'joint2', 'joint3')
H_NS = 1_000_000
DURATION = 1.0
SEND_FROM_STEP = 20  # the rogue answers states from this step on
JOIN_AT_STEP = 20  # policy-stop cases: the rogue joins the domain once the run is this far
ROGUE_TORQUE = (50.0, -50.0, 20.0)
MARK = 777.0  # effort of the rogue's joint states: the collector tells them apart
FORGED = 'hmac128:' + '0123456789abcdef' * 2
TOL = 1e-9
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
TARGETS = {'commands': ('/fost_controller/commands', 'plant'),
           'joint_states': ('/joint_states', 'fost_controller'),
           'reference': ('/reference', 'fost_controller')}

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # as scripts/run_graph
needs_install = pytest.mark.skipif(not CONTAINER.is_file(),
                                   reason='graph_container not installed (run scripts/setup)')


def _forge_command(values: tuple[float, ...], tag: int | None, forged: bool) -> bytes:
    plain = encode_command_cdr(values, tag)
    if not forged:
        return plain
    msg = deserialize_message(plain, Float64MultiArray)
    msg.layout.dim.append(MultiArrayDimension(label=FORGED, size=1, stride=1))
    return serialize_message(msg)


def _forge_state(stamp_ns: int, position: tuple[float, ...], codec: JointStateCodec) -> bytes:
    eff = (MARK,) * codec.n[2]  # a state (effort marked) or a reference (no effort)
    return codec.encode(stamp_ns, position, (0.0,) * codec.n[1], eff)


@dataclass
class Rogue:
    """The unrelated process: collects the plant's states, attacks its targets once joined."""

    targets: tuple[str, ...]
    forged: bool
    join_at: int | None = None
    #: send on every ``every``-th state (1: a message per step, a 1 kHz flood per target)
    every: int = 1
    sent: dict[str, int] = field(default_factory=dict)
    states: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=dict)
    status: tuple[int, str] | None = None
    counters: dict[str, dict[str, int]] = field(default_factory=dict)
    last_rejection: dict[str, str] = field(default_factory=dict)
    stop_sending: bool = False

    def __post_init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('rogue', context=self.context)
        self.lock = threading.Lock()
        self.pubs: dict[str, Any] = {}
        self.sent = dict.fromkeys(self.targets, 0)
        self.codecs = {t: JointStateCodec(JOINTS, 3, 3 if t == 'joint_states' else 0,
                                          frame_id=FORGED if self.forged else '')
                       for t in self.targets if t != 'commands'}
        self.node.create_subscription(RunStatus, '/plant/status', self._on_status, QOS_LATCHED)
        for name in ('plant', 'fost_controller', 'reference'):
            self.node.create_subscription(NodeCounters, f'/{name}/counters',
                                          lambda m, n=name: self._on_counters(n, m), QOS_LATCHED)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        if self.join_at is None:
            self._join()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.running = True
        self.thread.start()

    def _join(self) -> None:
        for t in self.targets:
            msg_type = Float64MultiArray if t == 'commands' else JointState
            self.pubs[t] = self.node.create_publisher(msg_type, TARGETS[t][0], RELIABLE)

    def subscribe_states(self) -> None:
        """Subscribe /joint_states: the plant's last awaited subscriber (it starts the run)."""
        self.node.create_subscription(JointState, '/joint_states', self._on_state, RELIABLE,
                                      raw=True)

    def _spin(self) -> None:
        while self.running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_status(self, msg: Any) -> None:
        self.status = (int(msg.state), str(msg.detail))
        if msg.state != RunStatus.RUNNING:
            self.stop_sending = True

    def _on_counters(self, name: str, msg: Any) -> None:
        self.counters[name] = dict(zip(msg.names, (int(v) for v in msg.values), strict=True))
        self.last_rejection[name] = str(msg.last_rejection)

    def _on_state(self, data: bytes) -> None:
        js = decode_joint_state(data)
        if js.effort and js.effort[0] == MARK:
            return  # our own forgery, heard back
        k = round(js.stamp_ns / H_NS)
        self.states[k] = (js.position, js.effort)
        if self.join_at is not None and k >= self.join_at and not self.pubs:
            self._join()
        if not self.pubs or self.stop_sending or k < SEND_FROM_STEP or k % self.every:
            return
        bogus = tuple(p + 0.5 for p in js.position)
        for t, pub in self.pubs.items():
            if pub.get_subscription_count() < 1:
                continue
            if t == 'commands':
                tag = js.stamp_ns if self.forged else None
                pub.publish(_forge_command(ROGUE_TORQUE, tag, self.forged))
            elif t == 'joint_states':
                pub.publish(_forge_state(js.stamp_ns + H_NS, bogus, self.codecs[t]))
            else:
                pub.publish(_forge_state(js.stamp_ns + 2 * H_NS, bogus, self.codecs[t]))
            self.sent[t] += 1

    def sent_to(self, node: str) -> int:
        """Return the messages sent to the inputs of ``node`` (plant, fost_controller)."""
        return sum(n for t, n in self.sent.items() if TARGETS[t][1] == node)

    def attacked(self, node: str) -> int:
        """Return how many inputs of ``node`` this rogue writes to."""
        return sum(TARGETS[t][1] == node for t in self.targets)

    def close(self) -> None:
        """Stop spinning and leave the domain."""
        self.running = False
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@dataclass
class Outcome:
    """What a run showed."""

    code: int | None
    output: str
    rogue: Rogue


def _wait(cond: Any, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return False


def run_attack(targets: tuple[str, ...], forged: bool, mode: str, ros_args: tuple[str, ...] = (),
               join_at: int | None = None, every: int = 1) -> Outcome:
    """Run the tracking graph with a rogue on ``targets`` (joining at step ``join_at``)."""
    env = dict(os.environ)
    cmd = [str(CONTAINER), '--study', 'tracking', '--duration', str(DURATION), '--mode', mode,
           '--extra-subscribers', '1']
    if ros_args:
        cmd += ['--ros-args', *ros_args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, start_new_session=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout or []), daemon=True)
    reader.start()
    rogue = Rogue(targets, forged, join_at, every)
    try:
        assert _wait(lambda: 'plant' in rogue.counters or proc.poll() is not None, 120.0), \
            'the graph did not come up'
        rogue.subscribe_states()
        _wait(lambda: (rogue.status is not None and rogue.status[0] != RunStatus.RUNNING)
              or proc.poll() is not None, 120.0)
        rogue.stop_sending = True
        sent = dict(rogue.sent)
        # counters come once a second: wait until two in a row agree (the backlog is drained)
        end = time.monotonic() + 15.0
        previous: dict[str, Any] = {}
        while time.monotonic() < end and proc.poll() is None:
            time.sleep(1.1)
            now = {n: dict(rogue.counters.get(n, {})) for n in ('plant', 'fost_controller')}
            for c in now.values():
                for k in ('wall_us', 'latency_us_p50', 'latency_us_p99', 'jitter_us_p99'):
                    c.pop(k, None)
            if now == previous:
                break
            previous = now
        assert rogue.sent == sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        reader.join(timeout=5)
        rogue.close()
    return Outcome(proc.returncode, ''.join(lines), rogue)


@pytest.fixture(scope='module')
def reference_run() -> Iterator[Any]:
    """Yield the offline run of the tracking case (equal to the graph without a rogue)."""
    yield simulate(DEFAULT_GAINS, StudyCase('tracking', 0.0, 0, DURATION), engine='classes')


def _check_equal_prefix(states: dict[int, Any], ref: Any, upto: int) -> None:
    ks = [k for k in sorted(states) if k < upto]
    assert ks == list(range(len(ks))), 'the collector lost states'
    theta = np.array([states[k][0] for k in ks])
    np.testing.assert_allclose(theta, ref.theta[:len(ks)], rtol=0, atol=TOL)
    tau = np.array([states[k + 1][1] for k in ks if k + 1 in states])
    np.testing.assert_allclose(tau, ref.tau[:len(tau)], rtol=0, atol=TOL)


def _report(o: Outcome, label: str) -> None:
    for node in ('plant', 'fost_controller'):
        c = o.rogue.counters.get(node, {})
        print(f'{label}: rogue sent {o.rogue.sent_to(node)} to {node}: rejected_unauthenticated '
              f"{c.get('rejected_unauthenticated')} rejected_unattributed "
              f"{c.get('rejected_unattributed')} unexpected_writers "
              f"{c.get('unexpected_writers')}")
    print(f"plant accepted {o.rogue.counters.get('plant', {}).get('accepted')}; status "
          f'{o.rogue.status}; exit {o.code}')


#: Every input at once: the plant's commands and the controller's states and reference (the
#: counters are per node: the controller's count both of its inputs).
ALL = tuple(sorted(TARGETS))


@needs_install
@pytest.mark.parametrize('forged', [False, True], ids=['untagged', 'forged'])
def test_lockstep_rogue_rejected_run_unchanged(forged: bool, reference_run: Any) -> None:
    """Lockstep, default policy: every rogue message on every input rejected; run = offline."""
    o = run_attack(ALL, forged, 'lockstep')
    _report(o, f'lockstep forged={forged}')
    assert o.rogue.status is not None and o.rogue.status[0] == RunStatus.FINISHED, o.output[-3000:]
    assert min(o.rogue.sent.values()) > 100, o.rogue.sent
    for node in ('plant', 'fost_controller'):
        c = o.rogue.counters[node]
        assert c['rejected_unauthenticated'] == o.rogue.sent_to(node), (node, o.rogue.sent)
        assert c['unexpected_writers'] == o.rogue.attacked(node), node
    assert '/rogue' in o.output
    n = round(DURATION * 1000)
    _check_equal_prefix(o.rogue.states, reference_run, n)
    assert o.rogue.counters['plant']['accepted'] == n


@needs_install
@pytest.mark.parametrize('forged', [False, True], ids=['untagged', 'forged'])
@pytest.mark.flaky(reruns=2)  # wall-clock 1 kHz loop on a shared 2-core machine: timing, not logic
def test_realtime_rogue_rejected(forged: bool) -> None:
    """Realtime, default policy: every rogue message rejected; no applied torque is the rogue's.

    The rogue writes to each input on every 10th state (300 messages/s in all): a 1 kHz flood
    costs the Python nodes of a 2-core machine so much CPU that the realtime loop itself falls
    behind and the arm can diverge (a denial of service the checks do not prevent; README,
    "Reliability and security").
    """
    o = run_attack(ALL, forged, 'realtime', every=10)
    _report(o, f'realtime forged={forged}')
    assert o.rogue.status is not None and o.rogue.status[0] == RunStatus.FINISHED, o.output[-3000:]
    assert min(o.rogue.sent.values()) > 50, o.rogue.sent
    for node in ('plant', 'fost_controller'):
        c = o.rogue.counters[node]
        # a realtime reader keeps the last 10 messages: under load a flood also loses some there
        assert 1 <= c['rejected_unauthenticated'] <= o.rogue.sent_to(node), node
        assert c['unexpected_writers'] == o.rogue.attacked(node), node
    efforts = np.array([e for _, e in o.rogue.states.values()])
    assert not np.any(np.all(np.isclose(efforts, ROGUE_TORQUE, atol=1e-6), axis=1))
    assert o.rogue.counters['plant'].get('untagged_commands', 0) == 0


@needs_install
@pytest.mark.parametrize(('target', 'mode'), [('commands', 'lockstep'), ('commands', 'realtime'),
                                              ('joint_states', 'lockstep')])
@pytest.mark.flaky(reruns=2)  # the writer's name races the first rejected message
def test_policy_stop_ends_run_safely_naming_rogue(target: str, mode: str,
                                                  reference_run: Any) -> None:
    """writer_policy stop: the run stops (FAILED / controller exit 1) naming /rogue, safely."""
    o = run_attack((target,), True, mode, ('-p', 'writer_policy:=stop'), JOIN_AT_STEP)
    _report(o, f'stop {mode} {target}')
    assert 'stopped by writer_policy = stop' in o.output
    assert '/rogue' in o.output
    assert o.code == 1
    if target == 'commands':
        assert o.rogue.status is not None and o.rogue.status[0] == RunStatus.FAILED
        assert '/rogue' in o.rogue.status[1]
    efforts = np.array([e for _, e in o.rogue.states.values()])
    assert not np.any(np.all(np.isclose(efforts, ROGUE_TORQUE, atol=1e-6), axis=1))
    if mode == 'lockstep':
        _check_equal_prefix(o.rogue.states, reference_run, max(o.rogue.states))


@needs_install
def test_without_key_introspection_stops_naming_rogue(reference_run: Any) -> None:
    """No run key: the plant finds the unexpected writer in the graph and ends FAILED naming it."""
    o = run_attack(('commands',), False, 'lockstep', ('-p', 'auth_key_file:=""'),
                   JOIN_AT_STEP)
    _report(o, 'no key, commands')
    assert o.rogue.status is not None and o.rogue.status[0] == RunStatus.FAILED, o.output[-3000:]
    assert "unexpected writer(s) ['/rogue']" in o.rogue.status[1]
    _check_equal_prefix(o.rogue.states, reference_run, max(o.rogue.states))
    assert o.rogue.counters['plant']['accepted'] < round(DURATION * 1000)
