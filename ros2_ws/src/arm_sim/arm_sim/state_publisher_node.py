"""ROS 2 node publishing the arm's URDF and link frames (what ``robot_state_publisher`` does).

* ``/robot_description`` (``std_msgs/String``, reliable, transient local): the URDF text of
  ``robot_description_file`` (default: ``urdf/three_link_arm.urdf`` installed with arm_sim),
  published once, kept for late subscribers (a recorder, Foxglove).
* ``/tf`` (``tf2_msgs/TFMessage``): for every ``decimation``-th ``/joint_states`` message, the
  transform parent -> child of every URDF joint at the measured positions
  (:func:`arm_sim.kinematics.joint_transforms`), stamped with the joint state's stamp; the
  fixed ``tool0`` joint rides along in each message (there is no ``/tf_static``). The message
  is CDR encoded by :func:`arm_sim.kinematics.encode_tf_message` and published as bytes.
  ``tf2_msgs`` has no ``ros-jazzy-*`` wheel: where its Python package is not installed, the
  node cannot create the ``/tf`` publisher, does not subscribe to ``/joint_states`` and
  publishes ``/robot_description`` only (``tf_available`` = 0 in ``~/counters``);
  ``recorder_node`` then writes the same ``/tf`` messages into its bags itself, from
  ``/robot_description`` and ``/joint_states``.

Parameters: ``robot_description_file`` (read-only), ``decimation`` (>= 1, read-only).
Counters: ``states``, ``tf_published``, ``tf_available``, ``rejected_encoding``,
``rejected_joints`` (a joint state missing a movable joint of the URDF).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Collection
from pathlib import Path
from typing import Any

from fost_ros.cdr import JointStateData
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.params import descriptor
from fost_ros.qos import QOS_DATA, QOS_DATA_PUB, QOS_LATCHED
from fost_ros.runtime import node_main
from fost_ros.validation import Rejected
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from arm_sim.kinematics import default_urdf_path, encode_tf_message, joint_transforms, parse_urdf

__all__ = ['WIRABLE_INPUTS', 'StatePublisherNode', 'main', 'tf_available']

WIRABLE_INPUTS = ('joint_states',)
_COUNTER_NAMES = ('states', 'tf_published', 'rejected_encoding', 'rejected_joints')


def tf_available() -> bool:
    """Whether the ``tf2_msgs`` Python package (needed to publish ``/tf``) is installed."""
    return importlib.util.find_spec('tf2_msgs') is not None


class StatePublisherNode(GraphNode):
    """Publishes ``/robot_description`` (latched) and ``/tf`` from ``/joint_states``.

    Parameters
    ----------
    wired_inputs : collection of str
        ``('joint_states',)`` when a container delivers the plant's states through
        :meth:`on_joint_state`.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'state_publisher'``).

    """

    wirable = WIRABLE_INPUTS
    default_name = 'state_publisher'
    counter_names = _COUNTER_NAMES

    def __init__(self, *, wired_inputs: Collection[str] = (), **node_kwargs: Any) -> None:
        super().__init__(wired_inputs=wired_inputs, **node_kwargs)
        path = self.declare_parameter('robot_description_file', default_urdf_path(), descriptor(
            'URDF file published on /robot_description.', read_only=True)).value
        decimation = self.declare_parameter('decimation', 1, descriptor(
            'Publish /tf for every n-th joint state (>= 1).', read_only=True,
            ir=(1, 1_000_000))).value
        try:
            if not isinstance(decimation, int) or decimation < 1:
                raise ValueError(f'decimation = {decimation!r} is out of range; valid range: '
                                 'integer >= 1')
            try:
                self.urdf = Path(path).read_text(encoding='utf8')
            except OSError as exc:
                raise ValueError(f'robot_description_file = {path!r}: {exc}') from None
            self.joints = parse_urdf(self.urdf)
        except ValueError:
            self.destroy_node()
            raise
        self._movable = [j.name for j in self.joints if j.type != 'fixed']
        self._decimation = int(decimation)
        self._seen = 0
        self.description_out = Outlet(self.create_publisher(String, '/robot_description',
                                                            QOS_LATCHED))
        self.description_out.publish(String(data=self.urdf))
        self.tf_out: Outlet | None = None
        if tf_available():
            from tf2_msgs.msg import TFMessage

            self.tf_out = Outlet(self.create_publisher(TFMessage, '/tf', QOS_DATA_PUB))
        else:
            self.get_logger().warning('tf2_msgs is not installed: /tf is not published '
                                      '(recorder_node derives it for its bags)')
        if self.tf_out is not None and 'joint_states' not in self.wired:
            self.create_subscription(JointState, '/joint_states', self.on_joint_state, QOS_DATA,
                                     raw=True)
        self.start_counters(extra=lambda: {'tf_available': int(self.tf_out is not None)})
        self.get_logger().info(f'robot description {path}: joints '
                               f'{", ".join(j.name for j in self.joints)}')

    def tf_cdr(self, msg: Any) -> bytes:
        """``/tf`` CDR for a joint state (CDR bytes or message); raise :class:`Rejected`."""
        js = JointStateData.of(msg)
        positions = dict(zip(js.name, js.position, strict=False))
        missing = [n for n in self._movable if n not in positions]
        if missing:
            raise Rejected('rejected_joints', f'joint state without {missing}')
        return encode_tf_message(js.stamp_ns, joint_transforms(self.joints, positions))

    def on_joint_state(self, msg: Any) -> None:
        """Publish the link frames of every ``decimation``-th joint state."""
        self._counters.inc('states')
        self._seen += 1
        if self.tf_out is None or (self._seen - 1) % self._decimation:
            return
        try:
            data = self.tf_cdr(msg)
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self.tf_out.publisher.publish(data)
        self._counters.inc('tf_published')

    def outlets(self) -> tuple[Any, ...]:
        """Return the outlets whose readers :meth:`close` waits for."""
        return (self.description_out, self.tf_out)


def main(args: list[str] | None = None) -> int:
    """Run the state publisher until SIGINT/SIGTERM (exit 2 on a configuration error)."""
    return node_main(StatePublisherNode, 'state_publisher_node', args)


if __name__ == '__main__':
    sys.exit(main())
