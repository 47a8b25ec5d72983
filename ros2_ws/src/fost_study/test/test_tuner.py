"""Tests of the cuckoo-search tuner, ``fost_study.cuckoo_search`` (Yang & Deb 2009).

Independent answers used here: the known optima of the sphere and Rosenbrock functions, the
closed form of Mantegna's sigma evaluated with ``scipy.special.gamma``, the tail of the unit
symmetric stable law, ``P(|L| > x) ~ (2/pi) Gamma(beta) sin(pi beta/2) x^-beta`` (the condition
Mantegna's sigma is built to satisfy), and one iteration re-derived in the test from the
equations in the module docstring.

Convergence budgets (checked on 60 seeds while writing the tests; worst case in brackets):

* shifted sphere, D = 5, box [-5, 5]^5: 400 iterations = 20 025 evaluations reach
  ``f < 1e-6`` and ``max|x - x*| < 1e-3`` (worst f ~ 1e-11);
* Rosenbrock, D = 2, box [-5, 5]^2: 500 iterations = 25 025 evaluations reach
  ``f < 1e-8`` and ``max|x - 1| < 1e-3`` (worst f ~ 1e-12).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fost_controller.core.exact import pow_exact
from fost_study.cuckoo_search import (
    Bounds,
    CheckpointMismatchError,
    CuckooResult,
    CuckooSearch,
    CuckooSettings,
    levy_steps,
    mantegna_sigma,
)
from scipy.special import gamma as sp_gamma

SPHERE_CENTRE = np.array([1.0, -2.0, 0.5, 3.0, -4.0])


# -------------------------------------------------------------------- module-level objectives
# (module level so that ProcessPoolExecutor can pickle them)
def sphere(X: np.ndarray) -> np.ndarray:
    """Shifted sphere, minimum 0 at SPHERE_CENTRE."""
    return np.sum((X - SPHERE_CENTRE[: X.shape[1]]) ** 2, axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    """Rosenbrock function, minimum 0 at (1, ..., 1)."""
    return np.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2, axis=1)


def box(d: int, half: float = 5.0) -> Bounds:
    return Bounds(tuple(f'x{i}' for i in range(d)), (-half,) * d, (half,) * d)


class Recorder:
    """Objective wrapper recording every evaluated point."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn
        self.points: list[np.ndarray] = []

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Record X and return the wrapped objective's costs."""
        self.points.append(np.array(X, copy=True))
        return self.fn(X)


def same_run(a: CuckooResult, b: CuckooResult) -> bool:
    """Return whether two results agree in every field except wall-clock time."""
    return dataclasses.replace(a, wall_time_s=0.0) == dataclasses.replace(b, wall_time_s=0.0)


def load_ckpt(path: Path) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


# -------------------------------------------------------------------- Lévy flights
def test_mantegna_sigma_matches_closed_form() -> None:
    """mantegna_sigma equals the closed form (scipy's gamma) and 0.696574... at beta = 1.5."""
    for beta in (0.5, 1.0, 1.3, 1.5, 1.9):
        num = sp_gamma(1 + beta) * np.sin(np.pi * beta / 2)
        den = sp_gamma((1 + beta) / 2) * beta * 2 ** ((beta - 1) / 2)
        assert mantegna_sigma(beta) == pytest.approx((num / den) ** (1 / beta), rel=1e-13)
    # beta = 3/2 with Gamma(5/2) = 3 sqrt(pi) / 4 exactly
    closed = (3 * math.sqrt(math.pi) / 4 * math.sqrt(0.5) / (sp_gamma(1.25) * 1.5 * 2**0.25)) ** (
        2 / 3
    )
    assert mantegna_sigma(1.5) == pytest.approx(closed, rel=1e-13)
    assert mantegna_sigma(1.5) == pytest.approx(0.6965745, abs=1e-7)


