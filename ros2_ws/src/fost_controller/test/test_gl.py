"""Tests of the Grünwald–Letnikov operators (``fost_controller.core.gl``, eq. 20).

Oracles: backward differences and rectangular sums written out, ``(-1)^i binom(g, i)`` from
scipy, the closed form ``D^g t^k = Gamma(k+1) / Gamma(k+1-g) t^(k-g)`` and its known first-order
GL error term, linearity, and the numba kernel ``gl_dot`` against the numpy operator.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from fost_controller.core.gl import GLOperator, gl_weights
from fost_controller.core.kernels_gl import gl_dot, gl_weights_row
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import binom, gamma

H = 1e-3


def _run(op: GLOperator, xs: np.ndarray) -> np.ndarray:
    """Feed the rows of ``xs`` (n, N) through ``op`` and stack the outputs."""
    return np.stack([op.update(x) for x in xs])


def _near_negative_integer(order: float) -> bool:
    return order < 0 and 0 < abs(order - round(order)) < 0.01


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.one_of(
        st.floats(min_value=-2.0, max_value=2.0, allow_nan=False).filter(
            lambda g: not _near_negative_integer(g)
        ),
        st.sampled_from([-2.0, -1.0, 0.0, 1.0, 2.0]),
    )
)
def test_weights_equal_signed_binomials(order: float) -> None:
    """w_i = (-1)^i binom(order, i) for |order| <= 2 (scipy.special.binom as oracle).

    scipy returns NaN for negative integer ``order``; there ``binom(-n, i) = (-1)^i
    binom(n + i - 1, i)`` is used instead. Just off a negative integer scipy itself loses
    accuracy (against exact rationals: 3.2e-10 relative at -0.99999, 3.7e-6 at -1 + 1e-9,
    while the recurrence stays within 6e-16); such orders (within 0.01) are left to the exact
    test below, and elsewhere scipy agrees to 3.7e-11 (measured on a 1e-4 grid), hence 1e-10.
    """
    i = np.arange(100)
    if order < 0 and order == int(order):
        n = -order
        expected = binom(n + i - 1, i)
    else:
        expected = (-1.0) ** i * binom(order, i)
    np.testing.assert_allclose(gl_weights(order, 100), expected, rtol=1e-10, atol=1e-15)


@pytest.mark.parametrize('order', [-1.99999, -1.0 + 1e-9, -0.99999, -0.37, 0.5, 0.99999, 1.99])
def test_weights_equal_exact_rationals(order: float) -> None:
    """w_i equals prod_{j<=i} (j - 1 - order) / j in exact rational arithmetic.

    99 rounded multiplications bound the float error by about 99 * 2^-53 = 1.1e-14 relative
    (rtol 1e-13); near a positive integer order a factor ``1 - (order + 1) / j`` cancels, so
    the weights after it are small and only absolutely accurate (measured <= 3.3e-16, hence
    atol 1e-15).
    """
    g = Fraction(order)
    acc = Fraction(1)
    exact = [1.0]
    for j in range(1, 100):
        acc *= Fraction(j - 1, 1) / j - g / j
        exact.append(float(acc))
    np.testing.assert_allclose(gl_weights(order, 100), exact, rtol=1e-13, atol=1e-15)


def test_weights_kernel_identical_to_numpy() -> None:
    """The kernel's weight recurrence reproduces gl_weights bit for bit."""
    orders = np.array([0.37, -0.81, 1.0, -1.0, 0.0])
    w = np.zeros((orders.size, 100))
    for i, g in enumerate(orders):
        gl_weights_row(g, w, i)
        np.testing.assert_array_equal(w[i], gl_weights(g, 100))


def test_order_one_is_backward_difference() -> None:
    """Order 1 gives (x_k - x_{k-1}) / h with x_{-1} = 0, on every channel."""
    rng = np.random.default_rng(1)
    xs = rng.normal(size=(250, 3))
    out = _run(GLOperator([1.0, 1.0, 1.0], 100, H), xs)
    prev = np.vstack([np.zeros((1, 3)), xs[:-1]])
    np.testing.assert_allclose(out, (xs - prev) / H, rtol=1e-12, atol=1e-9)


def test_order_zero_is_identity() -> None:
    """Order 0 returns the input unchanged."""
    rng = np.random.default_rng(2)
    xs = rng.normal(size=(150, 2))
    np.testing.assert_array_equal(_run(GLOperator([0.0, 0.0], 100, H), xs), xs)


def test_integral_of_constant_is_rectangular_sum() -> None:
    """Order -1 of a constant c is h c min(k+1, L): the L-sample rectangular sum."""
    c = 2.5
    op = GLOperator([-1.0], 100, H)
    out = np.array([op.update([c])[0] for _ in range(250)])
    k = np.arange(250)
    np.testing.assert_allclose(out, H * c * np.minimum(k + 1, 100), rtol=1e-12)


@pytest.mark.parametrize('k', [1, 2, 3])
@pytest.mark.parametrize('g', [-1.0, -0.7, -0.5, 0.3, 0.5, 0.9])
def test_power_function_closed_form(k: int, g: float) -> None:
    """D^g t^k matches Gamma(k+1)/Gamma(k+1-g) t^(k-g) to the predicted O(h) error.

    The GL operator's symbol is ``((1 - e^{-hs}) / h)^g = s^g (1 - g h s / 2 + O(h^2))``, so
    ``D_h^g f = D^g f - (g h / 2) D^{g+1} f + O(h^2)``: for ``f = t^k`` the relative error is
    ``-g (k - g) h / (2 t)`` (at most 2 % here, t = 99 h, the last sample inside the memory so
    the short memory truncates nothing). After removing that term the residual is O((h/t)^2);
    measured at most 1.02e-4 (k = 3, g = -1), hence the bound 3 (h/t)^2 = 3.1e-4.
    """
    n = 100
    op = GLOperator([g], n, H)
    for j in range(n):
        y = op.update([(j * H) ** k])[0]
    t = (n - 1) * H
    exact = gamma(k + 1) / gamma(k + 1 - g) * t ** (k - g)
    first_order = -g * (k - g) * H / (2 * t)
    rel = (y - exact) / exact
    assert abs(rel) <= 1.05 * abs(first_order) + 1e-4
    assert abs(rel - first_order) <= 3 * (H / t) ** 2


