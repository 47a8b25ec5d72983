"""A recorded run carries ``/robot_description`` and ``/tf`` that reproduce the plant's geometry.

``scripts/run_graph --record`` runs a short tracking study with the state publisher in the
plan; the bag is read with rosbags (types from the bag) and with ``mcap_ros2``'s decoder. Each
``/tf`` message is composed base_link -> link1 -> link2 -> link3 -> tool0 with rotation
matrices built here from the quaternions, and the frame origins are compared with
:func:`arm_sim.dynamics.link_tip_positions` of the joint state with the same stamp.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')
pytest.importorskip('rosbags')

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[4]
INSTALL = ROOT / 'ros2_ws' / 'install'
URDF = ROOT / 'ros2_ws' / 'src' / 'arm_sim' / 'urdf' / 'three_link_arm.urdf'


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Record a 0.3 s tracking run with scripts/run_graph (MCAP); return the bag."""
    if not (INSTALL / 'arm_sim' / 'lib' / 'arm_sim' / 'state_publisher_node').is_file():
        pytest.skip('nodes not installed (run scripts/setup)')
    out = tmp_path_factory.mktemp('tf') / 'bag'
    proc = subprocess.run([str(ROOT / 'scripts' / 'run_graph'), '--study', 'tracking',
                           '--duration', '0.3', '--record', str(out), '--quiet'],
                          env=os.environ, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def _rot(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_tf_reproduces_plant_forward_kinematics(bag: Path) -> None:
    """Every /tf places link2, link3, tool0 at the plant's link tips (1e-12 m), one per state."""
    from arm_sim.dynamics import ArmParams, link_tip_positions
    from rosbags.highlevel import AnyReader

    states: dict[int, np.ndarray] = {}
    tfs: dict[int, dict[str, np.ndarray]] = {}
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            if conn.topic not in ('/tf', '/joint_states'):
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/joint_states':
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                states[stamp] = np.asarray(msg.position, dtype=np.float64)
                continue
            stamps = {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in msg.transforms}
            assert len(stamps) == 1
            pose = {'base_link': np.eye(4)}
            for t in msg.transforms:
                m = np.eye(4)
                m[:3, :3] = _rot(t.transform.rotation)
                v = t.transform.translation
                m[:3, 3] = (v.x, v.y, v.z)
                pose[t.child_frame_id] = pose[t.header.frame_id] @ m
            tfs[stamps.pop()] = {k: p[:3, 3] for k, p in pose.items()}
    assert len(states) == 301 and set(tfs) == set(states)
    worst = 0.0
    for stamp, origins in tfs.items():
        tips = link_tip_positions(states[stamp], ArmParams())
        got = np.stack([origins['link2'], origins['link3'], origins['tool0']])
        np.testing.assert_allclose(got[:, :2], tips, rtol=0, atol=1e-12)
        assert np.all(got[:, 2] == 0.0)
        worst = max(worst, float(np.max(np.abs(got[:, :2] - tips))))
    assert len({tuple(np.round(states[s], 6)) for s in states}) > 100  # the arm moved
    print(f'\n/tf vs plant link tips: {len(tfs)} states, max error {worst:.3g} m')


def test_robot_description_and_independent_decoder(bag: Path) -> None:
    """/robot_description is the URDF; mcap_ros2 decodes /tf with the bag's own schema."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = bag.glob('*.mcap')
    seen: dict[str, list] = {}
    with mcap_file.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, decoded in reader.iter_decoded_messages(
                topics=['/robot_description', '/tf']):
            seen.setdefault(channel.topic, []).append(decoded)
    assert [m.data for m in seen['/robot_description']] == [URDF.read_text()]
    first = seen['/tf'][0].transforms
    assert [(t.header.frame_id, t.child_frame_id) for t in first] == [
        ('base_link', 'link1'), ('link1', 'link2'), ('link2', 'link3'), ('link3', 'tool0')]
    assert first[1].transform.translation.x == 0.8
