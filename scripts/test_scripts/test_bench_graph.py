"""Smoke tests of ``scripts/bench_graph`` and ``scripts/run_graph``'s command line.

The bench's quick run must succeed and its JSON must hold every figure (positive finite
numbers) of every deployment (separate, split, composed), each with its worst repeat, the
realtime figures again with the live view (``run_graph --view``) side by side, and the CPU of
every node; whether the targets are met is the benchmark's business, never a unit test's. The
median and worst of the repeats are checked on values worked out by hand. ``run_graph
--dry-run`` shows the commands: installed executables, one parameters file, the remaps of the
study, in the split deployment (the default) and with every node its own process. The
machine's wake-up floor (a lone thread waiting for 1 ms slots) is in the JSON, ordered
percentiles and a share, at SCHED_FIFO too or with the reason it was refused.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _bench_module() -> Any:
    spec = importlib.util.spec_from_file_location('bench_graph',
                                                  ROOT / 'scripts' / 'lib' / 'bench_graph.py')
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

FIGURES = (
    'lockstep_rtf_tracking', 'lockstep_rtf_full',
    'lockstep_rtf_tracking_composed', 'lockstep_rtf_full_composed',
    'lockstep_rtf_tracking_intra', 'lockstep_rtf_full_intra',
    'lockstep_rtf_tracking_split', 'lockstep_rtf_full_split',
    'realtime_rate_hz', 'period_jitter_us_p99', 'latency_us_p50', 'latency_us_p99',
    'realtime_split_rate_hz', 'realtime_split_jitter_us_p99', 'realtime_split_latency_us_p50',
    'realtime_split_latency_us_p99',
    'lockstep_rtf_tracking_in_driver', 'lockstep_rtf_full_in_driver',
    'realtime_in_driver_rate_hz', 'realtime_in_driver_latency_us_p50',
    'realtime_in_driver_latency_us_p99',
    'lockstep_round_trip_us_p50',
    'realtime_view_rate_hz', 'realtime_view_jitter_us_p99', 'realtime_view_latency_us_p50',
    'realtime_view_latency_us_p99',
)


#: The arrangements the quick smoke run starts: one of every deployment and study shape
#: (separate, split, in_driver; tracking and the full graph; realtime with and without the
#: view); the others differ from these only in run_graph options that run_graph's own tests
#: cover, and :func:`test_quick_plan_names_every_figure` checks that the full quick plan
#: still holds them.
SMOKE = ('tracking', 'full', 'tracking_split', 'full_split', 'tracking_in_driver',
         'realtime', 'realtime_view', 'realtime_split', 'realtime_in_driver')


def _figure_arrangement(key: str, names: list[str]) -> str:
    """Return the arrangement a figure key comes from (the longest name it carries)."""
    if key.startswith('lockstep_rtf_'):
        return key.removeprefix('lockstep_rtf_')
    if key == 'lockstep_round_trip_us_p50':
        return 'full'
    if key in ('realtime_rate_hz', 'period_jitter_us_p99', 'latency_us_p50', 'latency_us_p99'):
        return 'realtime'
    return max((n for n in names if key.startswith(n + '_')), key=len)


def _quick_plan() -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    bench = _bench_module()
    return bench.arrangements(bench.argparse.Namespace(quick=True, variants=False), 0.3, 1.0)


def test_quick_plan_names_every_figure() -> None:
    """Every figure of the smoke list comes from an arrangement of the --quick plan."""
    bench = _bench_module()
    lock, rt = _quick_plan()
    names = [*lock, *rt]
    assert {_figure_arrangement(k, names) for k in FIGURES} <= set(names)
    assert set(SMOKE) <= set(names)
    kept = bench.selected((lock, rt), 'realtime_split,tracking')
    assert kept == ({'tracking': lock['tracking']}, {'realtime_split': rt['realtime_split']})
    with pytest.raises(ValueError, match=r"unknown arrangement\(s\) \['nope'\]"):
        bench.selected((lock, rt), 'tracking,nope')


@pytest.mark.slow
@pytest.mark.graph
# once on a fresh clone (cold caches, 2 cores) the full graph's controller missed the plant's
# 120 s start-up window; the same run passed right after: start-up timing, not the bench's logic
@pytest.mark.flaky(reruns=1)
def test_bench_graph_quick_json() -> None:
    """`bench_graph --quick --json --only SMOKE` exits 0; its last line has every such figure."""
    proc = subprocess.run([str(ROOT / 'scripts' / 'bench_graph'), '--quick', '--json',
                           '--only', ','.join(SMOKE)],
                          capture_output=True, text=True, timeout=600, check=False, cwd=ROOT,
                          env=os.environ)
    assert proc.returncode == 0, proc.stderr[-3000:]
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    assert data['repeats'] == 1  # --quick: one run of each arrangement
    names = [*(plan := _quick_plan())[0], *plan[1]]
    ran = [k for k in FIGURES if _figure_arrangement(k, names) in SMOKE]
    assert len(ran) >= 20 and 'lockstep_rtf_full_composed' not in data  # not selected: not run
    assert set(data['runs']) == set(SMOKE)
    for key in ran:
        value = data[key]
        assert isinstance(value, (int, float)) and not isinstance(value, bool), key
        assert math.isfinite(value) and value > 0, (key, value)
        assert data[f'{key}_worst'] == value, key  # one repeat: its worst is its median
        assert data['repeat_values'][key] == [value], key
    for prefix in ('realtime', 'realtime_split'):
        for figure in ('late_pct', 'stale_commands_pct'):
            share = data[f'{prefix}_{figure}']
            assert isinstance(share, (int, float)) and 0.0 <= share <= 100.0, (prefix, figure)
    assert set(data['cpu_pct_per_node_split']) == {'graph_container', 'fost_controller'}
    assert set(data['targets_met_worst']) == set(data['targets_met'])
    assert set(data['cpu_pct_per_node']) == {'plant', 'reference', 'disturbance', 'noise',
                                             'fost_controller'}
    assert all(v is not None and v >= 0 for v in data['cpu_pct_per_node'].values())
    assert set(data['targets_met']) >= {'lockstep_rtf_tracking', 'lockstep_rtf_full',
                                        'realtime_late_pct', 'latency_us_p99'}
    assert 0.0 <= data['realtime_view_late_pct'] <= 100.0
    assert 'viz' in data['cpu_pct_per_node_realtime_view']
    effect = data['view_effect']  # side by side: the realtime figures without and with
    for key in ('realtime_rate_hz', 'realtime_late_pct', 'latency_us_p50', 'latency_us_p99'):
        row = effect[key]
        assert row['without'] == data[key] and row['with'] is not None, (key, row)
    assert effect['latency_us_p99']['ratio'] == round(
        data['realtime_view_latency_us_p99'] / data['latency_us_p99'], 3)
    assert 'lockstep_rtf_tracking' not in effect  # --quick: no lockstep run with the view
    for label in ('sleep', 'spin'):  # the machine's wake-up floor, sleeping and spinning
        p50, p99, p999 = (data[f'wakeup_{label}_late_us_{q}'] for q in ('p50', 'p99', 'p999'))
        assert 0 <= p50 <= p99 <= p999, (label, p50, p99, p999)
        assert 0.0 <= data[f'wakeup_{label}_late_pct'] <= 100.0
    if 'wakeup_fifo_unavailable' in data:  # this user may not use SCHED_FIFO: says why
        assert 'SCHED_FIFO' in data['wakeup_fifo_unavailable']
        assert not any(k.startswith('wakeup_fifo_late') for k in data)
    else:
        p50, p99, p999 = (data[f'wakeup_fifo_late_us_{q}'] for q in ('p50', 'p99', 'p999'))
        assert 0 <= p50 <= p99 <= p999, ('fifo', p50, p99, p999)
        assert 0.0 <= data['wakeup_fifo_late_pct'] <= 100.0
    assert 'wakeup_failure' not in data
    assert data['failures'] == {}


def test_wakeup_fifo_refused_is_a_reported_finding(monkeypatch: pytest.MonkeyPatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """A refused SCHED_FIFO makes the floor's probe say why (exit 0), not measure or fail."""
    bench = _bench_module()

    def refuse(*_args: Any) -> None:
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    assert bench.wakeup_member(0.01, 0.0, bench.FIFO_PROBE) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(out) == {'unavailable'}
    assert f'SCHED_FIFO {bench.FIFO_PROBE} not permitted' in out['unavailable']
    assert 'Operation not permitted' in out['unavailable']