def test_levy_step_tail_matches_stable_law() -> None:
    """Empirical P(|L| > x) at x = 10, 30 matches (2/pi) Gamma(b) sin(pi b/2) x^-b (b = 1.5)."""
    beta = 1.5
    steps = np.abs(levy_steps(np.random.default_rng(12345), (400_000,), beta))
    c = 2 / np.pi * math.gamma(beta) * math.sin(np.pi * beta / 2)
    for x in (10.0, 30.0):
        expected = c * x**-beta
        assert np.mean(steps > x) == pytest.approx(expected, rel=0.12)


# -------------------------------------------------------------------- convergence
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_sphere_reaches_optimum(seed: int) -> None:
    """Sphere D=5 in [-5, 5]^5: 400 iterations (20 025 evals) give f < 1e-6, |x - x*| < 1e-3."""
    settings = CuckooSettings(max_iter=400, tol=-math.inf, seed=seed)
    res = CuckooSearch(sphere, box(5), settings).run()
    assert res.n_evaluations == 25 * (1 + 2 * 400) == 20_025
    assert res.best_f < 1e-6
    np.testing.assert_allclose(res.best_x, SPHERE_CENTRE, atol=1e-3, rtol=0)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_rosenbrock_reaches_optimum(seed: int) -> None:
    """Rosenbrock D=2 in [-5, 5]^2: 500 iterations (25 025 evals) give f < 1e-8, |x-1| < 1e-3."""
    settings = CuckooSettings(max_iter=500, tol=-math.inf, seed=seed)
    res = CuckooSearch(rosenbrock, box(2), settings).run()
    assert res.best_f < 1e-8
    np.testing.assert_allclose(res.best_x, [1.0, 1.0], atol=1e-3, rtol=0)


# -------------------------------------------------------------------- the algorithm itself
def test_first_iteration_follows_the_equations(tmp_path: Path) -> None:
    """One iteration re-derived from the documented equations and draw order matches exactly."""
    s = CuckooSettings(n_nests=7, max_iter=1, seed=3, tol=-math.inf)
    bounds = Bounds(('a', 'b', 'c'), (-1.0, 0.0, 2.0), (1.0, 5.0, 2.5))
    lb, ub = np.array(bounds.lower), np.array(bounds.upper)
    rec = Recorder(sphere)
    CuckooSearch(rec, bounds, s).run(checkpoint=tmp_path / 'c.npz')

    rng = np.random.default_rng(3)
    x = lb + (ub - lb) * rng.random((7, 3))
    f = sphere(x)
    best = x[np.argmin(f)].copy()
    sigma = (sp_gamma(2.5) * np.sin(0.75 * np.pi) / (sp_gamma(1.25) * 1.5 * 2**0.25)) ** (1 / 1.5)
    u = rng.standard_normal((7, 3)) * sigma
    v = rng.standard_normal((7, 3))
    r = rng.standard_normal((7, 3))
    x1 = np.clip(x + 0.01 * (u / pow_exact(np.abs(v), 1 / 1.5)) * (x - best) * r, lb, ub)
    f1 = sphere(x1)
    for i in range(7):
        if f1[i] <= f[i]:
            x[i], f[i] = x1[i], f1[i]
    k = rng.random((7, 3)) > 0.25
    eps = rng.random()
    p1, p2 = rng.permutation(7), rng.permutation(7)
    x2 = np.clip(x + eps * (x[p1] - x[p2]) * k, lb, ub)
    f2 = sphere(x2)
    for i in range(7):
        if f2[i] <= f[i]:
            x[i], f[i] = x2[i], f2[i]

    assert len(rec.points) == 3
    np.testing.assert_array_equal(rec.points[1], x1)
    np.testing.assert_array_equal(rec.points[2], x2)
    ck = load_ckpt(tmp_path / 'c.npz')
    np.testing.assert_array_equal(ck['nests'], x)
    np.testing.assert_array_equal(ck['fitness'], f)
    assert float(ck['best_f']) == f.min()


