"""Property-based tests (hypothesis) of the numerical core and the arm plant.

Covered: the fuzzy layers, the three controllers, the GL operator, the metrics and the plant.

Each property is a claim that must hold for *every* admissible input, checked on generated
inputs that include the awkward ones (subnormals, +-1e300, signed zeros, universe edges, constant
and wildly jumping sequences). Oracles are independent of the code under test where possible:
bounds derived from the equations (``|U| <= 1`` and the GL weights bound ``|I^lam U|``), the
forward-error bound of a dot product for linearity, bit-exact shift/forgetting arguments for
the ring buffer, and a second controller / plant that never saw a rejected input.

Reproducibility and run time: every test uses :data:`_BASE`, the settings of the registered
(not loaded: loading would change other modules' defaults) hypothesis profile
``'fost-properties'`` with ``derandomize=True`` (the same examples on every run and machine),
``deadline=None`` (the CI machine is shared and loaded) and ``database=None`` (nothing written
to the repository); each test sets a small ``max_examples`` (the file takes ~15 s of CPU).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from arm_sim.dynamics import (
    ArmParams,
    Plant,
    PlantConfig,
    centrifugal,
    coriolis,
    forward_dynamics,
    gravity,
    mass_matrix,
)
from fost_controller.core.controllers import (
    GAIN_MAX,
    STEP_FIELDS,
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
    pack,
)
from fost_controller.core.fuzzy import make_layer1, make_layer2
from fost_controller.core.gl import GLOperator, gl_weights
from fost_controller.core.kernels_fuzzy import mamdani_eval
from fost_controller.core.metrics import W1, W2, compute_metrics
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

settings.register_profile(
    'fost-properties',
    derandomize=True,
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: Parent settings of every test here (see the module docstring).
_BASE = settings.get_profile('fost-properties')

EPS = float(np.finfo(np.float64).eps)
#: Smallest positive subnormal: the absolute rounding granule once products underflow.
ETA = 5e-324

LAYER1 = make_layer1()
LAYER2 = make_layer2()
CTYPES = list(ControllerType)

# ------------------------------------------------------------------------------ strategies
#: Awkward finite values: huge, subnormal, smallest normal, signed zeros, the universe edges and
#: their float neighbours.
_SPECIAL = [
    1e300, -1e300, 1.7976931348623157e308, -1.7976931348623157e308, 5e-324, -5e-324,
    2.2250738585072014e-308, -2.2250738585072014e-308, 0.0, -0.0, 1.0, -1.0,
    math.nextafter(1.0, 2.0), math.nextafter(-1.0, -2.0), math.nextafter(1.0, 0.0), 1e6, -1e6,
]
finite = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.floats(-2.0, 2.0),
    st.sampled_from(_SPECIAL),
)
#: Finite 1-D arrays of fuzzy inputs (evaluated in one vectorised call per example).
finite_vec = hnp.arrays(np.float64, st.integers(1, 16), elements=finite)


def _gains() -> st.SearchStrategy[JointGains]:
    """Any valid JointGains: kp, kd, kupd, kupi in [0, GAIN_MAX], mu, lam in [0, 1]."""
    gain = st.one_of(st.floats(0.0, GAIN_MAX), st.sampled_from([0.0, 1.0, GAIN_MAX, 5e-324]))
    order = st.one_of(st.floats(0.0, 1.0), st.sampled_from([0.0, 1.0, 0.5]))
    return st.builds(JointGains, gain, gain, gain, gain, order, order)


#: Bound on |r| and |y| (rad) of the generated sequences ("bounded": far beyond any joint angle).
R_MAX = 1e3


@st.composite
def signals(draw: st.DrawFn, steps: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Draw reference and measurement sequences ``(steps, n)`` with ``|r|, |y| <= R_MAX``.

    Either arrays drawn element-wise by hypothesis (constants, repeats and extreme jumps) or a
    seeded sinusoid plus noise of random scale with occasional steps (typical closed loop).
    """
    if draw(st.booleans()):
        el = st.floats(-R_MAX, R_MAX)
        r = draw(hnp.arrays(np.float64, (steps, n), elements=el))
        y = draw(hnp.arrays(np.float64, (steps, n), elements=el))
        return r, y
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    amp = draw(st.sampled_from([1e-6, 1e-2, 1.0, 10.0]))
    t = np.arange(steps)[:, None] * 1e-2
    r = amp * np.sin(t * rng.uniform(0.1, 10.0, n) + rng.uniform(0.0, 6.3, n))
    noise = amp * rng.uniform(0.0, 0.5) * rng.standard_normal((steps, n))
    jumps = np.where(rng.random((steps, n)) < 0.02, rng.uniform(-10 * amp, 10 * amp), 0.0)
    y = r + noise + jumps
    return np.clip(r, -R_MAX, R_MAX), np.clip(y, -R_MAX, R_MAX)