def test_bench_aggregate_median_and_worst() -> None:
    """Median and worst of the repeats: lowest rtf/rate, highest latency; failures left out."""
    agg = _bench_module().aggregate({
        'lockstep_rtf_full_split': [1.2, 0.9, 1.5],
        'realtime_split_rate_hz': [999.0, 990.5, None, 1000.0],
        'realtime_split_latency_us_p99': [700, 1200, 800, 650],
        'realtime_split_late_pct': [None, None]})
    assert agg['lockstep_rtf_full_split'] == 1.2 and agg['lockstep_rtf_full_split_worst'] == 0.9
    assert agg['realtime_split_rate_hz'] == 999.0
    assert agg['realtime_split_rate_hz_worst'] == 990.5
    assert agg['realtime_split_latency_us_p99'] == 750  # (700 + 800) / 2
    assert agg['realtime_split_latency_us_p99_worst'] == 1200
    assert agg['realtime_split_late_pct'] is None and agg['realtime_split_late_pct_worst'] is None
    assert agg['repeat_values']['realtime_split_rate_hz'] == [999.0, 990.5, None, 1000.0]


def test_run_graph_dry_run_shows_the_processes() -> None:
    """--dry-run prints one installed executable per process with the study's params and remaps."""
    def dry(*extra: str) -> tuple[list[str], str]:
        proc = subprocess.run([str(ROOT / 'scripts' / 'run_graph'), '--dry-run', '--study',
                               'noise', '--magnitude', '0.004', '--record',
                               '/tmp/never_written_bag', *extra],
                              capture_output=True, text=True, timeout=120, check=False,
                              cwd=ROOT, env=os.environ)
        assert proc.returncode == 0, proc.stderr
        return [ln for ln in proc.stdout.splitlines() if ln.startswith('/')], proc.stdout

    lines, _ = dry()  # split, the default: the plant's process holds the stages
    assert [Path(ln.split()[0]).name for ln in lines] == [
        'recorder_node', 'controller_node', 'state_publisher_node', 'graph_container']
    box = lines[-1].split()
    assert box[box.index('--nodes') + 1] == 'reference,noise,plant' and '--intra-process' in box
    key = box[box.index('--auth-key-file') + 1]
    assert Path(key).name == 'run.key' and Path(key).parent == Path(
        lines[0].split()[lines[0].split().index('--params-file') + 1]).parent
    lines, stdout = dry('--deployment', 'separate')
    exes = [Path(ln.split()[0]) for ln in lines]
    assert [e.name for e in exes] == ['recorder_node', 'reference_node', 'noise_node',
                                      'controller_node', 'state_publisher_node', 'plant_node']
    for e in exes:  # ros2_ws/install/<pkg>/lib/<pkg>/<exe>, where `ros2 run` looks
        assert e.parents[1].name == 'lib' and e.parents[3].name == 'install', e
        assert e.parent.name == e.parents[2].name and e.is_file(), e
    noise = next(ln for ln in lines if 'noise_node' in ln)
    assert '-r /joint_states/disturbed:=/joint_states' in noise
    ctrl = next(ln for ln in lines if 'controller_node' in ln)
    assert '-r /joint_states:=/joint_states/measured' in ctrl
    assert all('--params-file' in ln for ln in lines)
    # /joint_states readers the plant waits for: reference, noise, recorder, run_graph's "go"
    assert 'per: 0.004' in stdout and 'wait_for_subscribers: 4' in stdout


