"""Validation of incoming joint states and commands.

Every rejection is a :class:`Rejected` carrying the counter key it is counted under and a
human-readable reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from std_msgs.msg import Float64MultiArray


class Rejected(ValueError):  # noqa: N818 - a verdict, counted by its key
    """An input was rejected; ``key`` names the counter, ``str(self)`` the reason."""

    def __init__(self, key: str, reason: str) -> None:
        super().__init__(reason)
        self.key = key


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
