"""Tests of the controller options the paper leaves open: alpha inside the integral, long memories.

Oracles: GL sums built independently with ``np.convolve`` on ``gl_weights`` (a direct sum, memory
window by truncating the weights), the controller relations of eq. 41 rebuilt by hand from the
logged ``U``, ``alpha`` and ``e``, the numpy backend against the kernel, and the direct scheme
against the blocked one (bitwise where the blocked tail is empty).
"""

from __future__ import annotations

import numpy as np
import pytest
from fost_controller.core.controllers import (
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
    pack,
)
from fost_controller.core.gl import gl_weights
from fost_controller.core.kernel_layout import (
    FLAG_ALPHA_INSIDE,
    FLAG_GL_BLOCKED,
    GL_BLOCK,
    N_OUT,
    WORK_TAIL0,
)
from fost_controller.core.kernels_controller import controller_step
from fost_controller.core.kernels_gl import gl_blocked, gl_dot

H = 1e-3
GAINS = [
    JointGains(kp=8.0, kd=0.02, kupd=30.0, kupi=60.0, mu=0.4, lam=0.7),
    JointGains(kp=5.0, kd=0.015, kupd=10.0, kupi=40.0, mu=0.45, lam=0.55),
    JointGains(kp=12.0, kd=0.03, kupd=20.0, kupi=90.0, mu=0.6, lam=0.3),
]


def _direct(x: np.ndarray, order: float, memory: int) -> np.ndarray:
    """Unscaled GL sums ``sum_{j < min(k+1, L)} w_j x_{k-j}`` of every step ``k`` (numpy)."""
    return np.convolve(x, gl_weights(order, memory))[: x.size]


