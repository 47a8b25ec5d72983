"""Recorder: write the arm graph's topics to a self-describing, crash-safe rosbag2 (MCAP/SQLite3).

Every subscription is ``raw=True``: the CDR bytes as published go straight into a
:class:`fost_study.bag_writer.DurableWriter` (flushed when the oldest unflushed message is
``flush_period / 2`` old, after ``progress_every`` joint states and at 1 MiB MCAP chunks), with
the message definitions of :func:`fost_study.analysis.typestore.project_typestore`. Bag time is
the receive time on the node's clock; ``/recorder/progress`` reports the stamp of the latest
``/joint_states`` on disk (the lockstep plant's flow control); ``/tf`` is derived here
(:mod:`fost_study.derived_tf`) where no node can publish it. Parameters, message time,
shutdown and crash safety: ``docs/design.md``, "Nodes in detail" (and ``recorder_node --help``).
"""

from __future__ import annotations

import fnmatch
import importlib
import importlib.util
import json
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from fost_ros.cdr import header_stamp_ns
from fost_ros.validation import Rejected
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import get_types_from_msg

from fost_study.analysis.typestore import project_typestore
from fost_study.bag_writer import RECORDER_INFO, DurableWriter
from fost_study.derived_tf import DerivedTf

__all__ = ['DEFAULT_TOPICS', 'KNOWN_TYPES', 'RecorderNode', 'main']

#: Types of the graph's topics (``docs/design.md``), subscribed before they appear.
KNOWN_TYPES: dict[str, str] = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/joint_states/disturbed': 'sensor_msgs/msg/JointState',
    '/joint_states/measured': 'sensor_msgs/msg/JointState',
    '/reference': 'sensor_msgs/msg/JointState',
    '/fost_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/fost_controller/commands/disturbed': 'std_msgs/msg/Float64MultiArray',
    '/fost_controller/state': 'fost_msgs/msg/ControllerState',
    '/plant/status': 'fost_msgs/msg/RunStatus',
    '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
    '/robot_description': 'std_msgs/msg/String',
    '/tf': 'tf2_msgs/msg/TFMessage',
}

#: Every topic of ``docs/design.md``; ``/*/counters`` are the nodes' ``fost_msgs/NodeCounters``.
DEFAULT_TOPICS: list[str] = [*KNOWN_TYPES, '/*/counters']

#: The topic whose written stamps ``progress_topic`` reports (the plant's state, one a step).
PROGRESS_SOURCE = '/joint_states'

#: Topics whose subscription is transient local.
LATCHED_TOPICS = frozenset({'/plant/status', '/robot_description'})

#: Written by the recorder itself when ``tf2_msgs`` is missing (:mod:`fost_study.derived_tf`).
TF_TOPIC = '/tf'

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}

_DRAIN_IDLE_S = 0.2
_DRAIN_MAX_S = 2.0


def _is_pattern(name: str) -> bool:
    return any(c in name for c in '*?[')


