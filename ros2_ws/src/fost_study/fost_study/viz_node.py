"""Live view of the arm graph in Foxglove: a WebSocket server (``foxglove-sdk``) fed by ROS.

The node subscribes (``raw=True``, CDR bytes) to the graph's topics and forwards them to a
Foxglove WebSocket server (``foxglove.start_server``, protocol ``foxglove.sdk.v1``) as
``cdr``-encoded channels whose ``ros2msg`` schemas come from the rosbags typestore
(:func:`fost_study.analysis.typestore.project_typestore`): Foxglove decodes them exactly as
it decodes a recorded bag, so the same layout (``config/foxglove_layout.json``) serves both.

* Decimation to a display rate: per topic at most one message every ``1 / rate_hz`` s of
  wall time is forwarded (the graph runs at 1 kHz; a display needs ~30 Hz); the others are
  counted ``decimated``.
* ``/tf`` (``tf2_msgs/msg/TFMessage``): the link frames of every forwarded ``/joint_states``,
  from the latest ``/robot_description`` (before one arrives: ``robot_description_file``,
  default the URDF installed with arm_sim), by :class:`fost_study.derived_tf.DerivedTf`;
  the graph's own ``/tf`` is not needed (``tf2_msgs`` has no ``ros-jazzy-*`` wheel).
* ``/robot_description`` is sent again to every client that subscribes to it (it is latched
  in ROS, not in the WebSocket protocol).

Parameters: ``host`` (default ``127.0.0.1``), ``port`` (default 8765; 0 = any free port, see
:attr:`VizNode.port`), ``rate_hz`` (> 0, default 30), ``topics`` (names of
:data:`fost_study.recorder_node.KNOWN_TYPES`), ``robot_description_file``; all read-only.
Counters: ``forwarded``, ``decimated``, ``tf_forwarded``, ``subscribers``.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path
from typing import Any

import foxglove
from arm_sim.kinematics import default_urdf_path
from fost_ros.cdr import header_stamp_ns
from fost_ros.graph_node import GraphNode
from fost_ros.params import descriptor
from fost_ros.qos import QOS_LATCHED
from fost_ros.runtime import node_main
from fost_ros.validation import Rejected
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fost_study.analysis.typestore import project_typestore
from fost_study.derived_tf import DerivedTf
from fost_study.recorder_node import KNOWN_TYPES

__all__ = ['DEFAULT_VIZ_TOPICS', 'VizNode', 'main']

#: Topics forwarded by default (``/tf`` is derived from ``/joint_states``).
DEFAULT_VIZ_TOPICS = ['/joint_states', '/reference', '/joint_states/measured',
                      '/fost_controller/commands', '/plant/status', '/robot_description']
_STAMPED = ('sensor_msgs/msg/JointState', 'fost_msgs/msg/ControllerState')
_TF_TYPE = 'tf2_msgs/msg/TFMessage'
_DESCRIPTION = '/robot_description'


class _Listener(foxglove.ServerListener):
    """Re-sends the robot description to a client subscribing to it."""

    def __init__(self, node: VizNode) -> None:
        self.node = node

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.node.on_client_subscribe(channel.topic)


class VizNode(GraphNode):
    """Forwards decimated graph topics and derived ``/tf`` to a Foxglove WebSocket server."""

    default_name = 'viz'
    counter_names = ('forwarded', 'decimated', 'tf_forwarded', 'subscribers')

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(**node_kwargs)
        host = self.declare_parameter('host', '127.0.0.1', descriptor(
            'Address the WebSocket server binds to.', read_only=True)).value
        port = self.declare_parameter('port', 8765, descriptor(
            'TCP port of the WebSocket server (0: any free port).', read_only=True,
            ir=(0, 65535))).value
        rate = self.declare_parameter('rate_hz', 30.0, descriptor(
            'Display rate (Hz): per topic at most one message every 1/rate_hz s is forwarded.',
            read_only=True, fp=(1e-3, 1e4))).value
        topics = list(self.declare_parameter('topics', DEFAULT_VIZ_TOPICS, descriptor(
            'Topics forwarded (known graph topics).', read_only=True)).value)
        urdf_file = self.declare_parameter('robot_description_file', default_urdf_path(),
                                           descriptor('URDF used for /tf until a '
                                                      '/robot_description arrives.',
                                                      read_only=True)).value
        unknown = [t for t in topics if t not in KNOWN_TYPES or t == '/tf']
        try:
            if unknown:
                raise ValueError(f'topics {unknown} are not forwardable; valid: '
                                 f'{sorted(set(KNOWN_TYPES) - {"/tf"})}')
            if not isinstance(rate, float) or not rate > 0:
                raise ValueError(f'rate_hz = {rate!r} is out of range; valid range: > 0 (Hz)')
            try:
                urdf = Path(urdf_file).read_text(encoding='utf8')
            except OSError as exc:
                raise ValueError(f'robot_description_file = {urdf_file!r}: {exc}') from None
        except ValueError:
            self.destroy_node()
            raise
        self._period_ns = int(1e9 / rate)
        self._last: dict[str, int] = {}
        self._tf = DerivedTf()
        self._description = _string_cdr(urdf)
        self._tf.on_description(self._description)
        self._fox = foxglove.Context()
        store = project_typestore()
        self._channels: dict[str, Any] = {}
        for topic in [*topics, '/tf']:
            msgtype = _TF_TYPE if topic == '/tf' else KNOWN_TYPES[topic]
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            self._channels[topic] = foxglove.Channel(
                topic, message_encoding='cdr', context=self._fox,
                schema=foxglove.Schema(name=msgtype, encoding='ros2msg', data=msgdef.encode()))
        self.server = foxglove.start_server(
            name='fost arm graph', host=str(host), port=int(port), context=self._fox,
            server_listener=_Listener(self))
        for topic in topics:
            qos = (QOS_LATCHED if topic in (_DESCRIPTION, '/plant/status')
                   else QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
            self.create_subscription(_import_msg_class(KNOWN_TYPES[topic]), topic,
                                     lambda data, t=topic: self.on_message(t, data), qos,
                                     raw=True)
        self.start_counters()
        self.get_logger().info(f'Foxglove WebSocket server on ws://{host}:{self.port}, '
                               f'{rate:g} Hz: {", ".join(topics)} and /tf')

    @property
    def port(self) -> int:
        """TCP port the WebSocket server listens on."""
        return int(self.server.port)

    def on_client_subscribe(self, topic: str) -> None:
        """Count a client subscription; to ``/robot_description``: send the URDF again."""
        self._counters.inc('subscribers')
        if topic == _DESCRIPTION:
            self._channels[_DESCRIPTION].log(self._description, log_time=time.time_ns())

    def on_message(self, topic: str, data: bytes) -> None:
        """Forward ``data`` (CDR) unless its topic was forwarded less than 1/rate_hz ago."""
        if topic == _DESCRIPTION:
            self._description = bytes(data)
            self._tf.on_description(self._description)
            self._channels[topic].log(self._description, log_time=time.time_ns())
            self._counters.inc('forwarded')
            return
        now = time.monotonic_ns()
        if now - self._last.get(topic, -self._period_ns) < self._period_ns:
            self._counters.inc('decimated')
            return
        self._last[topic] = now
        stamp = self._stamp(topic, data)
        self._channels[topic].log(bytes(data), log_time=stamp)
        self._counters.inc('forwarded')
        if topic == '/joint_states':
            tf = self._tf.tf_cdr(bytes(data))
            if tf is not None:
                self._channels['/tf'].log(tf, log_time=stamp)
                self._counters.inc('tf_forwarded')

    def _stamp(self, topic: str, data: bytes) -> int:
        if KNOWN_TYPES[topic] in _STAMPED:
            try:
                return header_stamp_ns(bytes(data))
            except Rejected:
                pass
        return self.get_clock().now().nanoseconds

    def close(self) -> None:
        """Stop the WebSocket server, then publish the final counters."""
        self.server.stop()
        super().close()


def _import_msg_class(msgtype: str) -> Any:
    """``'pkg/msg/Name'`` -> the rclpy message class."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _string_cdr(text: str) -> bytes:
    """CDR of a ``std_msgs/String`` (little endian)."""
    data = text.encode('utf8') + b'\0'
    return b'\x00\x01\x00\x00' + len(data).to_bytes(4, 'little') + data


def main(args: list[str] | None = None) -> int:
    """Run the viz node until SIGINT/SIGTERM (exit 2 on a configuration error)."""
    return node_main(VizNode, 'viz_node', args)


if __name__ == '__main__':
    sys.exit(main())
