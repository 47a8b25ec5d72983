"""Message plumbing shared by the nodes of the arm graph (rclpy-side, no control maths).

* Stamps as integer nanoseconds, so that pairing by stamp is exact.
* The lockstep tag of an effort command (``docs/design.md``): ``std_msgs/Float64MultiArray``
  has no header, so the command names the joint state it answers in
  ``layout.dim[0].label = 'joints@<sec>.<nanosec:09d>'``. Consumers that do not know the
  convention ignore the layout.
* Validation of incoming ``JointState`` and command messages: every rejection is a
  :class:`Rejected` with a human-readable reason and a counter key.
* :class:`Counters`: per-node accepted/rejected counts, a throttled log of the reasons and a
  ``fost_msgs/NodeCounters`` message.
* :class:`StampPairer`: joins two streams (measurement and reference) by identical stamp.
* :class:`Outlet`: a publisher plus in-process sinks (composition, ``graph_container``).
* Node plumbing shared by the graph's nodes: the QoS profiles of ``docs/design.md``
  (:data:`QOS_DATA`, :data:`QOS_CLOCK`, :data:`QOS_LATCHED`), parameter descriptors
  (:func:`descriptor`), :class:`StepSequencer` (stamp -> step ``k`` for streaming stages),
  :class:`CountersPublisher` (``~/counters`` at 1 Hz wall time and on demand), the executor
  choice (:func:`make_executor`: ``FOST_EXECUTOR=events|single``) and :func:`run_nodes`, the
  spin loop every node's ``main`` uses (SIGINT/SIGTERM stop it cleanly; a node may ask to exit
  with a code).
"""

from __future__ import annotations

import functools
import math
import os
import re
import signal
import sys
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, Generic, TypeVar

import numpy as np
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = [
    'CONFIG_ERRORS',
    'EXECUTORS',
    'JointStateCodec',
    'JointStateData',
    'check_values',
    'clock_ns',
    'header_stamp_ns',
    'joint_state_codec',
    'decode_command',
    'decode_joint_state',
    'encode_clock',
    'encode_command_cdr',
    'is_cdr',
    'QOS_CLOCK',
    'QOS_DATA',
    'QOS_DATA_PUB',
    'QOS_LATCHED',
    'Counters',
    'CountersPublisher',
    'ExitRequest',
    'Outlet',
    'Rejected',
    'StampPairer',
    'StepSequencer',
    'command_stamp_ns',
    'descriptor',
    'encode_command',
    'make_executor',
    'ns_to_stamp',
    'run_nodes',
    'stamp_to_ns',
    'step_ns',
    'steady_clock',
    'validate_command',
    'validate_joint_state',
    'wait_acked',
]

_TAG = re.compile(r'^joints@(\d+)\.(\d{9})$')
NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp: Time) -> int:
    """Return a ``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int, out: Time | None = None) -> Time:
    """Return integer nanoseconds as ``builtin_interfaces/Time`` (filled into ``out`` if given)."""
    t = out if out is not None else Time()
    t.sec, t.nanosec = divmod(int(ns), NS_PER_S)
    return t


def step_ns(k: int, h: float) -> int:
    """Stamp of step ``k`` at sample time ``h`` (s), rounded to the nanosecond: t_k = k h."""
    return round(k * h * NS_PER_S)


class Rejected(ValueError):
    """An input was rejected; ``key`` names the counter, ``str(self)`` the reason."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(reason)
        self.key = key


def encode_command(values: Sequence[float] | np.ndarray, stamp_ns: int | None,
                   msg: Float64MultiArray | None = None) -> Float64MultiArray:
    """Fill a ``Float64MultiArray`` effort command, tagged with the answered state's stamp.

    ``stamp_ns=None`` leaves the layout untagged (a plain ros2_control command).
    """
    m = msg if msg is not None else Float64MultiArray()
    data = [float(v) for v in values]
    m.data = data
    if stamp_ns is None:
        m.layout.dim = []
    else:
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        m.layout.dim = [MultiArrayDimension(label=f'joints@{sec}.{nsec:09d}', size=len(data),
                                            stride=len(data))]
    m.layout.data_offset = 0
    return m


def command_stamp_ns(msg: Float64MultiArray) -> int | None:
    """Return the lockstep tag of a command in nanoseconds, or None if it carries none."""
    dims = msg.layout.dim
    if not dims:
        return None
    match = _TAG.match(dims[0].label)
    if match is None:
        return None
    return int(match.group(1)) * NS_PER_S + int(match.group(2))


