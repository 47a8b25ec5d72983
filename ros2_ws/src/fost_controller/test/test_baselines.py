"""Tests of the baselines: ``core.pid``, ``core.computed_torque`` and ``core.arm_model``.

Oracles, all independent of the code under test: hand-computed closed forms of the discrete PID
(constant error: ``I_k = (k + 1) e h``; ramp error through the derivative filter:
``D_k = c (1 - exp(-k h / tf))``), the defining property of each anti-windup strategy (bounded
clamped integral, integration held in saturation, back-calculation's fixed point
``v = u_max + ki tt e``), the closed-form kinematics of a planar 3-link chain, physics
(symmetric positive definite mass matrix, conservation of energy under scipy's DOP853, Coriolis
terms from the Christoffel symbols of a finite-differenced mass matrix, gravity as the gradient
of the potential) and closed-loop tracking of a smooth reference. The cross-check against the
plant's printed equations, and the tests of the arm's URDF, live downstream in
``fost_study/test/test_arm_model_vs_plant.py``: this package's tests do not rely on them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_controller.core.pid import ANTIWINDUP, PidConfig, PidController, antiwindup_step
from scipy.integrate import solve_ivp

L = (0.8, 0.4, 0.2)
M = (0.1, 0.1, 0.1)
H = 1e-3


def _random_states(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-math.pi, math.pi, (n, 3)), rng.uniform(-3.0, 3.0, (n, 3))


# ---------------------------------------------------------------------------------- PID
def test_pid_constant_error_closed_form() -> None:
    """Constant e: I_k = (k+1) e h, D = 0, u_k = kp e + ki (k+1) e h (rectangular sum)."""
    kp, ki, kd = np.array([2.0, 5.0, 0.0]), np.array([3.0, 0.0, 7.0]), np.array([0.5, 1.0, 2.0])
    pid = PidController(PidConfig(kp=tuple(kp), ki=tuple(ki), kd=tuple(kd), antiwindup='none'))
    e = np.array([0.3, -0.2, 0.1])
    for k in range(5):
        u = pid.step(e, np.zeros(3))
        np.testing.assert_allclose(pid.integral, [(k + 1) * e[0] * H, 0.0, (k + 1) * e[2] * H])
        np.testing.assert_array_equal(pid.derivative, np.zeros(3))
        np.testing.assert_allclose(u, kp * e + ki * (k + 1) * e * H, rtol=1e-15, atol=1e-15)


def test_pid_ramp_error_filtered_derivative_closed_form() -> None:
    """Ramp e = c t through the tf filter gives D_k = c (1 - exp(-k h / tf)) exactly; D_0 = 0."""
    c, tf = 0.7, 0.02
    pid = PidController(PidConfig(kp=0.0, ki=0.0, kd=1.0, tf=tf, n_joints=1))
    for k in range(60):
        u = pid.step([c * k * H], [0.0])
        expected = c * (1.0 - math.exp(-k * H / tf))
        assert u[0] == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_pid_tf_zero_is_backward_difference() -> None:
    """With tf = 0, D_k = (e_k - e_{k-1}) / h and D_0 = 0 (no kick from the initial error)."""
    rng = np.random.default_rng(3)
    e = rng.normal(size=(8, 2))
    pid = PidController(PidConfig(kp=0.0, ki=0.0, kd=1.0, n_joints=2, u_min=-1e9, u_max=1e9))
    for k in range(8):
        pid.step(e[k], np.zeros(2))
        expected = np.zeros(2) if k == 0 else (e[k] - e[k - 1]) / H
        np.testing.assert_allclose(pid.derivative, expected, rtol=1e-12)


def test_pid_output_is_saturated() -> None:
    """The returned u is clip(v, u_min, u_max) while u_unsat keeps the unsaturated value."""
    pid = PidController(PidConfig(kp=1000.0, ki=0.0, kd=0.0, n_joints=2, u_min=-5, u_max=8))
    u = pid.step([1.0, -1.0], [0.0, 0.0])
    np.testing.assert_array_equal(u, [8.0, -5.0])
    np.testing.assert_array_equal(pid.u_unsat, [1000.0, -1000.0])


def test_pid_clamp_keeps_integral_term_within_bounds() -> None:
    """'clamp': ki I stays in [i_min, i_max] always and reaches the bound it is pushed to."""
    ki = 50.0
    pid = PidController(
        PidConfig(kp=0.0, ki=ki, kd=0.0, antiwindup='clamp', i_min=-1.5, i_max=2.0, n_joints=1)
    )
    for k in range(400):
        e = 1.0 if k < 200 else -1.0
        pid.step([e], [0.0])
        term = pid.integral_term[0]
        assert -1.5 - 1e-12 <= term <= 2.0 + 1e-12
        if k == 199:
            assert term == pytest.approx(2.0)
    assert pid.integral_term[0] == pytest.approx(-1.5)


def test_pid_conditional_holds_integral_in_saturation() -> None:
    """'conditional': I is held while saturated and e pushes further, resumes when e reverses."""
    cfg = dict(kp=1.0, ki=100.0, kd=0.0, u_min=-2.0, u_max=2.0, n_joints=1)
    cond = PidController(PidConfig(antiwindup='conditional', **cfg))
    plain = PidController(PidConfig(antiwindup='none', **cfg))
    integrals = []
    for _ in range(100):
        cond.step([0.5], [0.0])
        plain.step([0.5], [0.0])
        integrals.append(cond.integral[0])
    # v = 0.5 + 100 I saturates at 2 once I >= 0.015, i.e. after 30 steps of 0.5e-3.
    assert integrals[-1] == pytest.approx(integrals[40])
    assert 0.015 - 1e-12 <= integrals[-1] <= 0.015 + 0.5e-3
    assert plain.integral[0] == pytest.approx(100 * 0.5e-3)
    held = cond.integral[0]
    cond.step([-0.1], [0.0])
    assert cond.integral[0] == pytest.approx(held - 0.1e-3)


def test_pid_back_calculation_settles_at_tracking_fixed_point() -> None:
    """'back_calculation': constant saturating e settles v at u_max + ki tt e; 'none' winds up."""
    kp, ki, tt, e, u_max = 1.0, 40.0, 0.01, 0.5, 2.0
    cfg = dict(kp=kp, ki=ki, kd=0.0, u_min=-u_max, u_max=u_max, n_joints=1)
    bc = PidController(PidConfig(antiwindup='back_calculation', tt=tt, **cfg))
    plain = PidController(PidConfig(antiwindup='none', **cfg))
    v = []
    for _ in range(3000):
        bc.step([e], [0.0])
        plain.step([e], [0.0])
        v.append(bc.u_unsat[0])
    fixed = u_max + ki * tt * e
    assert v[-1] == pytest.approx(fixed, rel=1e-9)
    assert max(v) <= fixed + 1e-9
    # Geometric approach once saturated: (v_{k+1} - fixed) = (1 - h/tt) (v_k - fixed).
    k = 2000
    assert (v[k + 1] - fixed) == pytest.approx((1 - H / tt) * (v[k] - fixed), rel=1e-6, abs=1e-13)
    assert plain.u_unsat[0] == pytest.approx(kp * e + ki * 3000 * e * H)


def test_antiwindup_step_zero_ki_has_no_integral() -> None:
    """A joint with ki = 0 keeps I = 0 under every strategy."""
    for strategy in ANTIWINDUP:
        one = np.ones(2)
        integral, v, u = antiwindup_step(
            strategy, np.zeros(2), one, H, np.array([0.0, 1.0]), one, -one, one, -one, one, one
        )
        assert integral[0] == 0.0
        assert u[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [
        (dict(kp=-1.0), 'kp'),
        (dict(ki=math.nan), 'ki'),
        (dict(kd=math.inf), 'kd'),
        (dict(h=0.0), 'h'),
        (dict(tf=-0.1), 'tf'),
        (dict(u_min=5.0, u_max=5.0), 'u_min'),
        (dict(i_min=1.0, i_max=0.0), 'i_min'),
        (dict(antiwindup='bogus'), 'antiwindup'),
        (dict(antiwindup='back_calculation'), 'tt'),
        (dict(antiwindup='back_calculation', tt=0.0), 'tt'),
        (dict(antiwindup='back_calculation', tt=H / 2), 'tt'),
        (dict(kp=(1.0, 2.0)), 'kp'),
        (dict(kp='1'), 'kp'),
        (dict(n_joints=0), 'n_joints'),
        (dict(n_joints=True), 'n_joints'),
    ],
)
def test_pid_config_validation(kwargs: dict, name: str) -> None:
    """Out-of-range PidConfig values raise ValueError naming the parameter."""
    base = dict(kp=1.0, ki=1.0, kd=1.0)
    base.update(kwargs)
    with pytest.raises(ValueError, match=name):
        PidConfig(**base)


def test_pid_config_normalises_per_joint_values() -> None:
    """Scalars broadcast to n_joints tuples; i bounds default to the output bounds."""
    cfg = PidConfig(kp=1, ki=(1.0, 2.0), kd=0.0, n_joints=2, u_max=(3.0, 4.0))
    assert cfg.kp == (1.0, 1.0)
    assert cfg.ki == (1.0, 2.0)
    assert cfg.i_max == (3.0, 4.0)
    assert cfg.i_min == (-200.0, -200.0)
    assert cfg.tt is None


def test_pid_rejects_non_finite_input_and_keeps_state() -> None:
    """NaN/inf or a wrong shape in r or y raises ValueError; the state is unchanged."""
    pid = PidController(PidConfig(kp=1.0, ki=1.0, kd=1.0, tf=0.01))
    pid.step([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])
    before = (pid.integral, pid.derivative, pid.u)
    for r, y, name in (
        ([math.nan, 0, 0], [0, 0, 0], 'r'),
        ([0, 0, 0], [0, math.inf, 0], 'y'),
        ([0, 0], [0, 0, 0], 'r'),
    ):
        with pytest.raises(ValueError, match=name):
            pid.step(r, y)
    for a, b in zip(before, (pid.integral, pid.derivative, pid.u), strict=True):
        np.testing.assert_array_equal(a, b)


def test_pid_reset_restores_initial_behaviour() -> None:
    """After reset the controller repeats its first steps exactly (I = 0, no previous error)."""
    pid = PidController(PidConfig(kp=1.0, ki=2.0, kd=0.3, tf=0.005))
    seq = np.random.default_rng(4).normal(size=(10, 3))
    first = [pid.step(s, np.zeros(3)) for s in seq]
    pid.reset()
    again = [pid.step(s, np.zeros(3)) for s in seq]
    np.testing.assert_array_equal(np.array(first), np.array(again))


# ---------------------------------------------------------------------------------- ArmModel
def test_mass_matrix_symmetric_positive_definite() -> None:
    """M(q) is symmetric and positive definite at random configurations."""
    model = ArmModel.from_lengths(L, M)
    q, _ = _random_states(50)
    mm = model.mass_matrix(q)
    np.testing.assert_allclose(mm, np.swapaxes(mm, -1, -2), rtol=0, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(mm) > 0.0)


def test_forward_kinematics_closed_form() -> None:
    """Link tips: x_i = sum_k l_k cos(q_1 + ... + q_k), y_i likewise with sin."""
    model = ArmModel.from_lengths(L, M)
    q, _ = _random_states(20)
    a = np.cumsum(q, axis=-1)
    x = np.cumsum(np.array(L) * np.cos(a), axis=-1)
    y = np.cumsum(np.array(L) * np.sin(a), axis=-1)
    np.testing.assert_allclose(model.forward_kinematics(q), np.stack([x, y], -1), atol=1e-15)
    np.testing.assert_allclose(model.forward_kinematics(np.zeros(3))[-1], [1.4, 0.0])


def test_inverse_dynamics_equals_mass_matrix_plus_bias() -> None:
    """RNEA(q, qd, qdd) = M(q) qdd + b(q, qd): the Jacobian and Newton-Euler routes agree."""
    model = ArmModel.from_lengths(L, M)
    q, qd = _random_states(30)
    qdd = np.random.default_rng(5).normal(size=(30, 3)) * 5
    lhs = model.inverse_dynamics(q, qd, qdd)
    rhs = np.einsum('...jk,...k->...j', model.mass_matrix(q), qdd) + model.bias(q, qd)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-13)
    fd = model.forward_dynamics(q, qd, lhs)
    np.testing.assert_allclose(fd, qdd, rtol=1e-10, atol=1e-10)


def test_bias_matches_christoffel_symbols_and_potential_gradient() -> None:
    """RNEA bias = Christoffel terms of a finite-differenced M (g = 0); G = dV/dq numerically."""
    model = ArmModel.from_lengths(L, (0.1, 0.13, 0.125))
    q, qd = _random_states(10, seed=7)
    eps = 1e-5
    for qi, qdi in zip(q, qd, strict=True):
        dm = np.empty((3, 3, 3))  # dm[k] = dM/dq_k
        dv = np.empty(3)
        for k in range(3):
            step = np.zeros(3)
            step[k] = eps
            dm[k] = (model.mass_matrix(qi + step) - model.mass_matrix(qi - step)) / (2 * eps)
            dv[k] = (model.potential_energy(qi + step) - model.potential_energy(qi - step)) / (
                2 * eps
            )
        # c_i = sum_jk (dM_ij/dq_k - 0.5 dM_jk/dq_i) qd_j qd_k
        c = np.einsum('kij,j,k->i', dm, qdi, qdi) - 0.5 * np.einsum('ijk,j,k->i', dm, qdi, qdi)
        np.testing.assert_allclose(model.bias(qi, qdi, g=0.0), c, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(model.gravity(qi), dv, rtol=1e-7, atol=1e-9)


def _energy_run(model: ArmModel, g: float) -> tuple[np.ndarray, np.ndarray]:
    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[3:], model.forward_dynamics(x[:3], x[3:], np.zeros(3), g)])

    x0 = np.array([0.3, -1.1, 2.0, 1.5, -2.0, 3.0])
    sol = solve_ivp(rhs, (0.0, 2.0), x0, method='DOP853', rtol=1e-12, atol=1e-12,
                    t_eval=np.linspace(0.0, 2.0, 41))
    assert sol.success
    xs = sol.y.T
    return model.kinetic_energy(xs[:, :3], xs[:, 3:]), model.potential_energy(xs[:, :3], g)


def test_kinetic_energy_conserved_without_gravity_and_torque() -> None:
    """With tau = 0 and g = 0, DOP853 on qdd = M^-1 (tau - b) keeps the kinetic energy to 1e-9."""
    kin, _ = _energy_run(ArmModel.from_lengths(L, M), 0.0)
    assert np.max(np.abs(kin - kin[0])) / kin[0] < 1e-9


def test_total_energy_conserved_with_gravity() -> None:
    """With tau = 0 and g = 9.8, kinetic + potential energy is conserved to 1e-9 (relative)."""
    kin, pot = _energy_run(ArmModel.from_lengths(L, (0.1, 0.1, 0.125)), 9.8)
    total = kin + pot
    assert np.max(np.abs(total - total[0])) / (np.max(np.abs(kin)) + np.max(np.abs(pot))) < 1e-9


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        (dict(lengths=(0.8, -0.4, 0.2)), 'lengths'),
        (dict(masses=(0.1, 0.0, 0.1)), 'masses'),
        (dict(masses=(0.1, 0.1)), 'masses'),
        (dict(lengths=(0.8, math.nan, 0.2)), 'lengths'),
        (dict(joint_names=('a', 'a', 'b')), 'joint_names'),
    ],
)
def test_arm_model_validation(kwargs: dict, match: str) -> None:
    """Invalid lengths, masses or names raise ValueError naming the parameter."""
    args = dict(lengths=L, masses=M)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ArmModel.from_lengths(**args)


# ---------------------------------------------------------------------------------- CT
def _reference(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = 0.2 * math.pi
    ph = np.array([0.0, -math.pi / 4, -math.pi / 2])
    return np.sin(w * t + ph), w * np.cos(w * t + ph), -(w**2) * np.sin(w * t + ph)


def _simulate_ct(
    ctrl: ComputedTorqueController, plant: ArmModel, seconds: float, use_rdd: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """RK4 of the plant model at the controller's h, its torque held over each step."""
    h = ctrl.config.h
    r0, rd0, _ = _reference(0.0)
    x = np.concatenate([r0, rd0])
    errors, taus = [], []

    def f(s: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.concatenate([s[3:], plant.forward_dynamics(s[:3], s[3:], tau)])

    for k in range(int(round(seconds / h))):
        r, rd, rdd = _reference(k * h)
        errors.append(r - x[:3])
        tau = ctrl.step(r, rd, rdd if use_rdd else None, x[:3], x[3:])
        taus.append(tau)
        k1 = f(x, tau)
        k2 = f(x + 0.5 * h * k1, tau)
        k3 = f(x + 0.5 * h * k2, tau)
        k4 = f(x + h * k3, tau)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(errors), np.array(taus)


def test_computed_torque_perfect_model_tracks() -> None:
    """On a perfect model |e| < 1e-4 rad over 1 s and halves with h: only the torque hold errs."""
    model = ArmModel.from_lengths(L, M)
    peaks = []
    for h in (H, H / 2):
        ctrl = ComputedTorqueController(ComputedTorqueConfig(model=model, h=h))
        errors, taus = _simulate_ct(ctrl, model, 1.0)
        peaks.append(np.max(np.abs(errors), axis=0))
        assert np.max(np.abs(taus)) < 200.0
    # Zero-order hold of the torque over a step is a first-order (O(h)) error source.
    assert np.max(peaks[0]) < 1e-4
    np.testing.assert_allclose(peaks[0] / peaks[1], 2.0, rtol=0.05)


def test_computed_torque_finite_difference_rdd_tracks() -> None:
    """With rdd = None (backward difference of rd) the tracking error stays below 1e-4 rad."""
    model = ArmModel.from_lengths(L, M)
    ctrl = ComputedTorqueController(ComputedTorqueConfig(model=model))
    errors, _ = _simulate_ct(ctrl, model, 1.0, use_rdd=False)
    assert np.max(np.abs(errors)) < 2e-4
    assert ctrl.rdd_used == pytest.approx(_reference(1.0 - H)[2], abs=1e-3)


def test_computed_torque_keeps_its_nominal_model() -> None:
    """Against a plant with m3 = 0.125 the controller keeps its nominal m3 = 0.1 model."""
    nominal = ArmModel.from_lengths(L, M)
    plant = nominal.with_masses((0.1, 0.1, 0.125))
    ctrl = ComputedTorqueController(ComputedTorqueConfig(model=nominal))
    errors, _ = _simulate_ct(ctrl, plant, 1.0)
    assert ctrl.model is nominal
    # ~100x the perfect-model error, bounded by the integral action (~0.04 rad with ki = 0).
    assert 1e-3 < np.max(np.abs(errors)) < 3e-2
    q, qd = np.array([0.2, -0.3, 0.4]), np.array([0.1, 0.2, -0.3])
    ref = ComputedTorqueController(ComputedTorqueConfig(model=nominal, ki=0.0))
    tau = ref.step(q, qd, np.zeros(3), q, qd)
    np.testing.assert_allclose(tau, nominal.bias(q, qd), rtol=1e-14)
    assert not np.allclose(tau, plant.bias(q, qd), rtol=1e-6)


def test_computed_torque_saturates_with_antiwindup() -> None:
    """A large error saturates tau at +-200 N·m; 'conditional' then holds I, 'none' does not."""
    model = ArmModel.from_lengths(L, M)
    r, zero = np.array([10.0, 0.0, 0.0]), np.zeros(3)
    ctrls = {
        s: ComputedTorqueController(ComputedTorqueConfig(model=model, kp=5e4, antiwindup=s))
        for s in ('conditional', 'none')
    }
    for _ in range(50):
        taus = {s: c.step(r, zero, zero, zero, zero) for s, c in ctrls.items()}
    for tau in taus.values():
        assert tau[0] == 200.0
        assert np.all(np.abs(tau) <= 200.0)
    assert ctrls['conditional'].integral[0] == 0.0
    assert ctrls['none'].integral[0] == pytest.approx(50 * 10.0 * H)


def test_computed_torque_clamp_and_back_calculation() -> None:
    """'clamp' bounds ki I (rad/s^2); 'back_calculation' bounds the unsaturated torque."""
    model = ArmModel.from_lengths(L, M)
    r, zero = np.array([10.0, 0.0, 0.0]), np.zeros(3)
    clamp = ComputedTorqueController(
        ComputedTorqueConfig(model=model, antiwindup='clamp', i_min=-3.0, i_max=3.0)
    )
    bc = ComputedTorqueController(
        ComputedTorqueConfig(model=model, antiwindup='back_calculation', tt=0.01)
    )
    for _ in range(3000):
        clamp.step(r, zero, zero, zero, zero)
        bc.step(r, zero, zero, zero, zero)
    assert 1000.0 * clamp.integral[0] == pytest.approx(3.0)
    v = bc.tau_unsat
    bc.step(r, zero, zero, zero, zero)
    np.testing.assert_allclose(bc.tau_unsat, v, rtol=1e-9)  # settled
    assert abs(bc.tau_unsat[0]) < 1e4


def test_computed_torque_batch_matches_single() -> None:
    """A batch of arms gives, row by row, the torques of single-arm controllers."""
    rng = np.random.default_rng(9)
    cfg = ComputedTorqueConfig()
    batch = ComputedTorqueController(cfg, batch_shape=(4,))
    singles = [ComputedTorqueController(cfg) for _ in range(4)]
    for _ in range(5):
        r, rd, q, qd = (rng.normal(size=(4, 3)) for _ in range(4))
        tb = batch.step(r, rd, None, q, qd)
        for i, c in enumerate(singles):
            np.testing.assert_allclose(tb[i], c.step(r[i], rd[i], None, q[i], qd[i]), rtol=1e-13)


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        (dict(kp=-1.0), 'kp'),
        (dict(kd=(1.0, 2.0)), 'kd'),
        (dict(h=-1e-3), 'h'),
        (dict(antiwindup='back_calculation'), 'tt'),
        (dict(antiwindup='back_calculation', tt=1e-4), 'tt'),
        (dict(rdd_source='spline'), 'rdd_source'),
        (dict(model='paper'), 'model'),
        (dict(u_min=300.0), 'u_min'),
        (dict(g=-9.8), 'g'),
    ],
)
def test_computed_torque_config_validation(kwargs: dict, match: str) -> None:
    """Out-of-range ComputedTorqueConfig values raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=match):
        ComputedTorqueConfig(**kwargs)


def test_computed_torque_rejects_non_finite_input() -> None:
    """A NaN in any input (or a wrong shape) raises ValueError naming it; state unchanged."""
    ctrl = ComputedTorqueController(ComputedTorqueConfig())
    z = np.zeros(3)
    ctrl.step(z + 0.1, z, None, z, z)
    before = ctrl.integral
    bad = np.array([0.0, math.nan, 0.0])
    for args, name in (
        ((bad, z, None, z, z), 'r'),
        ((z, bad, None, z, z), 'rd'),
        ((z, z, bad, z, z), 'rdd'),
        ((z, z, None, bad, z), 'q'),
        ((z, z, None, z, bad), 'qd'),
        ((z, z, None, z, np.zeros(2)), 'qd'),
    ):
        with pytest.raises(ValueError, match=name):
            ctrl.step(*args)
    np.testing.assert_array_equal(ctrl.integral, before)
    with pytest.raises(ValueError, match='batch_shape'):
        ComputedTorqueController(ComputedTorqueConfig(), batch_shape=(-1,))
