"""The recorder node writes complete, self-describing bags (rosbags and an independent reader).

The recorder runs as a subprocess (``python -m fost_study.recorder_node``), as in the
graph; a test node in this process (private rclpy ``Context``) publishes ``sensor_msgs``,
``fost_msgs`` and a latched ``RunStatus`` and counts what it sent. Bags are read back with
rosbags (``AnyReader``, types from the bag's own definitions) and with the ``mcap`` package's
``mcap_ros2`` decoder, which shares no code with rosbags.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('rosbags')

from rclpy.context import Context  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

SRC = Path(__file__).resolve().parents[2]  # ros2_ws/src
JOINTS = ['joint1', 'joint2', 'joint3']


def _env() -> dict[str, str]:
    env = dict(os.environ)
    paths = [str(SRC / 'fost_controller'), str(SRC / 'arm_sim')]
    env['PYTHONPATH'] = os.pathsep.join(paths + [env.get('PYTHONPATH', '')])
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def start_recorder(bag: Path, *extra: str) -> subprocess.Popen:
    """Start ``recorder_node`` writing ``bag`` (stdout/stderr captured)."""
    cfg = json.dumps({'controller': 'fostfpid', 'study': 'tracking', 'seed': 0})
    cmd = [sys.executable, '-m', 'fost_study.recorder_node', '--ros-args',
           '-p', f'output:={bag}', '-p', f"run_config:='{cfg}'", *extra]
    return subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


class Publisher:
    """A test node publishing JointState, ControllerState and a latched RunStatus."""

    def __init__(self) -> None:
        from fost_msgs.msg import ControllerState, RunStatus
        from sensor_msgs.msg import JointState

        self.ctx = Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node('recorder_test_pub', context=self.ctx)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.js = self.node.create_publisher(JointState, '/joint_states', qos)
        self.cs = self.node.create_publisher(ControllerState, '/fost_controller/state', qos)
        self.st = self.node.create_publisher(
            RunStatus, '/plant/status',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.sent = 0

    def wait_matched(self, proc: subprocess.Popen, timeout: float = 20.0) -> None:
        """Wait until the recorder subscribes to every publisher."""
        t0 = time.monotonic()
        while any(p.get_subscription_count() == 0 for p in (self.js, self.cs, self.st)):
            if proc.poll() is not None:
                raise AssertionError(f'recorder exited early: {proc.communicate()[1][-2000:]}')
            if time.monotonic() - t0 > timeout:
                raise AssertionError('recorder never subscribed')
            time.sleep(0.05)
        time.sleep(0.5)  # let the reverse discovery (recorder side) settle, too

    def publish_step(self, k: int) -> None:
        """Publish the joint state and controller state of step k (stamp k ms)."""
        from fost_msgs.msg import ControllerState, JointControllerState
        from sensor_msgs.msg import JointState

        m = JointState(name=JOINTS, position=[k * 1e-3, -k * 1e-3, 0.5],
                       velocity=[0.0, 0.0, 0.0], effort=[float(k), 0.0, 0.0])
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        self.js.publish(m)
        c = ControllerState(controller_type='fostfpid', cycle=k, joints=[
            JointControllerState(name=j, alpha=0.25 * (i + 1), error=k * 1e-6)
            for i, j in enumerate(JOINTS)])
        c.header.stamp = m.header.stamp
        self.cs.publish(c)
        self.sent = k + 1

    def status(self, state: int, steps: int) -> None:
        """Publish a RunStatus."""
        from fost_msgs.msg import RunStatus

        self.st.publish(RunStatus(state=state, steps=steps, sim_time=steps * 1e-3))

    def close(self) -> None:
        """Destroy the node and the context."""
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 20.0) -> str:
    """Signal the recorder and wait for it; return its stderr."""
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f'recorder did not stop: {err[-2000:]}') from None
    return err


def read_rosbags(bag: Path) -> dict[str, list]:
    """Topic -> decoded messages, with rosbags."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


N = 400


@pytest.fixture(scope='module')
def recorded(tmp_path_factory) -> Path:
    """Record a bag of N steps published by the test node, the recorder stopped with SIGINT."""
    bag = tmp_path_factory.mktemp('rec') / 'bag'
    proc = start_recorder(bag)
    pub = Publisher()
    try:
        pub.wait_matched(proc)
        pub.status(0, 0)
        for k in range(N):
            pub.publish_step(k)
            if k % 50 == 0:
                time.sleep(0.002)
        pub.status(1, N)
        time.sleep(0.3)
        err = stop(proc)
    finally:
        pub.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    return bag


