"""Packed arrays of the baselines for the numba kernels of :mod:`.kernels_baselines`.

:func:`pack_pid` and :func:`pack_computed_torque` turn one or more configurations (one per arm
of a batch) into a fresh :class:`~.kernels_baselines.PidPacked` /
:class:`~.kernels_baselines.CtPacked` state (as after construction or ``reset``), computing every
derived parameter with the expressions the classes use (the PID filter pole
``a = exp(-h / tf)``, the model's rotational inertia matrix), so that the kernels start from
the same bits as :class:`~.pid.PidController` and
:class:`~.computed_torque.ComputedTorqueController`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import cast

import numpy as np

from .computed_torque import ComputedTorqueConfig
from .kernels_baselines import CT_N_OUT, CT_WORK_PER_JOINT, PID_N_OUT, CtPacked, PidPacked
from .pid import ANTIWINDUP, PidConfig

__all__ = ['antiwindup_code', 'pack_computed_torque', 'pack_pid']


def antiwindup_code(strategy: str) -> int:
    """Kernel code (``kernels_baselines.AW_*``) of the anti-windup strategy ``strategy``."""
    if strategy not in ANTIWINDUP:
        raise ValueError(f'antiwindup = {strategy!r} is invalid; valid values: {ANTIWINDUP}')
    return ANTIWINDUP.index(strategy)


def _configs(configs: object, cls: type, what: str) -> list:
    items = [configs] if isinstance(configs, cls) else list(cast('Iterable[object]', configs))
    if not items or not all(isinstance(c, cls) for c in items):
        raise ValueError(f'configs must be a {what} or a non-empty sequence of them')
    return items


def _same(items: list, names: Sequence[str], what: str) -> None:
    for name in names:
        first = getattr(items[0], name)
        for k, c in enumerate(items[1:], 1):
            if getattr(c, name) != first:
                raise ValueError(
                    f'configs[{k}].{name} = {getattr(c, name)!r} differs from configs[0].{name} '
                    f'= {first!r}: a packed {what} batch shares it'
                )


def pack_pid(configs: PidConfig | Sequence[PidConfig]) -> PidPacked:
    """Fresh packed state of the PID loops of ``configs`` (loops of config ``c`` follow c-1's).

    All configs must share ``h`` and ``antiwindup``; every other field may differ per config
    (``N = sum n_joints``). ``tt`` is 1 where unused.
    """
    items = _configs(configs, PidConfig, 'PidConfig')
    _same(items, ('h', 'antiwindup'), 'PID')
    h = items[0].h

    def cat(name: str) -> np.ndarray:
        return np.concatenate([np.array(getattr(c, name)) for c in items])

    # The filter pole exactly as PidController computes it.
    a = np.concatenate([
        np.where(tf > 0.0, np.exp(-c.h / np.where(tf > 0.0, tf, 1.0)), 0.0)
        for c in items
        for tf in (np.array(c.tf),)
    ])
    tt = np.concatenate([np.ones(c.n_joints) if c.tt is None else np.array(c.tt) for c in items])
    n = sum(c.n_joints for c in items)
    return PidPacked(
        antiwindup_code(items[0].antiwindup),
        float(h),
        cat('kp'),
        cat('ki'),
        cat('kd'),
        np.ascontiguousarray(a, dtype=np.float64),
        cat('u_min'),
        cat('u_max'),
        cat('i_min'),
        cat('i_max'),
        tt,
        np.zeros(n),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n, dtype=np.int64),
        np.zeros((PID_N_OUT, n)),
    )


def pack_computed_torque(
    configs: ComputedTorqueConfig | Sequence[ComputedTorqueConfig],
) -> CtPacked:
    """Fresh packed state of one computed-torque controller per config (arm ``a`` = config ``a``).

    The configs may differ in their gains ``kp``, ``kd``, ``ki`` only: the model (compared by
    its arrays), ``h``, ``g``, bounds, anti-windup, ``tt`` and ``rdd_source`` must be equal.
    """
    items = _configs(configs, ComputedTorqueConfig, 'ComputedTorqueConfig')
    _same(items, ('h', 'g', 'u_min', 'u_max', 'i_min', 'i_max', 'antiwindup', 'tt',
                  'rdd_source'), 'computed-torque')
    c0 = items[0]
    m = c0.model
    for k, c in enumerate(items[1:], 1):
        cm = c.model
        if cm is not m and not all(
            np.array_equal(getattr(cm, f), getattr(m, f))
            for f in ('joint_origins', 'tip', 'masses', 'com', 'izz', 'axes')
        ):
            raise ValueError(f'configs[{k}].model differs from configs[0].model')
    n = m.n_joints
    p = len(items)
    origins = np.array(m.joint_origins)
    offsets = np.ascontiguousarray(np.concatenate([origins[1:, :2], np.array(m.tip)[None, :]]))
    # The rotational inertia matrix exactly as ArmModel computes it.
    weight = np.tril(np.ones((n, n))) * np.array(m.axes)
    rot = np.einsum('ij,ik,i->jk', weight, weight, np.array(m.izz))
    tt = np.ones(n) if c0.tt is None else np.array(c0.tt)
    return CtPacked(
        antiwindup_code(c0.antiwindup),
        float(c0.h),
        float(c0.g),
        c0.rdd_source == 'zero',
        np.array([c.kp for c in items], dtype=np.float64).reshape(p, n),
        np.array([c.kd for c in items], dtype=np.float64).reshape(p, n),
        np.array([c.ki for c in items], dtype=np.float64).reshape(p, n),
        np.array(c0.u_min),
        np.array(c0.u_max),
        np.array(c0.i_min),
        np.array(c0.i_max),
        tt,
        np.ascontiguousarray(origins[:, 2]),
        np.array(m.axes),
        np.ascontiguousarray(origins[0, :2]),
        offsets,
        np.array(m.com),
        np.array(m.masses),
        np.ascontiguousarray(rot),
        np.zeros((p, n)),
        np.zeros((p, n)),
        np.zeros(p, dtype=np.int64),
        np.zeros((p, n * (CT_WORK_PER_JOINT + 2 * n))),
        np.zeros((CT_N_OUT, p, n)),
    )