def test_count_history_and_result_fields() -> None:
    """n_evaluations = n(1 + 2 iter); history: iter + 1 non-increasing entries ending at best."""
    s = CuckooSettings(n_nests=10, max_iter=30, tol=-math.inf)
    res = CuckooSearch(sphere, box(3), s).run()
    assert res.iterations == 30 and res.stopped_by == 'max_iter'
    assert res.n_evaluations == 10 * (1 + 2 * 30)
    assert len(res.history) == 31
    assert all(b <= a for a, b in zip(res.history, res.history[1:], strict=False))
    assert res.history[-1] == res.best_f == sphere(np.array([res.best_x]))[0]
    assert res.settings == s and res.bounds == box(3)
    assert res.wall_time_s > 0


def test_same_seed_same_result() -> None:
    """Two runs with the same seed are identical (except wall time)."""
    s = CuckooSettings(max_iter=40, seed=11)
    a = CuckooSearch(rosenbrock, box(3), s).run()
    b = CuckooSearch(rosenbrock, box(3), s).run()
    assert same_run(a, b)


def test_different_seeds_differ() -> None:
    """Different seeds give different trajectories."""
    a = CuckooSearch(rosenbrock, box(3), CuckooSettings(max_iter=40, seed=1)).run()
    b = CuckooSearch(rosenbrock, box(3), CuckooSettings(max_iter=40, seed=2)).run()
    assert a.best_x != b.best_x and a.history != b.history


def test_every_evaluated_point_within_bounds() -> None:
    """All evaluated points lie in the box, even when the optimum lies outside it (clamping)."""
    bounds = Bounds(('p', 'q', 'r'), (-1.0, 0.5, -3.0), (0.0, 0.75, 2.0))
    rec = Recorder(sphere)  # optimum (1, -2, 0.5) is outside the box in p and q
    res = CuckooSearch(rec, bounds, CuckooSettings(max_iter=60)).run()
    pts = np.concatenate(rec.points)
    assert pts.shape == (res.n_evaluations, 3)
    assert np.all(pts >= np.array(bounds.lower)) and np.all(pts <= np.array(bounds.upper))
    np.testing.assert_allclose(res.best_x, [0.0, 0.5, 0.5], atol=1e-3)


def test_non_finite_costs_never_best() -> None:
    """Costs NaN, -inf, +inf are treated as +inf and never selected while finite costs exist."""

    def nasty(X: np.ndarray) -> np.ndarray:
        f = sphere(X)
        f[X[:, 0] > 0.0] = -np.inf  # would win if taken literally
        f[X[:, 1] > 0.0] = np.nan
        f[X[:, 2] > 4.0] = np.inf
        return f

    rec = Recorder(nasty)
    res = CuckooSearch(rec, box(3), CuckooSettings(max_iter=200)).run()
    assert np.any(np.concatenate(rec.points)[:, 0] > 0.0)  # -inf region was visited
    assert math.isfinite(res.best_f) and all(math.isfinite(h) for h in res.history)
    assert res.best_x[0] <= 0.0 and res.best_x[1] <= 0.0 and res.best_x[2] <= 4.0
    np.testing.assert_allclose(res.best_x, [0.0, -2.0, 0.5], atol=2e-2)  # constrained optimum


def test_all_non_finite_costs_run_to_completion() -> None:
    """If every cost is non-finite the run completes with best_f = +inf and strict-JSON output."""
    res = CuckooSearch(
        lambda X: np.full(X.shape[0], np.nan), box(2), CuckooSettings(max_iter=5)
    ).run()
    assert res.best_f == math.inf and res.stopped_by == 'max_iter' and res.iterations == 5
    out = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert out['best_f'] is None


def test_tol_early_stop() -> None:
    """The run stops at the first iteration whose best cost is <= tol, with stopped_by='tol'."""
    s = CuckooSettings(max_iter=1000, tol=1e-4)
    res = CuckooSearch(sphere, box(5), s).run()
    assert res.stopped_by == 'tol' and res.iterations < 1000
    assert res.best_f <= 1e-4 < res.history[-2]
    assert res.n_evaluations == 25 * (1 + 2 * res.iterations)
    huge = CuckooSearch(sphere, box(5), CuckooSettings(tol=1e9)).run()  # initial pop. suffices
    assert huge.iterations == 0 and huge.stopped_by == 'tol' and huge.n_evaluations == 25


