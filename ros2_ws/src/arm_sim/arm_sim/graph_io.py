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
"""

from __future__ import annotations

import math
import re
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = [
    'Counters',
    'Outlet',
    'Rejected',
    'StampPairer',
    'command_stamp_ns',
    'encode_command',
    'ns_to_stamp',
    'stamp_to_ns',
    'validate_command',
    'validate_joint_state',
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
    receiving node must then not subscribe to that topic itself (its ``wired_inputs``).

    Publishers may refill one preallocated message every cycle: a sink must copy what it keeps
    before returning and must not modify the message. A sink must also never publish back into
    the emitting node synchronously in a way that loops (the plant records a command and steps
    from its own loop, never from inside the callback chain).
    """

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self._sinks: list[Callable[[Any], None]] = []

    def connect(self, sink: Callable[[Any], None]) -> None:
        """Deliver every published message to ``sink`` in-process as well."""
        self._sinks.append(sink)

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` on the topic, then hand it to the in-process sinks."""
        self.publisher.publish(msg)
        for sink in self._sinks:
            sink(msg)
