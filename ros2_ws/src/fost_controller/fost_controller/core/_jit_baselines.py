"""The baselines' numba kernels under their historical import path (re-exports only).

The kernels (discrete PID and computed torque, one step on packed arrays) live in
:mod:`.kernels_baselines`; new code imports from there.
"""

from __future__ import annotations

from .kernels_baselines import (
    AW_BACK_CALCULATION,
    AW_CLAMP,
    AW_CONDITIONAL,
    AW_NONE,
    CT_N_OUT,
    CT_OUT_E,
    CT_OUT_ED,
    CT_OUT_INTEGRAL,
    CT_OUT_RDD,
    CT_OUT_U,
    CT_OUT_V,
    CT_WORK_PER_JOINT,
    PID_N_OUT,
    PID_OUT_D,
    PID_OUT_E,
    PID_OUT_INTEGRAL,
    PID_OUT_U,
    PID_OUT_V,
    CtPacked,
    PidPacked,
    ct_reset,
    ct_step,
    pid_reset,
    pid_step,
)

__all__ = [
    'AW_BACK_CALCULATION',
    'AW_CLAMP',
    'AW_CONDITIONAL',
    'AW_NONE',
    'CT_N_OUT',
    'CT_OUT_E',
    'CT_OUT_ED',
    'CT_OUT_INTEGRAL',
    'CT_OUT_RDD',
    'CT_OUT_U',
    'CT_OUT_V',
    'CT_WORK_PER_JOINT',
    'PID_N_OUT',
    'PID_OUT_D',
    'PID_OUT_E',
    'PID_OUT_INTEGRAL',
    'PID_OUT_U',
    'PID_OUT_V',
    'CtPacked',
    'PidPacked',
    'ct_reset',
    'ct_step',
    'pid_reset',
    'pid_step',
]