@st.composite
def controller_cases(draw: st.DrawFn, min_steps: int = 50, max_steps: int = 300) -> tuple:
    """(ControllerConfig, gains, r, y): a controller type and options, 1-3 loops, h, L, a run."""
    ctype = draw(st.sampled_from(CTYPES))
    alpha_integral = draw(st.sampled_from(['inside', 'outside']))
    n = draw(st.integers(1, 3))
    gains = draw(st.lists(_gains(), min_size=n, max_size=n))
    # Physical sample times (10 us .. 1 s). ControllerConfig accepts any finite h > 0, but for
    # h < ~1 / DBL_MAX (subnormal h) h^-mu overflows to inf and de becomes inf/NaN.
    h = draw(st.one_of(st.sampled_from([1e-3, 1e-5, 1.0]), st.floats(1e-5, 1.0)))
    memory = draw(st.one_of(st.just(100), st.integers(1, 150)))
    steps = draw(st.integers(min_steps, max_steps))
    r, y = draw(signals(steps, n))
    return ControllerConfig(ctype, h=h, memory=memory, alpha_integral=alpha_integral), gains, r, y


def _run(ctrl: FostController, r: np.ndarray, y: np.ndarray) -> np.ndarray:
    """All step outputs, shape (steps, 8, N)."""
    return np.stack([ctrl.step(r[k], y[k]).array for k in range(r.shape[0])])


def _u_bound(ctrl: FostController) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(I_max, kupd, kupi I_max)`` per loop, ``I_max = h^lam sum_i |w_i|``, effective lam."""
    h, mem = ctrl.config.h, ctrl.config.memory
    _, lam = ctrl.orders
    i_max = np.array([h**lv * np.abs(gl_weights(-lv, mem)).sum() for lv in lam])
    kupd = np.array([g.kupd for g in ctrl.gains])
    kupi = np.array([g.kupi for g in ctrl.gains])
    return i_max, kupd, kupi * i_max


def _gl_run(orders: np.ndarray, memory: int, h: float, x: np.ndarray) -> np.ndarray:
    """Return the outputs of a fresh GLOperator fed ``x`` (steps, N) row by row, (steps, N)."""
    op = GLOperator(orders, memory, h)
    return np.stack([op.update(x[k]) for k in range(x.shape[0])])


def _gl_abs(orders: np.ndarray, memory: int, h: float, x: np.ndarray) -> np.ndarray:
    """``h^-g sum_{i<L} |w_i| |x_{k-i}|`` per step and channel (the dot product's condition)."""
    out = np.empty_like(x)
    for c, g in enumerate(orders):
        w = np.abs(gl_weights(g, memory))
        out[:, c] = h ** (-g) * np.convolve(np.abs(x[:, c]), w)[: x.shape[0]]
    return out


# ------------------------------------------------------------------------------ fuzzy layers
@settings(_BASE, max_examples=100)
@given(finite_vec, finite_vec)
def test_fuzzy_outputs_inside_universes(e: np.ndarray, de: np.ndarray) -> None:
    """For any finite E, DE (even +-1e308, subnormals) U is in [-1, 1] and alpha in [0, 1]."""
    n = min(e.size, de.size)
    e, de = e[:n], de[:n]
    u = np.asarray(LAYER1.evaluate(e, de))
    alpha = np.asarray(LAYER2.evaluate(e, de))
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(alpha))
    assert np.all((-1.0 <= u) & (u <= 1.0)), u
    assert np.all((0.0 <= alpha) & (alpha <= 1.0)), alpha


