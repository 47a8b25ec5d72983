"""A controller from another package, found through the entry-point group, runs everywhere.

``test/data/pd_gravity_pkg`` is a package outside the project: one module (a PD with gravity
compensation on the nominal arm, :mod:`fost_controller.core.arm_model`) and its
``pyproject.toml`` declaring the entry point ``pd_gravity`` of ``fost_controller.controllers``.
For this module it is installed into a temporary directory on ``sys.path`` as the
``.dist-info`` that pip writes (name, version and entry points read from its ``pyproject``,
the module copied beside it); one test installs it with ``pip install --target`` instead and
finds the same controller.
With no edit of the project, the controller then runs through ``run_study`` (one offline
study), ``tune`` (a tiny differential evolution) and ``controller_node`` (in-process rclpy fed
by a test publisher).

Independent answers: the gravity torque of the paper's point-mass arm in closed form (the
potential ``V = g sum_k m_k y_k``, ``G_i = dV/dq_i``), and one tracking episode written out in
the test on :class:`arm_sim.dynamics.Plant` with that closed-form law.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from fost_controller import registry

PKG = Path(__file__).resolve().parent / 'data' / 'pd_gravity_pkg'
URDF = Path(__file__).resolve().parents[2] / 'arm_sim' / 'urdf' / 'three_link_arm.urdf'
KP, KD = (120.0, 60.0, 30.0), (6.0, 3.0, 1.5)


def write_dist_info(src: Path, site: Path) -> None:
    """Install package ``src`` into ``site`` as pip does: its module and a ``.dist-info``."""
    project = tomllib.loads((src / 'pyproject.toml').read_text())['project']
    for module in src.glob('*.py'):
        shutil.copy(module, site / module.name)
    dist = site / f'{project["name"].replace("-", "_")}-{project["version"]}.dist-info'
    dist.mkdir()
    (dist / 'METADATA').write_text(
        f'Metadata-Version: 2.1\nName: {project["name"]}\nVersion: {project["version"]}\n')
    lines = []
    for group, points in project['entry-points'].items():
        lines += [f'[{group}]'] + [f'{k} = {v}' for k, v in points.items()] + ['']
    (dist / 'entry_points.txt').write_text('\n'.join(lines))


def _activate(site: Path) -> None:
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    registry.refresh()


def _deactivate(site: Path) -> None:
    sys.path.remove(str(site))
    sys.modules.pop('pd_gravity_controller', None)
    importlib.invalidate_caches()
    registry.refresh()


@pytest.fixture(scope='module')
def plugin(tmp_path_factory: pytest.TempPathFactory) -> Iterator[registry.ControllerSpec]:
    """Install the test package on ``sys.path``; rescan the registry around the module."""
    site = tmp_path_factory.mktemp('site')
    write_dist_info(PKG, site)
    _activate(site)
    yield registry.get('pd_gravity')
    _deactivate(site)


def gravity_closed_form(q: np.ndarray, lengths=(0.8, 0.4, 0.2), masses=(0.1, 0.1, 0.1),
                        g: float = 9.8) -> np.ndarray:
    """``G_i = g sum_{k >= i} m_k sum_{j = i..k} l_j cos(q_1 + ... + q_j)`` (point masses)."""
    phi = np.cumsum(q)
    out = np.zeros(3)
    for i in range(3):
        for k in range(i, 3):
            out[i] += g * masses[k] * sum(lengths[j] * math.cos(phi[j]) for j in range(i, k + 1))
    return out


def gains_file(path: Path, kp=KP, kd=KD) -> Path:
    """Write a controller params file of pd_gravity (the form the node reads)."""
    doc = {'fost_controller': {'ros__parameters': {
        'controller_type': 'pd_gravity',
        **{f'joint{j + 1}': {'kp': float(kp[j]), 'kd': float(kd[j])} for j in range(3)}}}}
    path.write_text(yaml.safe_dump(doc))
    return path


def test_entry_point_registers_the_spec(plugin: registry.ControllerSpec) -> None:
    """The entry point adds pd_gravity after the built-ins, named by its distribution."""
    assert registry.names()[-1] == 'pd_gravity'
    assert registry.names()[:5] == ('fostfpid', 'fofpid', 'iostfpid', 'pid', 'computed_torque')
    assert registry.origin('pd_gravity') == 'distribution pd-gravity-controller 0.1.0'
    assert not registry.is_builtin('pd_gravity')
    assert plugin.fields == ('kp', 'kd') and plugin.kernel is None
    assert 'pd_gravity' in registry.baseline_names()


def test_law_is_pd_plus_closed_form_gravity(plugin: registry.ControllerSpec) -> None:
    """The law built from the spec gives kp e + kd ed + G(y) with G in closed form."""
    from fost_controller.control_laws import make_law
    from fost_controller.core.arm_model import ArmModel

    model = ArmModel.from_urdf(URDF.read_text())
    law = make_law('pd_gravity', 1e-3, 1, ('joint1', 'joint2', 'joint3'),
                   [{'kp': KP[j], 'kd': KD[j]} for j in range(3)], 200.0, model)
    r, rd = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.0, -0.2])
    y, yd = np.array([0.25, -0.1, 0.7]), np.array([0.0, 0.3, 0.1])
    u, rows = law.step(r, rd, y, yd)
    want = np.array(KP) * (r - y) + np.array(KD) * (rd - yd) + gravity_closed_form(y)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rows[0], r - y)
    assert np.isnan(rows[2:7]).all()


def _episode_by_hand(duration: float) -> float:
    """OBF of a tracking episode written out here: Plant, reference, closed-form PD + G."""
    from arm_sim.dynamics import Plant, PlantConfig
    from arm_sim.signals import Reference, ReferenceConfig
    from fost_controller.core.metrics import compute_metrics
    from fost_study.simulation.signals import reference_velocity

    h, n, lim = 1e-3, int(round(duration / 1e-3)), 200.0
    ref_cfg = ReferenceConfig()
    ref = Reference(ref_cfg)
    r0 = ref.at_step(0, h)
    plant = Plant(PlantConfig(h=h, effort_limit=lim), r0, np.zeros(3))
    rs, thetas, taus = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    for k in range(n):
        q, qd = plant.q, plant.qd
        r, rd = ref.at_step(k, h), reference_velocity(ref_cfg, k, h)
        u = np.array(KP) * (r - q) + np.array(KD) * (rd - qd) + gravity_closed_form(q)
        rs[k], thetas[k] = r, q
        taus[k] = plant.step(np.clip(u, -lim, lim))
    return float(compute_metrics(rs, thetas, taus, h).obf)


def test_run_study_offline_runs_the_plugin(plugin: registry.ControllerSpec,
                                           tmp_path: Path) -> None:
    """run_study tracking --offline with pd_gravity: its OBF is the hand-written episode's."""
    from fost_study.run_study import main

    params = tmp_path / 'params'
    params.mkdir()
    gains_file(params / 'pd_gravity.yaml')
    out = tmp_path / 'out'
    rc = main(['tracking', '--offline', '--controllers', 'pd_gravity', '--params-dir',
               str(params), '--duration', '0.3', '--no-ensemble', '--out', str(out)])
    assert rc == 0
    rows = json.loads((out / 'summary.json').read_text())['rows']
    (row,) = [r for r in rows if r['controller'] == 'pd_gravity']
    assert row['obf'] == pytest.approx(_episode_by_hand(0.3), rel=1e-9)
    assert (out / 'figures' / 'tracking_tracking_T0.3.png').is_file()


