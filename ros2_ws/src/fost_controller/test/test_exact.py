"""Tests of the CPU-independent exp and pow (``fost_controller.core.exact`` and their kernels).

Oracles: exactly known values (``exp(0) = 1``, ``0.001^-1 = 1000``, ``4^0.5 = 2``, ...), the
libm's ``math.exp`` / ``math.pow`` to 1 ulp (an independent implementation; correctly rounded
results differ from it by at most 1 ulp), the decimal reference against the double-double and
table kernels, and the claim itself: the fuzzy tables, GL scales and 2000-step controller
trajectories computed in a subprocess that imitates an older CPU (``NPY_DISABLE_CPU_FEATURES``
for numpy's SIMD loops, ``GLIBC_TUNABLES`` for glibc's FMA builds, ``OPENBLAS_CORETYPE`` for
BLAS, ``NUMBA_CPU_NAME=generic`` for the kernels' code generation) are bit-identical to those
of a subprocess with the machine's defaults. On an AVX-512 machine the code before this module
fails that test (numpy's ``np.exp``/``**`` and glibc's ``exp``/``pow`` round differently there).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import fost_controller
import numpy as np
import pytest
from fost_controller.core import kernels_exact
from fost_controller.core.exact import LN2, exp_exact, exp_fast, pow_exact
from fost_controller.core.fuzzy import make_layer1, make_layer2
from fost_controller.core.gl import GLOperator

PKG_ROOT = Path(fost_controller.__file__).resolve().parents[1]

#: Environment of the "older CPU" run: no AVX2/AVX-512 numpy loops, glibc's SSE2 builds of
#: exp/pow, a pre-AVX BLAS kernel, numba code for a generic x86-64 (compiled afresh).
OLD_CPU_ENV = {
    'NPY_DISABLE_CPU_FEATURES': 'X86_V3 X86_V4',
    'GLIBC_TUNABLES': 'glibc.cpu.hwcaps=-AVX2,-FMA',
    'OPENBLAS_CORETYPE': 'Prescott',
    'NUMBA_CPU_NAME': 'generic',
}

# Written by each subprocess: every table and trajectory the controller core computes.
_SNAPSHOT = r"""
import sys
import numpy as np
from fost_controller.core.controllers import (
    ControllerConfig, ControllerType, FostController, JointGains, pack,
)
from fost_controller.core.fuzzy import make_layer1, make_layer2
from fost_controller.core.gl import GLOperator

