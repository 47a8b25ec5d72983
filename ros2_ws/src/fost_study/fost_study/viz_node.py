"""Live view of the arm graph in Foxglove: a WebSocket server (``foxglove-sdk``) fed by ROS.

The node subscribes (``raw=True``, CDR bytes) to the graph's topics and forwards them to a
Foxglove WebSocket server (``foxglove.start_server``, protocol ``foxglove.sdk.v1``) as
``cdr``-encoded channels whose ``ros2msg`` schemas come from the rosbags typestore
(:func:`fost_study.analysis.typestore.project_typestore`): Foxglove decodes them exactly as
it decodes a recorded bag, so the same layout (``config/foxglove_layout.json``) serves both.

The 1 kHz topics are decimated to ``rate_hz`` by polling: their subscriptions (best effort,
keep last 1) belong to a second node that no executor spins, and a timer of the main node
forwards the newest sample of each every ``1 / rate_hz`` s if it is new. ``/tf`` is derived
from every forwarded ``/joint_states`` (:class:`fost_study.derived_tf.DerivedTf`); the latched
topics are sent again whenever a client subscribes to them. Entry points: :class:`VizNode`
(:attr:`VizNode.port`) and ``main``. Parameters, counters and the details:
``docs/foxglove.md``, "A live graph".
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path
from typing import Any

import foxglove
import rclpy
from arm_sim.kinematics import default_urdf_path
from fost_ros.cdr import header_stamp_ns
from fost_ros.graph_node import GraphNode
from fost_ros.params import descriptor
from fost_ros.qos import QOS_LATCHED
from fost_ros.runtime import node_main
from fost_ros.validation import Rejected
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fost_study.analysis.typestore import project_typestore
from fost_study.derived_tf import DerivedTf
from fost_study.recorder_node import KNOWN_TYPES

__all__ = ['DEFAULT_VIZ_TOPICS', 'VizNode', 'main']

#: Topics forwarded by default (``/tf`` is derived from ``/joint_states``).
DEFAULT_VIZ_TOPICS = ['/joint_states', '/reference', '/joint_states/measured',
                      '/fost_controller/commands', '/fost_controller/state', '/plant/status',
                      '/robot_description']
_STAMPED = ('sensor_msgs/msg/JointState', 'fost_msgs/msg/ControllerState')
_TF_TYPE = 'tf2_msgs/msg/TFMessage'
_DESCRIPTION = '/robot_description'
_LATCHED = (_DESCRIPTION, '/plant/status')
#: Polled readers: the newest sample only, no acknowledgements owed to the graph's writers.
POLL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


class _Listener(foxglove.ServerListener):
    """Re-sends the last message of a latched topic to a client subscribing to it."""

    def __init__(self, node: VizNode) -> None:
        self.node = node

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.node.on_client_subscribe(channel.topic)


class VizNode(GraphNode):
    """Forwards decimated graph topics and derived ``/tf`` to a Foxglove WebSocket server."""

    default_name = 'viz'
    counter_names = ('forwarded', 'polls', 'tf_forwarded', 'subscribers')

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
        self._tf = DerivedTf()
        self._description = _string_cdr(urdf)
        self._tf.on_description(self._description)
        #: last message of each latched topic (CDR, log time), sent again on a subscribe
        self._latched: dict[str, tuple[bytes, int]] = {}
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
        # the polled readers: a node of their own that no executor spins
        self._reader = rclpy.create_node(f'{self.get_name()}_reader', context=self.context,
                                         start_parameter_services=False, enable_rosout=False)
        self._polled: dict[str, Any] = {}
        for topic in topics:
            cls = _import_msg_class(KNOWN_TYPES[topic])
            if topic in _LATCHED:
                self.create_subscription(cls, topic,
                                         lambda data, t=topic: self.on_message(t, data),
                                         QOS_LATCHED, raw=True)
            else:
                self._polled[topic] = self._reader.create_subscription(
                    cls, topic, _unused, POLL_QOS, raw=True)
        self.create_timer(1.0 / rate, self.poll)
        self.start_counters()
        self.get_logger().info(f'Foxglove WebSocket server on ws://{host}:{self.port}, '
                               f'{rate:g} Hz: {", ".join(topics)} and /tf')

    @property
    def port(self) -> int:
        """TCP port the WebSocket server listens on."""
        return int(self.server.port)

    def on_client_subscribe(self, topic: str) -> None:
        """Count a client subscription; to a latched topic: send its last message again.

        ``/robot_description`` always has one (the URDF of ``robot_description_file`` until
        the graph's arrives); ``/plant/status`` once the plant has published.
        """
        self._counters.inc('subscribers')
        if topic == _DESCRIPTION:
            self._channels[_DESCRIPTION].log(self._description, log_time=time.time_ns())
        elif topic in self._latched and topic in self._channels:
            data, stamp = self._latched[topic]
            self._channels[topic].log(data, log_time=stamp)

    def poll(self) -> None:
        """Take the newest sample of every polled topic and forward the new ones."""
        self._counters.inc('polls')
        for topic, sub in self._polled.items():
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, True)
            if got is not None:
                self.on_message(topic, got[0])

    def on_message(self, topic: str, data: bytes) -> None:
        """Forward ``data`` (CDR) on its channel (``/joint_states``: with its ``/tf``)."""
        if topic == _DESCRIPTION:
            self._description = bytes(data)
            self._tf.on_description(self._description)
            self._channels[topic].log(self._description, log_time=time.time_ns())
            self._counters.inc('forwarded')
            return
        stamp = self._stamp(topic, data)
        if topic in _LATCHED:
            self._latched[topic] = (bytes(data), stamp)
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

    def destroy_node(self) -> None:
        """Destroy the polled readers' node with this one."""
        reader = getattr(self, '_reader', None)
        if reader is not None:
            reader.destroy_node()
            self._reader = None
        super().destroy_node()


def _unused(_data: bytes) -> None:
    """Do nothing: the polled subscriptions are never spun, so this is never called."""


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
