"""Tuning results do not depend on where the evaluations run.

Serial, threads, processes and a Dask cluster give bit-identical searches on a small FOFPID
tuning case through the real batch simulator.
"""

from __future__ import annotations

import numpy as np
import pytest
from fost_study.cuckoo_search import Bounds
from fost_study.differential_evolution import DESettings, DifferentialEvolution
from fost_study.executors import EXECUTORS, SerialExecutor, open_executor
from fost_study.simulator import StudyCase, make_objective


def _objective():
    """FOFPID OBF of a 50 ms tracking episode, 18 gains; picklable (process and Dask)."""
    return make_objective('fofpid', StudyCase('tracking', 0.0, duration=0.05))


def _box() -> Bounds:
    names, lo, hi = [], [], []
    for j in (1, 2, 3):
        for f, a, b in (('kp', 10, 500), ('kd', 0.1, 10), ('kupd', 1, 50), ('kupi', 10, 500),
                        ('mu', 0.2, 0.9), ('lam', 0.2, 0.9)):
            names.append(f'{f}{j}')
            lo.append(a)
            hi.append(b)
    return Bounds(tuple(names), tuple(lo), tuple(hi))


@pytest.fixture(scope='module')
def serial_run():
    """Return the reference: a tiny DE search evaluated in the caller's thread."""
    return DifferentialEvolution(_objective(), _box(), DESettings(popsize=1, maxiter=2)).run(5)


@pytest.mark.parametrize('kind', [k for k in EXECUTORS if k != 'serial'])
def test_executor_does_not_change_the_result(kind: str, serial_run) -> None:
    """Threads, processes and a Dask LocalCluster reproduce the serial search exactly."""
    with open_executor(kind, workers=2) as ex:
        res = DifferentialEvolution(_objective(), _box(), DESettings(popsize=1, maxiter=2),
                                    executor=ex, chunks=3).run(5)
    assert res.best_x == serial_run.best_x
    assert res.history == serial_run.history
    assert np.isfinite(res.best_f)


def test_serial_executor_delivers_exceptions() -> None:
    """SerialExecutor runs at once and hands an exception to future.result()."""
    fut = SerialExecutor().submit(lambda a: a + 1, 1)
    assert fut.result() == 2
    with pytest.raises(ZeroDivisionError):
        SerialExecutor().submit(lambda: 1 / 0).result()


@pytest.mark.parametrize('kw, match', [
    ({'kind': 'gpu'}, 'not one of'), ({'kind': 'thread', 'scheduler': 'tcp://x:1'}, 'needs'),
    ({'kind': 'thread', 'workers': 0}, 'workers'),
])
def test_bad_executor_options(kw: dict, match: str) -> None:
    """Unknown kinds, a scheduler without dask and zero workers are ValueErrors."""
    with pytest.raises(ValueError, match=match), open_executor(**kw):
        pass