@settings(_BASE, max_examples=100)
@given(finite_vec, finite_vec)
def test_layer1_odd_symmetry(e: np.ndarray, de: np.ndarray) -> None:
    """Layer I is odd: U(-E, -DE) = -U(E, DE) to 1e-12 (Table 2 is antisymmetric)."""
    n = min(e.size, de.size)
    e, de = e[:n], de[:n]
    u = np.asarray(LAYER1.evaluate(e, de))
    u_neg = np.asarray(LAYER1.evaluate(-e, -de))
    np.testing.assert_allclose(u_neg, -u, rtol=0.0, atol=1e-12)


@settings(_BASE, max_examples=100)
@given(finite_vec, finite_vec)
def test_fuzzy_saturation_equals_universe_edge(e: np.ndarray, de: np.ndarray) -> None:
    """Inputs beyond [-1, 1] give exactly the output at the universe edge (both layers)."""
    n = min(e.size, de.size)
    e, de = e[:n], de[:n]
    # The edge is written independently of np.clip: sign(x) where |x| > 1, else x itself.
    e_edge = np.where(np.abs(e) > 1.0, np.sign(e), e)
    de_edge = np.where(np.abs(de) > 1.0, np.sign(de), de)
    for layer in (LAYER1, LAYER2):
        np.testing.assert_array_equal(layer.evaluate(e, de), layer.evaluate(e_edge, de_edge))


@settings(_BASE, max_examples=60)
@given(
    finite_vec,
    st.integers(0, 15),
    st.sampled_from(['E', 'DE']),
    st.sampled_from([math.nan, -math.nan]),
)
def test_fuzzy_nan_raises(x: np.ndarray, where: int, arg: str, nan: float) -> None:
    """A NaN anywhere in E or DE raises ValueError (naming it) instead of returning NaN."""
    bad = x.copy()
    bad[where % bad.size] = nan
    good = np.zeros_like(x)
    args = (bad, good) if arg == 'E' else (good, bad)
    for layer in (LAYER1, LAYER2):
        with pytest.raises(ValueError, match=rf'^{arg} must'):
            layer.evaluate(*args)


@settings(_BASE, max_examples=40)
@given(st.sampled_from([math.inf, -math.inf]), finite, st.booleans())
def test_fuzzy_infinite_inputs_saturate_not_nan(inf: float, other: float, first: bool) -> None:
    """+-inf in E or DE gives a finite output, the universe-edge one (documented saturation)."""
    edge = math.copysign(1.0, inf)
    other_edge = other if abs(other) <= 1.0 else math.copysign(1.0, other)
    if first:
        args, edge_args = (inf, other), (edge, other_edge)
    else:
        args, edge_args = (other, inf), (other_edge, edge)
    for layer in (LAYER1, LAYER2):
        out = layer.evaluate(*args)
        assert math.isfinite(out)
        assert out == layer.evaluate(*edge_args)


@settings(_BASE, max_examples=50)
@given(finite_vec, finite_vec)
def test_fuzzy_kernel_equals_numpy_layer(e: np.ndarray, de: np.ndarray) -> None:
    """The scalar kernel mamdani_eval equals MamdaniLayer.evaluate to 1e-12 for finite inputs."""
    n = min(e.size, de.size)
    e, de = e[:n], de[:n]
    work = np.zeros((1, 3 * 7))
    for layer in (LAYER1, LAYER2):
        lo, hi = layer.universe_in
        ref = np.asarray(layer.evaluate(e, de))
        got = np.array(
            [
                mamdani_eval(
                    float(a), float(b), lo, hi, layer.centres_in, layer.k_in, layer.grid,
                    layer.mf_out, layer.rules, layer.centre_out, work, 0,
                )
                for a, b in zip(e, de, strict=True)
            ]
        )
        np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12)