def _import_msg_class(msgtype: str) -> Any:
    """``'pkg/msg/Name'`` -> the rclpy message class (ImportError/AttributeError if absent)."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


@dataclass
class _Topic:
    name: str
    msgtype: str
    connection: Any
    subscription: Any
    reliability: ReliabilityPolicy
    written: int = 0


class RecorderError(RuntimeError):
    """A fatal configuration error of the recorder (bad parameter, existing output)."""


class RecorderNode(Node):
    """Record topics of the arm graph into a rosbag2 written by rosbags.

    The writer is opened in the constructor and closed by :meth:`close` (idempotent); the
    owner must call it in a ``finally`` (``main`` does).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self._writer: DurableWriter | None = None
        self._topics: dict[str, _Topic] = {}
        self._skipped: dict[str, str] = {}
        self._write_errors = 0
        self.last_write = time.monotonic()
        self._closed = False

        output = self.declare_parameter('output', '').value
        topics = self.declare_parameter('topics', DEFAULT_TOPICS).value
        storage = self.declare_parameter('storage', 'mcap').value
        compression = self.declare_parameter('compression', 'none').value
        run_config = self.declare_parameter('run_config', '{}').value
        run_config_file = self.declare_parameter('run_config_file', '').value
        depth = self.declare_parameter('qos_depth', 1000).value
        poll = self.declare_parameter('poll_period', 0.5).value
        counters_period = self.declare_parameter('counters_period', 1.0).value
        executor_kind = self.declare_parameter('executor', 'events').value
        progress_topic = self.declare_parameter('progress_topic', '/recorder/progress').value
        progress_every = self.declare_parameter('progress_every', 20).value
        flush_period = self.declare_parameter('flush_period', 0.5).value
        fsync = self.declare_parameter('fsync', False).value

        if not output:
            raise RecorderError('parameter output (bag directory) is required, got ""')
        self.output = Path(output).expanduser().resolve()
        if self.output.exists():
            raise RecorderError(
                f'output {self.output} exists already; refusing to overwrite a bag '
                '(choose a new path or delete it)'
            )
        if storage not in STORAGES:
            raise RecorderError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        if compression not in ('none', 'zstd'):
            raise RecorderError(f'compression must be none or zstd, got {compression!r}')
        if executor_kind not in ('events', 'single'):
            raise RecorderError(f'executor must be events or single, got {executor_kind!r}')
        self.executor_kind = str(executor_kind)
        if not isinstance(depth, int) or depth < 1:
            raise RecorderError(f'qos_depth must be an integer >= 1, got {depth!r}')
        if not isinstance(progress_every, int) or progress_every < 1:
            raise RecorderError(f'progress_every must be an integer >= 1, got {progress_every!r}')
        self._progress_every = int(progress_every)
        self._progress_pub: Any = None
        self._time_cls: Any = None
        self._states_written = 0
        self._last_matched: dict[str, int] = {}
        if not isinstance(fsync, bool):
            raise RecorderError(f'fsync must be a bool, got {fsync!r}')
        for pname, pval in (('poll_period', poll), ('counters_period', counters_period),
                            ('flush_period', flush_period)):
            if not isinstance(pval, (int, float)) or not pval > 0:
                raise RecorderError(f'{pname} must be a number > 0 (s), got {pval!r}')
        source = 'run_config'
        if run_config_file and (run_config or '{}').strip() == '{}':
            try:
                run_config = Path(run_config_file).read_text(encoding='utf8')
            except OSError as exc:
                raise RecorderError(f'run_config_file {run_config_file!r}: {exc}') from None
            source = f'run_config_file {run_config_file}'
        try:
            config = json.loads(run_config or '{}')
        except json.JSONDecodeError as exc:
            raise RecorderError(f'{source} is not valid JSON ({exc}): {run_config!r}') from None
        if not isinstance(config, dict):
            raise RecorderError(f'run_config must be a JSON object, got {run_config!r}')
        self.run_config: dict[str, Any] = config
        self.storage = storage
        self._depth = int(depth)
        self._wanted = [str(t) for t in topics]
        if not self._wanted:
            raise RecorderError('topics must name at least one topic or pattern')

        self.flush_period = float(flush_period)
        self._pending_since: float | None = None  # monotonic time of the oldest unflushed msg
        self._pending_state: bytes | None = None  # latest /joint_states not yet flushed
        self._pending_states = 0
        self._flushes = 0
        self._derived_tf: DerivedTf | None = None  # /tf written here (no tf2_msgs installed)
        self._tf_conn: Any = None
        self._tf_written = 0
        self._typestore = project_typestore()
        self._writer = DurableWriter(self.output, storage_plugin=STORAGES[storage], fsync=fsync)
        if compression == 'zstd':
            self._writer.set_compression(
                CompressionMode.STORAGE if storage == 'mcap' else CompressionMode.MESSAGE,
                CompressionFormat.ZSTD)
        self._writer.open()
        try:
            config_text = json.dumps(config, indent=2, sort_keys=True)
            (self.output / 'run_config.json').write_text(config_text + '\n', encoding='utf8')
            info = {'storage': storage, 'compression': compression,
                    'flush_period': self.flush_period, 'fsync': fsync,
                    'progress_every': self._progress_every}
            (self.output / RECORDER_INFO).write_text(json.dumps(info, indent=2) + '\n',
                                                     encoding='utf8')
            self._writer.set_custom_data('run_config', json.dumps(config, sort_keys=True))
            self._counters_pub = self.create_publisher(
                self._msg_class('fost_msgs/msg/NodeCounters'), '~/counters',
                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
            if progress_topic:
                self._time_cls = self._msg_class('builtin_interfaces/msg/Time')
                self._progress_pub = self.create_publisher(
                    self._time_cls, str(progress_topic),
                    QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            if self._wanted_match(TF_TOPIC) and importlib.util.find_spec('tf2_msgs') is None:
                self._derived_tf = DerivedTf()
                self._tf_conn = self._writer.add_connection(
                    TF_TOPIC, KNOWN_TYPES[TF_TOPIC], typestore=self._typestore)
            for name in self._wanted:
                if not _is_pattern(name) and name in KNOWN_TYPES:
                    self._subscribe(name, KNOWN_TYPES[name])
            self._poll()
        except BaseException:
            self.close()
            raise
        # wall-clock timers: with use_sim_time the node clock stands still until the run starts
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(poll), self._poll, clock=steady)
        self.create_timer(float(counters_period), self.publish_counters, clock=steady)
        self.create_timer(self.flush_period / 4, self._flush_if_due, clock=steady)
        self.publish_counters()
        self.get_logger().info(
            f'recording to {self.output} ({storage}); topics: {", ".join(self._wanted)}'
        )

    # -- subscriptions -------------------------------------------------------------------------
    def _msg_class(self, msgtype: str) -> Any:
        return _import_msg_class(msgtype)

    def _ensure_type(self, msgtype: str) -> None:
        """Register ``msgtype`` from its installed ``.msg`` file if the typestore lacks it."""
        if msgtype in self._typestore.fielddefs:
            return
        from ament_index_python.packages import get_package_share_directory

        pkg, kind, name = msgtype.split('/')
        path = Path(get_package_share_directory(pkg)) / kind / f'{name}.msg'
        self._typestore.register(get_types_from_msg(path.read_text(encoding='utf8'), msgtype))

    def _qos(self, topic: str, reliability: ReliabilityPolicy) -> QoSProfile:
        durability = (DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED_TOPICS
                      else DurabilityPolicy.VOLATILE)
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self._depth,
                          reliability=reliability, durability=durability)

    def _subscribe(self, topic: str, msgtype: str,
                   reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE) -> None:
        if topic in self._topics or topic in self._skipped or (
                topic == TF_TOPIC and self._derived_tf is not None):
            return
        try:
            cls = self._msg_class(msgtype)
            self._ensure_type(msgtype)
        except Exception as exc:  # noqa: BLE001 - any failure means: cannot record this type
            self._skipped[topic] = f'{msgtype}: {exc}'
            self.get_logger().warning(f'not recording {topic}: type {msgtype} unavailable ({exc})')
            return
        assert self._writer is not None
        conn = self._writer.add_connection(topic, msgtype, typestore=self._typestore)
        entry = _Topic(topic, msgtype, conn, None, reliability)
        entry.subscription = self.create_subscription(
            cls, topic, lambda data, e=entry: self._on_message(e, data),
            self._qos(topic, reliability), raw=True)
        self._topics[topic] = entry

    def _wanted_match(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, w) if _is_pattern(w) else topic == w
                   for w in self._wanted)

    def matched(self) -> dict[str, int]:
        """Return the publishers matched (DDS level) with each subscription: what is heard."""
        return {t.name: t.subscription.get_publisher_count() for t in self._topics.values()}

    def _poll(self) -> None:
        """Subscribe to wanted topics that appeared; downgrade to best effort if needed.

        Also publishes ``~/counters`` at once when a subscription's matched publishers changed
        (a supervisor waits for them before it starts a run).
        """
        matched = self.matched()
        if matched != self._last_matched:
            self._last_matched = matched
            self.publish_counters()
        for topic, types in self.get_topic_names_and_types():
            if (topic in self._skipped or not self._wanted_match(topic)
                    or (topic == TF_TOPIC and self._derived_tf is not None)):
                continue
            entry = self._topics.get(topic)
            if entry is None:
                if len(types) > 1:
                    self.get_logger().warning(
                        f'{topic} has several types {types}; using {types[0]}')
                self._subscribe(topic, types[0], self._offered_reliability(topic))
            elif entry.msgtype not in types:
                self.get_logger().warning(
                    f'{topic} is published as {types}, recorded as {entry.msgtype}', once=True)
            elif (entry.reliability == ReliabilityPolicy.RELIABLE
                  and self._offered_reliability(topic) == ReliabilityPolicy.BEST_EFFORT):
                self.get_logger().info(f'{topic}: a publisher is best effort; resubscribing')
                self.destroy_subscription(entry.subscription)
                entry.reliability = ReliabilityPolicy.BEST_EFFORT
                entry.subscription = self.create_subscription(
                    self._msg_class(entry.msgtype), topic,
                    lambda data, e=entry: self._on_message(e, data),
                    self._qos(topic, entry.reliability), raw=True)

    def _offered_reliability(self, topic: str) -> ReliabilityPolicy:
        for info in self.get_publishers_info_by_topic(topic):
            if info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT:
                return ReliabilityPolicy.BEST_EFFORT
        return ReliabilityPolicy.RELIABLE

    # -- writing -------------------------------------------------------------------------------
    def _on_message(self, entry: _Topic, data: bytes) -> None:
        if self._writer is None:
            return
        try:
            t_ns = self.get_clock().now().nanoseconds
            flushed = self._writer.write(entry.connection, t_ns, data)
        except Exception as exc:  # noqa: BLE001 - count, log, keep recording the rest
            self._write_errors += 1
            self.get_logger().error(f'writing {entry.name} failed: {exc}',
                                    throttle_duration_sec=1.0)
            return
        entry.written += 1
        now = self.last_write = time.monotonic()
        if self._pending_since is None:
            self._pending_since = now
        if self._derived_tf is not None:
            self._derive_tf(entry.name, t_ns, data)
        if entry.name == PROGRESS_SOURCE:
            self._states_written += 1
            self._pending_states += 1
            self._pending_state = data
        if flushed:  # an MCAP chunk filled up and went to disk with this message
            self._flushed()
        elif (self._pending_states >= self._progress_every
              or now - self._pending_since >= self.flush_period / 2):
            self.flush()

    def _derive_tf(self, topic: str, t_ns: int, data: bytes) -> None:
        assert self._derived_tf is not None and self._writer is not None
        if topic == '/robot_description':
            self._derived_tf.on_description(data)
        elif topic == PROGRESS_SOURCE:
            tf = self._derived_tf.tf_cdr(data)
            if tf is not None:
                self._writer.write(self._tf_conn, t_ns, tf)
                self._tf_written += 1

    def _flush_if_due(self) -> None:
        if (self._pending_since is not None
                and time.monotonic() - self._pending_since >= self.flush_period / 2):
            self.flush()

    def flush(self) -> None:
        """Put every message written so far on disk, then report progress."""
        if self._writer is None or self._pending_since is None:
            return
        try:
            self._writer.flush()
        except Exception as exc:  # noqa: BLE001 - count, log, keep recording the rest
            self._write_errors += 1
            self.get_logger().error(f'flushing the bag failed: {exc}', throttle_duration_sec=1.0)
            return
        self._flushed()

    def _flushed(self) -> None:
        """Bookkeeping after a flush: progress = the latest /joint_states now on disk."""
        self._flushes += 1
        # a derived /tf written after a chunk closed with its joint state is still pending
        pending = self._writer is not None and self._writer.unflushed() > 0
        self._pending_since = time.monotonic() if pending else None
        state, self._pending_state = self._pending_state, None
        self._pending_states = 0
        if state is not None and self._progress_pub is not None:
            self._report_progress(state)

    def _report_progress(self, data: bytes) -> None:
        """Publish the stamp of a written ``/joint_states`` message (CDR) on progress_topic."""
        try:
            ns = header_stamp_ns(data)
        except Rejected:
            return
        sec, nsec = divmod(ns, 1_000_000_000)
        self._progress_pub.publish(self._time_cls(sec=sec, nanosec=nsec))

    def counts(self) -> dict[str, int]:
        """Messages written per topic (a derived ``/tf`` included)."""
        counts = {t.name: t.written for t in self._topics.values()}
        if self._derived_tf is not None:
            counts[TF_TOPIC] = self._tf_written
        return counts

    def flushed(self) -> int:
        """Messages on disk (as of the last flush), all topics."""
        return 0 if self._writer is None else sum(self._writer.flushed_counts.values())

    def publish_counters(self) -> None:
        """Publish ``~/counters``.

        ``written`` (total handed to the writer), ``flushed`` (on disk), ``flushes``,
        ``written:<topic>``, ``write_errors``, ``skipped_topics`` and ``matched:<topic>``
        (publishers the subscription is matched with).
        """
        if self._closed:
            return
        counts = self.counts()
        matched = self.matched()
        names = ['written', 'flushed', 'flushes', *[f'written:{t}' for t in counts],
                 'write_errors', 'skipped_topics', *[f'matched:{t}' for t in matched]]
        values = [sum(counts.values()), self.flushed(), self._flushes, *counts.values(),
                  self._write_errors, len(self._skipped), *matched.values()]
        msg = self._msg_class('fost_msgs/msg/NodeCounters')(
            node=self.get_fully_qualified_name(), names=names, values=values,
            last_rejection='; '.join(f'{k}: {v}' for k, v in self._skipped.items()))
        msg.header.stamp = self.get_clock().now().to_msg()
        self._counters_pub.publish(msg)

    def close(self) -> None:
        """Close the bag (MCAP summary + ``metadata.yaml``) and log the counts; idempotent."""
        if self._closed:
            return
        self.publish_counters()
        self._closed = True
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.close()
        except Exception:
            writer.abort()
            raise
        counts = self.counts()
        summary = ', '.join(f'{t} {n}' for t, n in sorted(counts.items()))
        self.get_logger().info(
            f'closed {self.output}: {sum(counts.values())} messages ({summary or "none"}); '
            f'write errors {self._write_errors}'
        )


