"""Chatter figures of a run: torque total variation against the reference's inverse dynamics.

A perfect tracker of the reference ``r(t)`` on the nominal arm applies the inverse-dynamics
torque ``tau_ref = M(r) rdd + b(r, rd)`` (:class:`~fost_controller.core.arm_model.ArmModel`,
``from_lengths()``: the paper's lengths and masses). Per link, the chatter ratio is the total
variation of the applied torque over that of ``tau_ref``
(:func:`~fost_controller.core.metrics.total_variation`, both from a zero torque before the run,
as IACCO: ``IACCO_i = h TV_i``). A ratio near 1 is a torque as smooth as the task needs; the
paper-tuned loops reach hundreds (chattering torque).

``rd`` and ``rdd`` are taken from the sampled reference by second-order finite differences
(``rd``: :func:`numpy.gradient`, ``edge_order=2``; ``rdd``: the central stencil
``(r_k+1 - 2 r_k + r_k-1) / h^2`` and the four-point one-sided stencils at the ends), so any
recorded reference works; for the paper's 0.1 Hz sine at ``h = 1 ms`` their relative error is
~``(omega h)^2 / 12`` ~ 3e-8.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.metrics import chatter_penalty, total_variation, tv_ratio
from numpy.typing import ArrayLike, NDArray

__all__ = ['chatter_figures', 'reference_torque', 'reference_tv', 'second_difference']


def reference_torque(r: ArrayLike, h: float, model: ArmModel | None = None) -> NDArray[np.float64]:
    """Inverse-dynamics torque ``tau_ref = M(r) rdd + b(r, rd)`` of a sampled reference (N·m).

    Parameters
    ----------
    r : array_like, shape (n, n_joints)
        Reference joint angles (rad) at ``t_k = k h``, ``n >= 4``.
    h : float
        Sample time (s), > 0.
    model : ArmModel, optional
        Default ``ArmModel.from_lengths()`` (the nominal arm).

    Returns
    -------
    ndarray, shape (n, n_joints)

    """
    ra = np.asarray(r, dtype=np.float64)
    if ra.ndim != 2 or ra.shape[0] < 4:
        raise ValueError(f'r must have shape (n, n_joints) with n >= 4, got {ra.shape}')
    if not h > 0.0:
        raise ValueError(f'h = {h!r} must be > 0 (s)')
    arm = ArmModel.from_lengths() if model is None else model
    rd = np.gradient(ra, h, axis=0, edge_order=2)
    return arm.inverse_dynamics(ra, rd, second_difference(ra, h))


def second_difference(r: NDArray[np.float64], h: float) -> NDArray[np.float64]:
    """Second derivative of samples ``r`` (axis 0, ``n >= 4``) to O(h^2), units of r / s^2.

    Interior: ``(r_k+1 - 2 r_k + r_k-1) / h^2``; ends: ``(2 r_0 - 5 r_1 + 4 r_2 - r_3) / h^2``
    and its mirror image.
    """
    if r.shape[0] < 4:
        raise ValueError(f'need >= 4 samples for the second difference, got {r.shape[0]}')
    out = np.empty_like(r)
    out[1:-1] = (r[2:] - 2.0 * r[1:-1] + r[:-2]) / h**2
    out[0] = (2.0 * r[0] - 5.0 * r[1] + 4.0 * r[2] - r[3]) / h**2
    out[-1] = (2.0 * r[-1] - 5.0 * r[-2] + 4.0 * r[-3] - r[-4]) / h**2
    return out


def reference_tv(r: ArrayLike, h: float, model: ArmModel | None = None) -> NDArray[np.float64]:
    """Total variation per link (N·m) of :func:`reference_torque` (from ``tau_{-1} = 0``)."""
    return total_variation(reference_torque(r, h, model))


def chatter_figures(tau: ArrayLike, r: ArrayLike, h: float, model: ArmModel | None = None,
                    *, tv_ref: ArrayLike | None = None) -> dict[str, Any]:
    """Per-link ``tv`` (N·m), ``tv_ref`` (N·m), ``tv_ratio`` and the ``penalty`` of a run.

    Parameters
    ----------
    tau : array_like, shape (n, n_links)
        Applied torque (N·m).
    r : array_like, shape (n, n_links)
        Reference (rad) of the same run.
    h : float
        Sample time (s).
    model : ArmModel, optional
        Default the nominal arm.
    tv_ref : array_like, optional
        The reference's total variation when already known (then ``r`` is not used).

    Returns
    -------
    dict
        ``{'tv': [..], 'tv_ref': [..], 'tv_ratio': [..], 'penalty': float}`` (JSON-ready);
        ``penalty = mean_i max(0, tv_ratio_i - 1)``.

    """
    tv = total_variation(tau)
    ref = reference_tv(r, h, model) if tv_ref is None else np.asarray(tv_ref, dtype=np.float64)
    ratio = tv_ratio(tv, ref)
    return {'tv': [float(v) for v in tv], 'tv_ref': [float(v) for v in ref],
            'tv_ratio': [float(v) for v in ratio], 'penalty': float(chatter_penalty(ratio))}
