"""Tests of the baselines' step kernels (``core.kernels_baselines``) and their packing.

Oracle: the numpy classes :class:`PidController` and :class:`ComputedTorqueController`, stepped
on the same random input sequences. The PID kernel performs the class's elementwise operations
in the class's order, so it must be bit-identical. The computed-torque kernel computes the
model's mass matrix, bias and ``M a`` as sequential scalar sums where the class uses numpy
matrix products (BLAS summation order) and LAPACK's solve, so it must agree to rounding: with
inputs of O(1) and torques up to O(100) N·m, a few ulp of the largest term, held to
``1e-12`` relative and absolute.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.baselines_packed import pack_computed_torque, pack_pid
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_controller.core.kernels_baselines import (
    CT_OUT_E,
    CT_OUT_RDD,
    CT_OUT_U,
    PID_OUT_D,
    PID_OUT_U,
    ct_reset,
    ct_step,
    pid_reset,
    pid_step,
)
from fost_controller.core.pid import ANTIWINDUP, PidConfig, PidController

N_STEPS = 300
TOL = {'rtol': 1e-12, 'atol': 1e-12}


def _tt(strategy: str) -> float | None:
    return 0.02 if strategy == 'back_calculation' else None


@pytest.mark.parametrize('strategy', ANTIWINDUP)
def test_pid_kernel_bit_identical_to_class(strategy: str) -> None:
    """pid_step equals PidController.step bit for bit (outputs and state), every strategy."""
    cfg = PidConfig(
        kp=[50.0, 80.0, 20.0], ki=[100.0, 0.0, 30.0], kd=[2.0, 1.0, 0.5],
        tf=[0.01, 0.0, 0.002], u_min=[-5.0, -4.0, -200.0], u_max=[5.0, 6.0, 200.0],
        antiwindup=strategy, tt=_tt(strategy), i_min=-2.0, i_max=3.0,
    )
    ctrl = PidController(cfg)
    pk = pack_pid(cfg)
    rng = np.random.default_rng(7)
    for _ in range(N_STEPS):
        r, y = rng.normal(0.0, 0.3, 3), rng.normal(0.0, 0.3, 3)
        u_class = ctrl.step(r, y)
        u_kernel = np.array([pid_step(j, r[j], y[j], pk) for j in range(3)])
        assert u_kernel.tobytes() == u_class.tobytes()
        assert pk.out[PID_OUT_U].tobytes() == u_class.tobytes()
        assert pk.out[PID_OUT_D].tobytes() == ctrl.derivative.tobytes()
        assert pk.integral.tobytes() == ctrl.integral.tobytes()


def test_pid_pack_of_several_configs_and_reset() -> None:
    """Loops of two packed configs follow their own class; pid_reset restarts a loop as new."""
    cfgs = [PidConfig(kp=10.0, ki=5.0, kd=0.3, tf=0.005),
            PidConfig(kp=[1.0, 2.0, 3.0], ki=0.0, kd=0.1, tf=0.0)]
    ctrls = [PidController(c) for c in cfgs]
    pk = pack_pid(cfgs)
    rng = np.random.default_rng(3)
    for k in range(50):
        if k == 25:
            for j in range(3, 6):
                pid_reset(j, pk)
            ctrls[1].reset()
        r, y = rng.normal(size=6), rng.normal(size=6)
        want = np.concatenate([c.step(r[3 * m:3 * m + 3], y[3 * m:3 * m + 3])
                               for m, c in enumerate(ctrls)])
        got = np.array([pid_step(i, r[i], y[i], pk) for i in range(6)])
        assert got.tobytes() == want.tobytes()


def _ct_case(model: ArmModel, strategy: str, rdd_source: str = 'finite_difference',
             p: int = 1) -> tuple[list[ComputedTorqueConfig], list[ComputedTorqueController]]:
    cfgs = [
        ComputedTorqueConfig(
            model=model, kp=[300.0 + 50 * a, 200.0, 100.0], kd=[30.0, 20.0 + a, 10.0],
            ki=[1000.0, 0.0, 300.0 + 10 * a], u_min=-3.0, u_max=3.0, antiwindup=strategy,
            tt=_tt(strategy), i_min=-50.0, i_max=50.0, rdd_source=rdd_source,
        )
        for a in range(p)
    ]
    return cfgs, [ComputedTorqueController(c) for c in cfgs]


def _planar_model_with_inertia() -> ArmModel:
    """Return a chain with rotational inertia, off-axis centres, yaws and a reversed axis."""
    return ArmModel(
        joint_origins=[[0.1, -0.05, 0.2], [0.7, 0.1, -0.3], [0.35, 0.0, 0.1]],
        tip=[0.25, 0.02],
        masses=[1.2, 0.7, 0.3],
        com=[[0.4, 0.05], [0.2, -0.03], [0.1, 0.01]],
        izz=[0.05, 0.02, 0.004],
        axes=[1.0, -1.0, 1.0],
    )


MODELS = {
    'paper': ArmModel.from_lengths,
    'inertia': _planar_model_with_inertia,
}


@pytest.mark.parametrize('model_name', sorted(MODELS))
@pytest.mark.parametrize('strategy', ANTIWINDUP)
def test_ct_kernel_matches_class(model_name: str, strategy: str) -> None:
    """ct_step equals ComputedTorqueController.step(rdd=None) to 1e-12 (torque, integral, rdd)."""
    (cfg,), (ctrl,) = _ct_case(MODELS[model_name](), strategy)
    pk = pack_computed_torque(cfg)
    rng = np.random.default_rng(11)
    for _ in range(N_STEPS):
        r, rd, q, qd = (rng.normal(size=3) for _ in range(4))
        tau = ctrl.step(r, rd, None, q, qd)
        ct_step(0, r, rd, q, qd, pk)
        np.testing.assert_allclose(pk.out[CT_OUT_U, 0], tau, **TOL)
        np.testing.assert_allclose(pk.integral[0], ctrl.integral, **TOL)
        np.testing.assert_allclose(pk.out[CT_OUT_RDD, 0], ctrl.rdd_used, **TOL)
        assert pk.out[CT_OUT_E, 0].tobytes() == ctrl.error.tobytes()


def test_ct_kernel_unsaturated_torque_is_inverse_dynamics() -> None:
    """Without saturation and integral, tau = RNEA(q, qd, rdd + kp e + kd ed) of the model."""
    model = _planar_model_with_inertia()
    cfg = ComputedTorqueConfig(model=model, kp=40.0, kd=7.0, ki=0.0, u_min=-1e9, u_max=1e9,
                               rdd_source='zero')
    pk = pack_computed_torque(cfg)
    rng = np.random.default_rng(5)
    for _ in range(20):
        r, rd, q, qd = (rng.normal(size=3) for _ in range(4))
        ct_step(0, r, rd, q, qd, pk)
        acc = 40.0 * (r - q) + 7.0 * (rd - qd)
        np.testing.assert_allclose(pk.out[CT_OUT_U, 0], model.inverse_dynamics(q, qd, acc),
                                   rtol=1e-12, atol=1e-12)


def test_ct_zero_feedforward_and_first_step() -> None:
    """The feedforward is 0 on step 0 and with rdd_source 'zero', else (rd - rd_prev) / h."""
    for source in ('finite_difference', 'zero'):
        (cfg,), _ = _ct_case(ArmModel.from_lengths(), 'conditional', source)
        pk = pack_computed_torque(cfg)
        q = qd = np.zeros(3)
        rd0, rd1 = np.array([0.1, 0.2, 0.3]), np.array([0.4, 0.1, 0.3])
        ct_step(0, q, rd0, q, qd, pk)
        assert pk.out[CT_OUT_RDD, 0].tolist() == [0.0] * 3
        ct_step(0, q, rd1, q, qd, pk)
        want = [0.0] * 3 if source == 'zero' else ((rd1 - rd0) / cfg.h).tolist()
        assert pk.out[CT_OUT_RDD, 0].tolist() == want


def test_ct_batch_of_arms_and_reset() -> None:
    """Arms of one packed batch (different gains) each follow their own class; reset is new."""
    cfgs, ctrls = _ct_case(ArmModel.from_lengths(), 'conditional', p=3)
    pk = pack_computed_torque(cfgs)
    rng = np.random.default_rng(2)
    for k in range(60):
        if k == 30:
            ct_reset(1, pk)
            ctrls[1].reset()
        for a, ctrl in enumerate(ctrls):
            r, rd, q, qd = (rng.normal(size=3) for _ in range(4))
            tau = ctrl.step(r, rd, None, q, qd)
            ct_step(a, r, rd, q, qd, pk)
            np.testing.assert_allclose(pk.out[CT_OUT_U, a], tau, **TOL)


def test_pack_rejects_mixed_shared_settings() -> None:
    """Packing configs that differ in a shared setting (h, model, strategy) raises ValueError."""
    with pytest.raises(ValueError, match='h'):
        pack_pid([PidConfig(kp=1.0, ki=0.0, kd=0.0), PidConfig(kp=1.0, ki=0.0, kd=0.0, h=2e-3)])
    base = ComputedTorqueConfig()
    with pytest.raises(ValueError, match='model'):
        pack_computed_torque([base, ComputedTorqueConfig(
            model=ArmModel.from_lengths(masses=(0.1, 0.1, 0.125)))])
    with pytest.raises(ValueError, match='antiwindup'):
        pack_computed_torque([base, ComputedTorqueConfig(antiwindup='none')])
    with pytest.raises(ValueError, match='configs'):
        pack_pid([])


def test_pid_kernel_handles_infinite_bounds() -> None:
    """Infinite output bounds (allowed by PidConfig) pass v through unchanged, as the class."""
    cfg = PidConfig(kp=2.0, ki=1.0, kd=0.0, u_min=-math.inf, u_max=math.inf)
    ctrl, pk = PidController(cfg), pack_pid(cfg)
    for k in range(5):
        e = 1e3 * (k + 1)
        want = ctrl.step([e, -e, 0.0], [0.0, 0.0, 0.0])
        got = [pid_step(j, v, 0.0, pk) for j, v in enumerate((e, -e, 0.0))]
        assert got == want.tolist()


_NO_NUMBA = """
import sys
sys.modules['numba'] = None
import numpy as np
from fost_controller.core import jit
from fost_controller.core.kernels_baselines import CT_OUT_U, ct_step, pid_step
from fost_controller.core.baselines_packed import pack_computed_torque, pack_pid
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_controller.core.pid import PidConfig, PidController
assert not jit.HAVE_NUMBA
pc = PidConfig(kp=20.0, ki=10.0, kd=1.0, tf=0.01)
cc = ComputedTorqueConfig()
p, ppk = PidController(pc), pack_pid(pc)
c, cpk = ComputedTorqueController(cc), pack_computed_torque(cc)
rng = np.random.default_rng(1)
for k in range(20):
    r, rd, q, qd = (rng.normal(size=3) for _ in range(4))
    assert [pid_step(j, r[j], q[j], ppk) for j in range(3)] == p.step(r, q).tolist()
    ct_step(0, r, rd, q, qd, cpk)
    assert np.allclose(cpk.out[CT_OUT_U, 0], c.step(r, rd, None, q, qd), rtol=1e-12, atol=1e-12)
print('ok')
"""


def test_baseline_kernels_run_without_numba() -> None:
    """With numba blocked the kernels run as plain Python and still match the classes."""
    pkg_root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(pkg_root),
                                                        os.environ.get('PYTHONPATH', '')]))
    proc = subprocess.run([sys.executable, '-c', _NO_NUMBA], capture_output=True, text=True,
                          env=env, timeout=180, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == 'ok'
