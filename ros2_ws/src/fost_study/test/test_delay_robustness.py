"""scripts/delay_robustness: OBF against loop delay per gain set, chaos ensembles, tolerance.

The tolerance and chaos rules are checked on constructed figures; a short run through the
tool checks its delay table against single episodes of the simulator and its rate table
(fost_study.rate_cost) against the per-episode class engine at h = 1 / rate.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

from arm_sim.dynamics import PlantDivergedError
from fost_controller.core.controllers import JointGains
from fost_controller.params_file import read_params_file
from fost_study import delay_robustness as dr
from fost_study.simulator import StudyCase, simulate

CONFIG = Path(__file__).resolve().parents[2] / 'fost_controller' / 'config'


def test_tolerated_delay_rule() -> None:
    """The largest d whose median stays within 10x the delay-free OBF; None if d = 0 fails."""
    rows = {0: {'median': 0.01}, 1: {'median': 0.05}, 2: {'median': 0.2}, 5: {'median': 0.05}}
    assert dr.tolerated_delay(rows) == 1  # d = 2 loses it: d = 5 does not count after that
    assert dr.tolerated_delay({0: {'median': math.inf}, 1: {'median': 1.0}}) is None
    assert dr.tolerated_delay({0: {'median': 0.01}, 1: {'median': math.inf}}) == 0


def test_summary_flags_chaos_and_divergence() -> None:
    """A relative spread above 1e-6, or a diverged member, marks the case chaotic."""
    assert not dr.summarise([1.0, 1.0 + 1e-9, 1.0 - 1e-9])['chaotic']
    s = dr.summarise([1.0, 1.5, 0.8])
    assert s['chaotic'] and s['median'] == 1.0 and (s['min'], s['max']) == (0.8, 1.5)
    assert dr.summarise([1.0, math.inf])['median'] == math.inf


def test_tool_table_matches_single_episodes(tmp_path: Path) -> None:
    """The first ensemble member at each delay is the plain simulator's OBF of the gains."""
    params = tmp_path / 'params'
    params.mkdir()
    shutil.copy(CONFIG / 'fofpid.yaml', params / 'fofpid.yaml')
    shutil.copy(CONFIG / 'fofpid.yaml', params / 'fofpid_delay.yaml')
    assert dr.main(['--out', str(tmp_path / 'o'), '--params-dir', str(params),
                    '--controllers', 'fofpid', '--duration', '0.2']) == 0
    table = json.loads((tmp_path / 'o' / 'delay_robustness.json').read_text())
    assert set(table) == {'fofpid:paper', 'fofpid:delay'}
    gains = [tuple(g.values()) for g in read_params_file(params / 'fofpid.yaml').gains]
    for d in (0, 1, 5):
        try:
            ep = simulate([JointGains(*g) for g in gains],
                          StudyCase('loop_delay', d, duration=0.2), record=False,
                          controller_type='fofpid')
        except PlantDivergedError:  # the shipped set may lose a delayed loop: the table says so
            assert table['fofpid:paper']['delays'][str(d)]['obf'] == math.inf
            assert d > 0
            continue
        assert table['fofpid:paper']['delays'][str(d)]['obf'] == float(ep.metrics.obf)
    assert (tmp_path / 'o' / 'delay_robustness.png').stat().st_size > 0
    assert 'tolerated d' in (tmp_path / 'o' / 'delay_robustness.md').read_text()
    # the rate table: the first member at 500 / 250 Hz is the per-episode simulator at h = 1/rate
    rates = json.loads((tmp_path / 'o' / 'rate_cost.json').read_text())
    assert set(rates) == {'fofpid:paper', 'fofpid:delay'}
    from fost_study.readings import DEFAULT, simulation_config
    row = rates['fofpid:paper']
    for rate in (1000, 500, 250):
        h = 1.0 / rate
        cfg = simulation_config(dataclasses.replace(DEFAULT, noise_hold=h), study='tracking',
                                duration=0.2, h=h, controller='fofpid')
        ep = simulate([JointGains(*g) for g in gains], StudyCase('tracking', 0.0, 0, 0.2, h),
                      cfg, record=False, controller_type='fofpid', engine='classes')
        assert math.isclose(row['rates'][str(rate)]['obf'], float(ep.metrics.obf), rel_tol=1e-9)
        assert row['cost'][str(rate)] == row['rates'][str(rate)]['median'] / row['rates'][
            '1000']['median']
    assert '500 Hz' in (tmp_path / 'o' / 'delay_robustness.md').read_text()


def test_bad_arguments_exit_2_with_a_reason(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """An unknown controller or a missing --params-dir exits 2 naming it; nothing is written."""
    assert dr.main(['--out', str(tmp_path / 'o'), '--controllers', 'bogus']) == 2
    assert "unknown controllers ['bogus']" in capsys.readouterr().err
    assert dr.main(['--out', str(tmp_path / 'o'), '--params-dir', str(tmp_path / 'none')]) == 2
    assert 'is not a directory' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()