def test_round_trip_same_messages_and_stamps(recorded: Path) -> None:
    """Every published JointState comes back with its stamp and values, in order."""
    msgs = read_rosbags(recorded)
    js = msgs['/joint_states']
    assert len(js) == N
    for k, m in enumerate(js):
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(k * 1_000_000, 10**9)
        assert list(m.name) == JOINTS
        assert m.position[0] == pytest.approx(k * 1e-3) and m.effort[0] == float(k)


def test_fost_msgs_decode_from_bag_definitions(recorded: Path) -> None:
    """ControllerState (nested JointControllerState) and RunStatus decode from the bag alone."""
    msgs = read_rosbags(recorded)
    cs = msgs['/fost_controller/state']
    assert len(cs) == N
    assert [j.alpha for j in cs[7].joints] == [0.25, 0.5, 0.75] and cs[7].cycle == 7
    assert [(s.state, s.steps) for s in msgs['/plant/status']] == [(0, 0), (1, N)]


def test_bag_metadata_and_run_config(recorded: Path) -> None:
    """metadata.yaml counts the messages, holds run_config; hashes equal rosidl's."""
    import yaml
    from ament_index_python.packages import get_package_share_directory
    from rosbags.rosbag2 import Reader

    with Reader(recorded) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        digests = {c.msgtype: c.digest for c in reader.connections}
    meta = yaml.safe_load((recorded / 'metadata.yaml').read_text())
    custom = meta['rosbag2_bagfile_information']['custom_data']
    assert counts['/joint_states'] == N and counts['/fost_controller/state'] == N
    assert json.loads(custom['run_config'])['study'] == 'tracking'
    assert json.loads((recorded / 'run_config.json').read_text())['controller'] == 'fostfpid'
    share = Path(get_package_share_directory('fost_msgs')) / 'msg' / 'ControllerState.json'
    if share.is_file():
        want = json.loads(share.read_text())['type_hashes'][0]['hash_string']
        assert digests['fost_msgs/msg/ControllerState'] == want


