"""Packed layout of the fuzzy controllers' kernels: codes, flags and output rows.

The controller state and parameters are plain arrays, one row per SISO loop ``i`` (``N`` loops:
3 joints for a node, ``P * 3`` flattened for a batch of ``P`` particles). ``T`` is the number of
fuzzy terms (7), ``M`` the number of output-grid points (101), ``L`` the GL memory (100).
The argument order of :func:`~.kernels_controller.controller_step` after ``(i, r, y)`` is
exactly the field order of :class:`Packed` (what :func:`~.controllers.pack` returns) followed
by ``out``, the ``(N_OUT, N)`` output rows ``OUT_*``.

* ``kind``: ``KIND_*`` code in bits 0-1 (``kind & KIND_MASK``) | :data:`FLAG_ALPHA_INSIDE`
  (``u = alpha kupd U + kupi I^lam[alpha U]``; without it eq. 41 as printed) |
  :data:`FLAG_GL_BLOCKED` (both GL sums by ``gl_blocked``, blocks of :data:`GL_BLOCK`);
* ``gains`` ``(N, 6)``: kp, kd, kupd, kupi, mu, lam (effective orders); ``wd``, ``wi``
  ``(N, L)``: GL weights of orders ``+mu`` and ``-lam``; ``hd = h ** -mu``, ``hi = h ** lam``;
* state: ``ebuf``, ``ubuf`` ``(N, L)`` ring buffers of ``e`` and ``U``, ``pos`` the next index,
  ``work`` the scratch of ``mamdani_eval`` (tails from :data:`WORK_TAIL0`); ``fz_*``: the two
  Mamdani layers (universes, MF centres and widths, output grid and MFs, rules, centre).

The GL sum of step ``k`` is ``sum_{j<L} w[j] * buf[(p - j) % L]`` with ``p`` the index just
written. Every field's shape, dtype and meaning: ``docs/design.md``, "The controller core".
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'FLAG_ALPHA_INSIDE',
    'FLAG_GL_BLOCKED',
    'GL_BLOCK',
    'KIND_FOFPID',
    'KIND_FOSTFPID',
    'KIND_IOSTFPID',
    'KIND_MASK',
    'N_OUT',
    'OUT_ALPHA',
    'OUT_DE',
    'OUT_DE_SAT',
    'OUT_E',
    'OUT_E_SAT',
    'OUT_INTEGRAL',
    'OUT_U',
    'OUT_U_FUZZY',
    'Packed',
    'STATUS_BAD_R',
    'STATUS_BAD_Y',
    'STATUS_OK',
    'WORK_TAIL0',
]

# Controller kinds (the ``kind`` argument of the kernels: ``kind & KIND_MASK``).
KIND_FOSTFPID = 0
KIND_FOFPID = 1
KIND_IOSTFPID = 2
#: Bits of ``kind`` that hold the controller kind; the higher bits are option flags.
KIND_MASK = 3
#: Flag of ``kind``: alpha acts inside the integral, ``u = alpha kupd U + kupi I^lam[alpha U]``.
FLAG_ALPHA_INSIDE = 4
#: Flag of ``kind``: both GL sums by the blocked scheme ``gl_blocked`` (long memories).
FLAG_GL_BLOCKED = 8
#: Head length ``B`` (samples) of ``gl_blocked``: the newest ``B`` terms are summed every
#: step, the older ones once per block of ``B`` steps.
GL_BLOCK = 64
#: First column of the GL tails in ``work`` (after the 3 T = 21 columns of mamdani_eval).
WORK_TAIL0 = 21

# Rows of the (8, N) output buffer.
OUT_E = 0  # e = r - y
OUT_DE = 1  # de = D^mu e
OUT_E_SAT = 2  # E = sat(kp e)
OUT_DE_SAT = 3  # DE = sat(kd de)
OUT_U_FUZZY = 4  # U = FLC_I(E, DE)
OUT_ALPHA = 5  # alpha = FLC_II(E, DE) (1 for FOFPID)
OUT_INTEGRAL = 6  # I = I^lam[U] (I^lam[alpha U] with FLAG_ALPHA_INSIDE)
OUT_U = 7  # u = alpha (kupd U + kupi I) (alpha (kupd U) + kupi I with FLAG_ALPHA_INSIDE)
N_OUT = 8

# Return codes of controller_step_all.
STATUS_OK = 0
STATUS_BAD_R = 1
STATUS_BAD_Y = 2


class Packed(NamedTuple):
    """Packed parameters and state of ``N`` loops, in the argument order of the kernels.

    ``controller_step(i, r_i, y_i, *packed, out)`` and
    ``controller_step_all(r, y, *packed, out)``; ``out`` is float64 (8, N), rows
    :data:`.step_result.STEP_FIELDS`. Shapes (T = 7 terms, M = 101 grid points, L = memory):

    * ``kind`` int: 0 FOSTFPID, 1 FOFPID, 2 IOSTFPID, with the option flags of
      :attr:`.controllers.ControllerConfig.kind_code` (``FLAG_ALPHA_INSIDE``);
    * ``gains`` (N, 6): kp, kd, kupd, kupi, mu, lam (effective orders);
    * ``wd``, ``wi`` (N, L): GL weights of order +mu and -lam; ``hd`` = h^-mu, ``hi`` = h^lam
      (N,);
    * state: ``ebuf``, ``ubuf`` (N, L) ring buffers of e and U, ``pos`` (N,) int64 next write
      index; ``work`` (N, 3T) scratch (``(N, 3T + 2 GL_BLOCK)`` for ``gl_scheme =
      'blocked'``: the GL tails of the current block, state);
    * fuzzy tables (row 0 = layer I, row 1 = layer II): ``fz_uin`` (2,) input universe lo, hi;
      ``fz_cin`` (2, T) input centres; ``fz_kin`` (2,) 1/(2 sigma_in^2); ``fz_grd`` (2, M)
      output grid; ``fz_mf`` (2, T, M) output MFs; ``fz_rul`` (2, T, T) int64
      [DE term, E term] -> output term; ``fz_mid`` (2,) output-universe centre.

    Use :func:`~.kernels_controller.set_loop_gains` (needs ``h``) to change one loop's gains
    inside numba and :func:`~.kernels_controller.reset_loop` to clear one loop's history. See
    the module docstring for the full table.

    In a fused ``@njit`` loop, unpack the tuple into locals once, before the time loop
    (``kind, gains, ..., fz_mid = packed``): reading NamedTuple fields at every call measured
    ~25 % slower. Loops ``i`` are independent (each has its own ``work`` row), so threads may
    share the arrays as long as each loop index is stepped by one thread only.
    """

    kind: int
    gains: NDArray[np.float64]
    wd: NDArray[np.float64]
    wi: NDArray[np.float64]
    hd: NDArray[np.float64]
    hi: NDArray[np.float64]
    ebuf: NDArray[np.float64]
    ubuf: NDArray[np.float64]
    pos: NDArray[np.int64]
    work: NDArray[np.float64]
    fz_uin: NDArray[np.float64]
    fz_cin: NDArray[np.float64]
    fz_kin: NDArray[np.float64]
    fz_grd: NDArray[np.float64]
    fz_mf: NDArray[np.float64]
    fz_rul: NDArray[np.int64]
    fz_mid: NDArray[np.float64]