@pytest.mark.slow
@pytest.mark.graph
def test_run_study_graph_equals_offline_for_the_plugin(
        plugin: registry.ControllerSpec, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Through the node graph (lockstep, own processes) pd_gravity's OBF is the offline one."""
    from fost_study.run_study import main

    site = next(p for p in sys.path if (Path(p) / 'pd_gravity_controller.py').is_file())
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join([site, os.environ.get('PYTHONPATH', '')]))
    params = tmp_path / 'params'
    params.mkdir()
    gains_file(params / 'pd_gravity.yaml')
    obf = {}
    for mode in ('graph', 'offline'):
        argv = ['tracking', '--controllers', 'pd_gravity', '--params-dir', str(params),
                '--duration', '0.3', '--no-figures', '--out', str(tmp_path / mode)]
        assert main(argv + (['--offline', '--no-ensemble'] if mode == 'offline' else [])) == 0
        rows = json.loads((tmp_path / mode / 'summary.json').read_text())['rows']
        obf[mode] = [r['obf'] for r in rows if r['controller'] == 'pd_gravity']
    assert obf['graph'] == obf['offline'] and len(obf['graph']) == 1


def test_tune_runs_the_plugin(plugin: registry.ControllerSpec, tmp_path: Path) -> None:
    """The tuner on pd_gravity writes a params file inside the spec's box and its record."""
    from fost_controller.params_file import read_params_file
    from fost_study.simulator import StudyCase, simulate
    from fost_study.tuning.cli import main

    out = tmp_path / 'pd.yaml'
    rc = main(['--controller', 'pd_gravity', '--out', str(out), '--duration', '0.2',
               '--workers', '1', '--optimizer', 'de', '--popsize', '2', '--generations', '2'])
    assert rc == 0
    rec = json.loads(out.with_suffix('.json').read_text())
    assert rec['bounds'] == {'kp': [1.0, 1e5], 'kd': [1e-2, 1e3]}
    assert rec['bounds_units'] == {'kp': 'N*m/rad', 'kd': 'N*m*s/rad'}
    params = read_params_file(out, 'pd_gravity')
    gains = np.array([[g['kp'], g['kd']] for g in params.gains])
    assert np.all((gains >= [1.0, 1e-2]) & (gains <= [1e5, 1e3]))
    again = simulate(gains, StudyCase('tracking', 0.0, 0, 0.2), controller_type='pd_gravity')
    assert float(again.metrics.obf) == pytest.approx(rec['best']['obf'], rel=1e-12)


