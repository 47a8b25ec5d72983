"""IPOP-CMA-ES (``cma``) behind the tuner's interface: finds known minima, replays, obeys its box.

The closed-form test functions have known minimisers; the tuner runs are checked against a
re-simulation of the gains they write.
"""

from __future__ import annotations

import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fost_study.cma_es import CMAES, CMASettings
from fost_study.cuckoo_search import Bounds
from fost_study.simulator import StudyCase, simulate

ROOT = Path(__file__).resolve().parents[4]
TUNE = ROOT / 'scripts' / 'tune'


def _box(dim: int, lo: float = -2.0, hi: float = 3.0) -> Bounds:
    return Bounds(tuple(f'x{i}' for i in range(dim)), (lo,) * dim, (hi,) * dim)


def _shifted_sphere(X: np.ndarray) -> np.ndarray:
    """sum_i (x_i - c_i)^2 with c_i = 0.1 i + 0.5 (minimum 0 at c, inside the box)."""
    c = 0.5 + 0.1 * np.arange(X.shape[1])
    return ((X - c) ** 2).sum(axis=1)


def test_finds_the_minimum_of_an_ill_conditioned_quadratic() -> None:
    """An ellipsoid with condition 1e4 in 5 dimensions: CMA-ES reaches f < 1e-8 at its centre."""
    scale = 10.0 ** (2 * np.arange(5) / 4)  # axis ratios 1 .. 100, condition number 1e4

    def ellipsoid(X: np.ndarray) -> np.ndarray:
        return (((X - 0.3) * scale) ** 2).sum(axis=1)

    res = CMAES(ellipsoid, _box(5), CMASettings(popsize=8, max_evaluations=3000)).run(1)
    assert res.best_f < 1e-8
    assert np.allclose(res.best_x, 0.3, atol=1e-4)


