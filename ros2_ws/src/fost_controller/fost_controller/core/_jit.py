"""The fuzzy controllers' numba kernels under their historical import path (re-exports only).

The kernels live in one module per concern: :mod:`.jit` (the ``njit`` shim, stack scratch),
:mod:`.kernel_layout` (packed arrays, ``KIND_*`` / ``FLAG_*`` / ``OUT_*`` / ``STATUS_*``),
:mod:`.kernels_exact` (libm-free ``exp`` / ``pow``), :mod:`.kernels_gl` (GL sums, eq. 20),
:mod:`.kernels_fuzzy` (Mamdani layers) and :mod:`.kernels_controller` (the controller step,
eqs. 20-42). New code imports from those; this module keeps older imports working.
"""

from __future__ import annotations

from .jit import HAVE_NUMBA, njit
from .jit import HOT as _HOT  # noqa: F401 - old private name
from .jit import stack_f64 as _stack_f64  # noqa: F401 - old private name
from .kernel_layout import (
    FLAG_ALPHA_INSIDE,
    FLAG_GL_BLOCKED,
    GL_BLOCK,
    KIND_FOFPID,
    KIND_FOSTFPID,
    KIND_IOSTFPID,
    KIND_MASK,
    N_OUT,
    OUT_ALPHA,
    OUT_DE,
    OUT_DE_SAT,
    OUT_E,
    OUT_E_SAT,
    OUT_INTEGRAL,
    OUT_U,
    OUT_U_FUZZY,
    STATUS_BAD_R,
    STATUS_BAD_Y,
    STATUS_OK,
    WORK_TAIL0,
)
from .kernels_controller import controller_step, controller_step_all, reset_loop, set_loop_gains
from .kernels_exact import exp_fast, pow_pos
from .kernels_fuzzy import fuzzy_pair as _fuzzy_pair  # noqa: F401 - old private name
from .kernels_fuzzy import mamdani_eval, sat
from .kernels_gl import gl_block_refresh, gl_blocked, gl_dot, gl_weights_row

__all__ = [
    'HAVE_NUMBA',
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
    'STATUS_BAD_R',
    'STATUS_BAD_Y',
    'STATUS_OK',
    'controller_step',
    'controller_step_all',
    'exp_fast',
    'gl_blocked',
    'gl_block_refresh',
    'gl_dot',
    'gl_weights_row',
    'mamdani_eval',
    'njit',
    'pow_pos',
    'reset_loop',
    'sat',
    'set_loop_gains',
    'WORK_TAIL0',
]
