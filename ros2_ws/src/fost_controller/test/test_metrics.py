"""Tests of the performance indices (``fost_controller.core.metrics``, eqs. 46-47).

Oracles: hand-computed answers on synthetic signals (constant error, ramp and step torques,
alternating torque), the defining sums written as Python loops, and the closed-form total
variation of a sampled sine (``4 A - A sin(2 pi / N)`` over one period of ``N`` samples).
"""

from __future__ import annotations

import numpy as np
import pytest
from fost_controller.core.metrics import (
    W1,
    W2,
    Metrics,
    chatter_penalty,
    compute_metrics,
    total_variation,
    tv_ratio,
)

H = 1e-3


def test_constant_error_iae() -> None:
    """A constant error c per link over n samples gives IAE_i = n h |c_i|."""
    n = 10_000
    r = np.zeros((n, 3))
    theta = np.tile([0.01, -0.02, 0.005], (n, 1))
    m = compute_metrics(r, theta, np.zeros((n, 3)), H)
    np.testing.assert_allclose(m.iae, [0.1, 0.2, 0.05], rtol=1e-12)
    assert m.iae_total == pytest.approx(0.35, rel=1e-12)
    np.testing.assert_array_equal(m.iacco, 0.0)
    assert m.obf == pytest.approx(W1 * 0.35, rel=1e-12)


def test_ramp_torque_iacco() -> None:
    """u_k = a k (from u_{-1} = 0) changes by a each sample: IACCO = n h |a|."""
    n = 500
    a = np.array([0.2, -0.5, 1.0])
    u = np.arange(n)[:, None] * a[None, :]
    m = compute_metrics(np.zeros((n, 3)), np.zeros((n, 3)), u, H)
    # u_0 = 0 = u_{-1}, then n - 1 increments of |a|
    np.testing.assert_allclose(m.iacco, (n - 1) * H * np.abs(a), rtol=1e-12)
    m1 = compute_metrics(np.zeros((n, 3)), np.zeros((n, 3)), u + a, H)
    np.testing.assert_allclose(m1.iacco, n * H * np.abs(a), rtol=1e-12)


def test_initial_torque_choice() -> None:
    """A constant torque u0 costs h |u0| with u_initial = 0 and nothing with u_initial = u0."""
    u = np.full((100, 3), 4.0)
    z = np.zeros((100, 3))
    assert compute_metrics(z, z, u, H).iacco == pytest.approx([4 * H] * 3)
    np.testing.assert_array_equal(compute_metrics(z, z, u, H, u_initial=4.0).iacco, 0.0)
    np.testing.assert_array_equal(
        compute_metrics(z, z, u, H, u_initial=[4.0, 0.0, 4.0]).iacco, [0.0, 4 * H, 0.0]
    )


def test_alternating_torque_and_weights() -> None:
    """Alternating u = +-1 gives IACCO = h (1 + 2 (n - 1)); OBF uses the given weights."""
    n = 101
    u = np.tile(np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None], (1, 3))
    r = np.ones((n, 3))
    theta = np.zeros((n, 3))
    m = compute_metrics(r, theta, u, 0.01, w1=0.5, w2=0.25)
    expected_iacco = 0.01 * (1 + 2 * (n - 1))
    np.testing.assert_allclose(m.iacco, expected_iacco, rtol=1e-12)
    np.testing.assert_allclose(m.iae, 0.01 * n, rtol=1e-12)
    np.testing.assert_allclose(m.obf_per_link, 0.5 * m.iae + 0.25 * m.iacco, rtol=1e-15)
    assert m.obf == pytest.approx(0.5 * 3 * 0.01 * n + 0.25 * 3 * expected_iacco, rel=1e-12)


def test_matches_loop_definition_and_batches() -> None:
    """Random signals: equals the defining loops, and a (P, n, 3) batch equals P single runs."""
    rng = np.random.default_rng(31)
    r, theta, u = (rng.normal(size=(4, 50, 3)) for _ in range(3))
    batch = compute_metrics(r, theta, u, H)
    assert batch.iae.shape == (4, 3) and batch.obf.shape == (4,)
    for p in range(4):
        single = compute_metrics(r[p], theta[p], u[p], H)
        iae = [H * sum(abs(r[p, k, i] - theta[p, k, i]) for k in range(50)) for i in range(3)]
        prev = np.zeros(3)
        iacco = np.zeros(3)
        for k in range(50):
            iacco += H * np.abs(u[p, k] - prev)
            prev = u[p, k]
        np.testing.assert_allclose(single.iae, iae, rtol=1e-12)
        np.testing.assert_allclose(single.iacco, iacco, rtol=1e-12)
        np.testing.assert_allclose(batch.obf[p], single.obf, rtol=1e-14)
        assert single.obf == pytest.approx(W1 * sum(iae) + W2 * iacco.sum(), rel=1e-12)