# ------------------------------------------------------------------------------ controllers
@settings(_BASE, max_examples=30)
@given(controller_cases(), st.sampled_from(['kernel', 'numpy']))
def test_controller_outputs_finite_and_bounded(case: tuple, backend: str) -> None:
    """Every field is finite, |U| <= 1, 0 <= alpha <= 1 and |u| <= alpha (kupd + kupi I_max).

    ``I_max = h^lam sum_i |w_i|`` (weights of order -lam, effective lam) bounds the GL integral
    of any history with ``|U| <= 1`` (also of ``alpha U``). With alpha inside the integral the
    bound is ``alpha kupd + kupi I_max``. Slack ``(L + 8) eps`` relative (rounding of a
    length-L dot product and three products) plus the smallest normal absolute (subnormal
    gains).
    """
    cfg, gains, r, y = case
    ctrl = FostController(cfg, gains, backend=backend)
    out = _run(ctrl, r, y)
    assert np.all(np.isfinite(out)), 'non-finite output'
    f = {name: out[:, k, :] for k, name in enumerate(STEP_FIELDS)}
    assert np.all(np.abs(f['U']) <= 1.0)
    assert np.all((0.0 <= f['alpha']) & (f['alpha'] <= 1.0))
    if cfg.controller_type is ControllerType.FOFPID:
        assert np.all(f['alpha'] == 1.0)
    i_max, kupd, kupi_i = _u_bound(ctrl)
    slack = 1.0 + (cfg.memory + 8) * EPS
    tiny = np.finfo(np.float64).tiny
    assert np.all(np.abs(f['integral']) <= i_max * slack + tiny)
    if cfg.alpha_integral == 'inside':
        bound = (f['alpha'] * kupd + kupi_i) * slack + tiny
    else:
        bound = f['alpha'] * (kupd + kupi_i) * slack + tiny
    excess = np.abs(f['u']) - bound
    assert np.all(excess <= 0.0), f'|u| exceeds its bound by {excess.max():.3e}'


def _de_condition(ctrl: FostController, e: np.ndarray) -> np.ndarray:
    """Condition ``h^-mu sum_i |w_i| |e_{k-i}|`` of the GL derivative, shape (steps, N).

    The rounding error of ``de`` is at most about ``(L + 2) eps`` times this.
    """
    h, mem = ctrl.config.h, ctrl.config.memory
    mu, _ = ctrl.orders
    return np.stack(
        [
            h ** (-m) * np.convolve(np.abs(e[:, i]), np.abs(gl_weights(m, mem)))[: e.shape[0]]
            for i, m in enumerate(mu)
        ],
        axis=1,
    )


#: Ill-conditioned DE (GL sum of a constant error at mu ~ 1 cancels): backends differ ~1e-8.
_ILL_CONDITIONED = (
    ControllerConfig('fostfpid'),
    [JointGains(0.0, 49.5, 1.0, 1.0, 0.999999, 0.5)],
    np.full((300, 1), 1000.0),
    np.zeros((300, 1)),
)


#: (alpha_integral, gl_scheme) of the controller property tests.
_OPTIONS = [('outside', 'direct'), ('inside', 'direct'), ('outside', 'blocked'),
            ('inside', 'blocked')]


