"""The URDF of the arm matches the plant, and its link frames reproduce the plant's geometry.

No ROS: the URDF is read with ``xml.etree`` here (independently of
:func:`arm_sim.kinematics.parse_urdf`) and compared with :class:`arm_sim.dynamics.ArmParams`
and the plant node's defaults; the transforms of :func:`arm_sim.kinematics.joint_transforms`
are composed with rotation matrices and compared with
:func:`arm_sim.dynamics.link_tip_positions`; the CDR of
:func:`arm_sim.kinematics.encode_tf_message` is compared with rosbags' serializer.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from arm_sim.dynamics import ArmParams, link_tip_positions
from arm_sim.kinematics import Transform, encode_tf_message, joint_transforms, parse_urdf

URDF = Path(__file__).resolve().parents[1] / 'urdf' / 'three_link_arm.urdf'
JOINTS = ('joint1', 'joint2', 'joint3')


def test_urdf_matches_plant_parameters() -> None:
    """Joint origins = link lengths, tip masses = m_i, joint names, z axes, effort limit."""
    p = ArmParams()
    root = ET.parse(URDF).getroot()
    assert root.tag == 'robot'
    joints = {j.get('name'): j for j in root.findall('joint')}
    chain = [('joint1', 'base_link', 'link1', 0.0), ('joint2', 'link1', 'link2', p.l1),
             ('joint3', 'link2', 'link3', p.l2), ('tool0_joint', 'link3', 'tool0', p.l3)]
    for name, parent, child, x in chain:
        j = joints[name]
        assert (j.find('parent').get('link'), j.find('child').get('link')) == (parent, child)
        assert [float(v) for v in j.find('origin').get('xyz').split()] == [x, 0.0, 0.0]
        assert [float(v) for v in j.find('origin').get('rpy').split()] == [0.0, 0.0, 0.0]
        if name in JOINTS:
            assert j.get('type') == 'revolute'
            assert [float(v) for v in j.find('axis').get('xyz').split()] == [0.0, 0.0, 1.0]
            assert float(j.find('limit').get('effort')) == 200.0
    links = {link.get('name'): link for link in root.findall('link')}
    for i, (m, length) in enumerate(((p.m1, p.l1), (p.m2, p.l2), (p.m3, p.l3)), start=1):
        inertial = links[f'link{i}'].find('inertial')
        assert float(inertial.find('mass').get('value')) == m
        assert [float(v) for v in inertial.find('origin').get('xyz').split()] == [length, 0, 0]


def test_plant_node_defaults_match_the_urdf() -> None:
    """The plant node's default joints, masses, lengths, effort and velocity limits."""
    pytest.importorskip('rclpy')
    from arm_sim.plant_node import PARAMETERS

    root = ET.parse(URDF).getroot()
    movable = [j for j in root.findall('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in movable] == PARAMETERS['joints'][0]
    for j in movable:
        assert float(j.find('limit').get('effort')) == PARAMETERS['effort_limit'][0]
        assert float(j.find('limit').get('velocity')) == PARAMETERS['max_velocity'][0]
    links = {link.get('name'): link for link in root.findall('link')}
    offsets = {j.find('parent').get('link'): float(j.find('origin').get('xyz').split()[0])
               for j in root.findall('joint')}
    for i in (1, 2, 3):
        mass = float(links[f'link{i}'].find('inertial').find('mass').get('value'))
        assert mass == PARAMETERS[f'm{i}'][0]
        assert offsets[f'link{i}'] == PARAMETERS[f'l{i}'][0]


def _matrix(t: Transform) -> np.ndarray:
    x, y, z, w = t.rotation
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, t.translation
    return m


def frame_origins(transforms: list[Transform]) -> dict[str, np.ndarray]:
    """Origin of every child frame in the root frame (composing parent -> child)."""
    pose = {transforms[0].parent: np.eye(4)}
    for t in transforms:
        pose[t.child] = pose[t.parent] @ _matrix(t)
    return {k: v[:3, 3] for k, v in pose.items()}


def test_link_frames_reproduce_link_tips() -> None:
    """For 200 random configurations link2, link3, tool0 sit at the tips to 1e-12 m, z = 0."""
    joints = parse_urdf(URDF.read_text())
    rng = np.random.default_rng(3)
    p = ArmParams()
    for q in rng.uniform(-2 * math.pi, 2 * math.pi, size=(200, 3)):
        o = frame_origins(joint_transforms(joints, dict(zip(JOINTS, q, strict=True))))
        tips = link_tip_positions(q, p)
        got = np.stack([o['link2'], o['link3'], o['tool0']])
        np.testing.assert_allclose(got[:, :2], tips, rtol=0, atol=1e-12)
        np.testing.assert_allclose(got[:, 2], 0.0, rtol=0, atol=1e-15)


def test_rpy_origin_and_axis() -> None:
    """A yaw of pi/2 in the origin then a pitch joint: the child x axis points down world z."""
    urdf = ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<parent link="a"/><child link="b"/><origin xyz="1 2 3" rpy="0 0 1.5707963267948966"/>'
            '<axis xyz="0 1 0"/></joint></robot>')
    (t,) = joint_transforms(parse_urdf(urdf), {'j': math.pi / 2})
    m = _matrix(t)
    np.testing.assert_allclose(m[:3, 3], [1, 2, 3])
    np.testing.assert_allclose(m[:3, 0], [0, 0, -1], atol=1e-15)  # Rz(90) Ry(90) e_x
    np.testing.assert_allclose(m[:3, 1], [-1, 0, 0], atol=1e-15)


@pytest.mark.parametrize('bad', ['<robot', '<urdf/>',
                                 '<robot><joint name="j" type="prismatic"><parent link="a"/>'
                                 '<child link="b"/></joint></robot>'])
def test_bad_urdf_refused(bad: str) -> None:
    """Not XML, a wrong root, an unsupported joint type: ValueError naming the problem."""
    with pytest.raises(ValueError, match='XML|root|prismatic'):
        parse_urdf(bad)


def test_tf_cdr_equals_rosbags_serialization() -> None:
    """encode_tf_message gives the bytes rosbags serializes for the same TFMessage."""
    pytest.importorskip('rosbags')
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    joints = parse_urdf(URDF.read_text())
    tfs = joint_transforms(joints, {'joint1': 0.3, 'joint2': -1.2, 'joint3': 2.5})
    stamp = 12_345_678_901
    msg = T['tf2_msgs/msg/TFMessage'](transforms=[
        T['geometry_msgs/msg/TransformStamped'](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](sec=12, nanosec=345_678_901),
                frame_id=t.parent),
            child_frame_id=t.child,
            transform=T['geometry_msgs/msg/Transform'](
                translation=T['geometry_msgs/msg/Vector3'](*t.translation),
                rotation=T['geometry_msgs/msg/Quaternion'](*t.rotation)))
        for t in tfs])
    assert encode_tf_message(stamp, tfs) == bytes(ts.serialize_cdr(msg, 'tf2_msgs/msg/TFMessage'))