out = {}
l1, l2 = make_layer1(), make_layer2()
out['mf_out'] = np.stack([l1.mf_out, l2.mf_out])
out['k_in'] = np.array([l1.k_in, l2.k_in])
x = np.linspace(-1.0, 1.0, 4001)
out['memberships'] = l1.memberships(x)
orders = np.linspace(0.0, 1.0, 201)
out['gl_scale'] = np.concatenate(
    [GLOperator(orders, 100, h).scale for h in (1e-3, 5e-4)]
    + [GLOperator(-orders, 100, h).scale for h in (1e-3, 5e-4)]
)
gains = [
    JointGains(4.0, 0.02, 30.0, 80.0, 0.6, 0.4),
    JointGains(3.0, 0.03, 20.0, 60.0, 0.75, 0.35),
    JointGains(5.0, 0.015, 10.0, 40.0, 0.45, 0.55),
]
n = 2000
k = np.arange(n, dtype=np.float64)[:, None]
r = 0.3 * ((k % 700.0) / 350.0 - 1.0) + 0.1 * np.arange(3.0)  # saw teeth, + - * / only
y = r + 0.2 * (np.random.default_rng(5).random((n, 3)) - 0.5)  # uniform draws: integer ops
for ctype, backend, steps in (
    ('fostfpid', 'kernel', n),
    ('iostfpid', 'kernel', n),
    ('fostfpid', 'numpy', n // 4),  # the numpy reference is ~100x slower
):
    cfg = ControllerConfig(controller_type=ControllerType(ctype))
    ctrl = FostController(cfg, gains, backend=backend)
    p = pack(ctrl)
    out[f'hd_hi_{ctype}_{backend}'] = np.concatenate([p.hd, p.hi])
    out[f'traj_{ctype}_{backend}'] = np.stack([ctrl.step(r[i], y[i]).array for i in range(steps)])
np.savez(sys.argv[1], **out)
"""


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance in ulps of two arrays of positive finite doubles (difference of bit patterns)."""
    return np.abs(np.asarray(a).view(np.int64) - np.asarray(b).view(np.int64))


def test_exp_exact_known_values() -> None:
    """exp_exact gives exp(0) = 1, exp(1) = e, exp(ln 2) = 2 exactly, and NaN/inf/0 edges."""
    assert exp_exact(0.0) == 1.0
    assert exp_exact(-0.0) == 1.0
    assert exp_exact(1.0) == math.e
    assert exp_exact(LN2) == 2.0
    got = exp_exact([np.nan, np.inf, -np.inf, 800.0, -800.0, -745.0])
    assert math.isnan(got[0])
    np.testing.assert_array_equal(got[1:], [np.inf, 0.0, np.inf, 0.0, 5e-324])
    assert exp_exact(np.zeros((2, 3))).shape == (2, 3)


def test_pow_exact_known_values() -> None:
    """pow_exact: 0.001^-1 = 1000, 0.001^1 = 0.001, 4^0.5 = 2, 2^10 = 1024 exactly, x^0 = 1."""
    assert pow_exact(0.001, -1.0) == 1000.0
    assert pow_exact(0.001, 1.0) == 0.001
    assert pow_exact(4.0, 0.5) == 2.0
    assert pow_exact(2.0, 10.0) == 1024.0
    assert pow_exact(1e-3, 0.0) == 1.0
    assert pow_exact(1.0, 0.37) == 1.0
    np.testing.assert_array_equal(pow_exact(0.0, [2.0, 0.0, -1.0]), [0.0, 1.0, np.inf])
    np.testing.assert_array_equal(pow_exact([0.25], [0.5, -0.5]), [0.5, 2.0])
    for bad in ((-1.0, 0.5), (np.nan, 1.0), (2.0, np.inf)):
        with pytest.raises(ValueError, match='pow_exact'):
            pow_exact(*bad)


def test_exp_exact_within_one_ulp_of_libm() -> None:
    """exp_exact agrees with math.exp (an independent implementation) to 1 ulp."""
    x = np.random.default_rng(0).uniform(-100.0, 5.0, 3000)
    ref = np.array([math.exp(v) for v in x])
    assert _ulps(exp_exact(x), ref).max() <= 1


def test_pow_exact_within_one_ulp_of_libm() -> None:
    """pow_exact agrees with math.pow to 1 ulp for sample times and orders in [-2, 2]."""
    rng = np.random.default_rng(1)
    h = rng.uniform(1e-9, 1.0, 2000)
    g = rng.uniform(-2.0, 2.0, 2000)
    ref = np.array([math.pow(a, b) for a, b in zip(h, g, strict=True)])
    assert _ulps(pow_exact(h, g), ref).max() <= 1


def test_exp_fast_is_accurate() -> None:
    """exp_fast is within 1 ulp of the correctly rounded exp_exact and equals it >= 99.5 %."""
    rng = np.random.default_rng(2)
    x = np.concatenate([rng.uniform(-100.0, 0.0, 3000), rng.uniform(-745.0, 709.7, 1000)])
    d = _ulps(exp_fast(x), exp_exact(x))
    assert d.max() <= 1
    assert np.mean(d == 0) >= 0.995


def test_exp_fast_edges() -> None:
    """exp_fast: exp(0) = 1, NaN stays NaN, overflow to inf, underflow to subnormals and 0."""
    x = np.array(
        [0.0, -0.0, np.nan, np.inf, -np.inf, 709.78, 709.79, 800.0, -708.5, -745.13, -746.0]
    )
    got = exp_fast(x)
    assert got[0] == got[1] == 1.0
    assert math.isnan(got[2])
    np.testing.assert_array_equal(got[[3, 6, 7]], np.inf)
    np.testing.assert_array_equal(got[[4, 10]], 0.0)
    np.testing.assert_array_equal(got[[5, 8, 9]], exp_exact(x[[5, 8, 9]]))  # incl. subnormals
    assert exp_fast(-1.0).shape == ()


def test_exp_fast_kernel_bit_identical_to_numpy() -> None:
    """The kernels' scalar exp_fast (compiled and as plain Python) has the numpy version's bits."""
    rng = np.random.default_rng(3)
    x = np.concatenate(
        [
            rng.uniform(-100.0, 0.0, 2000),
            rng.uniform(-746.0, 710.0, 500),
            [np.nan, np.inf, -np.inf, 0.0, 709.78, 709.79, -708.5, -745.13, -745.2, 1e-300],
        ]
    )
    ref = exp_fast(x).view(np.int64)
    compiled = np.array([kernels_exact.exp_fast(v) for v in x]).view(np.int64)
    np.testing.assert_array_equal(compiled, ref)
    if hasattr(kernels_exact.exp_fast, 'py_func'):
        plain = np.array([kernels_exact.exp_fast.py_func(float(v)) for v in x]).view(np.int64)
        np.testing.assert_array_equal(plain, ref)


def test_pow_pos_equals_pow_exact() -> None:
    """The kernels' double-double pow_pos equals the decimal pow_exact (so is CPU-independent)."""
    rng = np.random.default_rng(4)
    h = np.concatenate([np.full(1001, 1e-3), np.full(200, 5e-4), rng.uniform(1e-9, 2.0, 800)])
    g = np.concatenate(
        [np.linspace(-1.0, 1.0, 1001), rng.uniform(-1, 1, 200), rng.uniform(-2, 2, 800)]
    )
    got = np.array([kernels_exact.pow_pos(a, b) for a, b in zip(h, g, strict=True)])
    np.testing.assert_array_equal(got, pow_exact(h, g))


def test_tables_within_one_ulp_of_libm() -> None:
    """The output-MF tables and GL scales differ from math.exp / math.pow by at most 1 ulp."""
    for layer in (make_layer1(), make_layer2()):
        c = layer.config
        k = 1.0 / (2.0 * c.sigma_out * c.sigma_out)
        d = c.grid[None, :] - c.centres_out[:, None]
        ref = np.vectorize(math.exp)(-(d * d) * k)
        assert _ulps(layer.mf_out, ref).max() <= 1
    orders = np.linspace(-1.0, 1.0, 401)
    ref = np.array([math.pow(1e-3, -g) for g in orders])
    assert _ulps(GLOperator(orders, 100, 1e-3).scale, ref).max() <= 1


def _snapshot(path: Path, extra_env: dict[str, str]) -> subprocess.Popen[str]:
    env = dict(os.environ, **extra_env)
    env['PYTHONPATH'] = os.pathsep.join([str(PKG_ROOT), os.environ.get('PYTHONPATH', '')])
    return subprocess.Popen(
        [sys.executable, '-c', _SNAPSHOT, str(path)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
def test_results_bit_identical_on_an_older_cpu(tmp_path: Path) -> None:
    """Tables, GL scales and 2000-step trajectories are bit-identical with CPU features masked.

    The "older CPU" subprocess compiles the numba kernels afresh for a generic x86-64 (~20 s).
    """
    default = _snapshot(tmp_path / 'default.npz', {})
    older = _snapshot(
        tmp_path / 'older.npz', dict(OLD_CPU_ENV, NUMBA_CACHE_DIR=str(tmp_path / 'numba'))
    )
    for proc in (default, older):
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
    a = np.load(tmp_path / 'default.npz')
    b = np.load(tmp_path / 'older.npz')
    assert sorted(a.files) == sorted(b.files)
    differing = {
        name: int(np.sum(a[name].view(np.uint64) != b[name].view(np.uint64))) for name in a.files
    }
    assert all(v == 0 for v in differing.values()), f'differing float64 values: {differing}'
    assert np.isfinite(a['traj_fostfpid_kernel']).all()
    assert np.ptp(a['traj_fostfpid_kernel'][:, 5]) > 0.1  # alpha (layer II) really varies