def test_run_graph_rejects_bad_options() -> None:
    """A bad magnitude, clashing deployments or a negative recorder window exit 2 (usage)."""
    for args in (['--study', 'tracking', '--magnitude', '1.0'],
                 ['--study', 'noise', '--magnitude', '-0.1'],
                 ['--intra-process', '--deployment', 'separate'],
                 ['--composed', '--deployment', 'split'], ['--recorder-window', '-1'],
                 ['--mode', 'realtime', '--realtime-spin', '0.001'],
                 ['--mode', 'realtime', '--realtime-spin=-1e-4']):
        proc = subprocess.run([str(ROOT / 'scripts' / 'run_graph'), *args], capture_output=True,
                              text=True, timeout=120, check=False, cwd=ROOT, env=os.environ)
        assert proc.returncode == 2, (args, proc.stderr)
        assert 'error' in proc.stderr


def test_bench_graph_rejects_bad_options() -> None:
    """Zero repeats or a non-positive / non-finite duration exit 2 naming the flag, unrun."""
    for args, flag in ((['--repeats', '0'], '--repeats'), (['--duration', '-1'], '--duration'),
                       (['--realtime-duration', 'nan'], '--realtime-duration'),
                       (['--wakeup-duration', '0'], '--wakeup-duration'),
                       (['--wakeup-duration', 'inf'], '--wakeup-duration')):
        proc = subprocess.run([str(ROOT / 'scripts' / 'bench_graph'), *args], capture_output=True,
                              text=True, timeout=120, check=False, cwd=ROOT, env=os.environ)
        assert proc.returncode == 2, (args, proc.stderr)
        assert flag in proc.stderr and 'error' in proc.stderr, (args, proc.stderr)
