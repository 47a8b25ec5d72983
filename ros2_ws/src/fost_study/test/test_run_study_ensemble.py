"""run_study's chaos ensemble and named gain sets, through ``run_study.main`` on short episodes.

A chaotic cell (FOSTFPID gains whose output-disturbance OBF a 1e-12 gain change moves by far
more than 1e-6 after 2 s) is flagged and reported as the median of its ensemble, each member
re-simulated here one episode at a time with ``simulate``; a smooth cell is not flagged and is
bit for bit the plain simulation (and the ``--no-ensemble`` run). ``--gain-set delay`` runs
``<params-dir>/<controller>_delay.yaml`` with its own tuning record and refuses a missing file.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from pathlib import Path

import numpy as np
import pytest
from fost_controller.core.controllers import JointGains
from fost_study import run_study as rs
from fost_study import simulator
from fost_study.analysis.ranking import rank_study
from fost_study.analysis.run import run_from_episode
from fost_study.readings import DEFAULT, simulation_config

#: FOSTFPID gains tuned on the delay-free tracking case: smooth on tracking, chaotic under the
#: larger output disturbances.
CHAOTIC_FOSTFPID = (
    JointGains(313.5433982, 16.06754896, 36.47381342, 6.180120168, 0.7442994274, 0.5123641833),
    JointGains(719.9207302, 3.087753762, 6.149608618, 30.26447466, 0.9558454152, 0.5047087298),
    JointGains(294.3604148, 2.460463482, 0.7911872952, 10.67365013, 0.8429926901, 0.5181061924),
)


def _params_dir(tmp_path: Path, files: dict[str, tuple[JointGains, ...]]) -> Path:
    d = tmp_path / 'params'
    d.mkdir(exist_ok=True)
    for name, gains in files.items():
        rs.write_params(gains, name.removesuffix('_delay'), d / f'{name}.yaml')
    return d


def _plain(gains, controller: str, case: simulator.StudyCase):
    cfg = simulation_config(DEFAULT, study=case.study, duration=case.duration, h=case.h,
                            controller=controller)
    return simulator.simulate(gains, case, cfg, engine='kernel', controller_type=controller)


def test_perturbed_copies_change_every_gain_by_1e12_and_keep_the_orders() -> None:
    """Copies: kp..kupi scaled by 1 +- 1e-12 (both signs occur), mu and lambda exactly kept."""
    g = rs.gain_array(CHAOTIC_FOSTFPID)
    copies = rs.perturbed_copies('fostfpid', CHAOTIC_FOSTFPID, 6)
    rel = copies[:, :, :4] / g[None, :, :4] - 1.0
    np.testing.assert_allclose(np.abs(rel), 1e-12, rtol=1e-3)
    assert (rel > 0).any() and (rel < 0).any()
    assert np.array_equal(copies[:, :, 4:], np.broadcast_to(g[:, 4:], (6, 3, 2)))
    np.testing.assert_array_equal(copies, rs.perturbed_copies('fostfpid', CHAOTIC_FOSTFPID, 6))


def test_chaotic_cell_is_flagged_and_reported_as_the_ensemble_median(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Output disturbance 0.5 rad, 2 s: flagged; OBF, range = median, min, max of the members."""
    params = _params_dir(tmp_path, {'fostfpid': CHAOTIC_FOSTFPID})
    out = tmp_path / 'out'
    assert rs.main(['output_disturbance', '--offline', '--controllers', 'fostfpid',
                    '--duration', '2', '--params-dir', str(params), '--no-figures',
                    '--out', str(out)]) == 0
    console = capsys.readouterr()
    doc = json.loads((out / 'summary.json').read_text())
    case = simulator.study_cases('output_disturbance', duration=2.0)[-1]
    assert case.magnitude == 0.5
    row = next(r for r in doc['rows'] if r['case_id'] == case.case_id)
    # the members one episode at a time, independently of the batch
    members = [_plain(CHAOTIC_FOSTFPID, 'fostfpid', case).obf] + [
        _plain(tuple(JointGains(*j) for j in c), 'fostfpid', case).obf
        for c in rs.perturbed_copies('fostfpid', CHAOTIC_FOSTFPID, rs.ENSEMBLE - 1)]
    assert (max(members) - min(members)) / members[0] > 1e-4  # chaotic by far
    assert row['chaotic'] is True and row['ensemble'] == rs.ENSEMBLE
    assert row['obf'] == row['obf_median'] == statistics.median(members)
    assert (row['obf_min'], row['obf_max']) == (min(members), max(members))
    assert row['obf_run'] == members[0]
    csv_row = next(r for r in csv.DictReader((out / 'summary.csv').open())
                   if r['case_id'] == case.case_id)
    assert csv_row['chaotic'] == 'True'
    assert float(csv_row['obf']) == pytest.approx(statistics.median(members), rel=1e-9)
    assert ' chaotic' in next(line for line in (out / 'summary.md').read_text().splitlines()
                              if line.startswith('| A = +0.50 rad'))
    assert ' chaotic' in next(line for line in console.out.splitlines()
                              if line.startswith('A = +0.50 rad'))
    assert f'chaotic: {case.case_id} fostfpid' in console.err
    (entry,) = doc['ranking'][0]['entries']
    cells = [r['obf'] for r in doc['rows']]
    assert entry['obf_median'] == statistics.median(cells)
    assert entry['chaotic_cases'] == sum(bool(r['chaotic']) for r in doc['rows']) >= 1