@pytest.mark.graph
def test_controller_node_runs_the_plugin(plugin: registry.ControllerSpec) -> None:
    """controller_node with controller_type pd_gravity answers a state with kp e + kd ed + G."""
    pytest.importorskip('rclpy')
    from fost_controller.controller_node import ControllerNode
    from fost_ros.stamps import command_stamp_ns
    from fost_ros.testing import NodeHarness
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    h = NodeHarness('pd_gravity_test_helper', executor='single')
    try:
        node = h.add(ControllerNode, {
            'controller_type': 'pd_gravity', 'robot_description_file': str(URDF),
            'lockstep': True, 'reference_mode': 'paired',
            **{f'joint{j + 1}.{f}': v[j] for j in range(3) for f, v in (('kp', KP), ('kd', KD))}})
        got: list[tuple[int | None, list[float]]] = []
        h.helper.create_subscription(Float64MultiArray, '/fost_controller/commands',
                                     lambda m: got.append((command_stamp_ns(m), list(m.data))),
                                     qos)
        states = h.helper.create_publisher(JointState, '/joint_states', qos)
        refs = h.helper.create_publisher(JointState, '/reference', qos)
        assert h.spin_until(lambda: states.get_subscription_count() >= 1
                            and node.commands_out.publisher.get_subscription_count() >= 1, 10.0)
        r, rd = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.0, -0.2])
        y, yd = np.array([0.25, -0.1, 0.7]), np.array([0.0, 0.3, 0.1])
        for pub, q, qd in ((refs, r, rd), (states, y, yd)):
            msg = JointState(name=['joint1', 'joint2', 'joint3'], position=list(q),
                             velocity=list(qd))
            msg.header.stamp.nanosec = 1_000_000
            pub.publish(msg)
        assert h.spin_until(lambda: len(got) == 1, 10.0), 'no command'
        want = np.array(KP) * (r - y) + np.array(KD) * (rd - yd) + gravity_closed_form(y)
        assert got[0][0] == 1_000_000
        np.testing.assert_allclose(got[0][1], want, rtol=0, atol=1e-12)
    finally:
        h.close()


def test_pip_installed_package_registers(tmp_path: Path) -> None:
    """Installed by pip (--target), the test package registers the same controller."""
    src, site = tmp_path / 'src', tmp_path / 'site'
    shutil.copytree(PKG, src)  # pip builds in the source tree: a copy keeps test/data clean
    proc = subprocess.run([sys.executable, '-m', 'pip', 'install', '--no-deps',
                           '--no-build-isolation', '--no-index', '--quiet', '--target',
                           str(site), str(src)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    _activate(site)
    try:
        assert registry.get('pd_gravity').label == 'PD + gravity'
        assert registry.origin('pd_gravity') == 'distribution pd-gravity-controller 0.1.0'
    finally:
        _deactivate(site)