def test_linearity() -> None:
    """D^g (a x + b z) = a D^g x + b D^g z with per-channel orders."""
    rng = np.random.default_rng(3)
    orders = [0.4, -0.6, 0.9]
    x = rng.normal(size=(220, 3))
    z = rng.normal(size=(220, 3))
    a, b = 1.7, -0.3
    lhs = _run(GLOperator(orders, 100, H), a * x + b * z)
    rhs = a * _run(GLOperator(orders, 100, H), x) + b * _run(GLOperator(orders, 100, H), z)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-9)


def test_channels_are_independent_with_own_orders() -> None:
    """Each channel equals a one-channel operator of its own order."""
    rng = np.random.default_rng(4)
    orders = [0.2, -0.9]
    xs = rng.normal(size=(130, 2))
    both = _run(GLOperator(orders, 50, H), xs)
    for c, g in enumerate(orders):
        single = _run(GLOperator([g], 50, H), xs[:, c : c + 1])[:, 0]
        np.testing.assert_allclose(both[:, c], single, rtol=1e-13, atol=1e-12)


def test_short_memory_matches_direct_sum() -> None:
    """update() equals h^-g sum_{i<L} w_i x_{k-i} computed directly from the full record."""
    rng = np.random.default_rng(5)
    g, mem = -0.45, 30
    xs = rng.normal(size=95)
    op = GLOperator([g], mem, H)
    w = gl_weights(g, mem)
    for k in range(xs.size):
        got = op.update([xs[k]])[0]
        past = np.array([xs[k - i] if k - i >= 0 else 0.0 for i in range(mem)])
        assert got == pytest.approx(H ** (-g) * np.dot(w, past), rel=1e-12, abs=1e-12)


def test_set_orders_keeps_history() -> None:
    """After set_orders the new weights act on the unchanged past samples."""
    rng = np.random.default_rng(6)
    xs = rng.normal(size=(60, 1))
    op = GLOperator([0.5], 100, H)
    _run(op, xs[:40])
    op.set_orders([-0.3])
    after = _run(op, xs[40:])
    fresh = _run(GLOperator([-0.3], 100, H), xs)[40:]
    np.testing.assert_allclose(after, fresh, rtol=1e-12, atol=1e-12)


def test_reset_forgets_history() -> None:
    """reset() makes the operator behave like a new one."""
    rng = np.random.default_rng(7)
    xs = rng.normal(size=(30, 2))
    op = GLOperator([0.7, -0.7], 20, H)
    _run(op, xs)
    op.reset()
    np.testing.assert_array_equal(_run(op, xs), _run(GLOperator([0.7, -0.7], 20, H), xs))


def test_kernel_gl_dot_matches_operator() -> None:
    """The kernel's ring-buffer sum gl_dot times h^-g equals GLOperator.update."""
    rng = np.random.default_rng(8)
    orders = np.array([0.55, -0.35])
    mem = 100
    op = GLOperator(orders, mem, H)
    w = np.stack([gl_weights(g, mem) for g in orders])
    buf = np.zeros((2, mem))
    pos = 0
    for x in rng.normal(size=(333, 2)):
        ref = op.update(x)
        buf[:, pos] = x
        got = [H ** (-orders[i]) * gl_dot(w, buf, i, pos) for i in range(2)]
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
        pos = (pos + 1) % mem


def test_nonfinite_input_rejected_and_state_unchanged() -> None:
    """update() with NaN raises ValueError naming x and leaves the history alone."""
    op = GLOperator([0.5], 10, H)
    op.update([1.0])
    before, pos = op.history, op.position
    with pytest.raises(ValueError, match='x must be finite'):
        op.update([np.nan])
    np.testing.assert_array_equal(op.history, before)
    assert op.position == pos


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        ({'orders': [2.5]}, 'orders'),
        ({'orders': [np.nan]}, 'orders'),
        ({'orders': [0.5], 'memory': 0}, 'memory'),
        ({'orders': [0.5], 'memory': 2.0}, 'memory'),
        ({'orders': [0.5], 'h': 0.0}, 'h'),
        ({'orders': [0.5], 'h': np.inf}, 'h'),
    ],
)
def test_invalid_parameters_rejected(kwargs: dict, match: str) -> None:
    """Orders beyond |2|, non-integer or < 1 memory and non-positive h raise ValueError."""
    with pytest.raises(ValueError, match=match):
        GLOperator(**kwargs)


def test_gl_weights_validates() -> None:
    """gl_weights rejects |order| > 2 and memory < 1."""
    with pytest.raises(ValueError, match='order'):
        gl_weights(-2.01, 10)
    with pytest.raises(ValueError, match='memory'):
        gl_weights(0.5, 0)


def test_subnormal_sample_time_rejected() -> None:
    """A sample time below H_MIN (where h**-order would overflow to inf) is a ValueError."""
    from fost_controller.core.gl import H_MIN, GLOperator

    with pytest.raises(ValueError, match='h must be finite and >= 1e-09'):
        GLOperator([0.5], h=5e-324)
    assert np.isfinite(GLOperator([0.99], h=H_MIN).scale).all()