def validate_command(msg: Float64MultiArray, n: int, *, limit: float = math.inf) -> np.ndarray:
    """Return the command as an (n,) array, or raise :class:`Rejected`.

    Rejects a wrong length, non-finite values and magnitudes above ``limit`` (N·m) — a command
    is never silently truncated, padded or clipped into acceptance here.
    """
    data = msg.data
    if len(data) != n:
        raise Rejected('rejected_length',
                       f'command has {len(data)} values, expected {n} (one per joint)')
    arr = np.asarray(data, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise Rejected('rejected_nonfinite', f'command has non-finite values {arr.tolist()}')
    if np.any(np.abs(arr) > limit):
        raise Rejected('rejected_range',
                       f'command {arr.tolist()} exceeds the accepted magnitude {limit:g}')
    return arr


def validate_joint_state(msg: Any, joints: Sequence[str], *, need_velocity: bool = False,
                         limit: float = 1e6) -> tuple[np.ndarray, np.ndarray | None]:
    """Return (position, velocity) in the order of ``joints``, or raise :class:`Rejected`.

    Names may come in any order (they are mapped); unknown, missing or duplicate names, a
    position/velocity array whose length differs from the names, and non-finite or absurd
    (|x| > ``limit``) values are rejected. ``velocity`` is None when absent and not needed.
    """
    names = msg.name
    pos = msg.position
    vel = msg.velocity
    n = len(joints)
    vel_ok = len(vel) == n or (len(vel) == 0 and not need_velocity)
    if len(names) == n and len(pos) == n and vel_ok and list(names) == list(joints):
        # fast path: names in order; math.isfinite on a handful of floats beats numpy calls
        p = np.array(pos, dtype=np.float64)
        if all(math.isfinite(x) and abs(x) <= limit for x in pos):
            if len(vel) == 0:
                return p, None
            if all(math.isfinite(x) and abs(x) <= limit for x in vel):
                return p, np.array(vel, dtype=np.float64)
            raise Rejected('rejected_nonfinite', f'velocity {list(vel)} is not finite / in range')
        raise Rejected('rejected_nonfinite', f'position {list(pos)} is not finite / in range')
    names = list(names)
    if len(set(names)) != len(names):
        raise Rejected('rejected_names', f'duplicate joint names {names}')
    if len(pos) != len(names):
        raise Rejected('rejected_length',
                       f'{len(pos)} positions for {len(names)} names {names}')
    unknown = [n for n in names if n not in joints]
    if unknown:
        raise Rejected('rejected_names', f'unknown joints {unknown}; expected {list(joints)}')
    missing = [j for j in joints if j not in names]
    if missing:
        raise Rejected('rejected_names', f'missing joints {missing} (got {names})')
    if names == list(joints):
        order = None
    else:
        index = {n: i for i, n in enumerate(names)}
        order = [index[j] for j in joints]
    p = np.asarray(pos, dtype=np.float64)
    if order is not None:
        p = p[order]
    if not np.all(np.isfinite(p)) or np.any(np.abs(p) > limit):
        raise Rejected('rejected_nonfinite', f'position {p.tolist()} is not finite / in range')
    v: np.ndarray | None = None
    if len(vel) or need_velocity:
        if len(vel) != len(names):
            raise Rejected('rejected_length',
                           f'{len(vel)} velocities for {len(names)} names {names}')
        v = np.asarray(vel, dtype=np.float64)
        if order is not None:
            v = v[order]
        if not np.all(np.isfinite(v)) or np.any(np.abs(v) > limit):
            raise Rejected('rejected_nonfinite',
                           f'velocity {v.tolist()} is not finite / in range')
    return p, v


class Counters:
    """Named counters of a node, with a throttled log of rejection reasons.

    Parameters
    ----------
    logger
        The node's logger (``node.get_logger()``).
    names
        Counter names known from the start (published even while zero).
    throttle_s
        At most one warning per counter key per ``throttle_s`` seconds of wall time; the count
        of suppressed messages is included in the next warning.

    """

    def __init__(self, logger: Any, names: Sequence[str] = (), throttle_s: float = 1.0) -> None:
        self._logger = logger
        self._values: dict[str, int] = {n: 0 for n in names}
        self._last_log: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._throttle = float(throttle_s)
        self.last_rejection = ''

    def inc(self, name: str, by: int = 1) -> None:
        """Add ``by`` to counter ``name`` (created at zero if new)."""
        self._values[name] = self._values.get(name, 0) + by

    def get(self, name: str) -> int:
        """Return counter ``name`` (0 if never counted)."""
        return self._values.get(name, 0)

    def reject(self, key: str, reason: str) -> None:
        """Count a rejection under ``key`` and log ``reason`` (throttled per key)."""
        self.inc(key)
        self.last_rejection = f'{key}: {reason}'
        now = time.monotonic()
        last = self._last_log.get(key)
        if last is not None and now - last < self._throttle:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        extra = self._suppressed.pop(key, 0)
        more = f' (+{extra} similar since last report)' if extra else ''
        self._logger.warning(f'rejected input [{key}]: {reason}{more}')
        self._last_log[key] = now

    def as_dict(self) -> dict[str, int]:
        """Return a copy of all counters."""
        return dict(self._values)

    def to_msg(self, node_name: str, stamp: Time | None = None) -> Any:
        """Return a ``fost_msgs/NodeCounters`` message of the current values."""
        from fost_msgs.msg import NodeCounters

        msg = NodeCounters(node=node_name, names=list(self._values),
                           values=[int(v) for v in self._values.values()],
                           last_rejection=self.last_rejection)
        if stamp is not None:
            msg.header.stamp = stamp
        return msg


A = TypeVar('A')
B = TypeVar('B')


class StampPairer(Generic[A, B]):
    """Join two streams by identical stamp (integer ns); bounded, oldest dropped first.

    ``add_a``/``add_b`` return the matched pair ``(a, b)`` as soon as both halves of a stamp
    have arrived, else None. Entries older than a matched stamp are discarded (counted in
    :attr:`dropped`), so a lost message never blocks later ones.
    """

    def __init__(self, capacity: int = 64,
                 on_drop: Callable[[int, str], None] | None = None) -> None:
        if capacity < 1:
            raise ValueError(f'capacity must be >= 1, got {capacity}')
        self._a: OrderedDict[int, A] = OrderedDict()
        self._b: OrderedDict[int, B] = OrderedDict()
        self._cap = capacity
        self._on_drop = on_drop
        self.dropped = 0

    def _prune(self, store: OrderedDict[int, Any], upto: int, which: str) -> None:
        while store:
            ns = next(iter(store))
            if ns >= upto:
                break
            store.popitem(last=False)
            self.dropped += 1
            if self._on_drop is not None:
                self._on_drop(ns, which)

    def _bound(self, store: OrderedDict[int, Any], which: str) -> None:
        while len(store) > self._cap:
            ns, _ = store.popitem(last=False)
            self.dropped += 1
            if self._on_drop is not None:
                self._on_drop(ns, which)

    def add_a(self, ns: int, item: A) -> tuple[A, B] | None:
        """Offer the first stream's item with stamp ``ns``."""
        other = self._b.pop(ns, None)
        if other is None:
            self._a[ns] = item
            self._bound(self._a, 'a')
            return None
        self._prune(self._a, ns, 'a')
        self._prune(self._b, ns, 'b')
        return item, other

    def add_b(self, ns: int, item: B) -> tuple[A, B] | None:
        """Offer the second stream's item with stamp ``ns``."""
        other = self._a.pop(ns, None)
        if other is None:
            self._b[ns] = item
            self._bound(self._b, 'b')
            return None
        self._prune(self._a, ns, 'a')
        self._prune(self._b, ns, 'b')
        return other, item

    def clear(self) -> None:
        """Forget everything waiting."""
        self._a.clear()
        self._b.clear()


class Outlet:
    """A publisher plus in-process sinks: how a node emits a message.

    Standalone, an outlet is just its publisher. In a composed process (``graph_container``)
    with intra-process delivery, the container connects another node's input handler with
    :meth:`connect`; :meth:`publish` then calls it directly (no serialisation, no executor
    round trip) and still publishes on the topic for recorders and other processes. The
    receiving node must then not subscribe to that topic itself (its ``wired_inputs``). While
    sinks are connected, the DDS write is skipped when the topic has no subscriber (nobody could
    observe it; a recorder or another process subscribing makes it happen again).

    A node may also publish serialized bytes (:meth:`publish_cdr`, what the arm_sim nodes do:
    rclpy's message conversion costs several times the DDS write). Sinks connected with
    ``raw=True`` accept CDR bytes *or* message objects and get what was published; the others
    get a message object (built once per publish by the ``build`` callable, or deserialized).

    Convention for in-process delivery: a producer never mutates a message (or a field
    object) it has published; a sink that keeps something past its call copies it unless the
    producer documents fresh objects.
    """

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self._sinks: list[Callable[[Any], None]] = []
        self._raw: list[bool] = []

    @property
    def connected(self) -> bool:
        """True when in-process sinks are connected."""
        return bool(self._sinks)

    @property
    def observed(self) -> bool:
        """True when anything reads what is published: an in-process sink or a subscription."""
        return bool(self._sinks) or self.publisher.get_subscription_count() > 0

    def connect(self, sink: Callable[[Any], None], *, raw: bool = False) -> None:
        """Deliver every published message to ``sink`` in-process as well."""
        self._sinks.append(sink)
        self._raw.append(bool(raw))

    def _to_topic(self, msg: Any) -> None:
        # With in-process sinks the DDS copy only serves other subscribers (a recorder, another
        # process): skip the write (tens of microseconds) while there are none.
        if not self._sinks or self.publisher.get_subscription_count() > 0:
            self.publisher.publish(msg)

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` (a message object or CDR bytes) on the topic, then to the sinks."""
        self._to_topic(msg)
        if self._sinks:
            obj = None
            for sink, raw in zip(self._sinks, self._raw, strict=True):
                if raw or not is_cdr(msg):
                    sink(msg)
                else:
                    if obj is None:
                        from rclpy.serialization import deserialize_message

                        obj = deserialize_message(bytes(msg), self.publisher.msg_type)
                    sink(obj)

    def publish_cdr(self, data: bytes, build: Callable[[], Any] | None = None) -> None:
        """Publish CDR bytes; raw sinks get them, the others ``build()`` (once)."""
        self._to_topic(data)
        if self._sinks:
            obj = None
            for sink, raw in zip(self._sinks, self._raw, strict=True):
                if raw:
                    sink(data)
                else:
                    if obj is None:
                        if build is not None:
                            obj = build()
                        else:
                            from rclpy.serialization import deserialize_message

                            obj = deserialize_message(data, self.publisher.msg_type)
                    sink(obj)


# ---------------------------------------------------------------------------------------------
# Node plumbing: QoS, descriptors, stamp sequencing, counters, executors, the spin loop
# ---------------------------------------------------------------------------------------------

#: The lockstep data path (joint states, reference, commands): reliable, keep last 10, volatile.
#: Lockstep never has more than one message in flight per topic, so nothing is ever dropped.
QOS_DATA = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
#: Publishers of the data path: the same, with a deep writer history. Nodes in the loop never
#: have more than one message in flight, but a passive reader (a recorder, a test's capture) may
#: fall behind a fast lockstep run; a reliable writer re-sends only what its history still
#: holds, so 1000 samples (1 s at 1 kHz) let such a reader catch up without losing any.
QOS_DATA_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: ``/clock``: reliable as well (the reference node is driven by it in lockstep).
QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: ``/plant/status`` and ``~/counters``: latched (transient local, last message kept).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def steady_clock() -> Clock:
    """Return a steady (monotonic wall) clock, for timers that run while sim time stands."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def descriptor(description: str, *, read_only: bool = False,
               fp: tuple[float, float] | None = None, ir: tuple[int, int] | None = None,
               constraints: str = '') -> ParameterDescriptor:
    """Return a ``ParameterDescriptor`` (``fp``: FloatingPointRange, ``ir``: IntegerRange).

    The ranges are what ``ros2 param describe`` shows and what rclpy enforces before the node's
    own on-set validation (which goes through the core's config dataclasses).
    """
    d = ParameterDescriptor(description=description, read_only=read_only,
                            additional_constraints=constraints)
    if fp is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(fp[0]),
                                                     to_value=float(fp[1]), step=0.0)]
    if ir is not None:
        d.integer_range = [IntegerRange(from_value=int(ir[0]), to_value=int(ir[1]), step=1)]
    return d


class StepSequencer:
    """Map the stamps of a stream to steps ``k = t / h`` that must come in order 0, 1, 2, ...

    For the streaming stages (output disturbance, sensor noise), whose value at step ``k``
    depends on the steps before it. :meth:`classify` says what to do with a stamp:

    * ``('new', k, skipped)``: the next step (``skipped`` > 0 when a gap of at most
      ``max_gap`` steps was jumped: the caller advances its generator through them);
    * ``('repeat', k, 0)``: the last step again (the plant's start-up re-publish): re-send;
    * raises :class:`Rejected` for a stamp off the ``h`` grid, going backwards, or jumping
      ahead by more than ``max_gap`` steps.

    The first stamp must be step 0 (or within ``max_gap`` of it).
    """

    def __init__(self, h: float, max_gap: int = 0) -> None:
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h * NS_PER_S >= 1.0):
            raise ValueError(f'h = {h!r} s must be finite and at least 1 ns')
        if isinstance(max_gap, bool) or not isinstance(max_gap, int) or max_gap < 0:
            raise ValueError(f'max_gap = {max_gap!r} must be an integer >= 0')
        self.h = float(h)
        self.max_gap = max_gap
        self.last_k: int | None = None

    def step_of(self, ns: int) -> int:
        """Return ``k`` with ``step_ns(k, h) == ns``, else raise :class:`Rejected`."""
        k = round(ns / (self.h * NS_PER_S))
        if step_ns(k, self.h) != ns:
            raise Rejected('rejected_offgrid',
                           f'stamp {ns} ns is not on the grid k * h, h = {self.h:g} s')
        return k

    def reset(self) -> None:
        """Forget the last step: the next stamp must be step 0 again."""
        self.last_k = None

    def classify(self, ns: int) -> tuple[str, int, int]:
        """Classify stamp ``ns`` (see the class docstring) and advance on ``'new'``."""
        k = self.step_of(ns)
        last = self.last_k
        expected = 0 if last is None else last + 1
        if last is not None and k == last:
            return 'repeat', k, 0
        if k < expected:
            raise Rejected('rejected_out_of_order',
                           f'step {k} (stamp {ns} ns) is older than the last processed step '
                           f'{last}')
        gap = k - expected
        if gap > self.max_gap:
            raise Rejected('rejected_gap',
                           f'step {k} (stamp {ns} ns) jumps {gap} steps ahead of the expected '
                           f'step {expected} (max_gap = {self.max_gap}); the stream lost '
                           'messages or restarted')
        self.last_k = k
        return 'new', k, gap


class CountersPublisher:
    """``~/counters`` (``fost_msgs/NodeCounters``, latched) at a wall-clock period and on demand.

    Parameters
    ----------
    node
        The rclpy node.
    counters
        Its :class:`Counters`.
    period
        Publishing period (s of steady wall time); 0 publishes only on demand.
    extra
        Optional callable returning more ``{name: value}`` pairs (e.g. latency percentiles),
        merged into the message.

    """

    def __init__(self, node: Any, counters: Counters, period: float = 1.0,
                 extra: Callable[[], dict[str, int]] | None = None) -> None:
        from fost_msgs.msg import NodeCounters

        self._node = node
        self._counters = counters
        self._extra = extra
        self._pub = node.create_publisher(NodeCounters, '~/counters', QOS_LATCHED)
        self.timer = (node.create_timer(period, self.publish, clock=steady_clock())
                      if period > 0 else None)
        self.publish()  # latched: also tells a supervisor that the node is up

    def publish_final(self, timeout: float = 0.5) -> None:
        """Publish now and wait (at most ``timeout`` s) until the readers have it (at exit)."""
        self.publish()
        from rclpy.duration import Duration

        try:
            self._pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
        except Exception:  # noqa: BLE001 - context already shut down
            pass

    def publish(self) -> None:
        """Publish the current values now (no-op once the node's context is shut down)."""
        if not self._node.context.ok():
            return
        msg = self._counters.to_msg(self._node.get_fully_qualified_name(),
                                    self._node.get_clock().now().to_msg())
        if self._extra is not None:
            for name, value in self._extra().items():
                msg.names.append(name)
                msg.values.append(max(0, int(value)))
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001 - context torn down between the check and the call
            pass


def wait_acked(outlets: Iterable[Outlet | None], timeout: float = 2.0) -> bool:
    """Wait until every reliable reader acknowledged all data of ``outlets`` (``timeout`` s).

    A node calls it before declaring a run over (or exiting), so that a slow passive reader (a
    recorder) is not left without the tail of the run when the writer goes away.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    ok = True
    for o in outlets:
        if o is None:
            continue
        left = max(0.0, deadline - time.monotonic())
        try:
            ok = o.publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        except Exception:  # noqa: BLE001 - context already shut down
            return False
    return ok


class ExitRequest:
    """A node's exit code for the process (the worst code wins) and its request to stop.

    :meth:`set_code` records the code the process must end with (a FAILED run) without stopping
    it; :meth:`request` also asks the spin loop (:func:`run_nodes`) to stop.
    """

    def __init__(self) -> None:
        self.code: int | None = None
        self.requested = False
        self.reason = ''
        self._listeners: list[Callable[[int], None]] = []

    def set_code(self, code: int, reason: str = '') -> None:
        """Record ``code`` (!= 0: a failure) for the eventual exit; keep running."""
        if self.code is None or code > self.code:
            self.code = int(code)
            self.reason = reason

    def request(self, code: int, reason: str = '') -> None:
        """Ask the spin loop to stop; ``code`` != 0 marks a failure."""
        self.set_code(code, reason)
        self.requested = True
        for cb in list(self._listeners):
            cb(self.code if self.code is not None else code)

    def add_listener(self, cb: Callable[[int], None]) -> None:
        """Call ``cb(code)`` when a stop is requested (immediately if it already was)."""
        self._listeners.append(cb)
        if self.requested and self.code is not None:
            cb(self.code)


def _config_errors() -> tuple[type[BaseException], ...]:
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException
    from rclpy.impl.implementation_singleton import rclpy_implementation

    return (ValueError, ParameterException, InvalidParameterTypeException,
            rclpy_implementation.RCLError)


#: What a bad configuration raises at start-up: a core config's ValueError, rclpy's parameter
#: exceptions (wrong type, out of the descriptor's range) and ``RCLError`` (a params file that
#: is missing or not YAML, raised by ``rclpy.init``). The nodes' ``main`` turns them into one
#: "configuration error" line and exit code 2.
CONFIG_ERRORS = _config_errors()

#: Executors :func:`make_executor` builds.
EXECUTORS = ('events', 'single')


def make_executor(kind: str | None = None, context: Any = None) -> Any:
    """Return an executor: ``'events'`` or ``'single'`` (default: ``$FOST_EXECUTOR``, events).

    ``events`` is ``rclpy.experimental.EventsExecutor`` (C++ event queue): about 10x less
    overhead per callback than the ``SingleThreadedExecutor`` here (``scripts/bench_graph``);
    it does not support guard conditions (the nodes use none) and must be spun with a timeout
    (:func:`run_nodes` does).
    """
    kind = kind or os.environ.get('FOST_EXECUTOR', 'events') or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f'executor = {kind!r} is not one of {EXECUTORS} (FOST_EXECUTOR)')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


class _StopFlag:
    """SIGINT/SIGTERM handler: remember the signal; a second one raises KeyboardInterrupt."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


def run_nodes(nodes: Iterable[Any], *, executor: Any = None, slice_s: float = 0.1,
              handle_signals: bool = True) -> int:
    """Spin ``nodes`` under one executor until SIGINT/SIGTERM or a node's exit request.

    Nodes may carry an ``exit_request`` (:class:`ExitRequest`) and a ``close()`` method (final
    counters, stop threads); ``close()`` is called for each before returning, while the context
    is still valid (call ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)`` so
    that rclpy does not shut the context down on the signal first). The nodes are not destroyed.

    Returns
    -------
    int
        The highest exit code a node recorded or requested (0 for a clean stop by a signal;
        a plant whose run FAILED returns 1 even when the signal came first).

    """
    nodes = list(nodes)
    if not nodes:
        raise ValueError('run_nodes needs at least one node')
    context = nodes[0].context
    ex = executor if executor is not None else make_executor(context=context)
    for n in nodes:
        ex.add_node(n)
    stop = _StopFlag()
    previous: dict[int, Any] = {}
    if handle_signals:
        for s in (signal.SIGINT, signal.SIGTERM):
            previous[s] = signal.signal(s, stop)
    requests = [n.exit_request for n in nodes if isinstance(getattr(n, 'exit_request', None),
                                                              ExitRequest)]
    try:
        while stop.signum is None and context.ok():
            if any(r.requested for r in requests):
                break
            ex.spin_once(timeout_sec=slice_s)
    finally:  # a signal arriving while closing only sets the flag (handlers restored last)
        for n in nodes:
            close = getattr(n, 'close', None)
            if callable(close):
                try:
                    close()
                except Exception as exc:  # noqa: BLE001 - report, keep closing the others
                    print(f'{n.get_name()}: error while closing: {exc!r}', file=sys.stderr)
        for n in nodes:
            try:
                ex.remove_node(n)
            except Exception:  # noqa: BLE001
                pass
        try:
            ex.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001
            pass
        for s, h in previous.items():
            signal.signal(s, h)
    codes = [r.code for r in requests if r.code is not None]
    return max(codes) if codes else 0


# ---------------------------------------------------------------------------------------------
# CDR: raw (serialized) messages on the data path
# ---------------------------------------------------------------------------------------------
#
# rclpy spends ~40 us turning a JointState into CDR and ~70-90 us turning CDR into a message
# object (two cores shared with other work, scripts/bench_graph); publishing bytes costs ~10 us.
# The graph's nodes therefore subscribe with ``raw=True`` and publish bytes, encoded and decoded
# here with ``struct`` for the three types of the data path. Format: XCDR1 little endian as
# Fast DDS writes it (4-byte encapsulation header 00 01 00 00, then fields aligned to their
# size relative to the end of that header; strings are uint32 length incl. NUL + bytes + NUL;
# sequences are uint32 count + elements). Padding is written as zeros and ignored when read.

import struct as _struct  # noqa: E402

_ENCAP_LE = b'\x00\x01\x00\x00'
_U32 = _struct.Struct('<I')
_STAMP = _struct.Struct('<iI')
_CLOCK = _struct.Struct('<4siI')


class _Layout:
    """A fixed CDR layout as one ``struct.Struct``; ``const`` are the non-data field values."""

    def __init__(self) -> None:
        self.fmt = ['<']
        self.offset = 0  # relative to the stream origin (after the encapsulation header)
        self.const: list[Any] = []
        self.const_index: list[int] = []
        self.n_fields = 0
        self.pads: list[tuple[int, int]] = []  # (offset, length) of the alignment padding

    def align(self, n: int) -> None:
        pad = (-self.offset) % n
        if pad:
            self.fmt.append(f'{pad}x')
            self.pads.append((self.offset, pad))
            self.offset += pad

    def field(self, code: str, size: int, const: Any = None, n: int = 1) -> None:
        self.align(size)
        self.fmt.append(f'{n}{code}' if n != 1 else code)
        if const is not None:
            self.const.append(const)
            self.const_index.append(self.n_fields)
        self.n_fields += n if code != 's' else 1
        self.offset += size * n

    def string(self, text: str) -> None:
        raw = text.encode('utf8') + b'\x00'
        self.field('I', 4, len(raw))
        self.fmt.append(f'{len(raw)}s')
        self.const.append(raw)
        self.const_index.append(self.n_fields)
        self.n_fields += 1
        self.offset += len(raw)

    def build(self) -> _struct.Struct:
        return _struct.Struct(''.join(self.fmt))


class JointStateCodec:
    """Encode/decode ``sensor_msgs/JointState`` CDR for fixed names and array lengths.

    The layout (encapsulation, frame id, names, array counts) is serialized once; the bytes
    between the stamp and the arrays become constant fields of one ``struct`` each way.
    :meth:`encode` is a single ``pack`` (about 2.5 us); :meth:`decode` a single ``unpack`` that
    skips the alignment padding and compares the constant fields (about 4 us), falling back to
    parsing any JointState (names, frame id and lengths of its own) when they differ.
    :meth:`read` takes CDR bytes or a message object. All return / take
    :class:`JointStateData`; :func:`joint_state_codec` shares one codec per layout.
    """

    def __init__(self, names: Sequence[str], n_velocity: int | None = None,
                 n_effort: int | None = None, frame_id: str = '') -> None:
        self.names = tuple(str(n) for n in names)
        n = len(self.names)
        self.n = (n, n if n_velocity is None else n_velocity, n if n_effort is None else n_effort)
        lay = _Layout()
        lay.field('i', 4)  # stamp.sec
        lay.field('I', 4)  # stamp.nanosec
        lay.string(frame_id)
        lay.field('I', 4, n)
        for name in self.names:
            lay.string(name)
        arrays: list[tuple[int, int]] = []  # (byte offset in the message, count)
        n_fields_at: list[int] = []
        for count in self.n:
            lay.field('I', 4, count)
            n_fields_at.append(lay.n_fields)
            if count:
                lay.align(8)
                arrays.append((4 + lay.offset, count))
                lay.field('d', 8, None, count)
            else:
                arrays.append((4 + lay.offset, 0))
        self.frame_id = frame_id
        st = lay.build()
        self.size = 4 + st.size
        values: list[Any] = [0] * lay.n_fields
        for i, v in zip(lay.const_index, lay.const, strict=True):
            values[i] = v
        for at, count in zip(n_fields_at, self.n, strict=True):
            values[at:at + count] = [0.0] * count
        template = _ENCAP_LE + st.pack(*values)
        # Classify every byte after the stamp: array j, alignment padding, or constant (frame
        # id, names, counts); then one struct each way over the runs. Decoding skips the padding
        # (other serializers leave whatever was in memory there) and compares the constants.
        kind: list[Any] = ['c'] * self.size
        for o, n_pad in lay.pads:
            kind[4 + o:4 + o + n_pad] = ['p'] * n_pad
        for j, (off, count) in enumerate(arrays):
            kind[off:off + 8 * count] = [j] * (8 * count)
        enc, dec = ['<4siI'], ['<4xiI']
        # constants of the four gaps around the three arrays (encode: padding included as
        # zeros; decode: padding skipped)
        enc_groups: list[list[bytes]] = [[], [], [], []]
        dec_groups: list[list[bytes]] = [[], [], [], []]
        gap = 0
        for k, begin, stop in _runs(kind, 12, self.size):
            if isinstance(k, int):
                enc.append(f'{self.n[k]}d')
                dec.append(f'{self.n[k]}d')
                gap = k + 1
                continue
            enc.append(f'{stop - begin}s')
            enc_groups[gap].append(template[begin:stop])
            if k == 'p':
                dec.append(f'{stop - begin}x')
            else:
                dec.append(f'{stop - begin}s')
                dec_groups[gap].append(template[begin:stop])
        self._enc = _struct.Struct(''.join(enc))
        self._dec = _struct.Struct(''.join(dec))
        self._enc_groups = tuple(tuple(g) for g in enc_groups)
        self._dec_groups = tuple(tuple(g) for g in dec_groups)
        # where each constant group and array sits in the decoded tuple
        idx, at = [], 2
        for j in range(4):
            idx.append((at, at + len(dec_groups[j])))
            at += len(dec_groups[j])
            if j < 3:
                idx.append((at, at + self.n[j]))
                at += self.n[j]
        self._dec_index = tuple(idx)
        if self._enc.size != self.size or self._dec.size != self.size:
            raise AssertionError('JointStateCodec layout mismatch')

    def encode(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float] = (),
               effort: Sequence[float] = ()) -> bytes:
        """CDR bytes of a JointState stamped ``stamp_ns`` with this codec's names."""
        n_p, n_v, n_e = self.n
        if len(position) != n_p or len(velocity) != n_v or len(effort) != n_e:
            raise ValueError(f'{len(position)}/{len(velocity)}/{len(effort)} values for a '
                             f'JointState layout of {n_p}/{n_v}/{n_e}')
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        g0, g1, g2, g3 = self._enc_groups
        try:
            return self._enc.pack(_ENCAP_LE, sec, nsec, *g0, *position, *g1, *velocity, *g2,
                                  *effort, *g3)
        except _struct.error as exc:
            raise ValueError(f'JointState values must be numbers: {exc}') from None

    def decode(self, data: bytes) -> JointStateData:
        """Parse CDR bytes (any JointState); raise :class:`Rejected` if they are malformed."""
        if len(data) >= self.size and data[:4] == _ENCAP_LE:
            v = self._dec.unpack_from(data)
            (a0, b0), (p0, p1), (a1, b1), (v0, v1), (a2, b2), (e0, e1), (a3, b3) = \
                self._dec_index
            g0, g1, g2, g3 = self._dec_groups
            if v[a0:b0] == g0 and v[a1:b1] == g1 and v[a2:b2] == g2 and v[a3:b3] == g3:
                return JointStateData(v[0] * NS_PER_S + v[1], self.names, v[p0:p1], v[v0:v1],
                                      v[e0:e1])
        return decode_joint_state(data)

    def read(self, msg: Any) -> JointStateData:
        """Decode CDR bytes (this layout's fast path) or take a message / JointStateData."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return self.decode(bytes(msg))
        return JointStateData.of(msg)


@functools.lru_cache(maxsize=64)
def joint_state_codec(names: tuple[str, ...], n_velocity: int, n_effort: int) -> JointStateCodec:
    """The shared :class:`JointStateCodec` of a layout (names, velocity and effort lengths)."""
    return JointStateCodec(names, n_velocity, n_effort)


def _runs(kind: list[Any], start: int, stop: int) -> Iterator[tuple[Any, int, int]]:
    """``(kind, begin, end)`` of each run of equal entries of ``kind[start:stop]``."""
    pos = start
    while pos < stop:
        k, begin = kind[pos], pos
        while pos < stop and kind[pos] == k:
            pos += 1
        yield k, begin, pos


class JointStateData:
    """A decoded JointState: ``stamp_ns`` and the tuples of its fields.

    ``name``, ``position``, ``velocity``, ``effort`` are named as in the message, so
    :func:`validate_joint_state` takes it.
    """

    __slots__ = ('effort', 'name', 'position', 'stamp_ns', 'velocity')

    def __init__(self, stamp_ns: int, name: Sequence[str], position: Sequence[float],
                 velocity: Sequence[float], effort: Sequence[float]) -> None:
        self.stamp_ns = int(stamp_ns)
        self.name = tuple(name)
        self.position = tuple(position)
        self.velocity = tuple(velocity)
        self.effort = tuple(effort)

    @classmethod
    def from_msg(cls, msg: Any) -> JointStateData:
        """From a ``sensor_msgs/JointState`` object."""
        return cls(stamp_to_ns(msg.header.stamp), msg.name, msg.position, msg.velocity,
                   msg.effort)

    @classmethod
    def of(cls, msg: Any) -> JointStateData:
        """From CDR bytes or a message object (the input handlers take both)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return decode_joint_state(bytes(msg))
        if isinstance(msg, JointStateData):
            return msg
        return cls.from_msg(msg)

    def to_msg(self) -> Any:
        """Return a new ``sensor_msgs/JointState`` object."""
        from sensor_msgs.msg import JointState

        m = JointState()
        ns_to_stamp(self.stamp_ns, m.header.stamp)
        m.name = list(self.name)
        m.position = list(self.position)
        m.velocity = list(self.velocity)
        m.effort = list(self.effort)
        return m


class _Reader:
    __slots__ = ('data', 'o')

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[:4] != _ENCAP_LE:
            raise Rejected('rejected_encoding',
                           f'not little-endian CDR (header {bytes(data[:4]).hex()})')
        self.data = data
        self.o = 4

    def align(self, n: int) -> None:
        self.o += (-(self.o - 4)) % n

    def u32(self) -> int:
        self.align(4)
        v = _U32.unpack_from(self.data, self.o)[0]
        self.o += 4
        return v

    def string(self) -> str:
        n = self.u32()
        if n < 1 or self.o + n > len(self.data):
            raise Rejected('rejected_encoding', f'bad CDR string length {n}')
        s = self.data[self.o:self.o + n - 1].decode('utf8', 'replace')
        self.o += n
        return s

    def doubles(self) -> tuple[float, ...]:
        n = self.u32()
        if n:
            self.align(8)
        end = self.o + 8 * n
        if end > len(self.data):
            raise Rejected('rejected_encoding', f'CDR sequence of {n} doubles overruns the data')
        v = _struct.unpack_from(f'<{n}d', self.data, self.o)
        self.o = end
        return v


def decode_joint_state(data: bytes) -> JointStateData:
    """Parse the CDR bytes of any ``sensor_msgs/JointState`` (raise :class:`Rejected`)."""
    try:
        r = _Reader(data)
        sec, nsec = _STAMP.unpack_from(data, 4)
        r.o = 12
        r.string()  # frame_id
        names = [r.string() for _ in range(r.u32())]
        return JointStateData(sec * NS_PER_S + nsec, names, r.doubles(), r.doubles(),
                              r.doubles())
    except _struct.error as exc:
        raise Rejected('rejected_encoding', f'truncated JointState CDR: {exc}') from None


def encode_clock(stamp_ns: int) -> bytes:
    """CDR bytes of a ``rosgraph_msgs/Clock`` at ``stamp_ns``."""
    sec, nsec = divmod(int(stamp_ns), NS_PER_S)
    return _CLOCK.pack(_ENCAP_LE, sec, nsec)


def _leading_stamp_ns(data: Any, what: str) -> int:
    """The ``builtin_interfaces/Time`` a CDR message starts with (Clock, a header), in ns."""
    data = bytes(data)
    if len(data) < 12 or data[:4] != _ENCAP_LE:
        raise Rejected('rejected_encoding', f'not a little-endian CDR {what}')
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * NS_PER_S + nsec


def clock_ns(msg: Any) -> int:
    """Stamp (ns) of a ``rosgraph_msgs/Clock`` given as CDR bytes or as a message object."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return _leading_stamp_ns(msg, 'Clock')
    return stamp_to_ns(msg.clock)


def header_stamp_ns(msg: Any) -> int:
    """Header stamp (ns) of a message with a leading ``std_msgs/Header`` (e.g. JointState).

    Takes CDR bytes (only the stamp is read: it is the first field), a message object or a
    :class:`JointStateData`; raises :class:`Rejected` for bytes that are not little-endian CDR.
    """
    if isinstance(msg, (bytes, bytearray, memoryview)):
        return _leading_stamp_ns(msg, 'message with a header')
    if isinstance(msg, JointStateData):
        return msg.stamp_ns
    return stamp_to_ns(msg.header.stamp)


_COMMAND_STRUCTS: dict[tuple[int, int], tuple[_struct.Struct, list[Any]]] = {}


def encode_command_cdr(values: Sequence[float], stamp_ns: int | None) -> bytes:
    """CDR bytes of the effort command :func:`encode_command` builds (same tag convention)."""
    n = len(values)
    if stamp_ns is None:
        key, label = (n, -1), b''
    else:
        sec, nsec = divmod(int(stamp_ns), NS_PER_S)
        label = f'joints@{sec}.{nsec:09d}'.encode() + b'\x00'
        key = (n, len(label))
    entry = _COMMAND_STRUCTS.get(key)
    if entry is None:
        lay = _Layout()
        if stamp_ns is None:
            lay.field('I', 4, 0)  # no dims
        else:
            lay.field('I', 4, 1)
            lay.field('I', 4, len(label))
            lay.fmt.append(f'{len(label)}s')
            lay.n_fields += 1
            lay.offset += len(label)
            lay.field('I', 4, n)  # size
            lay.field('I', 4, n)  # stride
        lay.field('I', 4, 0)  # data_offset
        lay.field('I', 4, n)
        if n:
            lay.field('d', 8, None, n)
        entry = (lay.build(), [])
        _COMMAND_STRUCTS[key] = entry
    st = entry[0]
    if stamp_ns is None:
        return _ENCAP_LE + st.pack(0, 0, n, *[float(v) for v in values])
    return _ENCAP_LE + st.pack(1, len(label), label, n, n, 0, n, *[float(v) for v in values])


def decode_command(msg: Any) -> tuple[tuple[float, ...], int | None]:
    """``(values, tag_ns or None)`` of a command given as CDR bytes or a message object."""
    if not isinstance(msg, (bytes, bytearray, memoryview)):
        return tuple(msg.data), command_stamp_ns(msg)
    data = bytes(msg)
    try:
        r = _Reader(data)
        tag: int | None = None
        ndim = r.u32()
        for i in range(ndim):
            label = r.string()
            r.u32()
            r.u32()
            if i == 0:
                m = _TAG.match(label)
                if m is not None:
                    tag = int(m.group(1)) * NS_PER_S + int(m.group(2))
        r.u32()  # data_offset
        return r.doubles(), tag
    except _struct.error as exc:
        raise Rejected('rejected_encoding', f'truncated Float64MultiArray CDR: {exc}') from None


def check_values(values: Sequence[float], n: int, what: str = 'command') -> tuple[float, ...]:
    """Return ``values`` as a tuple of ``n`` finite floats, else raise :class:`Rejected`.

    The rejection keys are those of :func:`validate_command`.
    """
    if len(values) != n:
        raise Rejected('rejected_length', f'{what} has {len(values)} values, expected {n} '
                       '(one per joint)')
    vals = tuple(float(v) for v in values)
    if not all(map(math.isfinite, vals)):
        raise Rejected('rejected_nonfinite', f'{what} has non-finite values {list(vals)}')
    return vals


def is_cdr(msg: Any) -> bool:
    """Return True for serialized message bytes (a raw subscription's or outlet's)."""
    return isinstance(msg, (bytes, bytearray, memoryview))


def node_main(factory: Callable[[], Any], name: str, args: list[str] | None = None) -> int:
    """Run one node as a process: the body of every node's ``main(args=None)``.

    ``rclpy.init`` (without rclpy's own signal handlers), build the node, spin it with
    :func:`run_nodes` until SIGINT/SIGTERM or the node's exit request, destroy it, shut down.

    Returns
    -------
    int
        0 on a clean stop, the node's requested code (a plant whose run FAILED: 1), or 2 on a
        configuration error (:data:`CONFIG_ERRORS`), reported as one line on stderr.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    node: Any = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = factory()
        code = run_nodes([node])
    except (KeyboardInterrupt, ExternalShutdownException):
        request = getattr(node, 'exit_request', None)
        if isinstance(request, ExitRequest) and request.code is not None:
            code = request.code  # e.g. a FAILED run stays a failure
    except CONFIG_ERRORS as exc:  # bad parameter value/type, unreadable params file
        print(f'{name}: configuration error: {exc}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