def _signals(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(n)[:, None]
    r = np.sin(2 * np.pi * 0.1 * k * H + np.array([0.0, -0.8, -1.6]))
    return r, r + 0.02 * rng.standard_normal((n, 3))


def _run(cfg: ControllerConfig, r: np.ndarray, y: np.ndarray, backend: str = 'kernel'):
    ctrl = FostController(cfg, GAINS, backend=backend)
    return np.stack([ctrl.step(r[k], y[k]).array for k in range(r.shape[0])])


# ------------------------------------------------------------------------------ GL schemes
@pytest.mark.parametrize(('order', 'memory', 'n'), [
    (0.5, 2000, 2000),  # full memory: L = N, L not a multiple of the block
    (-0.7, 2000, 2000),
    (0.3, 1000, 2500),  # the ring wraps 2.5 times
    (-1.0, 640, 1500),  # L a multiple of the block
])
def test_blocked_gl_equals_direct_numpy_sum(order: float, memory: int, n: int) -> None:
    """gl_blocked equals a numpy direct sum to 1e-12 relative to sum |w_j x_k-j|, every step."""
    rng = np.random.default_rng(4)
    x = rng.standard_normal(n)
    w = gl_weights(order, memory)[None, :].copy()
    buf = np.zeros((1, memory))
    work = np.zeros((1, WORK_TAIL0 + 2 * GL_BLOCK))
    got = np.empty(n)
    for k in range(n):
        p = k % memory
        buf[0, p] = x[k]
        got[k] = gl_blocked(w, buf, work, 0, p, WORK_TAIL0)
    ref = _direct(x, order, memory)
    # Relative to the sum of the magnitudes of the terms (the scale of any summation order's
    # rounding): the result itself can cancel to ~0 on a random signal.
    scale = np.convolve(np.abs(x), np.abs(gl_weights(order, memory)))[:n]
    assert np.max(np.abs(got - ref) / scale) <= 1e-12


def test_blocked_gl_bitwise_direct_when_memory_fits_the_head() -> None:
    """For L <= GL_BLOCK the blocked sum has no tail and equals gl_dot bit for bit."""
    rng = np.random.default_rng(5)
    memory = GL_BLOCK - 7
    w = gl_weights(0.45, memory)[None, :].copy()
    a, b = np.zeros((1, memory)), np.zeros((1, memory))
    work = np.zeros((1, WORK_TAIL0 + 2 * GL_BLOCK))
    for k, x in enumerate(rng.standard_normal(300)):
        p = k % memory
        a[0, p] = b[0, p] = x
        assert gl_blocked(w, a, work, 0, p, WORK_TAIL0) == gl_dot(w, b, 0, p)


@pytest.mark.parametrize('ctype', list(ControllerType))
def test_blocked_controller_full_memory_equals_numpy_backend(ctype: ControllerType) -> None:
    """A controller with memory L = N steps: blocked kernel == numpy direct reference (1e-12)."""
    n = 1500
    r, y = _signals(np.random.default_rng(6), n)
    cfg = ControllerConfig(controller_type=ctype, memory=n, gl_scheme='blocked')
    assert cfg.kind_code & FLAG_GL_BLOCKED
    got = _run(cfg, r, y)
    ref = _run(cfg, r, y, backend='numpy')
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    direct = _run(ControllerConfig(controller_type=ctype, memory=n), r, y)
    np.testing.assert_allclose(got, direct, rtol=1e-12, atol=1e-12)


def test_blocked_set_gains_mid_block_applies_new_weights_to_history() -> None:
    """New orders mid-block: the blocked kernel still equals the direct one (tails refreshed)."""
    n, memory = 700, 300
    r, y = _signals(np.random.default_rng(7), n)
    a = FostController(ControllerConfig(memory=memory, gl_scheme='blocked'), GAINS)
    b = FostController(ControllerConfig(memory=memory), GAINS)
    new = JointGains(kp=6.0, kd=0.01, kupd=25.0, kupi=50.0, mu=0.8, lam=0.2)
    for k in range(n):
        if k == 333:  # 333 % 64 != 0: inside a block
            a.set_gains(1, new)
            b.set_gains(1, new)
        np.testing.assert_allclose(
            a.step(r[k], y[k]).array, b.step(r[k], y[k]).array, rtol=1e-12, atol=1e-12
        )


def test_gl_scheme_validated_and_work_columns() -> None:
    """gl_scheme must be 'direct' or 'blocked'; blocked widens work by two tails."""
    with pytest.raises(ValueError, match='gl_scheme'):
        ControllerConfig(gl_scheme='fft')
    assert ControllerConfig().work_columns == 21
    assert ControllerConfig(gl_scheme='blocked').work_columns == 21 + 2 * GL_BLOCK


# ------------------------------------------------------------------------------ alpha
def test_alpha_inside_equals_hand_built_eq41() -> None:
    """Inside: integral = h^lam GL[alpha U], u = alpha kupd U + kupi integral (by hand)."""
    n = 600
    r, y = _signals(np.random.default_rng(8), n)
    cfg = ControllerConfig(alpha_integral='inside')
    assert cfg.kind_code == FLAG_ALPHA_INSIDE
    out = _run(cfg, r, y)
    e, de, U, alpha, integral, u = out[:, 0], out[:, 1], out[:, 4], out[:, 5], out[:, 6], out[:, 7]
    assert np.ptp(alpha) > 0.05  # alpha varies, so inside and outside differ
    for j, g in enumerate(GAINS):
        np.testing.assert_allclose(e[:, j], r[:, j] - y[:, j], rtol=0, atol=0)
        de_ref = H ** -g.mu * _direct(e[:, j], g.mu, 100)
        np.testing.assert_allclose(de[:, j], de_ref, rtol=1e-12, atol=1e-9)
        i_ref = H ** g.lam * _direct(alpha[:, j] * U[:, j], -g.lam, 100)
        np.testing.assert_allclose(integral[:, j], i_ref, rtol=1e-12, atol=1e-15)
        u_ref = alpha[:, j] * g.kupd * U[:, j] + g.kupi * i_ref
        np.testing.assert_allclose(u[:, j], u_ref, rtol=1e-12, atol=1e-12)
    outside = _run(ControllerConfig(alpha_integral='outside'), r, y)
    assert np.max(np.abs(outside[:, 7] - u)) > 1e-3
    np.testing.assert_allclose(_run(cfg, r, y, backend='numpy'), out, rtol=1e-12, atol=1e-12)


def test_alpha_inside_default_and_fofpid_inside_bitwise() -> None:
    """'inside' is the default (flag set), 'outside' the bare kind; FOFPID is the same in both."""
    assert ControllerConfig().alpha_integral == 'inside'
    assert ControllerConfig(controller_type='iostfpid').kind_code == 2 | FLAG_ALPHA_INSIDE
    assert ControllerConfig(controller_type='iostfpid', alpha_integral='outside').kind_code == 2
    r, y = _signals(np.random.default_rng(9), 300)
    fo_in = _run(ControllerConfig(controller_type='fofpid', alpha_integral='inside'), r, y)
    fo_out = _run(ControllerConfig(controller_type='fofpid', alpha_integral='outside'), r, y)
    np.testing.assert_array_equal(fo_in, fo_out)
    with pytest.raises(ValueError, match='alpha_integral'):
        ControllerConfig(alpha_integral='middle')


def test_blocked_flag_with_narrow_work_raises() -> None:
    """controller_step refuses FLAG_GL_BLOCKED when work has no room for the GL tails."""
    p = list(pack(FostController(ControllerConfig(memory=300), GAINS[:1])))
    p[0] = p[0] | FLAG_GL_BLOCKED  # the flag on a direct controller's 21-column work
    with pytest.raises(ValueError, match='GL_BLOCK'):
        controller_step(0, 0.1, 0.0, *p, np.zeros((N_OUT, 1)))