def test_ranking_counts_a_chaotic_row_by_its_median() -> None:
    """A row read back from summary.csv with chaotic 'True' ranks by obf_median, not obf."""
    rows = [{'study': 'noise', 'controller': 'fofpid', 'obf': '5.0', 'chaotic': 'True',
             'obf_median': '1.0'},
            {'study': 'noise', 'controller': 'fofpid', 'obf': '3.0', 'chaotic': 'False',
             'obf_median': '2.0'},
            {'study': 'noise', 'controller': 'fofpid', 'obf': '4.0', 'chaotic': '',
             'obf_median': ''}]
    (entry,) = rank_study(rows).entries
    assert (entry.obf_median, entry.obf_min, entry.obf_max) == (3.0, 1.0, 4.0)
    assert entry.chaotic_cases == 1


def test_smooth_cell_is_not_flagged_and_is_the_plain_simulation(tmp_path: Path) -> None:
    """Tracking, 1 s: not chaotic, every column bit for bit simulate's and --no-ensemble's."""
    params = _params_dir(tmp_path, {'fostfpid': CHAOTIC_FOSTFPID})
    docs = {}
    for flag in ([], ['--no-ensemble']):
        out = tmp_path / ('off' if flag else 'on')
        assert rs.main(['tracking', '--offline', '--controllers', 'fostfpid', '--duration', '1',
                        '--params-dir', str(params), '--no-figures', '--out', str(out),
                        *flag]) == 0
        docs[bool(flag)] = json.loads((out / 'summary.json').read_text())
    (on,), (off,) = docs[False]['rows'], docs[True]['rows']
    case = simulator.study_cases('tracking', duration=1.0)[0]
    res = _plain(CHAOTIC_FOSTFPID, 'fostfpid', case)
    m = run_from_episode(res, controller='fostfpid', case=case).metrics()
    assert on['chaotic'] is False and on['obf_spread'] < 1e-9 and on['ensemble'] == rs.ENSEMBLE
    assert on['obf'] == on['obf_run'] == float(m.obf)
    assert [on[f'iae_link{i}'] for i in (1, 2, 3)] == [float(v) for v in m.iae]
    assert off['chaotic'] is None and off['obf_median'] is None and docs[True]['ensemble'] is None
    chaos = {'chaotic', 'obf_median', 'obf_min', 'obf_max', 'obf_spread', 'ensemble'}
    assert {k: v for k, v in on.items() if k not in chaos} == \
        {k: v for k, v in off.items() if k not in chaos}
    assert docs[False]['ensemble']['chaotic_cells'] == 0


def test_gain_set_delay_runs_the_delay_file_with_its_tuning_record(tmp_path: Path) -> None:
    """--gain-set delay: <c>_delay.yaml runs (its OBF, not the paper set's), its record read."""
    paper = simulator.DEFAULT_GAINS
    delay = tuple(JointGains(g.kp * 0.5, g.kd, g.kupd, g.kupi, g.mu, g.lam) for g in paper)
    params = _params_dir(tmp_path, {'fofpid': paper, 'fofpid_delay': delay})
    (params / 'tuning').mkdir()
    (params / 'tuning' / 'fofpid.json').write_text('{"convergence": {"converged": false}}')
    (params / 'tuning' / 'fofpid_delay.json').write_text('{"convergence": {"converged": true}}')
    out = tmp_path / 'out'
    assert rs.main(['tracking', '--offline', '--controllers', 'fofpid', '--duration', '0.3',
                    '--gain-set', 'delay', '--params-dir', str(params), '--no-figures',
                    '--out', str(out)]) == 0
    doc = json.loads((out / 'summary.json').read_text())
    case = simulator.study_cases('tracking', duration=0.3)[0]
    want = run_from_episode(_plain(delay, 'fofpid', case), controller='fofpid',
                            case=case).metrics()
    other = _plain(paper, 'fofpid', case).obf
    assert doc['rows'][0]['obf'] == float(want.obf) and not math.isclose(other, want.obf)
    assert doc['gain_set'] == 'delay'
    assert doc['gains_sources'] == {'fofpid': str(params / 'fofpid_delay.yaml')}
    assert doc['tuning_converged'] == {'fofpid': True}
    assert 'Gain set **delay**' in (out / 'summary.md').read_text()


def test_a_local_search_record_is_not_a_converged_tuning(tmp_path: Path) -> None:
    """Seeds that agree but all started from one point (scope local) count as not converged."""
    (tmp_path / 'tuning').mkdir()
    rec = tmp_path / 'tuning' / 'fofpid.json'
    rec.write_text('{"convergence": {"converged": true, "scope": "local"}}')
    assert rs.tuning_converged(str(tmp_path / 'fofpid.yaml')) is False
    rec.write_text('{"convergence": {"converged": true}}')
    assert rs.tuning_converged(str(tmp_path / 'fofpid.yaml')) is True


def test_gain_set_delay_without_the_file_is_an_error_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--gain-set delay with no <c>_delay.yaml: exit 2 naming the file; no DEFAULT_GAINS run."""
    params = _params_dir(tmp_path, {'fofpid_delay': simulator.DEFAULT_GAINS})
    out = tmp_path / 'out'
    assert rs.main(['tracking', '--offline', '--controllers', 'fofpid,fostfpid',
                    '--duration', '0.2', '--gain-set', 'delay', '--params-dir', str(params),
                    '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert f'{params / "fostfpid_delay.yaml"} does not exist' in err
    assert not (out / 'summary.json').exists()
    with pytest.raises(rs.StudyError, match='fostfpid_delay.yaml does not exist'):
        rs.load_gains('fostfpid', params, 'delay')