def test_independent_mcap_reader_decodes_the_bag(recorded: Path) -> None:
    """The mcap package with mcap_ros2's decoder reads the same messages as rosbags."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = recorded.glob('*.mcap')
    seen: dict[str, list] = {}
    with mcap_file.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, []).append(decoded)
    js = seen['/joint_states']
    assert len(js) == N
    assert [m.header.stamp.nanosec for m in js[:3]] == [0, 1_000_000, 2_000_000]
    assert js[123].position[0] == pytest.approx(0.123)
    assert seen['/fost_controller/state'][5].joints[2].name == 'joint3'


def test_sigint_mid_run_keeps_everything_sent_before(tmp_path: Path) -> None:
    """SIGINT while publishing leaves a complete bag holding every message sent before it."""
    bag = tmp_path / 'bag'
    proc = start_recorder(bag)
    pub = Publisher()
    stop_pub = threading.Event()
    sent_at_signal: list[int] = []

    def run() -> None:
        k = 0
        while not stop_pub.is_set() and k < 20000:
            pub.publish_step(k)
            k += 1
            time.sleep(0.001)

    try:
        pub.wait_matched(proc)
        th = threading.Thread(target=run)
        th.start()
        while pub.sent < 600:
            time.sleep(0.01)
        sent_at_signal.append(pub.sent)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.3)
        stop_pub.set()
        th.join()
        _, err = proc.communicate(timeout=20)
    finally:
        stop_pub.set()
        pub.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    assert (bag / 'metadata.yaml').is_file()
    ks = [m.header.stamp.nanosec // 1_000_000 + 1000 * m.header.stamp.sec
          for m in read_rosbags(bag)['/joint_states']]
    n0 = sent_at_signal[0]
    missing = sorted(set(range(n0)) - set(ks))
    assert not missing, f'{len(missing)} of {n0} sent before SIGINT missing: {missing[:10]}'
    assert ks == sorted(ks)


def test_sigterm_and_existing_output(tmp_path: Path) -> None:
    """SIGTERM also closes the bag; an existing output path is refused with a clear error."""
    bag = tmp_path / 'bag'
    proc = start_recorder(bag, '-p', 'storage:=sqlite3')
    t0 = time.monotonic()
    while not (bag / 'run_config.json').exists() and time.monotonic() - t0 < 20:
        time.sleep(0.05)
    err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 0, err[-2000:]
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.db3'))
    again = start_recorder(bag)
    _, err = again.communicate(timeout=30)
    assert again.returncode == 2
    assert 'exists already; refusing to overwrite' in err and 'Traceback' not in err


def test_bad_progress_every_refused(tmp_path: Path) -> None:
    """progress_every below 1 is a configuration error (exit 2) naming the parameter."""
    proc = start_recorder(tmp_path / 'bag', '-p', 'progress_every:=0')
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2 and 'progress_every must be an integer >= 1' in err
    assert 'Traceback' not in err and not (tmp_path / 'bag').exists()


def test_replayed_offline_episode_reads_back_exactly(tmp_path: Path) -> None:
    """An offline episode published with the graph's topics and stamps is read back bit-exact."""
    import numpy as np
    from fost_msgs.msg import ControllerState, JointControllerState, RunStatus
    from fost_study import simulator as sim
    from fost_study.analysis import read_bag
    from fost_study.analysis.run import run_from_episode
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    case = sim.StudyCase('input_disturbance', -2.5, 0, 0.5, 1e-3)
    res = sim.simulate(sim.DEFAULT_GAINS, case, sim.SimulationConfig(), controller_type='fofpid')
    off = run_from_episode(res, controller='fofpid', case=case)
    c_all = res.u + np.broadcast_to(
        np.asarray(case.input_disturbance().at_step(np.arange(case.n_steps), case.h)).reshape(
            case.n_steps, -1), res.u.shape)
    bag = tmp_path / 'bag'
    proc = start_recorder(bag)
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('replay', context=ctx)
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {t: node.create_publisher(JointState, t, qos) for t in
            ('/joint_states', '/reference', '/joint_states/disturbed', '/joint_states/measured')}
    cmd = {t: node.create_publisher(Float64MultiArray, t, qos) for t in
           ('/fost_controller/commands', '/fost_controller/commands/disturbed')}
    state = node.create_publisher(ControllerState, '/fost_controller/state', qos)
    clock = node.create_publisher(Clock, '/clock', qos)
    status = node.create_publisher(RunStatus, '/plant/status', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    everyone = [*pubs.values(), *cmd.values(), state, clock, status]
    try:
        t0 = time.monotonic()
        while any(p.get_subscription_count() == 0 for p in everyone):
            assert time.monotonic() - t0 < 20 and proc.poll() is None, 'recorder not up'
            time.sleep(0.05)
        time.sleep(0.5)
        n = case.n_steps
        for k in range(n + 1):
            c = Clock()
            c.clock.sec, c.clock.nanosec = divmod(k * 1_000_000, 1_000_000_000)
            clock.publish(c)
            eff = res.tau[k - 1] if k else np.zeros(3)
            pos = res.theta[min(k, n - 1)]  # state N is not logged offline: any value
            m = JointState(name=JOINTS, position=pos.tolist(), velocity=[0.0] * 3,
                           effort=eff.tolist())
            m.header.stamp = c.clock
            pubs['/joint_states'].publish(m)
            if k == n:
                break
            for topic, v in (('/reference', res.r[k]), ('/joint_states/disturbed', res.y[k]),
                             ('/joint_states/measured', res.y[k])):
                m = JointState(name=JOINTS, position=v.tolist())
                m.header.stamp = c.clock
                pubs[topic].publish(m)
            tag = [MultiArrayDimension(label=f'joints@{c.clock.sec}.{c.clock.nanosec:09d}',
                                       size=3, stride=3)]
            for topic, v in (('/fost_controller/commands', res.u[k]),
                             ('/fost_controller/commands/disturbed', c_all[k])):
                m = Float64MultiArray(data=v.tolist())
                m.layout.dim = tag
                cmd[topic].publish(m)
            s = ControllerState(controller_type='fofpid', cycle=k, joints=[
                JointControllerState(name=j, error=res.e[k, i], error_derivative=res.de[k, i],
                                     fuzzy_e=res.E[k, i], fuzzy_de=res.DE[k, i],
                                     layer1_output=res.U[k, i], alpha=res.alpha[k, i],
                                     integral=res.integral[k, i], effort=res.u[k, i])
                for i, j in enumerate(JOINTS)])
            s.header.stamp = c.clock
            state.publish(s)
            time.sleep(0.0002)
        status.publish(RunStatus(state=1, steps=n, sim_time=n * case.h))
        time.sleep(0.3)
        err = stop(proc)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    run = read_bag(bag)
    assert run.n == off.n and run.status == 'FINISHED'
    np.testing.assert_allclose(run.t, off.t, rtol=0, atol=1e-15)  # ns stamps vs k h
    for name in ('r', 'theta', 'y', 'u', 'tau'):
        np.testing.assert_array_equal(getattr(run, name), getattr(off, name), err_msg=name)
    for name in ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral'):
        np.testing.assert_array_equal(run.internals[name], off.internals[name], err_msg=name)
    assert float(run.metrics().obf) == res.obf
