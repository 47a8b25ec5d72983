"""The tuning protocol: resumable runs with anytime records, and verdicts from known data.

A campaign stopped part-way and continued stores the same runs, bit for bit, as one run
straight through; the convergence rule and the fixed-budget view are checked on constructed
anytime records whose answers are known.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from fost_study import tune_campaign
from fost_study.tuning.protocol import Group, parse_groups
from fost_study.tuning.protocol_report import best_at, converged

TINY = ['--groups', 'fofpid:default,iostfpid:as_printed', '--budget', '12', '--popsize', '4',
        '--duration', '0.05', '--workers', '1', '--quiet']


def _runs(out: Path) -> dict[str, str]:
    return {str(p.relative_to(out)): json.dumps({k: v for k, v in json.loads(p.read_text()).items()
                                                 if k not in ('wall_time_s', 'created',
                                                              'machine')})
            for p in sorted(out.glob('runs/*/run*.json'))}


def test_continued_campaign_equals_one_straight_run(tmp_path: Path) -> None:
    """Runs 0-1, then 0-2 again: run 2 is added, runs 0-1 untouched, all equal a fresh 0-2."""
    a, b = tmp_path / 'a', tmp_path / 'b'
    assert tune_campaign.main(['--out', str(a), *TINY, '--runs', '2']) == 0
    first = _runs(a)
    assert tune_campaign.main(['--out', str(a), *TINY, '--runs', '3', '--report']) == 0
    assert tune_campaign.main(['--out', str(b), *TINY, '--runs', '3']) == 0
    cont, fresh = _runs(a), _runs(b)
    assert len(fresh) == 6 and cont == fresh
    assert all(cont[k] == v for k, v in first.items())
    rec = json.loads((a / 'runs/fofpid-default-paper/run02.json').read_text())
    assert rec['evaluations'] <= 12 and rec['anytime'][-1][0] == rec['evaluations']
    assert rec['best_f'] == rec['best']['obf']
    text = (a / 'report.md').read_text()
    assert '## Rankings' in text and 'not converged' in text


def test_one_run_a_group_reports_without_an_interval(tmp_path: Path) -> None:
    """A group of one run has no median interval: the report says '-', the JSON null."""
    one = ['--groups', 'fofpid:default', '--budget', '12', '--popsize', '4', '--duration',
           '0.05', '--workers', '1', '--quiet', '--runs', '1']
    assert tune_campaign.main(['--out', str(tmp_path), *one, '--report']) == 0
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['groups'][0]['final_median_ci95'] == [None, None]
    row = next(line for line in (tmp_path / 'report.md').read_text().splitlines()
               if line.startswith('| fofpid-default-paper |'))
    assert '[-, -]' in row


def test_max_minutes_stops_before_the_next_run(tmp_path: Path) -> None:
    """--max-minutes 0 starts no run and exits 3 (runs missing, call again)."""
    assert tune_campaign.main(['--out', str(tmp_path), *TINY, '--runs', '1',
                               '--max-minutes', '0']) == 3
    assert not list(tmp_path.glob('runs/*/run*.json'))


def test_report_without_runs_is_refused(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """--report-only or --no-run on a directory without runs exits 2 naming it; nothing written."""
    for flag in ('--report-only', '--no-run'):
        assert tune_campaign.main(['--out', str(tmp_path / 'none'), flag]) == 2
        assert 'no runs there' in capsys.readouterr().err
    assert not (tmp_path / 'none').exists()


def test_bad_groups_are_refused() -> None:
    """Unknown controller, reading or objective, and duplicates, exit 2 with a reason."""
    for g in ('bogus', 'fofpid:nope', 'fofpid:default:x', 'fofpid,fofpid'):
        with pytest.raises(ValueError):
            parse_groups(g)
    assert Group.parse('fostfpid:as_printed').label == 'fostfpid-as_printed-paper'


def _run(seed: int, curve: list[tuple[int, float]]) -> dict:
    return {'seed': seed, 'anytime': [list(p) for p in curve], 'evaluations': curve[-1][0]}


def test_best_at_reads_the_anytime_record() -> None:
    """best_at is the last best recorded within the budget, inf before the first record."""
    r = _run(0, [(10, 5.0), (20, 3.0), (40, 1.0)])
    assert [best_at(r, b) for b in (5, 10, 39, 40, 100)] == [math.inf, 5.0, 3.0, 1.0, 1.0]


def test_convergence_rule_on_constructed_runs() -> None:
    """Flat after half the budget with 3 runs within 5 %: converged; still falling: not."""
    flat = [_run(s, [(50, 1.2), (100, v), (200, v)]) for s, v in enumerate((1.0, 1.01, 1.04))]
    c = converged(flat)
    assert c['converged'] and c['doubling_gain'] == 0.0 and c['runs_within_5pct'] == 3
    falling = [_run(s, [(100, 1.0), (200, 0.9)]) for s in range(3)]
    c = converged(falling)
    assert not c['converged'] and c['doubling_gain'] == pytest.approx(0.1)
    spread = [_run(s, [(100, v), (200, v)]) for s, v in enumerate((1.0, 1.2, 1.3))]
    assert not converged(spread)['converged']


def test_shipped_set_is_the_best_eligible_run_and_replays(tmp_path: Path) -> None:
    """--ship writes the best run's gains; its record's scripts/tune command replays that run."""
    import shlex

    from fost_controller.params_file import read_params_file
    from fost_study import tune

    out, cfg = tmp_path / 'c', tmp_path / 'config'
    argv = ['--out', str(out), '--groups', 'fofpid:default', '--budget', '12', '--popsize', '4',
            '--duration', '0.05', '--workers', '1', '--quiet', '--runs', '2']
    assert tune_campaign.main([*argv, '--ship', str(cfg)]) == 0
    rec = json.loads((cfg / 'tuning' / 'fofpid.json').read_text())
    runs = [json.loads(p.read_text()) for p in sorted(out.glob('runs/*/run*.json'))]
    eligible = [c for c in rec['selection']['considered'] if c['eligible']]
    assert rec['seed'] == min(eligible, key=lambda c: c['best_f'])['seed']
    assert rec['best_vector'] == next(r for r in runs if r['seed'] == rec['seed'])['best_vector']
    params = read_params_file(cfg / 'fofpid.yaml', 'fofpid')
    assert [g['kp'] for g in params.gains] == rec['best_vector'][0::6]
    replay = shlex.split(rec['command'])[1:]
    replay[replay.index('--out') + 1] = str(tmp_path / 'r.yaml')
    assert tune.main([*replay, '--executor', 'serial', '--quiet', '--sensitivity-patterns',
                      '0']) == 0
    again = json.loads((tmp_path / 'r.json').read_text())
    assert list(again['best_vector'].values()) == rec['best_vector']
    assert again['anytime'] == rec['anytime']


def test_paper_distance_on_constructed_evaluations(tmp_path: Path) -> None:
    """Every cell 10x the paper's under one reading, 100x under the other: 1 and 2 decades."""
    from fost_study.tuning.protocol_paper import paper_distance

    groups = parse_groups('fostfpid:default,fofpid:default,iostfpid:default,'
                          'fostfpid:as_printed,iostfpid:as_printed')
    for g in groups:
        for seed in (0, 1):
            d = tmp_path / 'runs' / g.label
            d.mkdir(parents=True, exist_ok=True)
            (d / f'run{seed:02d}.json').write_text(json.dumps({'seed': seed, 'duration': 0.1}))
            for reading, factor in (('default', 10.0), ('as_printed', 100.0)):
                if g.controller != 'fofpid' and g.reading != reading:
                    continue
                rows = [{'study': 'tracking', 'magnitude': 0.0, 'controller': g.controller,
                         'iae1': factor * 1e-3, 'iae2': factor * 2e-3, 'iae3': factor * 3e-3,
                         'obf': factor * 0.01, 'paper_iae1': 1e-3, 'paper_iae2': 2e-3,
                         'paper_iae3': 3e-3, 'paper_obf': 0.01}]
                e = tmp_path / 'evals' / f'{g.label}@{reading}'
                e.mkdir(parents=True, exist_ok=True)
                (e / f'run{seed:02d}.json').write_text(json.dumps({'rows': rows}))
    res = paper_distance(tmp_path, groups, n_boot=200)
    assert res['readings']['default']['median_abs_log10'] == pytest.approx(1.0)
    assert res['readings']['as_printed']['ci95'] == pytest.approx([2.0, 2.0])
    assert res['readings']['default']['order_cases'] == 1
    (diff,) = res['differences']
    assert diff['ci95'] == pytest.approx([-1.0, -1.0]) and diff['verdict'] == 'default closer'
