"""Tests of the plant core.

Printed eqs. 1-19 vs. an independent Lagrangian derivation, energy conservation, RK4
convergence order, numba kernels vs. the numpy reference, and Plant behaviour.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from arm_sim import _jit
from arm_sim.dynamics import (
    ArmParams,
    Plant,
    PlantConfig,
    PlantDivergedError,
    centrifugal,
    coriolis,
    forward_dynamics,
    forward_kinematics,
    gravity,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    rk4_step_numpy,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

NOMINAL = ArmParams()


# ---------------------------------------------------------------------------------------------
# Independent derivation (sympy Lagrangian)
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope='module')
def lagrangian_terms():
    """Lambdified M(q), C(q, qd) qd and G(q) from a sympy Lagrangian of the point-mass arm."""
    q = sp.symbols('q1:4')
    w = sp.symbols('w1:4')
    m1, m2, m3, l1, l2, l3, g = sp.symbols('m1 m2 m3 l1 l2 l3 g')
    # Absolute link angles from the horizontal; point masses at the tips; gravity along -y.
    a = [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
    ad = [w[0], w[0] + w[1], w[0] + w[1] + w[2]]
    lengths = [l1, l2, l3]
    masses = [m1, m2, m3]
    x = y = vx = vy = sp.Integer(0)
    kin = pot = sp.Integer(0)
    for mi, li, ai, adi in zip(masses, lengths, a, ad, strict=True):
        x, y = x + li * sp.cos(ai), y + li * sp.sin(ai)
        vx, vy = vx - li * sp.sin(ai) * adi, vy + li * sp.cos(ai) * adi
        kin += mi * (vx**2 + vy**2) / 2
        pot += mi * g * y
    dT_dw = [sp.diff(kin, wi) for wi in w]
    mass = sp.Matrix(3, 3, lambda i, j: sp.expand(sp.diff(dT_dw[i], w[j])))
    # Euler-Lagrange: d/dt dT/dw - dT/dq + dV/dq = tau, with d/dt dT/dw = M qdd + sum_j
    # d(dT/dw)/dq_j w_j, so the velocity terms are C(q, w) w = sum_j ... - dT/dq.
    cw = sp.Matrix(
        [sum(sp.diff(dT_dw[i], q[j]) * w[j] for j in range(3)) - sp.diff(kin, q[i])
         for i in range(3)]
    )
    grav = sp.Matrix([sp.diff(pot, qi) for qi in q])
    prm = (m1, m2, m3, l1, l2, l3, g)
    return (
        sp.lambdify((q, prm), mass, 'numpy'),
        sp.lambdify((q, w, prm), cw, 'numpy'),
        sp.lambdify((q, prm), grav, 'numpy'),
    )


def _random_params(rng: np.random.Generator) -> ArmParams:
    m = rng.uniform(0.05, 2.0, 3)
    ll = rng.uniform(0.1, 1.5, 3)
    return ArmParams(*m, *ll, g=rng.uniform(0.0, 12.0))


def _assert_close_scaled(actual: np.ndarray, expected: np.ndarray, rtol: float = 1e-12) -> None:
    scale = max(1.0, float(np.max(np.abs(expected))))
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * scale)


def test_terms_match_sympy_lagrangian(lagrangian_terms):
    """Printed D, P + R and g (eqs. 2-19) equal the Lagrangian of the point-mass arm to 1e-12."""
    m_fn, cw_fn, g_fn = lagrangian_terms
    rng = np.random.default_rng(1)
    for i in range(50):
        p = NOMINAL if i < 10 else _random_params(rng)
        prm = tuple(p.as_array())
        q = rng.uniform(-math.pi, math.pi, 3)
        qd = rng.uniform(-5.0, 5.0, 3)
        _assert_close_scaled(mass_matrix(q, p), np.asarray(m_fn(q, prm), dtype=float))
        _assert_close_scaled(
            centrifugal(q, qd, p) + coriolis(q, qd, p),
            np.asarray(cw_fn(q, qd, prm), dtype=float).ravel(),
        )
        _assert_close_scaled(gravity(q, p), np.asarray(g_fn(q, prm), dtype=float).ravel())


def test_kinetic_energy_is_half_qd_d_qd():
    """kinetic_energy (from tip velocities) equals qd^T D(q) qd / 2, vectorised over states."""
    rng = np.random.default_rng(2)
    q = rng.uniform(-math.pi, math.pi, (100, 3))
    qd = rng.uniform(-5.0, 5.0, (100, 3))
    d = mass_matrix(q, NOMINAL)
    expected = 0.5 * np.einsum('ni,nij,nj->n', qd, d, qd)
    np.testing.assert_allclose(kinetic_energy(q, qd, NOMINAL), expected, rtol=1e-12)


def test_forward_kinematics_known_poses_and_broadcasting():
    """End effector is at (l1+l2+l3, 0) stretched out, folds correctly, and broadcasts."""
    p = NOMINAL
    np.testing.assert_allclose(forward_kinematics([0.0, 0.0, 0.0], p), [1.4, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        forward_kinematics([math.pi / 2, 0.0, 0.0], p), [0.0, 1.4], atol=1e-15
    )
    # Link 2 folded back, link 3 pointing up again: x = 0.8 - 0.4, y = 0.2.
    np.testing.assert_allclose(
        forward_kinematics([0.0, math.pi, -math.pi / 2], p), [0.4, 0.2], atol=1e-15
    )
    q = np.random.default_rng(3).uniform(-3, 3, (4, 5, 3))
    xy = forward_kinematics(q, p)
    assert xy.shape == (4, 5, 2)
    np.testing.assert_array_equal(xy[2, 3], forward_kinematics(q[2, 3], p))


def test_potential_energy_matches_gravity_gradient():
    """gravity(q) is the gradient of potential_energy(q) (central differences, 1e-8)."""
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, 3)
        eps = 1e-6
        grad = [
            (potential_energy(q + eps * e, NOMINAL) - potential_energy(q - eps * e, NOMINAL))
            / (2 * eps)
            for e in np.eye(3)
        ]
        np.testing.assert_allclose(gravity(q, NOMINAL), grad, rtol=0, atol=1e-8)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    q=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
    m=st.lists(st.floats(1e-3, 10.0), min_size=3, max_size=3),
    ll=st.lists(st.floats(1e-2, 5.0), min_size=3, max_size=3),
)
def test_mass_matrix_symmetric_positive_definite(q, m, ll):
    """D(q) is symmetric (to rounding) and positive definite for any q and parameters."""
    p = ArmParams(*m, *ll)
    d = mass_matrix(q, p)
    # Printed D12 (eq. 3) and D21 (eq. 5) are algebraically equal but grouped differently, so
    # they may differ in the last bits: each entry is a sum of terms of size up to
    # M (l1 + l2 + l3)^2 (M the total mass), which cancel when the arm folds back, so the
    # rounding bound scales with that, not with max|D|.
    scale = sum(m) * sum(ll) ** 2
    np.testing.assert_allclose(d, d.T, rtol=0, atol=16 * np.finfo(float).eps * scale)
    np.linalg.cholesky(d)  # raises LinAlgError unless positive definite
    assert np.linalg.eigvalsh(d)[0] > 0.0


# ---------------------------------------------------------------------------------------------
# Energy conservation and convergence order of the integrator
# ---------------------------------------------------------------------------------------------


def _free_run(p: ArmParams, q0, qd0, n: int) -> np.ndarray:
    plant = Plant(PlantConfig(params=p, h=1e-3), q0, qd0)
    states = np.empty((n + 1, 6))
    states[0] = plant.state
    for k in range(n):
        plant.step((0.0, 0.0, 0.0))
        states[k + 1] = plant.state
    return states


def test_kinetic_energy_conserved_without_gravity():
    """With g = 0 and zero torque, kinetic energy stays constant over 10 s at h = 1 ms."""
    p = dataclasses.replace(NOMINAL, g=0.0)
    s = _free_run(p, (0.3, -0.5, 0.8), (1.0, -2.0, 3.0), 10_000)
    ke = kinetic_energy(s[:, :3], s[:, 3:], p)
    # RK4 local error is O(h^5) per step; measured max relative drift 6.0e-12 over 10 s, so
    # 1e-10 leaves a ~16x margin while a first-order scheme (~1e-3) or a wrong term would fail.
    assert np.max(np.abs(ke - ke[0])) / ke[0] < 1e-10


def test_total_energy_conserved_with_gravity():
    """With gravity and zero torque, kinetic + potential energy stays constant over 10 s."""
    p = NOMINAL
    s = _free_run(p, (0.3, -0.5, 0.8), (1.0, -2.0, 3.0), 10_000)
    e = kinetic_energy(s[:, :3], s[:, 3:], p) + potential_energy(s[:, :3], p)
    # The falling arm reaches far higher speeds (the light tip whips around), so the O(h^5)
    # local error is larger: measured max drift 8.4e-7 relative to |E0| = 0.73 J over 10 s;
    # 1e-5 leaves a ~12x margin. A sign error in any printed term drifts by O(1).
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-5
    assert np.max(np.abs(s[:, 3:])) > 5.0  # the motion is not trivial


def test_rk4_global_error_is_fourth_order():
    """Halving h cuts the RK4 error at t = 1 s by ~16x (vs. DOP853 at rtol 1e-12)."""
    p = NOMINAL
    prm = p.as_array()
    x0 = np.array([0.0, -math.pi / 4, -math.pi / 2, 0.6, 0.4, 0.0])
    tau = np.array([1.0, 0.3, 0.05])

    def f(_t, x):
        return np.concatenate([x[3:], forward_dynamics(x[:3], x[3:], tau, p)])

    ref = solve_ivp(f, (0.0, 1.0), x0, method='DOP853', rtol=1e-12, atol=1e-12).y[:, -1]

    def err(h: float) -> float:
        x = x0.copy()
        for _ in range(round(1.0 / h)):
            _jit.rk4_step(x, tau, h, prm, x)
        return float(np.max(np.abs(x - ref)))

    e1, e2 = err(0.005), err(0.0025)  # measured 2.6e-5 and 1.6e-6: ratio 15.8
    assert 12.0 <= e1 / e2 <= 20.0


# ---------------------------------------------------------------------------------------------
# Numba kernels vs. the numpy reference
# ---------------------------------------------------------------------------------------------


def _random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = np.concatenate([rng.uniform(-math.pi, math.pi, (n, 3)), rng.uniform(-5, 5, (n, 3))], 1)
    return x, rng.uniform(-20.0, 20.0, (n, 3))


def test_accel_kernel_matches_numpy():
    """_jit.accel equals forward_dynamics to 1e-12 over random states and parameters."""
    rng = np.random.default_rng(5)
    x, tau = _random_states(rng, 100)
    out = np.empty(3)
    for i in range(100):
        p = NOMINAL if i < 20 else _random_params(rng)
        _jit.accel(*x[i], *tau[i], p.as_array(), out)
        _assert_close_scaled(out, forward_dynamics(x[i, :3], x[i, 3:], tau[i], p))


def test_rk4_kernels_match_numpy():
    """_jit.rk4_step and rk4_step_batch equal rk4_step_numpy to 1e-12, in place or not."""
    rng = np.random.default_rng(6)
    x, tau = _random_states(rng, 64)
    prm = NOMINAL.as_array()
    ref = rk4_step_numpy(x, tau, 1e-3, NOMINAL)
    out = np.empty(6)
    for i in range(64):
        _jit.rk4_step(x[i], tau[i], 1e-3, prm, out)
        _assert_close_scaled(out, ref[i])
    batch = np.empty_like(x)
    _jit.rk4_step_batch(x, tau, 1e-3, prm, batch)
    _assert_close_scaled(batch, ref)
    for i in range(64):
        _jit.rk4_step(x[i], tau[i], 1e-3, prm, out)
        np.testing.assert_array_equal(batch[i], out)  # batch is the same arithmetic
    inplace = x.copy()
    _jit.rk4_step_batch(inplace, tau, 1e-3, prm, inplace)
    np.testing.assert_array_equal(inplace, batch)


@pytest.mark.skipif(not _jit.HAVE_NUMBA, reason='numba not installed')
def test_kernels_callable_from_njit():
    """The kernels can be called from another @njit function (a fused episode loop)."""

    @_jit.njit
    def episode(x, tau, h, prm, n):
        for _ in range(n):
            _jit.rk4_step(x, tau, h, prm, x)
        return x

    rng = np.random.default_rng(7)
    x0, tau = _random_states(rng, 1)
    prm = NOMINAL.as_array()
    expected = x0[0].copy()
    for _ in range(5):
        expected = rk4_step_numpy(expected, tau[0], 1e-3, NOMINAL)
    _assert_close_scaled(episode(x0[0].copy(), tau[0], 1e-3, prm, 5), expected)


def test_njit_shim_fallback_returns_function():
    """Without numba the shim returns functions unchanged, both as @njit and @njit(...)."""

    def f(a):
        return a + 1

    saved = _jit._numba_njit
    try:
        _jit._numba_njit = None
        assert _jit.njit(f) is f
        assert _jit.njit(cache=True, nogil=True)(f) is f
    finally:
        _jit._numba_njit = saved


# ---------------------------------------------------------------------------------------------
# Parameters and Plant
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ('name', 'value'),
    [('m1', 0.0), ('m2', -0.1), ('m3', math.nan), ('l1', 0.0), ('l2', math.inf),
     ('l3', -1.0), ('g', -9.8), ('g', math.nan), ('m1', 'heavy')],
)
def test_arm_params_rejects_bad_values(name, value):
    """ArmParams raises ValueError naming the parameter for non-finite or out-of-range values."""
    with pytest.raises(ValueError, match=name):
        ArmParams(**{name: value})


def test_arm_params_array_and_with_m3():
    """as_array gives [m1, m2, m3, l1, l2, l3, g]; with_m3 changes only m3 and validates."""
    np.testing.assert_array_equal(NOMINAL.as_array(), [0.1, 0.1, 0.1, 0.8, 0.4, 0.2, 9.8])
    p = NOMINAL.with_m3(0.125)
    assert p.m3 == 0.125 and dataclasses.replace(p, m3=0.1) == NOMINAL
    with pytest.raises(ValueError, match='m3'):
        NOMINAL.with_m3(0.0)


@pytest.mark.parametrize(
    ('name', 'value'),
    [('h', 0.0), ('h', math.nan), ('effort_limit', -1.0), ('max_velocity', math.inf),
     ('params', 'nominal')],
)
def test_plant_config_rejects_bad_values(name, value):
    """PlantConfig raises ValueError naming the parameter for invalid values."""
    with pytest.raises(ValueError, match=name):
        PlantConfig(**{name: value})


def test_plant_saturates_torque():
    """Step clips tau to +-effort_limit, returns the applied torque, and integrates with it."""
    cfg = PlantConfig(effort_limit=200.0)
    plant = Plant(cfg, q0=(0.1, 0.2, 0.3))
    ref = Plant(cfg, q0=(0.1, 0.2, 0.3))
    applied = plant.step([500.0, -1e6, 3.0])
    np.testing.assert_array_equal(applied, [200.0, -200.0, 3.0])
    ref.step(applied)
    np.testing.assert_array_equal(plant.state, ref.state)
    np.testing.assert_array_equal(plant.saturate([250.0, -250.0, 1.0]), [200.0, -200.0, 1.0])


@pytest.mark.parametrize(
    'tau', [[math.nan, 0.0, 0.0], [0.0, math.inf, 0.0], [1.0, 2.0], [[1.0, 2.0, 3.0]], 'abc']
)
def test_plant_rejects_bad_tau(tau):
    """Step raises ValueError naming 'tau' for non-finite or mis-shaped torque; state is kept."""
    plant = Plant(PlantConfig(), q0=(0.1, 0.2, 0.3))
    before = plant.state
    with pytest.raises(ValueError, match='tau'):
        plant.step(tau)
    np.testing.assert_array_equal(plant.state, before)
    assert plant.k == 0


def test_plant_divergence_raises_and_keeps_state():
    """Exceeding max_velocity raises PlantDivergedError with the time; state is unchanged."""
    plant = Plant(PlantConfig(max_velocity=10.0, h=1e-3))
    for _ in range(3):
        plant.step((0.0, 0.0, 0.0))
    before = plant.state
    with pytest.raises(PlantDivergedError, match=r't = 0\.004 s'):
        for _ in range(10_000):
            plant.step((200.0, -200.0, 200.0))
            before = plant.state
    np.testing.assert_array_equal(plant.state, before)
    assert np.all(np.abs(plant.qd) <= 10.0)


def test_plant_time_is_step_counter_times_h():
    """T is exactly k * h after many steps (no accumulated drift) and reset restores t = 0."""
    h = 1e-3
    plant = Plant(PlantConfig(h=h), q0=(0.0, -math.pi / 4, -math.pi / 2))
    for _ in range(10_000):
        plant.step((0.0, 0.0, 0.0))
    assert plant.k == 10_000
    assert plant.t == 10_000 * h == 10.0
    plant.reset((0.1, 0.2, 0.3), (0.0, 1.0, 0.0))
    assert plant.t == 0.0 and plant.k == 0
    np.testing.assert_array_equal(plant.state, [0.1, 0.2, 0.3, 0.0, 1.0, 0.0])


def test_plant_properties_are_copies_and_set_params_applies():
    """q, qd, state are copies; set_params changes the dynamics (heavier m3 falls differently)."""
    plant = Plant(PlantConfig(), q0=(0.1, 0.2, 0.3))
    plant.q[0] = 99.0
    plant.state[3] = 99.0
    np.testing.assert_array_equal(plant.state, [0.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    other = Plant(PlantConfig(), q0=(0.1, 0.2, 0.3))
    other.set_params(NOMINAL.with_m3(0.125))
    assert other.params.m3 == 0.125 and other.config.params.m3 == 0.125
    plant.step((0.0, 0.0, 0.0))
    other.step((0.0, 0.0, 0.0))
    expected = rk4_step_numpy(np.array([0.1, 0.2, 0.3, 0, 0, 0]), np.zeros(3), 1e-3,
                              NOMINAL.with_m3(0.125))
    _assert_close_scaled(other.state, expected)
    assert not np.array_equal(plant.state, other.state)
