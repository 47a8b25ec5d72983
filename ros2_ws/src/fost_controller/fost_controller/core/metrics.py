"""Performance indices of a run (Section 6, eqs. 46-47).

Per link ``i`` over samples ``k = 0..n-1`` with sample time ``h`` (s):

* ``IAE_i = h sum_k |r_ik - theta_ik|`` (rad·s), on the *true* joint position (not the noisy
  or disturbed measurement: passing the right signal is the caller's job);
* ``IACCO_i = h sum_k |u_ik - u_i(k-1)|`` (N·m·s), on the *applied* (saturated) torque, with
  ``u_{-1} = u_initial`` (default 0: the torque before the run is zero, so the first sample's
  jump counts);
* ``OBF_i = w1 IAE_i + w2 IACCO_i`` with ``w1 = 0.999``, ``w2 = 0.001`` (eq. 47);
* ``IAE = sum_i IAE_i``, ``IACCO = sum_i IACCO_i``, ``OBF = w1 IAE + w2 IACCO``.

Chatter figures (not in the paper): the torque's total variation
``TV_i = sum_k |u_ik - u_i(k-1)|`` (N·m, same ``u_{-1}`` convention, so ``IACCO_i = h TV_i``),
its ratio ``TV_i / TV_ref,i`` to the total variation of a smooth reference torque (e.g. the
inverse dynamics of the reference trajectory, which a perfect tracker would apply) and the
chatter penalty ``mean_i max(0, ratio_i - 1)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['W1', 'W2', 'Metrics', 'chatter_penalty', 'compute_metrics', 'total_variation',
           'tv_ratio']

#: Default weight of IAE in the OBF (paper).
W1 = 0.999
#: Default weight of IACCO in the OBF (paper).
W2 = 0.001


@dataclass(frozen=True)
class Metrics:
    """Indices of one run (or a batch of runs: leading axes ``...``).

    Attributes
    ----------
    iae, iacco, obf_per_link : ndarray, shape (..., n_links)
        Per-link IAE (rad·s), IACCO (N·m·s) and ``w1 IAE_i + w2 IACCO_i``.
    iae_total, iacco_total, obf : ndarray, shape (...) (0-d for a single run)
        Sums over the links; ``obf = w1 iae_total + w2 iacco_total``.

    """

    iae: NDArray[np.float64]
    iacco: NDArray[np.float64]
    obf_per_link: NDArray[np.float64]
    iae_total: NDArray[np.float64]
    iacco_total: NDArray[np.float64]
    obf: NDArray[np.float64]

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python (JSON-ready) values: lists for arrays, floats for 0-d totals."""
        return {
            name: np.asarray(getattr(self, name)).tolist()
            for name in ('iae', 'iacco', 'obf_per_link', 'iae_total', 'iacco_total', 'obf')
        }


def _weight(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f'{name} must be a finite real number >= 0, got {value!r}')
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f'{name} must be finite and >= 0, got {v!r}')
    return v


def compute_metrics(
    r: ArrayLike,
    theta: ArrayLike,
    u: ArrayLike,
    h: float,
    *,
    w1: float = W1,
    w2: float = W2,
    u_initial: ArrayLike = 0.0,
) -> Metrics:
    """IAE, IACCO and OBF of a run.

    Parameters
    ----------
    r, theta : array_like, shape (..., n, n_links)
        Reference and true joint positions (rad), ``n >= 1`` samples (3 links for the arm).
    u : array_like, shape (..., n, n_links)
        Applied (saturated) torque (N·m).
    h : float
        Sample time (s), finite > 0.
    w1, w2 : float
        OBF weights (finite >= 0); default 0.999 and 0.001 (paper).
    u_initial : float or array_like broadcastable to (..., n_links)
        Torque before the first sample, ``u_{-1}`` (N·m); default 0.

    Returns
    -------
    Metrics

    Raises
    ------
    ValueError
        Mismatched or too-small shapes, non-finite values, ``h <= 0`` or bad weights.

    """
    if (
        isinstance(h, bool)
        or not isinstance(h, Real)
        or not math.isfinite(float(h))
        or float(h) <= 0.0
    ):
        raise ValueError(f'h must be a finite real number > 0 (s), got {h!r}')
    hf = float(h)
    w1f = _weight(w1, 'w1')
    w2f = _weight(w2, 'w2')
    arrays = {}
    for name, value in (('r', r), ('theta', theta), ('u', u)):
        a = np.asarray(value, dtype=np.float64)
        if a.ndim < 2 or a.shape[-2] < 1 or a.shape[-1] < 1:
            raise ValueError(
                f'{name} must have shape (..., n, n_links) with n >= 1, got {a.shape}'
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f'{name} must be finite')
        arrays[name] = a
    shape = arrays['r'].shape
    for name in ('theta', 'u'):
        if arrays[name].shape != shape:
            raise ValueError(
                f'{name} must have the same shape as r {shape}, got {arrays[name].shape}'
            )
    u0 = np.asarray(u_initial, dtype=np.float64)
    if not np.all(np.isfinite(u0)):
        raise ValueError(f'u_initial must be finite, got {u_initial!r}')
    try:
        u0 = np.broadcast_to(u0, shape[:-2] + shape[-1:])
    except ValueError:
        raise ValueError(
            f'u_initial must broadcast to {shape[:-2] + shape[-1:]}, got shape {u0.shape}'
        ) from None
    ua = arrays['u']
    iae = hf * np.sum(np.abs(arrays['r'] - arrays['theta']), axis=-2)
    du = np.diff(ua, axis=-2, prepend=u0[..., None, :])
    iacco = hf * np.sum(np.abs(du), axis=-2)
    obf_per_link = w1f * iae + w2f * iacco
    iae_total = iae.sum(axis=-1)
    iacco_total = iacco.sum(axis=-1)
    obf = w1f * iae_total + w2f * iacco_total
    return Metrics(
        iae=iae,
        iacco=iacco,
        obf_per_link=obf_per_link,
        iae_total=np.asarray(iae_total),
        iacco_total=np.asarray(iacco_total),
        obf=np.asarray(obf),
    )