@settings(_BASE, max_examples=25)
@given(controller_cases(max_steps=200), st.sampled_from(_OPTIONS))
@example(_ILL_CONDITIONED, ('outside', 'direct'))
def test_controller_kernel_equals_numpy(case: tuple, options: tuple[str, str]) -> None:
    """The kernel backend equals the numpy backend to 1e-10 of each field's reachable magnitude.

    For every ``alpha_integral`` (the integral of ``alpha U`` and ``u = alpha kupd U + kupi I``
    inside) and both GL schemes of the kernel.

    Scales per loop (at least 1): ``max |e|``; for ``de`` the GL condition
    :func:`_de_condition`; 1 for ``E``, ``DE``, ``U``, ``alpha``; ``I_max`` for the integral;
    ``kupd + kupi I_max`` for ``u`` (not its value, which may be a cancellation). The backends
    differ only in the order of summation (sequential kernel loops vs numpy's pairwise sums).

    Stage by stage, always: ``de`` to 1e-10 of its condition; ``E``, ``DE``, ``u`` from the
    kernel's own signals exactly; ``U``, ``alpha`` = the numpy layers at the kernel's ``E``,
    ``DE`` to 1e-12; the integral = the numpy GL of the kernel's ``U`` to 1e-10 ``I_max``.
    End to end (every field against the numpy run) unless ``DE`` is ill-determined at some
    step, i.e. ``kd (L + 2) eps cond(de) > 1e-13`` while ``kd de`` is not safely saturated:
    with ``mu`` near 1 the GL sum of a near-constant error cancels (``|sum w_i| << sum
    |w_i|``), so the two summation orders can give ``DE`` that differ by ~1e-8 (e.g.
    ``mu = 0.999999``, constant ``e``, :data:`_ILL_CONDITIONED`): rounding, not a bug.
    """
    cfg, gains, r, y = case
    inside = options[0] == 'inside'
    cfg = dataclasses.replace(cfg, alpha_integral=options[0], gl_scheme=options[1])
    kernel = FostController(cfg, gains, backend='kernel')
    a = _run(kernel, r, y)
    b = _run(FostController(cfg, gains, backend='numpy'), r, y)
    f = {name: a[:, k, :] for k, name in enumerate(STEP_FIELDS)}
    g = np.array([x.as_tuple() for x in gains])
    mem, h = cfg.memory, cfg.h
    np.testing.assert_array_equal(f['e'], r - y)
    cond = _de_condition(kernel, f['e'])
    assert np.all(np.abs(f['de'] - b[:, 1, :]) <= 1e-10 * np.maximum(1.0, cond))
    lo, hi = cfg.layer1.universe_in
    np.testing.assert_array_equal(f['E'], np.clip(g[:, 0] * f['e'], lo, hi))
    np.testing.assert_array_equal(f['DE'], np.clip(g[:, 1] * f['de'], lo, hi))
    np.testing.assert_allclose(f['U'], kernel.layer1.evaluate(f['E'], f['DE']), rtol=0, atol=1e-12)
    if cfg.controller_type is not ControllerType.FOFPID:
        alpha = kernel.layer2.evaluate(f['E'], f['DE'])
        np.testing.assert_allclose(f['alpha'], alpha, rtol=0, atol=1e-12)
    _, lam = kernel.orders
    i_max, kupd, kupi_i = _u_bound(kernel)
    k_max = kupd + kupi_i  # a scale of u (its bound with alpha = 1)
    integral = _gl_run(-lam, mem, h, f['alpha'] * f['U'] if inside else f['U'])
    assert np.all(np.abs(f['integral'] - integral) <= 1e-10 * np.maximum(1.0, i_max))
    if inside:
        u = f['alpha'] * (g[:, 2] * f['U']) + g[:, 3] * f['integral']
    else:
        u = f['alpha'] * (g[:, 2] * f['U'] + g[:, 3] * f['integral'])
    np.testing.assert_array_equal(f['u'], u)
    de_err = g[:, 1] * (mem + 2) * EPS * cond  # bound on |DE_kernel - DE_numpy| before sat
    if np.any((de_err > 1e-13) & (np.abs(g[:, 1] * f['de']) < 1.0 + de_err)):
        return  # DE ill-conditioned: end-to-end agreement is not a property of the code
    scales = np.stack(
        [np.abs(f['e']).max(axis=0), cond.max(axis=0), *np.ones((4, g.shape[0])), i_max, k_max]
    )
    worst = np.abs(a - b) / np.maximum(1.0, scales)[None]
    k, j, i = np.unravel_index(int(np.argmax(worst)), worst.shape)
    assert worst.max() <= 1e-10, (
        f'field {STEP_FIELDS[j]} loop {i} step {k}: kernel {a[k, j, i]!r} numpy {b[k, j, i]!r}'
    )


def _state(ctrl: FostController) -> tuple[np.ndarray, ...]:
    p = pack(ctrl)
    return (p.ebuf.copy(), p.ubuf.copy(), p.pos.copy(), p.gains.copy())


@settings(_BASE, max_examples=25)
@given(
    controller_cases(min_steps=20, max_steps=120),
    st.sampled_from(['kernel', 'numpy']),
    st.floats(0.0, 1.0),
    st.sampled_from(['r', 'y']),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.integers(0, 2),
)
def test_controller_nan_rejected_state_unchanged(
    case: tuple, backend: str, frac: float, arg: str, bad: float, loop: int
) -> None:
    """NaN/inf mid-run raises ValueError, state unchanged: later steps equal a clean run's."""
    cfg, gains, r, y = case
    ctrl = FostController(cfg, gains, backend=backend)
    clean = FostController(cfg, gains, backend=backend)
    k_bad = int(frac * (r.shape[0] - 1))
    for k in range(r.shape[0]):
        if k == k_bad:
            before = _state(ctrl)
            rb, yb = r[k].copy(), y[k].copy()
            (rb if arg == 'r' else yb)[loop % rb.size] = bad
            with pytest.raises(ValueError, match=rf'^{arg} must be finite'):
                ctrl.step(rb, yb)
            for x0, x1 in zip(before, _state(ctrl), strict=True):
                np.testing.assert_array_equal(x1, x0)
        np.testing.assert_array_equal(ctrl.step(r[k], y[k]).array, clean.step(r[k], y[k]).array)


