"""Differential evolution behind the tuner interface.

Finds known minima, is deterministic per seed and independent of the executor, validates its
settings.
Independent answers: closed-form minima (a shifted sphere, the Rosenbrock valley at (1, 1)).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from fost_study.cuckoo_search import Bounds
from fost_study.differential_evolution import DESettings, DifferentialEvolution

BOX = Bounds(names=('a', 'b', 'c'), lower=(-5.0, -5.0, -5.0), upper=(5.0, 5.0, 5.0))


def sphere(X: np.ndarray) -> np.ndarray:
    """Shifted sphere, minimum 0 at (1, -2, 0.5)."""
    return np.sum((X - np.array([1.0, -2.0, 0.5])) ** 2, axis=1)


def rosenbrock(X: np.ndarray) -> np.ndarray:
    """2-D Rosenbrock, minimum 0 at (1, 1)."""
    return 100.0 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1.0 - X[:, 0]) ** 2


def test_finds_the_sphere_minimum() -> None:
    """The best point is the closed-form minimiser to 1e-4 and the history never increases."""
    res = DifferentialEvolution(sphere, BOX, DESettings(popsize=10, maxiter=300, tol=1e-12)).run(0)
    assert np.allclose(res.best_x, (1.0, -2.0, 0.5), atol=1e-4)
    assert res.best_f < 1e-8
    h = np.array(res.history)
    assert np.all(np.diff(h) <= 0.0) and h[-1] == res.best_f
    assert res.n_evaluations <= 10 * 3 * (res.iterations + 1)


def test_finds_the_rosenbrock_valley() -> None:
    """Rosenbrock's minimum (1, 1) within 1e-3."""
    box = Bounds(names=('x', 'y'), lower=(-2.0, -2.0), upper=(2.0, 2.0))
    res = DifferentialEvolution(rosenbrock, box, DESettings(popsize=15, maxiter=600,
                                                            tol=1e-12)).run(3)
    assert np.allclose(res.best_x, (1.0, 1.0), atol=1e-3)


def test_same_seed_same_result_whatever_the_executor() -> None:
    """Serial and a 2-thread executor with 3 blocks give bit-identical runs; seeds differ."""
    s = DESettings(popsize=6, maxiter=20)
    a = DifferentialEvolution(sphere, BOX, s).run(7)
    with ThreadPoolExecutor(2) as ex:
        b = DifferentialEvolution(sphere, BOX, s, executor=ex, chunks=3).run(7)
    c = DifferentialEvolution(sphere, BOX, s).run(8)
    assert a.best_x == b.best_x and a.history == b.history
    assert c.best_x != a.best_x


def test_non_finite_costs_never_win() -> None:
    """A NaN cost (a diverged episode) is treated as +inf."""
    def f(X: np.ndarray) -> np.ndarray:
        out = sphere(X)
        out[X[:, 0] > 0.5] = np.nan
        return out

    res = DifferentialEvolution(f, BOX, DESettings(popsize=8, maxiter=60)).run(1)
    assert np.isfinite(res.best_f) and res.best_x[0] <= 0.5


@pytest.mark.parametrize('kw, match', [
    ({'popsize': 0}, 'popsize'), ({'maxiter': 1.5}, 'maxiter'), ({'mutation': (1.0, 0.5)},
     'mutation'), ({'recombination': 2.0}, 'recombination'), ({'tol': -1.0}, 'tol'),
    ({'strategy': 'magic'}, 'strategy'),
])
def test_settings_validated(kw: dict, match: str) -> None:
    """Invalid settings raise ValueError naming the setting."""
    with pytest.raises(ValueError, match=match):
        DESettings(**kw)


def test_settings_round_trip() -> None:
    """to_dict/from_dict round-trips the settings."""
    s = DESettings(popsize=7, mutation=(0.4, 0.9))
    assert DESettings.from_dict(s.to_dict()) == s