def total_variation(u: ArrayLike, *, u_initial: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Total variation of a torque per link, ``TV_i = sum_k |u_ik - u_i(k-1)|`` (N·m).

    Parameters
    ----------
    u : array_like, shape (..., n, n_links)
        Torque samples (N·m), finite, ``n >= 1``.
    u_initial : float or array_like broadcastable to (..., n_links)
        ``u_{-1}`` (N·m); default 0, as for IACCO, so that ``IACCO_i = h TV_i``.

    Returns
    -------
    ndarray, shape (..., n_links)

    Raises
    ------
    ValueError
        Too few dimensions or samples, non-finite values or an ``u_initial`` that does not
        broadcast.

    """
    a = np.asarray(u, dtype=np.float64)
    if a.ndim < 2 or a.shape[-2] < 1 or a.shape[-1] < 1:
        raise ValueError(f'u must have shape (..., n, n_links) with n >= 1, got {a.shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError('u must be finite')
    u0 = np.asarray(u_initial, dtype=np.float64)
    if not np.all(np.isfinite(u0)):
        raise ValueError(f'u_initial must be finite, got {u_initial!r}')
    try:
        u0 = np.broadcast_to(u0, a.shape[:-2] + a.shape[-1:])
    except ValueError:
        raise ValueError(
            f'u_initial must broadcast to {a.shape[:-2] + a.shape[-1:]}, got shape {u0.shape}'
        ) from None
    return np.sum(np.abs(np.diff(a, axis=-2, prepend=u0[..., None, :])), axis=-2)


def tv_ratio(tv: ArrayLike, tv_ref: ArrayLike) -> NDArray[np.float64]:
    """Chatter ratio ``TV_i / TV_ref,i`` (dimensionless; 1 = as smooth as the reference).

    Parameters
    ----------
    tv : array_like, shape (..., n_links)
        Total variation of the applied torque (N·m), >= 0 (``inf`` allowed: diverged).
    tv_ref : array_like, broadcastable to ``tv``
        Total variation of the reference torque (N·m), finite > 0.

    Raises
    ------
    ValueError
        Negative or NaN ``tv``, ``tv_ref`` not finite > 0, or shapes that do not broadcast.

    """
    a = np.asarray(tv, dtype=np.float64)
    b = np.asarray(tv_ref, dtype=np.float64)
    if np.any(np.isnan(a)) or np.any(a < 0.0):
        raise ValueError('tv must be >= 0 (N*m)')
    if not (np.all(np.isfinite(b)) and np.all(b > 0.0)):
        raise ValueError(f'tv_ref must be finite > 0 (N*m), got {b.tolist()}')
    try:
        return a / b
    except ValueError:
        raise ValueError(f'tv_ref of shape {b.shape} does not broadcast to {a.shape}') from None


def chatter_penalty(ratio: ArrayLike) -> NDArray[np.float64]:
    """Chatter penalty ``mean_i max(0, ratio_i - 1)`` over the last axis (the links).

    Zero for a torque no rougher than the reference; ``inf`` if any ratio is ``inf``.
    """
    r = np.asarray(ratio, dtype=np.float64)
    if r.ndim < 1 or r.shape[-1] < 1 or np.any(np.isnan(r)):
        raise ValueError(f'ratio must have shape (..., n_links) without NaN, got {r.shape}')
    return np.mean(np.maximum(r - 1.0, 0.0), axis=-1)