# ------------------------------------------------------------------------------ GL operator
orders_strategy = st.one_of(st.floats(-1.0, 1.0), st.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0]))
h_strategy = st.one_of(st.sampled_from([1e-3, 1.0]), st.floats(1e-4, 1.0))
seq_elements = st.floats(-1e6, 1e6)


@st.composite
def gl_cases(draw: st.DrawFn) -> tuple[np.ndarray, int, float, int]:
    """(orders (N,), memory L, h, steps)."""
    n = draw(st.integers(1, 3))
    orders = np.array(draw(st.lists(orders_strategy, min_size=n, max_size=n)))
    memory = draw(st.one_of(st.just(100), st.integers(1, 150)))
    return orders, memory, draw(h_strategy), draw(st.integers(1, 250))


@settings(_BASE, max_examples=40)
@given(gl_cases(), st.data())
def test_gl_linearity(case: tuple, data: st.DataObject) -> None:
    """D(a x + b y) = a D x + b D y within the dot-product forward-error bound.

    Both sides are length-L dot products (plus a few products/sums), each within
    ``(L + 4) eps`` of ``h^-g sum |w_i| (|a x_i| + |b y_i|)``, so their gap is at most twice that;
    ``8 (L + 4) eta max(1, h^-g)`` covers absolute rounding once products underflow.
    """
    orders, memory, h, steps = case
    n = orders.size
    x = data.draw(hnp.arrays(np.float64, (steps, n), elements=seq_elements))
    y = data.draw(hnp.arrays(np.float64, (steps, n), elements=seq_elements))
    a = data.draw(st.floats(-1e3, 1e3))
    b = data.draw(st.floats(-1e3, 1e3))
    lhs = _gl_run(orders, memory, h, a * x + b * y)
    rhs = a * _gl_run(orders, memory, h, x) + b * _gl_run(orders, memory, h, y)
    cond = _gl_abs(orders, memory, h, np.abs(a * x) + np.abs(b * y))
    tol = 2 * (memory + 4) * EPS * cond + 8 * (memory + 4) * ETA * np.maximum(1.0, h**-orders)
    gap = np.abs(lhs - rhs)
    assert np.all(gap <= tol), f'worst gap/tol {(gap / tol).max():.3e}'


@settings(_BASE, max_examples=40)
@given(gl_cases(), st.integers(0, 300), st.data())
def test_gl_time_invariance_zero_prefix(case: tuple, prefix: int, data: st.DataObject) -> None:
    """Prefixing P zeros shifts the output by P samples exactly (zeros before, bitwise equal)."""
    orders, memory, h, steps = case
    x = data.draw(hnp.arrays(np.float64, (steps, orders.size), elements=seq_elements))
    ref = _gl_run(orders, memory, h, x)
    shifted = _gl_run(orders, memory, h, np.concatenate([np.zeros((prefix, orders.size)), x]))
    np.testing.assert_array_equal(shifted[:prefix], 0.0)
    np.testing.assert_array_equal(shifted[prefix:], ref)


@settings(_BASE, max_examples=30)
@given(gl_cases(), st.integers(0, 200), st.data())
def test_gl_short_memory_forgets(case: tuple, prefix: int, data: st.DataObject) -> None:
    """Two inputs that agree on their last L samples give bitwise the same output (memory L)."""
    orders, memory, h, steps = case
    n = orders.size
    hist = hnp.arrays(np.float64, (prefix, n), elements=seq_elements)
    common = data.draw(hnp.arrays(np.float64, (steps, n), elements=seq_elements))
    xa = np.concatenate([data.draw(hist), common])
    xb = np.concatenate([data.draw(hist), common])
    ya = _gl_run(orders, memory, h, xa)
    yb = _gl_run(orders, memory, h, xb)
    start = prefix + memory - 1  # from here the last L samples lie in the common tail
    np.testing.assert_array_equal(ya[start:], yb[start:])