def test_minimum_on_the_boundary_stays_inside_the_box() -> None:
    """A linear function's minimum is a box corner: every candidate inside, best at the corner."""
    seen: list[np.ndarray] = []

    def linear(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return X.sum(axis=1)

    res = CMAES(linear, _box(4), CMASettings(popsize=6, max_evaluations=1200)).run(0)
    allx = np.vstack(seen)
    assert allx.min() >= -2.0 and allx.max() <= 3.0
    assert np.allclose(res.best_x, -2.0, atol=1e-3)


def test_budget_history_and_anytime_record_agree() -> None:
    """Episodes never exceed the budget; history and anytime curve are the running minimum."""
    s = CMASettings(popsize=10, max_evaluations=500, refine_evaluations=100)
    calls: list[tuple[int, float]] = []
    res = CMAES(_shifted_sphere, _box(5), s).run(3, lambda n, f, x: calls.append((n, f)))
    assert res.n_evaluations <= 500
    assert res.anytime[-1][0] == res.n_evaluations
    assert list(res.history) == [f for _, f in res.anytime] == [f for _, f in calls]
    assert all(b <= a for a, b in zip(res.history, res.history[1:], strict=False))
    assert res.best_f == res.history[-1] == pytest.approx(float(_shifted_sphere(
        np.array([res.best_x]))[0]), rel=0, abs=0)
    assert res.runs[-1]['kind'] == 'refine'
    assert sum(r['evaluations'] for r in res.runs) == res.n_evaluations


def test_restarts_double_the_population() -> None:
    """A run that stops early (flat function: tolfun) restarts with twice the population."""
    res = CMAES(lambda X: np.zeros(len(X)), _box(3), CMASettings(
        popsize=4, max_evaluations=2000, max_restarts=3)).run(0)
    pops = [r['popsize'] for r in res.runs]
    assert pops == [4 * 2 ** i for i in range(len(pops))] and len(pops) >= 2


def test_same_seed_same_run_any_executor() -> None:
    """A seed gives the same record bit for bit, in one block or split over two threads."""
    s = CMASettings(popsize=8, max_evaluations=400)
    a = CMAES(_shifted_sphere, _box(6), s).run(7)
    with ThreadPoolExecutor(2) as ex:
        b = CMAES(_shifted_sphere, _box(6), s, executor=ex, chunks=2).run(7)
    c = CMAES(_shifted_sphere, _box(6), s).run(8)
    assert a.anytime == b.anytime and a.best_x == b.best_x
    assert a.anytime != c.anytime


def test_diverged_candidates_rank_last() -> None:
    """Infinite costs (diverged episodes) are recorded as inf and never become the best."""
    def half_diverged(X: np.ndarray) -> np.ndarray:
        f = _shifted_sphere(X)
        return np.where(X[:, 0] > 1.0, np.inf, f)

    res = CMAES(half_diverged, _box(3), CMASettings(popsize=6, max_evaluations=600)).run(0)
    assert np.isfinite(res.best_f) and res.best_x[0] <= 1.0


def test_start_point_scored_first_and_searched_around() -> None:
    """x0 is the first episode (f ~ 0 at the sphere's centre); the first generation is near it."""
    c = 0.5 + 0.1 * np.arange(4)
    seen: list[np.ndarray] = []

    def sphere(X: np.ndarray) -> np.ndarray:
        seen.append(X.copy())
        return _shifted_sphere(X)

    s = CMASettings(popsize=6, sigma0=0.001, max_evaluations=61, max_restarts=0)
    res = CMAES(sphere, _box(4), s).run(0, x0=c)
    assert res.anytime[0][0] == 1 and res.anytime[0][1] < 1e-28  # c up to the unit-cube map
    np.testing.assert_allclose(res.best_x, c, rtol=0, atol=1e-14)
    assert res.runs[0]['kind'] == 'start' and res.runs[1]['kind'] == 'first'
    np.testing.assert_allclose(seen[0], c[None, :], rtol=0, atol=1e-14)
    # unit-cube step 0.001 on a box 5 wide: the first generation within 10 steps of x0
    assert np.abs(seen[1] - c).max() < 10 * 0.001 * 5.0
    with pytest.raises(ValueError, match='not a point'):
        CMAES(sphere, _box(4), s).run(0, x0=np.full(4, 3.5))


@pytest.mark.parametrize(('kw', 'needle'), [
    ({'popsize': 3}, 'popsize'), ({'sigma0': 0.0}, 'sigma0'), ({'sigma0': 1.5}, 'sigma0'),
    ({'max_evaluations': 10}, 'max_evaluations'), ({'incpopsize': 0}, 'incpopsize'),
    ({'refine_evaluations': 6000}, 'refine_evaluations'), ({'tolx': -1.0}, 'tolx'),
    ({'max_restarts': True}, 'max_restarts'),
])
def test_bad_settings_are_refused_by_name(kw: dict, needle: str) -> None:
    """Each invalid setting raises ValueError naming it."""
    with pytest.raises(ValueError, match=needle):
        CMASettings(**kw)


def test_tune_default_optimizer_writes_a_resimulating_record(tmp_path: Path) -> None:
    """scripts/tune (CMA-ES default, pinned numerics) writes gains that re-simulate to best_f."""
    out = tmp_path / 'f.yaml'
    env = {k: v for k, v in os.environ.items() if k != 'FOST_PINNED_NUMERICS'}
    proc = subprocess.run(
        [str(TUNE), '--controller', 'fofpid', '--out', str(out), '--budget', '48',
         '--cma-popsize', '8', '--duration', '0.2', '--quiet', '--sensitivity-patterns', '0',
         '--executor', 'serial'], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    rec = json.loads(out.with_suffix('.json').read_text())
    assert rec['optimizer'] == 'cma' and rec['evaluations'] <= 48
    assert rec['anytime'][-1] == [rec['evaluations'], rec['best_f']]
    assert rec['numerics']['pinned'] is (rec['numerics']['env']['OPENBLAS_CORETYPE']
                                         == 'Haswell')
    x = np.array(list(rec['best_vector'].values())).reshape(3, 6)
    from fost_controller.core.controllers import JointGains
    from fost_study.readings import DEFAULT, simulation_config

    case = StudyCase('tracking', 0.0, 0, 0.2)
    cfg = simulation_config(DEFAULT, study='tracking', duration=0.2, controller='fofpid')
    ep = simulate([JointGains(*row) for row in x], case, cfg, record=False)
    assert float(ep.metrics.obf) == rec['best']['obf'] == rec['best_f']


def test_pinned_numerics_override_the_machine_paths(tmp_path: Path) -> None:
    """A pinned search replays whatever numpy/BLAS paths the environment selects; unpinned not.

    The environment imitates another CPU (numpy without its AVX2 loops, OpenBLAS's Prescott
    kernels): pinned, the record equals the plain run's; unpinned, the search takes another path.
    And the plain run equals, bit for bit, ``data/tune_fofpid_seed0_quick.json``, made on an AMD
    EPYC (numpy AVX2, no AVX-512): on an Intel CPU with AVX-512 the same floats must come out.
    """
    base = {k: v for k, v in os.environ.items() if k != 'FOST_PINNED_NUMERICS'}
    other = {'NPY_DISABLE_CPU_FEATURES': 'X86_V3 X86_V4', 'OPENBLAS_CORETYPE': 'Prescott'}
    runs = {}
    for name, env in (('plain', base), ('pinned_other', {**base, **other}),
                      ('unpinned_other', {**base, **other, 'FOST_PINNED_NUMERICS': '0'})):
        out = tmp_path / f'{name}.yaml'
        proc = subprocess.run(
            [str(TUNE), '--controller', 'fofpid', '--out', str(out), '--budget', '144',
             '--duration', '0.2', '--quiet', '--sensitivity-patterns', '0'],
            capture_output=True, text=True, timeout=300, env=env)
        assert proc.returncode == 0, proc.stderr
        rec = json.loads(out.with_suffix('.json').read_text())
        runs[name] = rec | {'path': (rec['anytime'], rec['best_vector'])}
    assert runs['pinned_other']['numerics']['pinned'] is True
    assert runs['pinned_other']['path'] == runs['plain']['path']
    assert runs['unpinned_other']['numerics']['pinned'] is False
    assert runs['unpinned_other']['path'] != runs['plain']['path']
    want = json.loads((Path(__file__).parent / 'data' / 'tune_fofpid_seed0_quick.json')
                      .read_text())
    assert runs['plain']['path'] == (want['anytime'], want['best_vector'])

