"""Link frames of a URDF joint chain and their ``tf2_msgs/TFMessage`` CDR encoding (no ROS).

What ``robot_state_publisher`` does for the arm, without rclpy: :func:`parse_urdf` reads the
joints of a URDF (``xml.etree``), :func:`joint_transforms` gives, for joint positions, the
transform parent -> child of every joint, and :func:`encode_tf_message` serializes them as
the CDR of a ``tf2_msgs/msg/TFMessage`` (``geometry_msgs/TransformStamped[] transforms``),
so a node can publish it as bytes and a recorder can write it to a bag.

Transform of a joint (URDF semantics): ``T = T_origin(xyz, rpy) * R(axis, q)`` for a revolute
or continuous joint at position ``q`` (rad); ``T_origin`` alone for a fixed one. ``rpy`` are
fixed-axis roll, pitch, yaw: ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Quaternions are
``(x, y, z, w)``, unit, ``w >= 0`` not enforced.

For the three-link arm (``urdf/three_link_arm.urdf``) the chain base_link -> link1 -> link2 ->
link3 -> tool0 places the origin of link ``i + 1`` at the tip of link ``i``:
:func:`arm_sim.dynamics.link_tip_positions` in the x-y plane of base_link.
"""

from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = ['Transform', 'UrdfJoint', 'default_urdf_path', 'encode_tf_message',
           'joint_transforms', 'parse_urdf']

Quaternion = tuple[float, float, float, float]
Vector = tuple[float, float, float]


@dataclass(frozen=True)
class UrdfJoint:
    """One joint of a URDF: frames, type, origin (m, rad) and unit axis."""

    name: str
    type: str
    parent: str
    child: str
    xyz: Vector
    rpy: Vector
    axis: Vector

    def __post_init__(self) -> None:
        if self.type not in ('revolute', 'continuous', 'fixed'):
            raise ValueError(f'joint {self.name}: type = {self.type!r} is not supported; '
                             'valid: revolute, continuous, fixed')
        n = math.sqrt(sum(a * a for a in self.axis))
        if self.type != 'fixed' and not n > 0:
            raise ValueError(f'joint {self.name}: axis = {self.axis!r} is not a direction')


@dataclass(frozen=True)
class Transform:
    """Transform parent -> child: translation (m) and rotation (unit quaternion x, y, z, w)."""

    parent: str
    child: str
    translation: Vector
    rotation: Quaternion


def _floats(text: str | None, default: Vector, what: str) -> Vector:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise ValueError(f'{what} = {text!r} is not three numbers') from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f'{what} = {text!r} is not three finite numbers')
    return values  # type: ignore[return-value]


def parse_urdf(text: str) -> list[UrdfJoint]:
    """Return the joints of a URDF document in file order.

    Raises
    ------
    ValueError
        Not XML, no ``<robot>`` root, a joint without parent/child, an unsupported type.

    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ValueError(f'robot description is not XML: {exc}') from None
    if root.tag != 'robot':
        raise ValueError(f'robot description root is <{root.tag}>, expected <robot>')
    joints = []
    for j in root.findall('joint'):
        name = j.get('name', '?')
        parent, child = j.find('parent'), j.find('child')
        if parent is None or child is None or not parent.get('link') or not child.get('link'):
            raise ValueError(f'joint {name}: parent and child links are required')
        origin, axis = j.find('origin'), j.find('axis')
        joints.append(UrdfJoint(
            name, j.get('type', ''), str(parent.get('link')), str(child.get('link')),
            _floats(None if origin is None else origin.get('xyz'), (0.0, 0.0, 0.0),
                    f'joint {name} origin xyz'),
            _floats(None if origin is None else origin.get('rpy'), (0.0, 0.0, 0.0),
                    f'joint {name} origin rpy'),
            _floats(None if axis is None else axis.get('xyz'), (1.0, 0.0, 0.0),
                    f'joint {name} axis')))
    return joints


def _mul(a: Quaternion, b: Quaternion) -> Quaternion:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def _axis_angle(axis: Vector, angle: float) -> Quaternion:
    n = math.sqrt(sum(a * a for a in axis))
    s = math.sin(angle / 2.0) / n
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2.0))


def _rpy(rpy: Vector) -> Quaternion:
    roll, pitch, yaw = rpy
    q = _axis_angle((0.0, 0.0, 1.0), yaw)
    q = _mul(q, _axis_angle((0.0, 1.0, 0.0), pitch))
    return _mul(q, _axis_angle((1.0, 0.0, 0.0), roll))


def joint_transforms(joints: Sequence[UrdfJoint],
                     positions: Mapping[str, float]) -> list[Transform]:
    """Return parent -> child of every joint at ``positions`` (rad, by joint name).

    A movable joint missing from ``positions`` raises ``KeyError``; fixed joints need none.
    """
    out = []
    for j in joints:
        rot = _rpy(j.rpy)
        if j.type != 'fixed':
            rot = _mul(rot, _axis_angle(j.axis, float(positions[j.name])))
        out.append(Transform(j.parent, j.child, j.xyz, rot))
    return out


def _string(buf: bytearray, text: str) -> None:
    data = text.encode() + b'\0'
    buf += b'\0' * (-len(buf) % 4)
    buf += struct.pack('<I', len(data)) + data


def encode_tf_message(stamp_ns: int, transforms: Sequence[Transform]) -> bytes:
    """CDR (little endian, XCDR1) of a ``tf2_msgs/TFMessage``, every transform at ``stamp_ns``.

    Each ``geometry_msgs/TransformStamped``: ``header`` (stamp, ``frame_id`` = parent),
    ``child_frame_id``, ``transform`` (translation, rotation). Alignment counts from the end of
    the 4-byte encapsulation header.
    """
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    body = bytearray(struct.pack('<I', len(transforms)))
    for t in transforms:
        body += b'\0' * (-len(body) % 4)
        body += struct.pack('<iI', sec, nsec)
        _string(body, t.parent)
        _string(body, t.child)
        body += b'\0' * (-len(body) % 8)
        body += struct.pack('<7d', *t.translation, *t.rotation)
    return b'\x00\x01\x00\x00' + bytes(body)


def default_urdf_path() -> str:
    """Path of ``three_link_arm.urdf``: installed share directory, else the source tree."""
    from pathlib import Path

    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory('arm_sim')) / 'urdf' / 'three_link_arm.urdf'
        if path.is_file():
            return str(path)
    except Exception:  # noqa: BLE001 - not installed / no ament index: use the source tree
        pass
    return str(Path(__file__).resolve().parents[1] / 'urdf' / 'three_link_arm.urdf')