@settings(_BASE, max_examples=30)
@given(gl_cases(), st.data())
def test_gl_order_zero_is_identity(case: tuple, data: st.DataObject) -> None:
    """Order 0 returns its input exactly (w = [1, 0, ...], h^0 = 1) for any L and h."""
    orders, memory, h, steps = case
    el = st.floats(allow_nan=False, allow_infinity=False)
    x = data.draw(hnp.arrays(np.float64, (steps, orders.size), elements=el))
    np.testing.assert_array_equal(_gl_run(np.zeros(orders.size), memory, h, x), x)


# ------------------------------------------------------------------------------ metrics
@st.composite
def metric_cases(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(r, theta, u, h): shape (n, links), theta equal to r on a drawn mask."""
    shape = (draw(st.integers(1, 200)), draw(st.integers(1, 3)))
    el = st.floats(-1e6, 1e6)
    r = draw(hnp.arrays(np.float64, shape, elements=el))
    other = draw(hnp.arrays(np.float64, shape, elements=el))
    same = draw(hnp.arrays(np.bool_, shape))
    u = draw(hnp.arrays(np.float64, shape, elements=st.floats(-200.0, 200.0)))
    h = draw(st.one_of(st.sampled_from([1e-3, 1.0]), st.floats(1e-6, 1.0)))
    return r, np.where(same, r, other), u, h


@settings(_BASE, max_examples=60)
@given(metric_cases())
def test_metrics_nonnegative_and_iae_zero_iff_exact_tracking(case: tuple) -> None:
    """IAE, IACCO >= 0, and IAE_i == 0 exactly when r_i == theta_i at every sample.

    Precondition: no single term ``h |r - theta|`` underflows to 0 (a subnormal difference times
    ``h < 1``), else IAE can be 0 with r != theta in floating point.
    """
    r, theta, u, h = case
    d = np.abs(r - theta)
    assume(np.all((d == 0.0) | (h * d > 0.0)))
    m = compute_metrics(r, theta, u, h)
    assert np.all(m.iae >= 0.0) and np.all(m.iacco >= 0.0)
    assert m.iae_total >= 0.0 and m.iacco_total >= 0.0 and m.obf >= 0.0
    np.testing.assert_array_equal(m.iae == 0.0, np.all(r == theta, axis=0))
    assert (m.iae_total == 0.0) == bool(np.all(r == theta))


@settings(_BASE, max_examples=40)
@given(metric_cases(), st.floats(1e-3, 1e3))
def test_metrics_linear_in_h(case: tuple, c: float) -> None:
    """Every index at sample time c h is c times the index at h (to 1e-14 relative).

    Each index is ``h`` times a sum that does not depend on ``h`` (then summed over <= 3 links
    and weighted): at most ~10 roundings apart, all terms non-negative. Plus ``8 (1 + c) eta``
    absolute: a subnormal index (e.g. ``h |r - theta| = 1e-3 * 2.2e-308``) has no relative
    precision, only an absolute granule ``eta``.
    """
    r, theta, u, h = case
    m1 = compute_metrics(r, theta, u, h)
    m2 = compute_metrics(r, theta, u, c * h)
    for name in ('iae', 'iacco', 'obf_per_link', 'iae_total', 'iacco_total', 'obf'):
        np.testing.assert_allclose(
            getattr(m2, name), c * getattr(m1, name), rtol=1e-14, atol=8 * (1 + c) * ETA
        )


@settings(_BASE, max_examples=40)
@given(metric_cases())
def test_obf_is_weighted_sum(case: tuple) -> None:
    """OBF = 0.999 IAE + 0.001 IACCO per link and in total (eq. 47 default weights)."""
    r, theta, u, h = case
    m = compute_metrics(r, theta, u, h)
    assert (W1, W2) == (0.999, 0.001)
    np.testing.assert_allclose(m.obf_per_link, 0.999 * m.iae + 0.001 * m.iacco, rtol=4 * EPS)
    np.testing.assert_allclose(m.obf, 0.999 * m.iae_total + 0.001 * m.iacco_total, rtol=4 * EPS)
    np.testing.assert_allclose(m.obf, m.obf_per_link.sum(), rtol=1e-14, atol=8 * ETA)


# ------------------------------------------------------------------------------ plant
angles = hnp.arrays(np.float64, 3, elements=st.floats(-10.0, 10.0))
#: |qd| <= 20 rad/s: one step with any admissible torque then stays far below max_velocity.
rates = hnp.arrays(np.float64, 3, elements=st.floats(-20.0, 20.0))
#: Torques within the default effort limit (N·m).
torques = hnp.arrays(np.float64, 3, elements=st.floats(-200.0, 200.0))
params_strategy = st.one_of(
    st.just(ArmParams()),
    st.builds(
        ArmParams,
        *(st.floats(1e-2, 10.0) for _ in range(3)),
        *(st.floats(0.05, 2.0) for _ in range(3)),
        st.floats(0.0, 20.0),
    ),
)


@settings(_BASE, max_examples=60)
@given(angles, rates, torques, params_strategy)
def test_plant_dynamics_finite_and_mass_matrix_spd(
    q: np.ndarray, qd: np.ndarray, tau: np.ndarray, p: ArmParams
) -> None:
    """D(q) is symmetric positive definite and forward_dynamics is finite and solves eq. 1."""
    d = mass_matrix(q, p)
    # D12/D21 (eqs. 3, 5) are the same sum grouped differently; every term is at most
    # 2 M Lsum^2 (M = total mass, Lsum = total length), which bounds their rounding gap. Not
    # eps max|D|: when the arm folds back the sums cancel and |D| can be far below their terms.
    m_tot, l_tot = p.m1 + p.m2 + p.m3, p.l1 + p.l2 + p.l3
    np.testing.assert_allclose(d, d.T, rtol=0, atol=16 * EPS * m_tot * l_tot**2)
    assert np.linalg.eigvalsh(0.5 * (d + d.T)).min() > 0.0
    np.linalg.cholesky(d)
    acc = forward_dynamics(q, qd, tau, p)
    assert acc.shape == (3,) and np.all(np.isfinite(acc))
    # Eq. 1 residual; a backward-stable solve leaves ~eps |D| |acc| (plus the rhs rounding).
    terms = (centrifugal(q, qd, p), coriolis(q, qd, p), gravity(q, p))
    residual = d @ acc + sum(terms) - tau
    scale = np.abs(d) @ np.abs(acc) + sum(np.abs(t) for t in terms) + np.abs(tau)
    assert np.all(np.abs(residual) <= 1e-12 * scale + ETA), residual


@st.composite
def plant_cases(draw: st.DrawFn) -> tuple[PlantConfig, np.ndarray, np.ndarray]:
    """(config with a random effort limit, q0, qd0)."""
    limit = draw(st.one_of(st.just(200.0), st.floats(1e-3, 200.0)))
    return PlantConfig(effort_limit=limit), draw(angles), draw(rates)


@settings(_BASE, max_examples=40)
@given(plant_cases(), hnp.arrays(np.float64, 3, elements=finite))
def test_plant_step_saturates_torque(case: tuple, tau: np.ndarray) -> None:
    """Plant.step applies clip(tau, +-limit) for any finite tau: same state as stepping that."""
    cfg, q0, qd0 = case
    lim = cfg.effort_limit
    expected = np.where(tau > lim, lim, np.where(tau < -lim, -lim, tau))
    a = Plant(cfg, q0, qd0)
    b = Plant(cfg, q0, qd0)
    applied = a.step(tau)
    assert np.all(np.abs(applied) <= lim)
    np.testing.assert_array_equal(applied, expected)
    b.step(expected)
    np.testing.assert_array_equal(a.state, b.state)


@settings(_BASE, max_examples=40)
@given(
    plant_cases(),
    torques,
    st.integers(0, 2),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.integers(0, 3),
)
def test_plant_rejects_nonfinite_torque(
    case: tuple, tau: np.ndarray, where: int, bad: float, warmup: int
) -> None:
    """A NaN/inf torque raises ValueError and leaves state and time as if it never happened."""
    cfg, q0, qd0 = case
    a = Plant(cfg, q0, qd0)
    b = Plant(cfg, q0, qd0)
    for _ in range(warmup):
        a.step(tau)
        b.step(tau)
    state, k = a.state, a.k
    tb = tau.copy()
    tb[where] = bad
    with pytest.raises(ValueError, match=r'^tau .* must be finite'):
        a.step(tb)
    np.testing.assert_array_equal(a.state, state)
    assert a.k == k
    a.step(tau)
    b.step(tau)
    np.testing.assert_array_equal(a.state, b.state)
    assert a.t == b.t