class _StopFlag:
    """Set by SIGINT/SIGTERM; the spin loop checks it (no exception inside a write)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        self.signum = signum


def make_executor(kind: str) -> Any:
    """Return the executor of the recorder.

    ``'events'``: rclpy's C++ ``EventsExecutor`` (several times less overhead per message);
    ``'single'``: the Python ``SingleThreadedExecutor``.
    """
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    return SingleThreadedExecutor()


def spin_until_stopped(node: RecorderNode, executor: Any, stop: _StopFlag) -> None:
    """Spin until ``stop`` is set or the context shuts down, then drain delivered messages."""
    while stop.signum is None and rclpy.ok(context=node.context):
        executor.spin_once(timeout_sec=0.1)
    start = time.monotonic()
    idle_since = time.monotonic()
    while rclpy.ok(context=node.context):
        before = node.last_write
        executor.spin_once(timeout_sec=0.02)
        now = time.monotonic()
        if node.last_write != before:
            idle_since = now
        if now - idle_since > _DRAIN_IDLE_S or now - start > _DRAIN_MAX_S:
            break


def main(args: list[str] | None = None) -> None:
    """Run the recorder until SIGINT/SIGTERM; the bag is closed (complete) in every case."""
    from fost_ros.runtime import help_requested, node_help

    if help_requested(args):  # its parameters, nothing started (no bag opened)
        sys.exit(node_help(RecorderNode, 'recorder_node', args))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopFlag()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node: RecorderNode | None = None
    code = 0
    try:
        try:
            node = RecorderNode()
        except RecorderError as exc:
            print(f'recorder_node: error: {exc}', file=sys.stderr)
            code = 2
        if node is not None:
            executor = make_executor(node.executor_kind)
            executor.add_node(node)
            try:
                spin_until_stopped(node, executor, stop)
            except (KeyboardInterrupt, ExternalShutdownException):
                pass
            finally:
                executor.remove_node(node)
    finally:
        try:
            if node is not None:
                node.close()
                node.destroy_node()
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
            if rclpy.ok():
                rclpy.shutdown()
    if code:
        sys.exit(code)


if __name__ == '__main__':
    main()