# -------------------------------------------------------------------- checkpoint / resume
class InterruptError(Exception):
    """Raised by a callback to simulate an interrupted run."""


def test_resume_equals_uninterrupted_run(tmp_path: Path) -> None:
    """A run aborted after k = 7 iterations and resumed equals an uninterrupted run bit-for-bit."""
    s = CuckooSettings(n_nests=12, max_iter=20, seed=5, tol=-math.inf)
    full = CuckooSearch(rosenbrock, box(3), s).run(checkpoint=tmp_path / 'full.npz')

    def stop_at_7(it: int, best_f: float, best_x: np.ndarray) -> None:
        if it == 7:
            raise InterruptError

    part = tmp_path / 'part.npz'
    with pytest.raises(InterruptError):
        CuckooSearch(rosenbrock, box(3), s).run(checkpoint=part, callback=stop_at_7)
    ck = load_ckpt(part)
    assert json.loads(str(ck['meta']))['iteration'] == 7
    resumed = CuckooSearch(rosenbrock, box(3), s).run(checkpoint=part, resume=True)

    assert same_run(full, resumed)
    a, b = load_ckpt(tmp_path / 'full.npz'), load_ckpt(part)
    for key in ('nests', 'fitness', 'best_x', 'best_f', 'history'):
        np.testing.assert_array_equal(a[key], b[key])
    ma, mb = json.loads(str(a['meta'])), json.loads(str(b['meta']))
    assert ma['rng_state'] == mb['rng_state'] and ma['n_evaluations'] == mb['n_evaluations']
    assert not list(tmp_path.glob('*.tmp'))  # atomic writes leave no temporary file


def test_resume_of_finished_run_returns_same_result(tmp_path: Path) -> None:
    """Resuming a completed checkpoint evaluates nothing and returns the same result."""
    s = CuckooSettings(max_iter=5)
    path = tmp_path / 'done.npz'
    first = CuckooSearch(sphere, box(2), s).run(checkpoint=path)
    rec = Recorder(sphere)
    again = CuckooSearch(rec, box(2), s).run(checkpoint=path, resume=True)
    assert same_run(first, again) and rec.points == []


def test_resume_rejects_mismatched_settings_or_bounds(tmp_path: Path) -> None:
    """Resuming with other settings or bounds fails with a message naming what differs."""
    path = tmp_path / 'c.npz'
    CuckooSearch(sphere, box(2), CuckooSettings(max_iter=3)).run(checkpoint=path)
    with pytest.raises(CheckpointMismatchError, match=r'settings differ \(pa: checkpoint 0.25'):
        CuckooSearch(sphere, box(2), CuckooSettings(max_iter=3, pa=0.3)).run(path, resume=True)
    with pytest.raises(CheckpointMismatchError, match='bounds differ'):
        CuckooSearch(sphere, box(2, 4.0), CuckooSettings(max_iter=3)).run(path, resume=True)


def test_resume_needs_an_existing_checkpoint(tmp_path: Path) -> None:
    """resume=True without a path, with a missing file or a foreign file raises clearly."""
    cs = CuckooSearch(sphere, box(2), CuckooSettings(max_iter=3))
    with pytest.raises(ValueError, match='checkpoint path'):
        cs.run(resume=True)
    with pytest.raises(FileNotFoundError, match='does not exist'):
        cs.run(tmp_path / 'missing.npz', resume=True)
    (tmp_path / 'junk.npz').write_text('not a checkpoint')
    with pytest.raises(ValueError, match='not a readable cuckoo checkpoint'):
        cs.run(tmp_path / 'junk.npz', resume=True)


