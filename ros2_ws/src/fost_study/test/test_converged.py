"""Converged tuning: the convergence rule, tune_converged across executors, scripts/tune --seeds.

The rule is checked on hand-made values at and around the 5 % boundary; ``tune_converged``
with differential evolution must give the same bits serially, on threads and on processes;
``scripts/tune --optimizer de --seeds 0,1,2`` must write a record whose convergence block
agrees with the per-seed runs it lists, and whose reading is the one given with ``--set``.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from fost_study.differential_evolution import DESettings
from fost_study.executors import open_executor
from fost_study.readings import AS_PRINTED
from fost_study.simulator import StudyCase
from fost_study.tuning.converged import (
    OptimizerSpec,
    convergence,
    parse_seeds,
    tune_converged,
)

ROOT = Path(__file__).resolve().parents[4]
TUNE = ROOT / 'scripts' / 'tune'


def test_convergence_rule_at_the_boundary() -> None:
    """max/min - 1 <= 5 % over >= 3 finite seeds converges; 5.1 %, 2 seeds or inf do not."""
    assert convergence([1.0, 1.05, 1.02], [0, 1, 2])['converged'] is True
    assert convergence([1.0, 1.051, 1.02], [0, 1, 2])['converged'] is False
    assert convergence([1.0, 1.0], [0, 1])['converged'] is False
    c = convergence([2.0, math.inf, 2.0], [3, 4, 5])
    assert c['converged'] is False and c['spread'] is None and c['best'][1] is None
    c = convergence([0.3, 0.2, 0.25], [7, 8, 9])
    assert c['best_seed'] == 8 and math.isclose(c['spread'], 0.5)
    assert math.isclose(c['mean'], 0.25) and math.isclose(c['sd'], 0.05)


def test_parse_seeds() -> None:
    """Comma lists and ranges; duplicates and negatives refused."""
    assert parse_seeds('0,1,2') == (0, 1, 2)
    assert parse_seeds('3-5,9') == (3, 4, 5, 9)
    for bad in ('0,0', '-1', 'a', ''):
        with pytest.raises(ValueError):
            parse_seeds(bad)


@pytest.mark.parametrize('kind', ['thread', 'process'])
def test_tune_converged_is_executor_independent(kind: str) -> None:
    """Same per-seed bests and gains serially and on a pool of 2 (chunks of the population)."""
    case = StudyCase('tracking', duration=0.1)
    spec = OptimizerSpec('de', DESettings(popsize=1, maxiter=2))
    ref = tune_converged('iostfpid', case, AS_PRINTED, spec, (0, 1))
    with open_executor(kind, 2) as ex:
        got = tune_converged('iostfpid', case, AS_PRINTED, spec, (0, 1), executor=ex, chunks=2)
    assert [r.best_f for r in got.runs] == [r.best_f for r in ref.runs]
    assert [r.x18 for r in got.runs] == [r.x18 for r in ref.runs]
    assert got.runs[0].x18 != got.runs[1].x18  # the seeds are different runs


def test_stored_seeds_resume_a_tuning_to_the_same_result(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """A tune unit killed after seed 0: the rerun loads seed 0, runs only seed 1, same payload."""
    import fost_study.tuning.converged as conv
    from fost_study.reproduction.units import UnitStore, run_tune_unit

    spec = {'kind': 'tune', 'controller': 'iostfpid', 'reading': {}, 'duration': 0.1,
            'optimizer': {'name': 'de', 'popsize': 1, 'generations': 2}, 'seeds': [0, 1]}
    ref = run_tune_unit(spec)
    store = UnitStore(tmp_path).seeds('tune-x', 'abc')
    run_tune_unit(spec, seed_store=store)
    assert store.path(0).is_file() and store.path(1).is_file()
    store.path(1).unlink()  # killed while seed 1 ran
    calls: list[int] = []
    real = conv.run_optimizer

    def counting(spec_: object, obj: object, bounds: object, seed: int, **kw: object) -> object:
        calls.append(seed)
        return real(spec_, obj, bounds, seed, **kw)

    monkeypatch.setattr(conv, 'run_optimizer', counting)
    got = run_tune_unit(spec, seed_store=store)
    assert calls == [1]
    for key in ('convergence', 'best_vector'):
        assert got[key] == ref[key]
    assert [r['x18'] for r in got['runs']] == [r['x18'] for r in ref['runs']]
    other = UnitStore(tmp_path).seeds('tune-x', 'changed-spec')
    assert other.load(0) is None  # a seed of another spec is never reused
    store.clear()
    assert not list(tmp_path.glob('units/tune-x.seed*'))


def test_tune_cli_seeds_record(tmp_path: Path) -> None:
    """scripts/tune --optimizer de --seeds 0,1,2: convergence block consistent with its runs."""
    out = tmp_path / 'g.yaml'
    proc = subprocess.run(
        [str(TUNE), '--controller', 'fofpid', '--out', str(out), '--optimizer', 'de',
         '--popsize', '1', '--generations', '1', '--seeds', '0,1,2', '--duration', '0.2',
         '--quiet', '--sensitivity-patterns', '0', '--executor', 'serial',
         '--set', 'gl_memory=50'], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rec = json.loads(out.with_suffix('.json').read_text())
    runs = rec['runs']
    assert [r['seed'] for r in runs] == [0, 1, 2] and rec['optimizer'] == 'de'
    best = [r['best_f'] for r in runs]
    conv = rec['convergence']
    assert conv['best'] == best
    assert math.isclose(conv['spread'], max(best) / min(best) - 1.0)
    assert conv['converged'] == (max(best) <= 1.05 * min(best))
    assert rec['seed'] == runs[best.index(min(best))]['seed'] and rec['best_f'] == min(best)
    assert rec['reading']['gl_memory'] == 50 and rec['reading']['name'] == 'gl_memory=50'
    assert rec['executor'] == 'serial' and rec['evaluations'] == 18 * 2
    assert ('NOT converged' in proc.stderr) == (not conv['converged'])


def test_tune_cli_refuses_checkpoint_with_de(tmp_path: Path) -> None:
    """--checkpoint with --optimizer de is a usage error (exit status 2) naming the reason."""
    proc = subprocess.run(
        [str(TUNE), '--controller', 'fofpid', '--out', str(tmp_path / 'g.yaml'), '--optimizer',
         'de', '--checkpoint', str(tmp_path / 'c.npz'), '--quiet'],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and '--checkpoint needs --optimizer cuckoo' in proc.stderr