def test_as_dict_is_plain_python() -> None:
    """as_dict() returns lists and floats only (JSON-ready)."""
    z = np.zeros((5, 3))
    d = compute_metrics(z, z + 1.0, z, H).as_dict()
    assert set(d) == {'iae', 'iacco', 'obf_per_link', 'iae_total', 'iacco_total', 'obf'}
    assert isinstance(d['iae'], list) and isinstance(d['obf'], float)
    assert isinstance(compute_metrics(z, z, z, H), Metrics)


@pytest.mark.parametrize(
    ('args', 'kwargs', 'match'),
    [
        ((np.zeros((5, 3)), np.zeros((5, 2)), np.zeros((5, 3)), H), {}, 'theta must have'),
        ((np.zeros(3), np.zeros(3), np.zeros(3), H), {}, r'r must have shape'),
        ((np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), H), {}, 'n >= 1'),
        ((np.full((5, 3), np.nan), np.zeros((5, 3)), np.zeros((5, 3)), H), {}, 'r must be'),
        ((np.zeros((5, 3)), np.zeros((5, 3)), np.full((5, 3), np.inf), H), {}, 'u must be'),
        ((np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)), 0.0), {}, 'h must be'),
        ((np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)), H), {'w1': -1.0}, 'w1'),
        (
            (np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)), H),
            {'u_initial': [1, 2]},
            'u_initial',
        ),
    ],
)
def test_validation(args: tuple, kwargs: dict, match: str) -> None:
    """Shape mismatches, empty runs, non-finite data, h <= 0 and bad options raise ValueError."""
    with pytest.raises(ValueError, match=match):
        compute_metrics(*args, **kwargs)


def test_total_variation_of_one_sine_period() -> None:
    """A sin(2 pi k / N), k < N, from u_-1 = 0: up A, down 2A, up A - A sin(2 pi / N)."""
    n = 4000
    amp = np.array([1.5, 0.2, 7.0])
    u = amp * np.sin(2.0 * np.pi * np.arange(n) / n)[:, None]
    np.testing.assert_allclose(total_variation(u), amp * (4.0 - np.sin(2.0 * np.pi / n)),
                               rtol=1e-12)


def test_total_variation_is_iacco_over_h_and_loop_sum() -> None:
    """TV equals IACCO / h and the defining loop sum, with and without u_initial."""
    rng = np.random.default_rng(3)
    u = rng.normal(size=(2, 300, 3))
    z = np.zeros_like(u)
    np.testing.assert_allclose(total_variation(u), compute_metrics(z, z, u, H).iacco / H,
                               rtol=1e-12)
    u0 = np.array([0.5, -1.0, 2.0])
    loop = np.zeros((2, 3))
    for b in range(2):
        for i in range(3):
            prev = u0[i]
            for k in range(300):
                loop[b, i] += abs(u[b, k, i] - prev)
                prev = u[b, k, i]
    np.testing.assert_allclose(total_variation(u, u_initial=u0), loop, rtol=1e-12)


def test_tv_ratio_and_chatter_penalty() -> None:
    """The ratio is tv / tv_ref; the penalty the mean excess over 1 (0 if smooth, inf kept)."""
    ratio = tv_ratio([20.0, 3.0, 0.5], [2.0, 3.0, 1.0])
    np.testing.assert_array_equal(ratio, [10.0, 1.0, 0.5])
    assert chatter_penalty(ratio) == pytest.approx(9.0 / 3.0)
    np.testing.assert_array_equal(chatter_penalty([[1.0, 0.2, 0.9], [2.0, 4.0, 1.0]]),
                                  [0.0, 4.0 / 3.0])
    assert chatter_penalty(tv_ratio([np.inf, 1.0, 1.0], 1.0)) == np.inf


@pytest.mark.parametrize(('call', 'match'), [
    (lambda: total_variation(np.zeros(3)), 'u must have shape'),
    (lambda: total_variation(np.full((4, 3), np.nan)), 'u must be finite'),
    (lambda: total_variation(np.zeros((4, 3)), u_initial=[1.0, 2.0]), 'u_initial must'),
    (lambda: tv_ratio([1.0, -1.0, 1.0], 1.0), 'tv must be >= 0'),
    (lambda: tv_ratio([1.0, 1.0, 1.0], [1.0, 0.0, 1.0]), 'tv_ref must be finite > 0'),
    (lambda: chatter_penalty([np.nan, 1.0]), 'without NaN'),
])
def test_chatter_validation(call: object, match: str) -> None:
    """Bad shapes, non-finite torques, negative TV and non-positive reference TV raise."""
    with pytest.raises(ValueError, match=match):
        call()  # type: ignore[operator]