def test_callback_and_progress(capsys: pytest.CaptureFixture[str]) -> None:
    """Callback receives (iteration, best_f, best_x) for iterations 0..N; progress uses stderr."""
    calls: list[tuple[int, float, tuple[float, ...]]] = []
    res = CuckooSearch(sphere, box(2), CuckooSettings(max_iter=4)).run(
        callback=lambda i, f, x: calls.append((i, f, tuple(x))), progress=True
    )
    assert [c[0] for c in calls] == [0, 1, 2, 3, 4]
    assert tuple(c[1] for c in calls) == res.history
    assert calls[-1][2] == res.best_x
    err = capsys.readouterr().err
    assert 'iter 4/4' in err and err.endswith('\n')


# -------------------------------------------------------------------- executors
def test_thread_pool_equals_serial() -> None:
    """ThreadPoolExecutor runs (default and 3 chunks) equal the serial run exactly."""
    s = CuckooSettings(max_iter=25, seed=9)
    serial = CuckooSearch(rosenbrock, box(3), s).run()
    with ThreadPoolExecutor(max_workers=2) as ex:
        pooled = CuckooSearch(rosenbrock, box(3), s, executor=ex).run()
        pooled3 = CuckooSearch(rosenbrock, box(3), s, executor=ex, chunks=3).run()
    assert same_run(serial, pooled) and same_run(serial, pooled3)


def test_process_pool_equals_serial() -> None:
    """ProcessPoolExecutor (pickled objective) equals the serial run exactly."""
    # functools.partial of a numpy function pickles by reference under any start method
    row_norm = functools.partial(np.linalg.norm, axis=1)
    s = CuckooSettings(max_iter=10, seed=4)
    serial = CuckooSearch(row_norm, box(5), s).run()
    with ProcessPoolExecutor(max_workers=2) as ex:
        pooled = CuckooSearch(row_norm, box(5), s, executor=ex).run()
    assert same_run(serial, pooled)


class SyncExecutor:
    """Minimal submit()-only executor (as Dask/Ray offer) recording chunk sizes."""

    def __init__(self) -> None:
        self.sizes: list[int] = []

    def submit(self, fn: Any, *args: Any) -> Future[Any]:
        """Run fn(*args) now and return a completed future."""
        self.sizes.append(args[0].shape[0])
        fut: Future[Any] = Future()
        fut.set_result(fn(*args))
        return fut


def test_submit_only_executor_and_chunking() -> None:
    """A submit-only executor works; default 2 chunks, contiguous and in order; chunks honoured."""
    s = CuckooSettings(n_nests=9, max_iter=3)
    serial = CuckooSearch(sphere, box(2), s).run()
    ex = SyncExecutor()
    assert same_run(serial, CuckooSearch(sphere, box(2), s, executor=ex).run())
    assert ex.sizes == [5, 4] * 7
    ex4 = SyncExecutor()
    assert same_run(serial, CuckooSearch(sphere, box(2), s, executor=ex4, chunks=4).run())
    assert ex4.sizes[:4] == [3, 2, 2, 2]
    with ThreadPoolExecutor(max_workers=3) as tp:
        assert CuckooSearch(sphere, box(2), s, executor=tp).chunks == 3


def test_objective_with_wrong_output_shape_rejected() -> None:
    """An objective not returning one cost per row raises ValueError."""
    with pytest.raises(ValueError, match='one cost per row'):
        CuckooSearch(lambda X: X, box(2), CuckooSettings(max_iter=2)).run()
    with pytest.raises(ValueError, match='one cost per row'):
        CuckooSearch(lambda X: X[:, :1], box(2), executor=SyncExecutor()).run()


# -------------------------------------------------------------------- configuration
def test_default_settings_are_the_papers() -> None:
    """Defaults: 25 nests, pa 0.25, beta 1.5, alpha0 0.01, 100 iterations, tol 1e-9, seed 0."""
    s = CuckooSettings()
    expected = (25, 0.25, 1.5, 0.01, 100, 1e-9, 0)
    assert (s.n_nests, s.pa, s.beta, s.step_scale, s.max_iter, s.tol, s.seed) == expected


