"""Stamps as integer nanoseconds, and the lockstep tag of an effort command.

``std_msgs/Float64MultiArray`` has no header, so a command names the joint state it answers in
``layout.dim[0].label = 'joints@<sec>.<nanosec:09d>'`` (``docs/design.md``, "Lockstep");
consumers that do not know the convention ignore the layout. Integer nanoseconds make pairing
by stamp exact.

A label that starts with ``joints@`` but is not ``joints@<digits>.<9 digits>`` (``joints@1.5``,
``joints@x``) is a malformed tag: :func:`parse_tag` raises :class:`fost_ros.validation.Rejected`
(key ``rejected_tag``), so the command is rejected, never taken for an untagged one. Any other
label (another layout convention) or no dimension at all means untagged.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from fost_ros.validation import Rejected

TAG_PREFIX = 'joints@'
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


def parse_tag(label: str) -> int | None:
    """Return the stamp (ns) of a ``layout.dim[0].label``, None if it is no lockstep tag.

    Raises
    ------
    fost_ros.validation.Rejected
        ``rejected_tag``: the label starts with ``joints@`` but is malformed.

    """
    if not label.startswith(TAG_PREFIX):
        return None
    match = _TAG.match(label)
    if match is None:
        raise Rejected('rejected_tag', f'malformed lockstep tag {label[:64]!r}: expected '
                       "'joints@<sec>.<nanosec, 9 digits>'")
    return int(match.group(1)) * NS_PER_S + int(match.group(2))


def command_stamp_ns(msg: Float64MultiArray) -> int | None:
    """Return the lockstep tag of a command in nanoseconds, or None if it carries none.

    Raises :class:`fost_ros.validation.Rejected` (``rejected_tag``) for a malformed tag.
    """
    dims = msg.layout.dim
    if not dims:
        return None
    return parse_tag(dims[0].label)
