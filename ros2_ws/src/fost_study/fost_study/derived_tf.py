"""``/tf`` for bags where no node can publish it: derived from ``/robot_description`` + states.

``tf2_msgs`` has no ``ros-jazzy-*`` wheel, so without it ``arm_sim``'s ``state_publisher_node``
publishes ``/robot_description`` only. The recorder then writes ``/tf``
(``tf2_msgs/msg/TFMessage``, a type the rosbags typestore knows) itself: :class:`DerivedTf`
parses the latest ``/robot_description`` it recorded and turns every recorded
``/joint_states`` into the message the state publisher would have sent (same
:func:`arm_sim.kinematics.joint_transforms` and CDR encoder, stamped with the joint state's
stamp; bag time = the joint state's receive time).
"""

from __future__ import annotations

import struct

from arm_sim.kinematics import UrdfJoint, encode_tf_message, joint_transforms, parse_urdf
from fost_ros.cdr import decode_joint_state
from fost_ros.validation import Rejected

__all__ = ['DerivedTf', 'decode_string']


def decode_string(data: bytes) -> str:
    """Text of a ``std_msgs/String`` CDR message (raise ``ValueError`` if malformed)."""
    if len(data) < 8:
        raise ValueError('std_msgs/String CDR shorter than 8 bytes')
    (n,) = struct.unpack_from('<I' if data[1] == 1 else '>I', data, 4)
    if n < 1 or 8 + n > len(data):
        raise ValueError(f'std_msgs/String CDR: length {n} does not fit {len(data)} bytes')
    return data[8:8 + n - 1].decode('utf8')


class DerivedTf:
    """Turns ``/joint_states`` CDR into ``/tf`` CDR once a robot description is known."""

    def __init__(self) -> None:
        self.joints: list[UrdfJoint] = []
        self.error = ''

    def on_description(self, data: bytes) -> None:
        """Take a ``/robot_description`` (``std_msgs/String`` CDR); keep the last good one."""
        try:
            self.joints = parse_urdf(decode_string(data))
            self.error = ''
        except ValueError as exc:
            self.error = str(exc)

    def tf_cdr(self, joint_state: bytes) -> bytes | None:
        """``/tf`` CDR for a joint state, or None (no description yet, undecodable state)."""
        if not self.joints:
            return None
        try:
            js = decode_joint_state(joint_state)
            positions = dict(zip(js.name, js.position, strict=False))
            return encode_tf_message(js.stamp_ns, joint_transforms(self.joints, positions))
        except (Rejected, KeyError):
            return None