@pytest.mark.parametrize(
    ('field', 'value'),
    [
        ('n_nests', 1),
        ('n_nests', 2.5),
        ('n_nests', True),
        ('pa', -0.1),
        ('pa', 1.5),
        ('pa', math.nan),
        ('beta', 0.0),
        ('beta', 2.0),
        ('step_scale', 0.0),
        ('step_scale', math.inf),
        ('max_iter', 0),
        ('tol', math.nan),
        ('tol', math.inf),
        ('seed', -1),
        ('seed', 'zero'),
    ],
)
def test_invalid_settings_rejected(field: str, value: object) -> None:
    """Each invalid setting raises ValueError naming the field and its valid range."""
    with pytest.raises(ValueError, match=rf'^{field} must be .* (in|>=) '):
        CuckooSettings(**{field: value})


@pytest.mark.parametrize(
    ('kwargs', 'message'),
    [
        ({'names': ('a', 'b'), 'lower': (0.0,), 'upper': (1.0, 1.0)}, 'equal lengths'),
        ({'names': (), 'lower': (), 'upper': ()}, 'at least one'),
        ({'names': ('a', 'a'), 'lower': (0.0, 0.0), 'upper': (1.0, 1.0)}, 'unique'),
        ({'names': ('a',), 'lower': (math.nan,), 'upper': (1.0,)}, 'finite'),
        ({'names': ('a',), 'lower': (0.0,), 'upper': (math.inf,)}, 'finite'),
        ({'names': ('a',), 'lower': (1.0,), 'upper': (1.0,)}, 'lower < upper'),
    ],
)
def test_invalid_bounds_rejected(kwargs: dict[str, Any], message: str) -> None:
    """Invalid bounds raise ValueError with an explanatory message."""
    with pytest.raises(ValueError, match=message):
        Bounds(**kwargs)


def test_bounds_and_result_serialisation() -> None:
    """Bounds.as_dict maps names to (lo, hi); a result's to_dict is strict JSON and round-trips."""
    b = Bounds(['kp', 'ki'], [0, 0.5], [10, 2])  # lists coerced to float tuples
    assert b.as_dict() == {'kp': (0.0, 10.0), 'ki': (0.5, 2.0)}
    assert Bounds.from_mapping(b.as_dict()) == b and Bounds.from_dict(b.to_dict()) == b
    res = CuckooSearch(sphere, b, CuckooSettings(max_iter=3)).run()
    out = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert out['best_params'] == dict(zip(b.names, res.best_x, strict=True))
    assert out['bounds'] == b.to_dict() and out['settings']['n_nests'] == 25
    assert CuckooSettings.from_dict(out['settings']) == res.settings


def test_levy_steps_do_not_depend_on_numpy_simd() -> None:
    """The same seed gives the same Lévy steps with numpy's AVX2/AVX-512 loops masked."""
    import os
    import subprocess
    import sys

    code = ('import numpy as np; from fost_study.cuckoo.levy import levy_steps; '
            'print(levy_steps(np.random.default_rng(3), (25, 18), 1.5).tobytes().hex())')
    here = levy_steps(np.random.default_rng(3), (25, 18), 1.5).tobytes().hex()
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES='X86_V3 X86_V4')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True, timeout=120).stdout.strip()
    assert out == here


def test_log10_gains_correctly_rounded_on_every_cpu() -> None:
    """pow10 (log10 point -> gain) equals the decimal pow_exact(10, z) bit for bit.

    numpy's ``10.0 ** z`` differs from it in about 1 of 1,500 values here (another rounding with
    its AVX-512 loops), which sent one seed's search elsewhere on an Intel and an AMD machine.
    """
    from fost_study.tuning.space import expand_population, pow10

    Z = np.random.default_rng(7).uniform(-3.0, 5.3, size=(400, 18))
    want = pow_exact(10.0, Z)
    assert np.array_equal(pow10(Z), want)
    X = expand_population(Z[:, :6], [0, 1, 3, 4, 2, 5], [True, True, True, True, False, False],
                          np.zeros(18))
    assert np.array_equal(X[:, [0, 1, 3, 4]], want[:, :4]) and np.array_equal(X[:, 2], Z[:, 4])
