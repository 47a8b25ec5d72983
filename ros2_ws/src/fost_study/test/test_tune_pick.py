"""``--pick eligible``: the best incumbent that passes the shipping rule, checked best first."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fost_controller.params_file import read_params_file
from fost_study.chatter import reference_tv
from fost_study.readings import DEFAULT, simulation_config
from fost_study.simulator import StudyCase, precompute_signals
from fost_study.tuning import sensitivity
from fost_study.tuning.eligible import Incumbent, pick_eligible
from fost_study.tuning.sensitivity import obf_sensitivity
from fost_study.tuning.space import FIELDS

ROOT = Path(__file__).resolve().parents[4]
CONFIG = ROOT / 'ros2_ws' / 'src' / 'fost_controller' / 'config'
CASE = StudyCase('tracking', 0.0, 0, 10.0)  # the TV rule is for the whole tracking case


def _setup(controller: str = 'fofpid') -> tuple[list[float], object, list[float]]:
    gains = read_params_file(CONFIG / f'{controller}.yaml', controller).gains
    x = [float(g[f]) for g in gains for f in FIELDS]
    cfg = simulation_config(DEFAULT, study='tracking', duration=CASE.duration,
                            controller=controller)
    ref = reference_tv(precompute_signals(CASE, cfg.reference)['r'], CASE.h)
    return x, cfg, list(ref)


def test_lowest_eligible_incumbent_is_picked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Incumbents are checked best first; one refused as chaotic gives way to the next."""
    x, cfg, ref = _setup()
    def kp1(f: float) -> tuple[float, ...]:
        return (x[0] * f, *x[1:])

    best, second = tuple(x), kp1(1 + 1e-6)
    calls: list[tuple[float, ...]] = []
    real = sensitivity.obf_sensitivity

    def fake(controller: str, x18: tuple[float, ...], case: object, config: object,
             **kw: object) -> dict:
        calls.append(tuple(x18))
        got = real(controller, x18, case, config, **kw)
        return {**got, 'sensitivity': 1e-3} if tuple(x18) == best else got

    monkeypatch.setattr(sensitivity, 'obf_sensitivity', fake)
    inc = [Incumbent(10, 3.0, kp1(1 + 2e-6)), Incumbent(20, 2.0, second),
           Incumbent(30, 1.0, best)]
    got = pick_eligible('fofpid', inc, CASE, cfg, ref)
    assert calls == [best, second]  # the best first, then the next best; no more
    p = got['pick']
    assert p['episodes'] == 20 and p['f'] == 2.0 and p['checked'] == 2
    assert p['sensitivity'] == obf_sensitivity('fofpid', second, CASE, cfg)['sensitivity'] <= 1e-9
    assert max(p['tv_ratio']) <= 20.0


def test_nothing_eligible_gives_no_pick(monkeypatch: pytest.MonkeyPatch) -> None:
    """When every incumbent is refused the pick is None and the count of checks is given."""
    x, cfg, ref = _setup()
    monkeypatch.setattr(sensitivity, 'obf_sensitivity',
                        lambda *a, **k: {'sensitivity': 1.0})
    got = pick_eligible('fofpid', [Incumbent(1, 1.0, tuple(x))], CASE, cfg, ref)
    assert got['pick'] is None and got['checked'] == 1


def test_tune_pick_eligible_record(tmp_path: Path) -> None:
    """scripts/tune --pick eligible: the YAML's gains are the pick, which is an incumbent."""
    from fost_study import tune

    out = tmp_path / 'p.yaml'
    assert tune.main(['--controller', 'fofpid', '--out', str(out), '--budget', '48',
                      '--start', str(CONFIG / 'fofpid.yaml'), '--cma-sigma', '0.01',
                      '--cma-popsize', '8', '--quiet', '--pick',
                      'eligible', '--executor', 'serial']) == 0
    rec = json.loads(out.with_suffix('.json').read_text())
    pick = rec['pick']['pick']
    assert pick is not None and rec['best_f'] == pick['f'] == rec['best']['obf']
    assert [pick['episodes'], pick['f']] in rec['anytime']
    gains = read_params_file(out, 'fofpid').gains
    assert np.allclose([float(g[f]) for g in gains for f in FIELDS], pick['x18'], rtol=1e-15)
    assert rec['sensitivity'] <= 1e-9
