"""Tests of the FOSTFPID / FOFPID / IOSTFPID controllers (``fost_controller.core.controllers``).

Oracles: the controller relations of eqs. 36, 41 and 42 (IOSTFPID = FOSTFPID at mu = lam = 1,
FOFPID = FOSTFPID without alpha), closed-form GL partial sums
``sum_{i<=n} (-1)^i binom(g, i) = (-1)^n binom(g - 1, n)`` for a constant error, direct GL sums
over the recorded signals, the numpy reference path against the numba kernel, a plain-Python
sequential sum against ``gl_dot`` (bit for bit), and the kernel run as plain Python
(``NUMBA_DISABLE_JIT=1``) against the compiled one. The closed forms are those of eq. 41 as
printed (``alpha_integral='outside'``, named where a test depends on it); the ``'inside'``
variant is tested against its own hand-built form in ``test_controller_options.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fost_controller.core.controllers import (
    GAIN_MAX,
    STEP_FIELDS,
    ControllerConfig,
    ControllerType,
    FostController,
    JointGains,
    Packed,
    StepResult,
    pack,
)
from fost_controller.core.fuzzy import MamdaniConfig, make_layer1, make_layer2
from fost_controller.core.gl import gl_weights
from fost_controller.core.kernel_layout import FLAG_ALPHA_INSIDE, KIND_IOSTFPID, N_OUT
from fost_controller.core.kernels_controller import controller_step, set_loop_gains
from fost_controller.core.kernels_gl import gl_dot
from scipy.special import binom

H = 1e-3
#: eq. 41 as printed: alpha outside the integral (the closed forms below are written for it).
PRINTED = 'outside'
PKG_ROOT = Path(__file__).resolve().parents[1]


def _random_gains(rng: np.random.Generator, n: int) -> list[JointGains]:
    return [
        JointGains(
            kp=rng.uniform(0.5, 20.0),
            kd=rng.uniform(1e-3, 0.2),
            kupd=rng.uniform(1.0, 100.0),
            kupi=rng.uniform(1.0, 200.0),
            mu=rng.uniform(0.05, 0.95),
            lam=rng.uniform(0.05, 0.95),
        )
        for _ in range(n)
    ]


def _random_sequence(rng: np.random.Generator, steps: int, n: int) -> tuple[np.ndarray, ...]:
    """Make references and measurements with small (unsaturated) and large errors."""
    t = np.arange(steps)[:, None] * H
    r = np.sin(0.2 * np.pi * t + np.linspace(0, 2, n)[None, :])
    scale = np.where(rng.random((steps, 1)) < 0.2, 0.5, 0.02)
    y = r + scale * rng.standard_normal((steps, n))
    return r, y


def _run(ctrl: FostController, r: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([ctrl.step(r[k], y[k]).array for k in range(r.shape[0])])


def test_iostfpid_equals_fostfpid_at_unit_orders() -> None:
    """IOSTFPID ignores mu/lam in its gains and equals FOSTFPID run with mu = lam = 1."""
    rng = np.random.default_rng(21)
    gains = _random_gains(rng, 3)
    unit = [JointGains(g.kp, g.kd, g.kupd, g.kupi, 1.0, 1.0) for g in gains]
    r, y = _random_sequence(rng, 300, 3)
    io = FostController(ControllerConfig('iostfpid'), gains)
    fo = FostController(ControllerConfig('fostfpid'), unit)
    np.testing.assert_array_equal(_run(io, r, y), _run(fo, r, y))
    np.testing.assert_array_equal(io.orders[0], np.ones(3))
    np.testing.assert_array_equal(io.orders[1], np.ones(3))
    assert io.gains == tuple(gains)


@pytest.mark.parametrize('backend', ['kernel', 'numpy'])
def test_fofpid_is_fostfpid_without_alpha(backend: str) -> None:
    """FOFPID has alpha = 1 and u = kupd U + kupi I with the same U, I as FOSTFPID (eq. 36)."""
    rng = np.random.default_rng(22)
    gains = _random_gains(rng, 3)
    r, y = _random_sequence(rng, 250, 3)
    fo = _run(FostController(ControllerConfig('fofpid', alpha_integral=PRINTED), gains,
                             backend=backend), r, y)
    st = _run(FostController(ControllerConfig('fostfpid', alpha_integral=PRINTED), gains,
                             backend=backend), r, y)
    np.testing.assert_array_equal(fo[:, 5], 1.0)
    np.testing.assert_array_equal(fo[:, :5], st[:, :5])
    np.testing.assert_array_equal(fo[:, 6], st[:, 6])
    kupd = np.array([g.kupd for g in gains])
    kupi = np.array([g.kupi for g in gains])
    np.testing.assert_allclose(fo[:, 7], kupd * st[:, 4] + kupi * st[:, 6], rtol=1e-13)
    np.testing.assert_allclose(st[:, 7], st[:, 5] * fo[:, 7], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('backend', ['kernel', 'numpy'])
def test_constant_error_closed_forms(backend: str) -> None:
    """Constant e: de and the integral follow the closed-form GL partial sums, u = alpha(...).

    With e = c from k = 0 (zero before), ``D^mu e = h^-mu c (-1)^k binom(mu - 1, k)`` and, with
    kd = 0 so that U = U0 is constant, ``I_k = h^lam U0 (-1)^n binom(-lam - 1, n)``,
    n = min(k, L - 1) (the short memory stops the growth after L samples).
    """
    c, mu, lam, mem = 0.04, 0.6, 0.7, 100
    g = JointGains(kp=10.0, kd=0.0, kupd=30.0, kupi=80.0, mu=mu, lam=lam)
    ctrl = FostController(ControllerConfig('fostfpid', memory=mem, alpha_integral=PRINTED), [g],
                          backend=backend)
    steps = 180
    out = _run(ctrl, np.full((steps, 1), c), np.zeros((steps, 1)))[:, :, 0]
    k = np.arange(steps)
    de_expected = H ** (-mu) * c * (-1.0) ** k * binom(mu - 1.0, k)
    de_expected[k >= mem] = H ** (-mu) * c * np.sum(gl_weights(mu, mem))
    np.testing.assert_allclose(out[:, 1], de_expected, rtol=1e-10)
    u0 = make_layer1().evaluate(c * 10.0, 0.0)
    alpha0 = make_layer2().evaluate(c * 10.0, 0.0)
    n = np.minimum(k, mem - 1)
    i_expected = H**lam * u0 * (-1.0) ** n * binom(-lam - 1.0, n)
    np.testing.assert_allclose(out[:, 4], u0, rtol=1e-13)
    np.testing.assert_allclose(out[:, 5], alpha0, rtol=1e-13)
    np.testing.assert_allclose(out[:, 6], i_expected, rtol=1e-10)
    np.testing.assert_allclose(out[:, 7], alpha0 * (30.0 * u0 + 80.0 * i_expected), rtol=1e-10)
    assert np.all(np.diff(out[:mem, 6]) > 0)  # the integral grows while the memory fills


def test_integer_integral_of_constant_error() -> None:
    """IOSTFPID with kd = 0 and constant e: I_k = h U0 min(k + 1, L) (rectangular sum)."""
    g = JointGains(kp=5.0, kd=0.0, kupd=1.0, kupi=1.0, mu=0.5, lam=0.5)
    ctrl = FostController(ControllerConfig('iostfpid', alpha_integral=PRINTED), [g])
    out = _run(ctrl, np.full((150, 1), -0.1), np.zeros((150, 1)))[:, :, 0]
    u0 = make_layer1().evaluate(-0.5, 0.0)
    np.testing.assert_allclose(out[:, 6], H * u0 * np.minimum(np.arange(150) + 1, 100), rtol=1e-12)
    np.testing.assert_allclose(out[1:, 1], 0.0, atol=1e-9)  # backward difference of a constant


@pytest.mark.parametrize('ctype', list(ControllerType))
def test_kernel_equals_numpy_reference(ctype: ControllerType) -> None:
    """The numba kernel equals the numpy path over a random 2000-step, 6-loop run to 1e-12.

    Relative to each signal's largest magnitude (de reaches ~2e3 at h^-1, u ~1e2): summation
    order differs between the kernel loops and numpy (measured: 2.2e-13 absolute on u, 3e-15
    scaled).
    """
    rng = np.random.default_rng(23)
    gains = _random_gains(rng, 6)
    r, y = _random_sequence(rng, 2000, 6)
    cfg = ControllerConfig(ctype)
    a = _run(FostController(cfg, gains, backend='kernel'), r, y)
    b = _run(FostController(cfg, gains, backend='numpy'), r, y)
    scale = np.maximum(1.0, np.abs(b).max(axis=0, keepdims=True))  # per signal and loop
    worst = (np.abs(a - b) / scale).max()
    assert worst <= 1e-12, f'max scaled difference {worst:.3e}'
    assert np.abs(a - b)[:, 4:6].max() <= 1e-12  # U and alpha (in [-1, 1]) absolutely


@pytest.mark.parametrize('memory', [5, 300])
def test_kernel_equals_numpy_reference_other_memories(memory: int) -> None:
    """Kernel == numpy path to 1e-12 also for a memory shorter than 8 and one beyond 128."""
    rng = np.random.default_rng(31)
    gains = _random_gains(rng, 4)
    r, y = _random_sequence(rng, 3 * memory + 60, 4)
    cfg = ControllerConfig('fostfpid', memory=memory)
    a = _run(FostController(cfg, gains, backend='kernel'), r, y)
    b = _run(FostController(cfg, gains, backend='numpy'), r, y)
    np.testing.assert_array_equal(a[:, 0], b[:, 0])
    scale = np.maximum(1.0, np.abs(b).max(axis=0, keepdims=True))
    assert (np.abs(a - b) / scale).max() <= 1e-12


def test_gl_dot_is_the_sequential_sum() -> None:
    """gl_dot is exactly the plain sum over j = 0..L-1 of w[j] buf[(p - j) % L], in j order.

    The order is part of the contract: closed-loop episodes (and the recorded tuning results)
    reproduce bit for bit only with it.
    """
    rng = np.random.default_rng(32)
    for mem in (1, 2, 7, 100, 131):
        w = rng.normal(size=(2, mem))
        buf = rng.normal(size=(2, mem)) * 10.0 ** rng.integers(-3, 4, size=(2, mem))
        for p in sorted({0, mem - 1, int(rng.integers(mem))}):
            for i in range(2):
                acc = 0.0
                for j in range(mem):
                    acc += float(w[i, j]) * float(buf[i, (p - j) % mem])
                assert gl_dot(w, buf, i, p) == acc


def test_controller_step_rejects_tables_not_7_terms() -> None:
    """controller_step raises ValueError on fuzzy tables with other than 7 terms."""
    p = list(pack(FostController(ControllerConfig(), _random_gains(np.random.default_rng(2), 1))))
    p[11], p[14] = np.zeros((2, 5)), np.zeros((2, 5, 101))
    p[15] = np.zeros((2, 5, 5), dtype=np.int64)
    with pytest.raises(ValueError, match='7 terms'):
        controller_step(0, 0.1, 0.0, *p, np.zeros((N_OUT, 1)))


def test_kernel_without_numba_equals_compiled() -> None:
    """With NUMBA_DISABLE_JIT=1 the kernels run as plain Python and give the same outputs."""
    rng = np.random.default_rng(24)
    gains = _random_gains(rng, 3)
    r, y = _random_sequence(rng, 40, 3)
    ref = _run(FostController(ControllerConfig(), gains), r, y)
    code = (
        'import json, sys, numpy as np\n'
        'from fost_controller.core.controllers import ControllerConfig, FostController, '
        'JointGains\n'
        'import fost_controller.core.kernels_controller as j\n'
        'assert not hasattr(j.controller_step_all, "py_func"), "jit not disabled"\n'
        'd = json.loads(sys.stdin.read())\n'
        'c = FostController(ControllerConfig(), [JointGains(*g) for g in d["g"]])\n'
        'out = [c.step(rk, yk).array.tolist() for rk, yk in zip(d["r"], d["y"])]\n'
        'print(json.dumps(out))\n'
    )
    payload = json.dumps({'g': [g.as_tuple() for g in gains], 'r': r.tolist(), 'y': y.tolist()})
    env = dict(
        os.environ,
        NUMBA_DISABLE_JIT='1',
        PYTHONPATH=os.pathsep.join([str(PKG_ROOT), os.environ.get('PYTHONPATH', '')]),
    )
    proc = subprocess.run(
        [sys.executable, '-c', code],
        input=payload,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    got = np.array(json.loads(proc.stdout))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('backend', ['kernel', 'numpy'])
@pytest.mark.parametrize('bad', ['r', 'y'])
def test_nonfinite_rejected_and_state_unchanged(backend: str, bad: str) -> None:
    """NaN/inf in r or y raises ValueError naming it, and later steps are as if it never came."""
    rng = np.random.default_rng(25)
    gains = _random_gains(rng, 3)
    r, y = _random_sequence(rng, 60, 3)
    ctrl = FostController(ControllerConfig(), gains, backend=backend)
    clean = FostController(ControllerConfig(), gains, backend=backend)
    _run(ctrl, r[:30], y[:30])
    _run(clean, r[:30], y[:30])
    for value in (np.nan, np.inf):
        rr, yy = r[30].copy(), y[30].copy()
        (rr if bad == 'r' else yy)[1] = value
        with pytest.raises(ValueError, match=f'{bad} must be finite'):
            ctrl.step(rr, yy)
    np.testing.assert_array_equal(_run(ctrl, r[30:], y[30:]), _run(clean, r[30:], y[30:]))


def test_wrong_shape_rejected() -> None:
    """Inputs r and y must have shape (N,)."""
    ctrl = FostController(ControllerConfig(), _random_gains(np.random.default_rng(0), 3))
    with pytest.raises(ValueError, match=r'r must have shape \(3,\)'):
        ctrl.step(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match=r'y must have shape \(3,\)'):
        ctrl.step(np.zeros(3), np.zeros((3, 1)))


@pytest.mark.parametrize('backend', ['kernel', 'numpy'])
def test_set_gains_keeps_history(backend: str) -> None:
    """After set_gains (orders changed too) de and I are GL sums over the *whole* recorded past."""
    rng = np.random.default_rng(26)
    g_old = _random_gains(rng, 3)
    g_new = _random_gains(rng, 3)
    r, y = _random_sequence(rng, 160, 3)
    ctrl = FostController(ControllerConfig(alpha_integral=PRINTED), g_old, backend=backend)
    before = _run(ctrl, r[:70], y[:70])
    ctrl.set_gains(1, g_new[1])
    ctrl.set_all_gains([g_old[0], g_new[1], g_new[2]])
    after = _run(ctrl, r[70:], y[70:])
    rec = np.concatenate([before, after])
    assert ctrl.gains == (g_old[0], g_new[1], g_new[2])
    for i, g in ((1, g_new[1]), (2, g_new[2])):
        wd = gl_weights(g.mu, 100)
        wi = gl_weights(-g.lam, 100)
        for k in range(70, 160):
            past = np.arange(k, k - 100, -1)
            ok = past >= 0
            e_hist = np.where(ok, rec[np.clip(past, 0, None), 0, i], 0.0)
            u_hist = np.where(ok, rec[np.clip(past, 0, None), 4, i], 0.0)
            assert rec[k, 1, i] == pytest.approx(H ** (-g.mu) * wd @ e_hist, rel=1e-10, abs=1e-9)
            assert rec[k, 6, i] == pytest.approx(H**g.lam * wi @ u_hist, rel=1e-10, abs=1e-12)
            u_f = make_layer1().evaluate(rec[k, 2, i], rec[k, 3, i])
            assert rec[k, 4, i] == pytest.approx(u_f, abs=1e-12)
            assert rec[k, 2, i] == pytest.approx(np.clip(g.kp * rec[k, 0, i], -1, 1), abs=1e-15)


@pytest.mark.parametrize('backend', ['kernel', 'numpy'])
def test_reset_behaves_like_new(backend: str) -> None:
    """reset() forgets the history and keeps the gains."""
    rng = np.random.default_rng(27)
    gains = _random_gains(rng, 3)
    r, y = _random_sequence(rng, 120, 3)
    ctrl = FostController(ControllerConfig(), gains, backend=backend)
    _run(ctrl, r, y)
    ctrl.reset()
    np.testing.assert_array_equal(
        _run(ctrl, r, y), _run(FostController(ControllerConfig(), gains, backend=backend), r, y)
    )


def test_step_result_copy_semantics() -> None:
    """step() returns owned data by default; copy=False views the buffer the next step reuses."""
    rng = np.random.default_rng(28)
    ctrl = FostController(ControllerConfig(), _random_gains(rng, 3))
    r, y = _random_sequence(rng, 3, 3)
    owned = ctrl.step(r[0], y[0])
    snapshot = owned.array.copy()
    view = ctrl.step(r[1], y[1], copy=False)
    first_view = view.u.copy()
    ctrl.step(r[2], y[2])
    np.testing.assert_array_equal(owned.array, snapshot)
    assert not np.array_equal(view.u, first_view)
    assert isinstance(owned, StepResult)
    assert tuple(owned.as_dict()) == STEP_FIELDS
    np.testing.assert_array_equal(owned.e, r[0] - y[0])
    twin = FostController(ControllerConfig(), ctrl.gains)
    ctrl.reset()
    u_only = ctrl.step_u(r[0], y[0])
    expected = twin.step(r[0], y[0]).u
    ctrl.step(r[1], y[1])  # must not overwrite the copy step_u returned
    np.testing.assert_array_equal(u_only, expected)


def test_pack_layout_and_fused_loop() -> None:
    """pack() has the documented layout; controller_step on it advances the controller itself."""
    rng = np.random.default_rng(29)
    gains = _random_gains(rng, 6)
    r, y = _random_sequence(rng, 150, 6)
    ctrl = FostController(ControllerConfig(), gains)
    p = pack(ctrl)
    assert isinstance(p, Packed)
    n, mem = 6, 100
    shapes = {
        'gains': (n, 6),
        'wd': (n, mem),
        'wi': (n, mem),
        'hd': (n,),
        'hi': (n,),
        'ebuf': (n, mem),
        'ubuf': (n, mem),
        'pos': (n,),
        'work': (n, 21),
        'fz_uin': (2,),
        'fz_cin': (2, 7),
        'fz_kin': (2,),
        'fz_grd': (2, 101),
        'fz_mf': (2, 7, 101),
        'fz_rul': (2, 7, 7),
        'fz_mid': (2,),
    }
    for name, shape in shapes.items():
        arr = getattr(p, name)
        assert arr.shape == shape, name
        assert arr.dtype == (np.int64 if name in ('pos', 'fz_rul') else np.float64), name
        assert arr.flags.c_contiguous, name
    assert p.kind == FLAG_ALPHA_INSIDE  # FOSTFPID (kind 0) with the default alpha inside
    np.testing.assert_array_equal(p.gains[:, 4], [g.mu for g in gains])
    np.testing.assert_allclose(p.hd, H ** -np.array([g.mu for g in gains]), rtol=1e-15)
    np.testing.assert_allclose(p.hi, H ** np.array([g.lam for g in gains]), rtol=1e-15)
    np.testing.assert_array_equal(p.fz_mid, [0.0, 0.5])
    ref = FostController(ControllerConfig(), gains, backend='numpy')
    out = np.zeros((N_OUT, n))
    for k in range(100):
        for i in range(n):
            controller_step(i, r[k, i], y[k, i], *p, out)
        np.testing.assert_allclose(out, ref.step(r[k], y[k]).array, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(p.pos, 100 % mem)
    snap = pack(ref)  # numpy backend: a snapshot with the same layout and state
    for name in ('gains', 'wd', 'wi', 'ebuf', 'ubuf', 'pos'):
        np.testing.assert_allclose(getattr(snap, name), getattr(p, name), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        ctrl.step(r[100], y[100]).array, ref.step(r[100], y[100]).array, rtol=1e-12, atol=1e-12
    )


def test_set_loop_gains_kernel_forces_unit_orders_for_iostfpid() -> None:
    """set_loop_gains writes gains, weights and scales, forcing mu = lam = 1 for IOSTFPID."""
    n, mem = 2, 100
    gains = np.zeros((n, 6))
    wd, wi = np.zeros((n, mem)), np.zeros((n, mem))
    hd, hi = np.zeros(n), np.zeros(n)
    set_loop_gains(0, 0, H, 1.0, 2.0, 3.0, 4.0, 0.3, 0.6, gains, wd, wi, hd, hi)
    set_loop_gains(1, KIND_IOSTFPID, H, 1.0, 2.0, 3.0, 4.0, 0.3, 0.6, gains, wd, wi, hd, hi)
    np.testing.assert_array_equal(gains, [[1, 2, 3, 4, 0.3, 0.6], [1, 2, 3, 4, 1, 1]])
    np.testing.assert_array_equal(wd[0], gl_weights(0.3, mem))
    np.testing.assert_array_equal(wi[1], np.ones(mem))
    np.testing.assert_allclose(hd, [H**-0.3, 1 / H], rtol=1e-15)
    np.testing.assert_allclose(hi, [H**0.6, H], rtol=1e-15)


@pytest.mark.parametrize(
    ('field', 'value', 'match'),
    [
        ('kp', -1.0, r'kp must be finite and in \[0, 1e\+06\]'),
        ('kd', np.nan, r'kd must be finite and in \[0, 1e\+06\]'),
        ('kupd', 2e6, r'kupd must be finite and in \[0, 1e\+06\]'),
        ('kupi', np.inf, r'kupi must be finite and in \[0, 1e\+06\]'),
        ('mu', 1.2, r'mu must be finite and in \[0, 1\]'),
        ('lam', -0.1, r'lam must be finite and in \[0, 1\]'),
        ('mu', True, r'mu must be a real number'),
        ('kp', '3', r'kp must be a real number'),
    ],
)
def test_invalid_gains_messages(field: str, value: object, match: str) -> None:
    """JointGains rejects out-of-range or non-numeric fields naming the field and the range."""
    values = {'kp': 1.0, 'kd': 0.1, 'kupd': 10.0, 'kupi': 10.0, 'mu': 0.5, 'lam': 0.5}
    values[field] = value
    with pytest.raises(ValueError, match=match):
        JointGains(**values)
    assert GAIN_MAX == 1e6


def test_gain_bounds_inclusive() -> None:
    """Gains at 0 and GAIN_MAX and orders at 0 and 1 are accepted."""
    JointGains(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    JointGains(GAIN_MAX, GAIN_MAX, GAIN_MAX, GAIN_MAX, 1.0, 1.0)
    assert JointGains.from_sequence([1, 2, 3, 4, 0.5, 0.25]).as_tuple() == (1, 2, 3, 4, 0.5, 0.25)


def test_config_validation() -> None:
    """ControllerConfig rejects unknown types, bad h/memory and mismatched fuzzy layers."""
    assert ControllerConfig('fofpid').controller_type is ControllerType.FOFPID
    with pytest.raises(ValueError, match='controller_type'):
        ControllerConfig('pid')
    with pytest.raises(ValueError, match='h must be'):
        ControllerConfig(h=0.0)
    with pytest.raises(ValueError, match='memory'):
        ControllerConfig(memory=0)
    with pytest.raises(ValueError, match='n_points'):
        ControllerConfig(layer2=MamdaniConfig(universe_out=(0.0, 1.0), n_points=51))
    with pytest.raises(ValueError, match='layer1 must be a MamdaniConfig'):
        ControllerConfig(layer1=None)  # type: ignore[arg-type]


def test_controller_argument_validation() -> None:
    """FostController and set_gains reject bad gains sequences, indices and backends."""
    g = JointGains(1.0, 0.1, 10.0, 10.0, 0.5, 0.5)
    with pytest.raises(ValueError, match='sequence of JointGains'):
        FostController(ControllerConfig(), g)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match='at least one'):
        FostController(ControllerConfig(), [])
    with pytest.raises(ValueError, match='backend'):
        FostController(ControllerConfig(), [g], backend='cuda')
    ctrl = FostController(ControllerConfig(), [g, g, g])
    with pytest.raises(ValueError, match=r'i must be an integer loop index in \[0, 2\]'):
        ctrl.set_gains(3, g)
    with pytest.raises(ValueError, match='must hold 3'):
        ctrl.set_all_gains([g, g])
    with pytest.raises(ValueError, match=r'gains\[1\] must be a JointGains'):
        ctrl.set_all_gains([g, (1, 2, 3, 4, 0.5, 0.5), g])  # type: ignore[list-item]
