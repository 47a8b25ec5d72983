"""scripts/reproduce: the --quick campaign end to end, resume after a kill, Dask, the statistics.

The end-to-end run goes through the bash wrapper with the default readings (those the
simulator can compute: as printed, GL memory 1000, true-position output metric, zero initial
state) and must write a CSV of finite values for >= 4 readings x 5 studies x the paper's 3
controllers (the baselines, also in the campaign, may diverge under the tiny quick tuning and
must then be flagged ``diverged``).
A smaller campaign (one reading, two controllers, every study) is the reference for a run
killed with SIGKILL and restarted, and for a run on a Dask LocalCluster: both must write the
same CSV bytes. The comparison figures are checked against a table computed by hand, and a
reading the simulator cannot compute must be refused by name.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from fost_study.readings import SIMULATOR_OPTIONS, ReadingError, SimulatorOption
from fost_study.reproduction.cli import parse_readings
from fost_study.reproduction.compare import order_agreement, reading_stats
from fost_study.reproduction.plan import select_cases

ROOT = Path(__file__).resolve().parents[4]
REPRODUCE = ROOT / 'scripts' / 'reproduce'
STUDIES = ('tracking', 'input_disturbance', 'output_disturbance', 'noise', 'mass')
SMALL = ['--quick', '--readings', 'as_printed', '--no-best', '--controllers', 'fofpid,iostfpid',
         '--workers', '2']


def _run(args: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND='Agg')
    return subprocess.run([str(REPRODUCE), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline='', encoding='utf8') as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope='module')
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run the default --quick campaign; return its output directory."""
    out = tmp_path_factory.mktemp('quick')
    t0 = time.perf_counter()
    proc = _run(['--quick', '--out', str(out)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    (out / 'wall_s.txt').write_text(f'{time.perf_counter() - t0:.1f}\n')
    return out


@pytest.fixture(scope='module')
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run an uninterrupted small campaign on threads (the reference of resume and Dask)."""
    out = tmp_path_factory.mktemp('small')
    proc = _run([*SMALL, '--out', str(out)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def test_quick_writes_finite_csv_for_every_reading_study_controller(quick: Path) -> None:
    """>= 4 readings x 5 studies x 3 controllers of finite IAE, IACCO and OBF."""
    rows = _rows(quick / 'reproduction.csv')
    combos = {(r['reading'], r['study'], r['controller']) for r in rows}
    readings = {r['reading'] for r in rows}
    assert len(readings) >= 4, readings
    for reading in readings:
        for study in STUDIES:
            for c in ('fostfpid', 'fofpid', 'iostfpid'):
                assert (reading, study, c) in combos, (reading, study, c)
    for r in rows:
        finite = all(math.isfinite(float(r[k])) for k in ('iae1', 'iae2', 'iae3', 'iacco', 'obf'))
        if r['controller'] in ('fostfpid', 'fofpid', 'iostfpid'):
            assert finite, (r['reading'], r['case'], r['controller'])
        else:  # a baseline may diverge under the tiny quick tuning: then it says so
            assert finite == (r['diverged'] == 'false'), (r['reading'], r['case'])
    needed = {'reading', 'study', 'case', 'controller', 'iae1', 'iae2', 'iae3', 'iacco', 'obf',
              'paper_iae1', 'paper_iae2', 'paper_iae3'}
    assert needed <= set(rows[0])


def test_quick_summary_figures_and_paper_columns(quick: Path) -> None:
    """summary.md states the quick budget and links the figures, which exist."""
    text = (quick / 'summary.md').read_text()
    assert '--quick run' in text and 'not converged' in text
    for name in ('fig_median_log_ratio.png', 'fig_within_2x.png', 'fig_order_match.png'):
        assert f']({name})' in text and (quick / name).stat().st_size > 1000
    rows = _rows(quick / 'reproduction.csv')
    mass = [r for r in rows if r['study'] == 'mass' and r['controller'] == 'fostfpid']
    assert mass and all(float(r['paper_obf']) > 0 for r in mass)  # Table 16
    track = [r for r in rows if r['study'] == 'tracking' and r['controller'] == 'fofpid']
    assert {float(r['paper_obf']) for r in track} == {0.0090}  # Section 6 text


def test_quick_under_five_minutes(quick: Path) -> None:
    """The --quick campaign (wrapper start to exit) took less than 5 minutes here."""
    assert float((quick / 'wall_s.txt').read_text()) < 300.0


def test_killed_campaign_resumes_to_the_same_csv(small: Path, tmp_path: Path) -> None:
    """SIGKILL after the first stored unit, then the same command: identical CSV, units reused."""
    out = tmp_path / 'killed'
    env = dict(os.environ, MPLBACKEND='Agg')
    proc = subprocess.Popen([str(REPRODUCE), *SMALL, '--out', str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if [p for p in (out / 'units').glob('tune-*.json') if '.seed' not in p.name]:
                break
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not (out / 'reproduction.csv').exists(), 'killed too late to test resuming'
    stored = len([p for p in (out / 'units').glob('*.json') if '.seed' not in p.name])
    assert stored >= 1
    again = _run([*SMALL, '--out', str(out)])
    assert again.returncode == 0, again.stderr[-3000:]
    assert again.stderr.count('(stored)') >= stored
    assert (out / 'reproduction.csv').read_bytes() == (small / 'reproduction.csv').read_bytes()


def test_report_only_reports_the_finished_readings(small: Path, tmp_path: Path) -> None:
    """--report-only computes nothing: all units stored gives the same CSV; one missing, a note."""
    import shutil

    out = tmp_path / 'copy'
    shutil.copytree(small / 'units', out / 'units')
    proc = _run([*SMALL, '--report-only', '--out', str(out)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / 'reproduction.csv').read_bytes() == (small / 'reproduction.csv').read_bytes()
    victim = sorted((out / 'units').glob('eval-*mass*.json'))[0]
    victim.unlink()
    proc = _run([*SMALL, '--report-only', '--out', str(out)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert not victim.exists()  # nothing was computed
    assert len(_rows(out / 'reproduction.csv')) == 0
    assert 'as_printed not reported: 1 unit(s)' in (out / 'summary.md').read_text()


def test_dask_gives_the_same_csv(small: Path, tmp_path: Path) -> None:
    """--executor dask (a LocalCluster of 2 workers) writes the same CSV bytes as threads."""
    pytest.importorskip('distributed')
    out = tmp_path / 'dask'
    proc = _run([*SMALL, '--executor', 'dask', '--out', str(out)])
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / 'reproduction.csv').read_bytes() == (small / 'reproduction.csv').read_bytes()


def _row(study: str, mag: float, c: str, ours: tuple, paper: tuple,
         obf: tuple = (math.nan, math.nan)) -> dict:
    return {'study': study, 'magnitude': mag, 'controller': c,
            'iae1': ours[0], 'iae2': ours[1], 'iae3': ours[2], 'obf': obf[0],
            'paper_iae1': paper[0], 'paper_iae2': paper[1], 'paper_iae3': paper[2],
            'paper_obf': obf[1]}


def test_statistics_against_a_hand_computed_table() -> None:
    """Median |log10 ratio|, share within 2x and order matches of a 2-case table by hand."""
    nan = math.nan
    rows = [
        # case 1 (IAE order): paper a < b; ours a < b -> match
        _row('noise', 0.001, 'a', (1e-3, 2e-3, 4e-3), (1e-3, 1e-3, 1e-3)),   # logs 0, .301, .602
        _row('noise', 0.001, 'b', (1e-2, 1e-2, 1e-2), (1e-2, 1e-3, 1e-2)),   # logs 0, 1, 0
        # case 2 (OBF order, the paper gives OBFs): paper b < a; ours a < b -> no match
        _row('mass', 0.105, 'a', (nan, nan, nan), (nan, nan, nan), (0.5, 2.0)),   # log .602
        _row('mass', 0.105, 'b', (nan, nan, nan), (nan, nan, nan), (math.inf, 1.0)),  # inf
    ]
    s = reading_stats(rows, ['a', 'b'])
    # 8 cells, sorted: 0, 0, 0, log 2, log 4, log 4, 1, inf -> median (log 2 + log 4) / 2
    assert s['cells'] == 8
    assert math.isclose(s['median_abs_log10'], math.log10(8.0) / 2, rel_tol=1e-12)
    assert s['within_2x'] == 0.5  # 0, 0, 0 and exactly 2x
    assert (s['order_matches'], s['order_cases']) == (1, 2)
    assert order_agreement(rows, ['a']) == (0, 0)  # one controller orders nothing


def test_reading_the_simulator_cannot_compute_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    """A key without a simulator field, at a non-implicit value, is refused by name."""
    monkeypatch.setitem(SIMULATOR_OPTIONS, 'alpha_integral',
                        SimulatorOption('no_such_field_in_the_simulator', 'outside'))
    with pytest.raises(ReadingError, match='alpha_integral.*not supported by this simulator'):
        parse_readings('alpha_integral_inside', STUDIES)
    assert [r.name for r in parse_readings('as_printed,initial_state=zero', STUDIES)] == [
        'as_printed', 'initial_state=zero']
    with pytest.raises(ReadingError, match='unknown reading'):
        parse_readings('as_printd', STUDIES)


def test_case_selection_keeps_both_signs_and_the_ends() -> None:
    """Two cases per study: the sweep's ends; the input study: +5 and -5 N*m."""
    assert select_cases('input_disturbance', 2) == (5.0, -5.0)
    assert select_cases('noise', 2) == (0.001, 0.010)
    assert select_cases('tracking', 2) == (0.0,)
    assert len(select_cases('input_disturbance', None)) == 20


def test_baselines_join_when_the_simulator_and_tuner_accept_them() -> None:
    """probe_baselines refuses none today; their tuning ignores the fuzzy-only reading keys."""
    from fost_study.readings import AS_PRINTED
    from fost_study.reproduction.plan import probe_baselines, tuning_reading

    assert probe_baselines() == {}
    r = AS_PRINTED.with_values(gl_memory=1000, initial_state='zero')
    assert tuning_reading(r, 'pid') == {'initial_state': 'zero'}
    assert tuning_reading(r, 'fofpid') == {'gl_memory': 1000, 'alpha_integral': 'outside',
                                           'initial_state': 'zero'}


def test_a_tune_unit_is_keyed_by_its_search_box(monkeypatch: pytest.MonkeyPatch) -> None:
    """Another search box is another tune unit (a stored tuning is never reused for it)."""
    from fost_study.readings import AS_PRINTED
    from fost_study.reproduction.campaign import tune_spec
    from fost_study.reproduction.plan import CampaignSettings, spec_hash
    from fost_study.tuning import space

    st = CampaignSettings()
    before = {c: spec_hash(tune_spec(st, AS_PRINTED, c)) for c in ('fostfpid', 'pid')}
    monkeypatch.setitem(space.DEFAULT_BOUNDS, 'kp', (20.0, 1e5))
    monkeypatch.setitem(space.BASELINE_BOUNDS, 'pid', {**space.BASELINE_BOUNDS['pid'],
                                                       'tf': (1e-4, 0.1)})
    for c in ('fostfpid', 'pid'):
        assert spec_hash(tune_spec(st, AS_PRINTED, c)) != before[c], c


def test_best_combination_takes_each_keys_closest_value() -> None:
    """Best combination: every improving single-key ablation, per key its closest value only."""
    from fost_study.reproduction.campaign import Campaign, CampaignOutcome
    from fost_study.reproduction.plan import ablation

    out = CampaignOutcome()
    scores = {'as_printed': 1.56, 'noise_hold_0.01': 1.46, 'noise_hold_0.1': 1.29,
              'alpha_integral_inside': 0.92, 'output_metric_true': 2.27}
    for name, score in scores.items():
        out.readings[name] = ablation(name)
        out.stats[name] = {'median_abs_log10': score}
    best = Campaign.best_reading(None, out)  # type: ignore[arg-type]  # uses the outcome only
    assert best is not None and best.name == 'best_combination'
    assert best.noise_hold == 0.1 and best.alpha_integral == 'inside'
    assert best.output_metric == ablation('as_printed').output_metric
    out.stats['noise_hold_0.1'] = {'median_abs_log10': 1.50}  # now 0.01 is the closer one
    assert Campaign.best_reading(None, out).noise_hold == 0.01  # type: ignore[arg-type,union-attr]
