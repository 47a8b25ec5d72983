"""scripts/tune (cuckoo-search tuner CLI), its convergence plot and the shipped tuned gain files.

Tiny runs (2 iterations, 4 nests, 0.2 s episodes) exercise the whole pipeline: the YAML must
load into a real :class:`ControllerNode` through ``--ros-args --params-file`` with every value
unchanged, the JSON record must carry the documented keys and per-link metrics that an
independent :func:`simulate` call (the step-by-step ``'classes'`` engine) reproduces, a
checkpointed run stopped and resumed must equal an uninterrupted one, and bad bounds must be
refused with a message on stderr and a non-zero exit status. The shipped
``config/{fostfpid,fofpid,iostfpid}.yaml`` must load into the node, name all 18 gains and
reproduce the OBF of their tuning record. ``--apply`` is checked against a running node. The
record's chatter figures are checked against the torque log of an independent episode, and
``--objective deployable`` against its definition ``OBF + W * penalty``.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import threading
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest
import yaml

SRC = Path(__file__).resolve().parents[2]
ROOT = SRC.parents[1]
TUNE = ROOT / 'scripts' / 'tune'
CONFIG = SRC / 'fost_controller' / 'config'
CONTROLLERS = ('fostfpid', 'fofpid', 'iostfpid')
TINY = ['--optimizer', 'cuckoo', '--iterations', '2', '--nests', '4', '--duration', '0.2',
        '--quiet']
RECORD_KEYS = {
    'controller', 'case', 'seed', 'settings', 'gain_scale', 'bounds', 'search_space', 'history',
    'best_f', 'best_gains', 'best', 'iterations', 'evaluations', 'wall_time_s', 'machine',
    'revision', 'workers', 'executor', 'command', 'objective_kind', 'chatter', 'sensitivity',
}
ROS_SUFFIX = {'kp': 'kp', 'kd': 'kd', 'kupd': 'kupd', 'kupi': 'kupi', 'mu': 'mu', 'lam': 'lambda'}


def _load_script(name: str) -> ModuleType:
    return importlib.import_module(f'fost_study.{name}')


@pytest.fixture(scope='module')
def tune() -> ModuleType:
    return _load_script('tune')


@pytest.fixture(scope='module')
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny fostfpid run through the bash wrapper; returns its YAML path."""
    out = tmp_path_factory.mktemp('tune') / 'fostfpid.yaml'
    proc = subprocess.run([str(TUNE), '--controller', 'fostfpid', '--out', str(out), *TINY],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def _flatten(tree: dict[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def _node_params(path: Path, names: list[str]) -> tuple[Any, dict[str, Any]]:
    """Construct a ControllerNode from ``--params-file path``; its controller and values."""
    rclpy = pytest.importorskip('rclpy')
    from fost_controller.controller_node import ControllerNode

    context = rclpy.Context()
    rclpy.init(context=context, args=['--ros-args', '--params-file', str(path)])
    try:
        node = ControllerNode(context=context)
        try:
            values = {n: node.get_parameter(n).value for n in names}
            return node.controller.gains, values
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def _gains_in_file(params: dict[str, Any]) -> list[Any]:
    from fost_controller.core.controllers import JointGains

    return [JointGains(**{f: params[f'joint{j}.{s}'] for f, s in ROS_SUFFIX.items()})
            for j in (1, 2, 3)]


# ------------------------------------------------------------------------------ tiny run outputs
def test_tiny_run_yaml_loads_into_node_unchanged(tiny_run: Path) -> None:
    """The tuned YAML configures a ControllerNode via --params-file with every value equal."""
    params = _flatten(yaml.safe_load(tiny_run.read_text())['fost_controller']['ros__parameters'])
    assert params['controller_type'] == 'fostfpid'
    gains, values = _node_params(tiny_run, list(params))
    assert values == params
    assert list(gains) == _gains_in_file(params)


def test_tiny_run_json_record(tiny_run: Path, tune: ModuleType) -> None:
    """The JSON has the documented keys, natural-unit bounds holding the best gains, metrics."""
    from fost_study.simulator import StudyCase, gains_from_vector, simulate

    rec = json.loads(tiny_run.with_suffix('.json').read_text())
    assert RECORD_KEYS <= set(rec)
    assert rec['settings'] == {'n_nests': 4, 'pa': 0.25, 'beta': 1.5, 'step_scale': 0.01,
                               'max_iter': 2, 'tol': 1e-9, 'seed': 0}
    assert len(rec['history']) == 3 and rec['evaluations'] == 4 * (1 + 2 * 2)
    assert all(a >= b for a, b in zip(rec['history'], rec['history'][1:], strict=False))
    assert rec['machine']['cpu_count'] >= 1 and rec['revision']
    # bounds in natural units, gains searched as log10, best gains inside the box
    assert rec['bounds']['kp1'] == {'lower': 10.0, 'upper': 1e5, 'scale': 'log10',
                                    'unit': '1/rad'}
    assert rec['bounds']['mu2']['scale'] == 'linear'
    assert rec['search_space']['names'][0] == 'log10_kp1'
    assert math.isclose(rec['search_space']['upper'][0], 5.0)
    x = [rec['best_vector'][n] for n in tune.param_names()]
    for n, v in rec['best_vector'].items():
        assert rec['bounds'][n]['lower'] <= v <= rec['bounds'][n]['upper'], n
    # per-link metrics: an independent episode (the step-by-step classes engine) agrees
    ep = simulate(gains_from_vector(x), StudyCase('tracking', duration=0.2), engine='classes',
                  controller_type='fostfpid')
    best = rec['best']
    np.testing.assert_allclose(best['per_link']['iae'], ep.metrics.iae, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(best['per_link']['iacco'], ep.metrics.iacco, rtol=1e-9,
                               atol=1e-12)
    assert math.isclose(best['obf'], float(ep.metrics.obf), rel_tol=1e-9)
    assert math.isclose(rec['best_f'], best['obf'], rel_tol=1e-12)
    # chatter figures from the same episode's torque log; the sensitivity is a small number
    from fost_study.chatter import chatter_figures

    ch = chatter_figures(ep.tau, ep.r, ep.case.h)
    assert rec['objective_kind'] == 'paper' and rec['chatter']['paper_obf'] == best['obf']
    np.testing.assert_allclose(rec['chatter']['tv'], ch['tv'], rtol=1e-9)
    np.testing.assert_allclose(rec['chatter']['tv_ratio'], ch['tv_ratio'], rtol=1e-9)
    assert rec['sensitivity'] == max(rec['sensitivity_detail']['changes'])
    assert rec['sensitivity_detail']['rel'] == 1e-12


def test_deployable_objective_record(tmp_path: Path, tune: ModuleType) -> None:
    """--objective deployable minimises OBF + w * penalty; the record keeps the paper OBF."""
    out = tmp_path / 'dep.yaml'
    assert tune.main(['--controller', 'fofpid', '--out', str(out), *TINY, '--objective',
                      'deployable', '--chatter-weight', '0.01']) == 0
    rec = json.loads(out.with_suffix('.json').read_text())
    ch = rec['chatter']
    assert rec['objective_kind'] == 'deployable' and ch['weight'] == 0.01
    assert ch['paper_obf'] == rec['best']['obf']
    assert math.isclose(ch['deployable_obf'], ch['paper_obf'] + 0.01 * ch['penalty'],
                        rel_tol=1e-15)
    assert math.isclose(rec['best_f'], ch['deployable_obf'], rel_tol=1e-12)
    assert ch['penalty'] == pytest.approx(np.mean(np.maximum(np.asarray(ch['tv_ratio']) - 1, 0)))
    assert 'deployable objective' in out.read_text().splitlines()[1]


def test_start_gains_are_the_first_episode(tmp_path: Path, tune: ModuleType) -> None:
    """--start scores the given gains first (their own OBF) and the best is never worse."""
    from fost_controller.core.controllers import JointGains
    from fost_controller.params_file import read_params_file
    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.simulator import StudyCase, simulate

    out = tmp_path / 'start.yaml'
    start = CONFIG / 'fofpid.yaml'
    assert tune.main(['--controller', 'fofpid', '--out', str(out), '--start', str(start),
                      '--cma-sigma', '0.01', '--restarts', '0', '--cma-popsize', '6',
                      '--budget', '13', '--duration', '0.2', '--quiet',
                      '--sensitivity-patterns', '0', '--executor', 'serial']) == 0
    rec = json.loads(out.with_suffix('.json').read_text())
    gains = read_params_file(start, 'fofpid').gains
    cfg = simulation_config(DEFAULT, study='tracking', duration=0.2, controller='fofpid')
    ep = simulate([JointGains(**g) for g in gains], StudyCase('tracking', 0.0, 0, 0.2), cfg,
                  record=False)
    assert rec['start']['params_file'] == str(start)
    assert rec['anytime'][0] == [1, pytest.approx(float(ep.metrics.obf), rel=1e-12)]
    assert rec['best_f'] <= rec['anytime'][0][1] and rec['restarts'][0]['kind'] == 'start'


@pytest.mark.parametrize(('args', 'message'), [
    (['--optimizer', 'de'], '--start is for --optimizer cma'),
    (['--controller', 'pid'], '--start is for the fuzzy controllers'),
    (['--start-file', 'fostfpid.yaml'], "controller_type 'fostfpid' != expected 'fofpid'"),
])
def test_bad_start_rejected(tmp_path: Path, tune: ModuleType,
                            capsys: pytest.CaptureFixture[str], args: list[str],
                            message: str) -> None:
    """--start with another optimizer, a baseline or another controller's file exits 2."""
    start = CONFIG / 'fofpid.yaml'
    if args[0] == '--start-file':
        start, args = CONFIG / args[1], []
    ctrl = [] if '--controller' in args else ['--controller', 'fofpid']
    out = tmp_path / 'x.yaml'
    assert tune.main([*ctrl, *args, '--out', str(out), '--start', str(start), '--budget', '24',
                      '--duration', '0.2', '--quiet']) == tune.EXIT_USAGE
    err = capsys.readouterr().err
    assert message in err, err
    assert not out.exists()


def test_iostfpid_searches_12_gains_with_orders_fixed(tmp_path: Path, tune: ModuleType) -> None:
    """IOSTFPID: a 12-dimensional search, mu = lambda = 1 in the YAML and recorded as fixed."""
    out = tmp_path / 'io.yaml'
    assert tune.main(['--controller', 'iostfpid', '--out', str(out), *TINY]) == 0
    rec = json.loads(out.with_suffix('.json').read_text())
    assert len(rec['search_space']['names']) == 12
    assert rec['bounds']['lam3'] == {'scale': 'fixed', 'value': 1.0, 'unit': '1',
                                     'reason': 'iostfpid forces mu = lambda = 1'}
    params = yaml.safe_load(out.read_text())['fost_controller']['ros__parameters']
    assert params['controller_type'] == 'iostfpid'
    assert all(params[j]['mu'] == 1.0 and params[j]['lambda'] == 1.0
               for j in ('joint1', 'joint2', 'joint3'))


def test_resume_equals_uninterrupted_run(tmp_path: Path, tiny_run: Path,
                                         tune: ModuleType) -> None:
    """--stop-after 1 then --resume from the checkpoint reproduces the uninterrupted run."""
    out = tmp_path / 'resumed.yaml'
    ck = tmp_path / 'ck.npz'
    base = ['--controller', 'fostfpid', '--out', str(out), '--checkpoint', str(ck), *TINY]
    assert tune.main([*base, '--stop-after', '1']) == tune.EXIT_STOPPED
    assert ck.is_file() and not out.exists()
    assert tune.main([*base, '--resume']) == 0
    a = json.loads(tiny_run.with_suffix('.json').read_text())
    b = json.loads(out.with_suffix('.json').read_text())
    for key in ('history', 'best_f', 'best_vector', 'best', 'evaluations', 'iterations'):
        assert a[key] == b[key], key
    assert b['resumed'] is True
    body = [ln for ln in tiny_run.read_text().splitlines() if not ln.startswith('#')]
    assert body == [ln for ln in out.read_text().splitlines() if not ln.startswith('#')]
    # a checkpoint of another controller is refused
    assert tune.main(['--controller', 'fofpid', '--out', str(out), '--checkpoint', str(ck),
                      *TINY, '--resume']) == tune.EXIT_USAGE


def test_result_independent_of_workers(tmp_path: Path, tune: ModuleType) -> None:
    """Serial evaluation (--workers 1) and the 2-thread pool give bit-identical results."""
    recs = []
    for w in ('1', '2'):
        out = tmp_path / f'w{w}.yaml'
        assert tune.main(['--controller', 'fofpid', '--out', str(out), '--workers', w,
                          *TINY]) == 0
        recs.append(json.loads(out.with_suffix('.json').read_text()))
    assert recs[0]['history'] == recs[1]['history']
    assert recs[0]['best_vector'] == recs[1]['best_vector']
    assert (recs[0]['executor'], recs[1]['executor']) == ('serial', 'thread')


# ------------------------------------------------------------------------------ bad arguments
def test_bad_bound_exits_nonzero_with_message(tmp_path: Path) -> None:
    """The wrapper exits 2 on lo >= hi, with one clear line on stderr and no output files."""
    out = tmp_path / 'x.yaml'
    proc = subprocess.run([str(TUNE), '--controller', 'fostfpid', '--out', str(out),
                           '--bound', 'kp=100:10', *TINY], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2
    assert "bound 'kp': lower 100.0 must be < upper 10.0" in proc.stderr
    assert 'Traceback' not in proc.stderr and not out.exists()


@pytest.mark.parametrize(('args', 'message'), [
    (['--bound', 'kq=1:2'], "unknown bound name 'kq'"),
    (['--bound', 'kp4=1:2'], "unknown bound name 'kp4'"),
    (['--bound', 'kd2=5:5'], 'must be < upper'),
    (['--bound', 'kp=0:100'], 'must be > 0 when gains are searched as log10'),
    (['--bound', 'kp=-1:100', '--gain-scale', 'linear'], 'outside the valid gain range'),
    (['--bound', 'mu=0.2:1.5'], 'outside the valid order range [0, 1]'),
    (['--bound', 'kp=10'], 'expected NAME=LO:HI'),
    (['--bound', 'kp=a:10'], "'a' is not a number"),
    (['--bound', 'lambda=0.5:0.9', '--controller', 'iostfpid'], 'fixed to 1 for iostfpid'),
    (['--bounds', 'missing.yaml'], 'cannot read the file'),
    (['--bounds', 'list.yaml'], 'expected a mapping name: [lo, hi]'),
    (['--bounds', 'three.yaml'], "'kp' must be [lo, hi]"),
    (['--bounds', 'broken.yaml'], 'not valid YAML'),
    (['--resume'], '--resume needs --checkpoint'),
    (['--nests', '1'], '--nests must be an integer >= 2'),
    (['--chatter-weight', '-1'], 'must be finite >= 0'),
    (['--sensitivity-patterns', '-1'], 'must be >= 0'),
])
def test_bad_arguments_rejected(tmp_path: Path, tune: ModuleType,
                                capsys: pytest.CaptureFixture[str], args: list[str],
                                message: str) -> None:
    """Bad bounds, bound files and settings exit 2 with a message naming the problem."""
    (tmp_path / 'list.yaml').write_text('- 1\n- 2\n')
    (tmp_path / 'three.yaml').write_text('kp: [1.0, 2.0, 3.0]\n')
    (tmp_path / 'broken.yaml').write_text('kp: [1.0, 2.0\n')
    args = [str(tmp_path / a) if a.endswith('.yaml') else a for a in args]
    ctrl = [] if '--controller' in args else ['--controller', 'fostfpid']
    out = tmp_path / 'x.yaml'
    assert tune.main([*ctrl, '--out', str(out), *TINY, *args]) == tune.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith('scripts/tune: error: ') and message in err, err
    assert not out.exists()


def test_bounds_file_and_overrides(tmp_path: Path, tune: ModuleType) -> None:
    """A bounds file applies first, --bound after it; per-joint names override one joint."""
    f = tmp_path / 'b.yaml'
    f.write_text('bounds:\n  kp: [20.0, 2000.0]\n  lambda2: {lower: 0.3, upper: 0.6}\n')
    space = tune.build_space('fofpid', [*tune.load_bounds_file(f), ('kp3', 50.0, 500.0)])
    assert space.bounds['kp1'] == space.bounds['kp2'] == (20.0, 2000.0)
    assert space.bounds['kp3'] == (50.0, 500.0)
    assert space.bounds['lam2'] == (0.3, 0.6) and space.bounds['lam1'] == (0.01, 0.99)
    b = space.csa_bounds()
    assert b.names[0] == 'log10_kp1' and math.isclose(b.upper[0], math.log10(2000.0))
    x = space.to_vector(np.asarray(b.lower))
    assert math.isclose(x[0], 20.0) and x[4] == 0.01


# ------------------------------------------------------------------------------ shipped configs
@pytest.mark.parametrize('controller', CONTROLLERS)
def test_shipped_config_loads_and_matches_record(controller: str) -> None:
    """config/<c>.yaml loads into the node, names all 18 gains, reproduces its record's OBF.

    The shipped loops are non-chaotic (record sensitivity < 1e-6) and the core computes the
    same bits on every x86-64 CPU, so the OBF must match the record exactly, whichever CPU
    made the record (its fingerprint is in the record).
    """
    from fost_study.simulator import StudyCase, simulate

    path = CONFIG / f'{controller}.yaml'
    params = _flatten(yaml.safe_load(path.read_text())['fost_controller']['ros__parameters'])
    assert params['controller_type'] == controller
    gain_names = {f'joint{j}.{s}' for j in (1, 2, 3) for s in ROS_SUFFIX.values()}
    assert gain_names <= set(params) and len(gain_names) == 18
    gains, values = _node_params(path, list(params))
    assert values == params
    assert list(gains) == _gains_in_file(params)
    rec = json.loads((CONFIG / 'tuning' / f'{controller}.json').read_text())
    assert rec['controller'] == controller and rec['case']['case_id'] == 'tracking'
    assert rec['optimizer'] in ('cma', 'cuckoo') and rec['settings']
    assert rec['machine']['cpu_model'] and 'numpy_simd' in rec['machine']
    assert rec['sensitivity'] is not None and rec['sensitivity'] < 1e-6, rec['sensitivity']
    ep = simulate(gains, StudyCase('tracking'), controller_type=controller, record=False)
    assert float(ep.metrics.obf) == rec['best']['obf']


@pytest.mark.parametrize('controller', ['pid', 'computed_torque'])
def test_shipped_baseline_config_matches_record(controller: str) -> None:
    """config/<baseline>.yaml reproduces its tuning record's OBF exactly; its loop is smooth."""
    from fost_controller.params_file import read_params_file
    from fost_study.simulator import StudyCase, simulate

    params = read_params_file(CONFIG / f'{controller}.yaml', controller)
    rec = json.loads((CONFIG / 'tuning' / f'{controller}.json').read_text())
    gains = [[g[f] for f in rec['best_gains']['joint1']] for g in params.gains]
    ep = simulate(gains, StudyCase('tracking'), controller_type=controller, record=False)
    assert float(ep.metrics.obf) == rec['best']['obf']
    assert rec['sensitivity'] < 1e-6 and 'numpy_simd' in rec['machine']


# ------------------------------------------------------------------------------ plot, --apply
def test_plot_convergence_writes_png(tmp_path: Path, tiny_run: Path) -> None:
    """plot_convergence draws a PNG from tuning records and refuses a non-record file."""
    plot = _load_script('plot_convergence')
    png = tmp_path / 'fig13.png'
    rec = tiny_run.with_suffix('.json')
    assert plot.main(['-o', str(png), str(rec), str(rec)]) == 0
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    bad = tmp_path / 'bad.json'
    bad.write_text('{"history": []}')
    assert plot.main(['-o', str(png), str(bad)]) == 2


@pytest.mark.graph
def test_apply_sets_gains_on_running_node(tune: ModuleType,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """--apply sets all 18 gains atomically on a live node; another controller is refused."""
    rclpy = pytest.importorskip('rclpy')
    from fost_controller.controller_node import ControllerNode
    from rclpy.executors import SingleThreadedExecutor

    x = np.array([400.0, 3.0, 20.0, 100.0, 0.5, 0.6] * 3) * np.repeat([1.0, 1.5, 2.0], 6)
    x[[4, 5, 10, 11, 16, 17]] = [0.5, 0.6, 0.7, 0.4, 0.3, 0.2]
    context = rclpy.Context()
    rclpy.init(context=context)
    node = ControllerNode(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        assert not tune.apply_to_node('fost_controller', 'fofpid', x, timeout=10.0)
        assert 'runs controller_type' in capsys.readouterr().err
        assert node.get_parameter('joint1.kp').value != 400.0
        assert tune.apply_to_node('fost_controller', 'fostfpid', x, timeout=10.0)
        report = capsys.readouterr().out
        assert 'set_parameters_atomically succeeded' in report
        assert report.count(': set\n') == 18
        for j in range(3):
            for m, s in enumerate(ROS_SUFFIX.values()):
                assert node.get_parameter(f'joint{j + 1}.{s}').value == x[6 * j + m]
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
