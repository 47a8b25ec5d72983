"""The deployments of ``scripts/run_graph``: which nodes share a process, and how they are wired.

Checked without starting anything (the plan and ``run_graph``'s children): the ``split``
default puts the plant and its stages in one ``graph_container`` wired only among themselves,
the controller in a process of its own; the plant waits for exactly the ``/joint_states``
readers that read it over DDS; every process of a run points at the one run key; the old
``--composed`` / ``--intra-process`` options keep their meaning. That the deployments run and
equal the simulator is ``test_graph.py``'s business.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from fost_study.deployment import (  # noqa: E402
    CONTROLLER_PROCESS,
    DRIVER_PROCESS,
    PLANT_PROCESS,
    process_groups,
    resolve_deployment,
    wired_nodes,
)
from fost_study.graph_container import KNOWN_NODES, GraphOptions, plan_graph  # noqa: E402
from fost_study.run_graph import GraphError, build_children, make_parser  # noqa: E402

FULL = GraphOptions('noise', 0.01, all_stages=True)


def _split(opts: GraphOptions) -> dict[str, object]:
    return {s.name: s for s in plan_graph(opts, wired=PLANT_PROCESS)}


def test_resolve_deployment_defaults_and_aliases() -> None:
    """No option is split; --composed and --intra-process alone mean composed; clashes fail."""
    assert resolve_deployment(None, False, False) == ('split', True)
    assert resolve_deployment('separate', False, False) == ('separate', False)
    assert resolve_deployment('driver', False, False) == ('driver', True)
    assert resolve_deployment('in_driver', False, False) == ('in_driver', True)
    assert resolve_deployment('in_driver', False, True) == ('in_driver', True)
    assert resolve_deployment(None, True, False) == ('composed', False)
    assert resolve_deployment(None, True, True) == ('composed', True)
    assert resolve_deployment(None, False, True) == ('composed', True)
    assert resolve_deployment('composed', True, False) == ('composed', False)
    with pytest.raises(ValueError, match='conflicts'):
        resolve_deployment('split', True, False)
    with pytest.raises(ValueError, match='intra-process'):
        resolve_deployment('separate', False, True)
    with pytest.raises(ValueError, match='not one of'):
        resolve_deployment('cluster', False, False)


def test_process_groups() -> None:
    """split: the controller and the state publisher alone, the plant's group last."""
    names = ['reference', 'disturbance', 'noise', 'fost_controller', 'state_publisher', 'plant']
    assert process_groups(names, 'split') == [('fost_controller',), ('state_publisher',),
                                              ('reference', 'disturbance', 'noise', 'plant')]
    assert process_groups(names, 'separate') == [(n,) for n in names]
    assert process_groups(names, 'composed') == [tuple(names)]
    assert wired_nodes(names, 'composed', False) == ()
    assert wired_nodes(names, 'separate', False) == ()
    assert wired_nodes(names, 'split', True) == ('reference', 'disturbance', 'noise', 'plant')
    # driver: the stages with the controller, the plant (and the state publisher) alone, last
    assert process_groups(names, 'driver') == [
        ('reference', 'disturbance', 'noise', 'fost_controller'), ('state_publisher',),
        ('plant',)]
    assert wired_nodes(names, 'driver', True) == ('reference', 'disturbance', 'noise',
                                                  'fost_controller')
    # in_driver: the controller in the plant's process with the stages; the state publisher alone
    assert process_groups(names, 'in_driver') == [
        ('state_publisher',), ('reference', 'disturbance', 'noise', 'fost_controller', 'plant')]
    assert wired_nodes(names, 'in_driver', True) == DRIVER_PROCESS


def test_in_driver_full_graph_wiring() -> None:
    """Full graph, in_driver: every edge of the loop is in-process; the plant awaits no node."""
    g = {s.name: s for s in plan_graph(FULL, wired=DRIVER_PROCESS)}
    assert g['reference'].wired_inputs == ('joint_states',)
    assert set(g['disturbance'].wired_inputs) == {'commands', 'joint_states'}
    assert set(g['noise'].wired_inputs) == {'joint_states', 'reference'}
    assert set(g['fost_controller'].wired_inputs) == {'joint_states', 'reference'}
    assert g['plant'].wired_inputs == ('commands',)
    assert g['plant'].parameters['wait_for_subscribers'] == 0
    # the controller is found by name: the node of controller_type, as the other deployments
    assert g['fost_controller'].parameters['controller_type'] == 'fostfpid'
    # tracking: the controller reads the plant's states in-process too
    t = {s.name: s for s in plan_graph(GraphOptions('tracking'), wired=DRIVER_PROCESS)}
    assert set(t['fost_controller'].wired_inputs) == {'joint_states', 'reference'}
    assert t['plant'].wired_inputs == ('commands',)
    assert t['plant'].parameters['wait_for_subscribers'] == 0


def test_driver_full_graph_wiring() -> None:
    """Full graph, driver: the stages feed the controller in-process; the plant's edges are DDS."""
    g = {s.name: s for s in plan_graph(FULL, wired=CONTROLLER_PROCESS)}
    assert g['reference'].wired_inputs == ()  # /joint_states from the plant's process
    assert g['disturbance'].wired_inputs == ('commands',)  # the controller's, in-process
    assert set(g['noise'].wired_inputs) == {'joint_states', 'reference'}
    assert set(g['fost_controller'].wired_inputs) == {'joint_states', 'reference'}
    assert g['plant'].wired_inputs == ()
    # /joint_states readers over DDS: the reference and the disturbance node
    assert g['plant'].parameters['wait_for_subscribers'] == 2


def test_split_full_graph_wiring() -> None:
    """Full graph, split: the stages are wired to each other; the controller's edges are DDS."""
    g = _split(FULL)
    assert g['reference'].wired_inputs == ('joint_states',)
    assert set(g['disturbance'].wired_inputs) == {'joint_states'}  # commands come over DDS
    assert set(g['noise'].wired_inputs) == {'joint_states', 'reference'}
    assert g['fost_controller'].wired_inputs == ()
    assert g['plant'].wired_inputs == ('commands',)  # the disturbed command, in-process
    # /joint_states readers over DDS: none of the graph's nodes (the stages are wired)
    assert g['plant'].parameters['wait_for_subscribers'] == 0


def test_split_tracking_and_recording_subscribers() -> None:
    """Tracking, split: the controller reads /joint_states over DDS; a recording adds two."""
    g = _split(GraphOptions('tracking'))
    assert g['reference'].wired_inputs == ('joint_states',)
    assert g['fost_controller'].wired_inputs == ()
    assert g['plant'].wired_inputs == ()
    assert g['plant'].parameters['wait_for_subscribers'] == 1
    g = _split(GraphOptions('tracking', record='/tmp/never_written', extra_subscribers=1))
    # controller, state publisher (its own process; it reads the states when it derives /tf
    # itself), recorder, the one extra
    assert g['state_publisher'].wired_inputs == ()
    readers = 3 + int('joint_states' in g['state_publisher'].inputs)
    assert g['plant'].parameters['wait_for_subscribers'] == readers
    # the container's plan (recorder elsewhere: recorder_window) waits for the same readers
    c = _split(GraphOptions('tracking', recorder_window=200, extra_subscribers=2))
    assert c['plant'].parameters['wait_for_subscribers'] == readers
    assert c['plant'].parameters['recorder_window'] == g['plant'].parameters['recorder_window']


def test_plan_rejects_unknown_wired_nodes() -> None:
    """A wired name that is no node of any graph is a ValueError naming the valid ones."""
    with pytest.raises(ValueError, match='not nodes of a graph'):
        plan_graph(FULL, wired=('plant', 'controller'))
    assert set(PLANT_PROCESS) <= set(KNOWN_NODES)


def _children(tmp_path: Path, *argv: str) -> tuple[list, list]:
    args = make_parser().parse_args(['--study', 'noise', '--magnitude', '0.01', *argv])
    from fost_study.graph_container import options_from_args

    return build_children(args, options_from_args(args, record=args.record), tmp_path)


def test_split_children_share_run_graphs_key(tmp_path: Path) -> None:
    """split: a container of reference+noise+plant and the controller, both on run.key."""
    children, specs = _children(tmp_path, '--all-stages')
    assert [c.name for c in children] == ['fost_controller', 'graph_container']
    ctrl, box = children
    assert box.nodes == ['reference', 'disturbance', 'noise', 'plant']
    cmd = box.cmd
    key = tmp_path / 'run.key'
    assert cmd[cmd.index('--auth-key-file') + 1] == str(key)
    assert cmd[cmd.index('--nodes') + 1] == 'reference,disturbance,noise,plant'
    assert '--intra-process' in cmd and '--all-stages' in cmd
    assert stat.S_IMODE(key.stat().st_mode) == 0o600
    # the controller's own process reads run_graph's parameters file, which names the key
    params = Path(ctrl.cmd[ctrl.cmd.index('--params-file') + 1])
    assert f'auth_key_file: {key}' in params.read_text()
    assert {s.parameters['auth_key_file'] for s in specs if 'auth_key_file' in s.parameters} \
        == {str(key)}


def test_driver_children(tmp_path: Path) -> None:
    """driver: a container of the stages and the controller first, the plant alone."""
    children, _ = _children(tmp_path, '--all-stages', '--deployment', 'driver')
    assert [c.name for c in children] == ['graph_container', 'plant']
    box, plant = children
    assert box.nodes == ['reference', 'disturbance', 'noise', 'fost_controller']
    assert box.cmd[box.cmd.index('--nodes') + 1] == 'reference,disturbance,noise,fost_controller'
    assert '--intra-process' in box.cmd
    assert os.path.basename(plant.cmd[0]) == 'plant_node'


def test_in_driver_children(tmp_path: Path) -> None:
    """in_driver: one container holds plant, stages and controller; a recording's stay apart."""
    children, _ = _children(tmp_path, '--all-stages', '--deployment', 'in_driver')
    assert [c.name for c in children] == ['graph_container']
    box = children[0]
    assert box.nodes == list(DRIVER_PROCESS)
    assert box.cmd[box.cmd.index('--nodes') + 1] == ','.join(DRIVER_PROCESS)
    assert '--intra-process' in box.cmd
    (tmp_path / 'r').mkdir()
    children, _ = _children(tmp_path / 'r', '--deployment', 'in_driver', '--record',
                            str(tmp_path / 'bag'))
    assert [c.name for c in children] == ['recorder', 'state_publisher', 'graph_container']


def test_composed_and_separate_children(tmp_path: Path) -> None:
    """--composed is one container (all nodes, run's key); separate is one process a node."""
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    children, _ = _children(tmp_path / 'a', '--composed', '--intra-process')
    assert [c.name for c in children] == ['graph_container']
    assert '--nodes' not in children[0].cmd and '--intra-process' in children[0].cmd
    assert str(tmp_path / 'a' / 'run.key') in children[0].cmd
    children, _ = _children(tmp_path / 'b', '--deployment', 'separate')
    assert [c.name for c in children] == ['reference', 'noise', 'fost_controller', 'plant']
    assert all(os.path.basename(c.cmd[0]).endswith('_node') for c in children)


def test_split_with_recorder_and_view(tmp_path: Path) -> None:
    """--record and --view stay processes of their own beside the split deployment."""
    children, _ = _children(tmp_path, '--record', str(tmp_path / 'bag'), '--view')
    names = [c.name for c in children]
    assert names == ['recorder', 'viz', 'fost_controller', 'state_publisher', 'graph_container']
    box = children[-1].cmd
    assert box[box.index('--recorder-window') + 1] == '200'


def test_composed_with_recorder_and_view(tmp_path: Path) -> None:
    """--composed --record --view: the recorder and the view beside one container."""
    children, _ = _children(tmp_path, '--composed', '--intra-process', '--record',
                            str(tmp_path / 'bag'), '--view')
    assert [c.name for c in children] == ['recorder', 'viz', 'graph_container']
    assert [os.path.basename(c.cmd[0]) for c in children] == ['recorder_node', 'viz_node',
                                                              'graph_container']


def test_clashing_options_are_a_usage_error(tmp_path: Path) -> None:
    """--composed with --deployment split is reported as one line (GraphError)."""
    with pytest.raises(GraphError, match='conflicts'):
        _children(tmp_path, '--composed', '--deployment', 'split')


def test_pin_plan_one_cpu_each_plant_first_round_robin() -> None:
    """--pin-cpus: each loop process its own CPU in order; more processes than CPUs share."""
    from fost_study.graph_processes import pin_plan

    assert pin_plan(['graph_container', 'fost_controller'], {0, 1}) == {
        'graph_container': frozenset({0}), 'fost_controller': frozenset({1})}
    three = pin_plan(['plant', 'fost_controller', 'reference'], {2, 5})
    assert three == {'plant': frozenset({2}), 'fost_controller': frozenset({5}),
                     'reference': frozenset({2})}
    assert pin_plan(['plant'], set()) == {}


@pytest.mark.skipif(not hasattr(os, 'sched_getaffinity'), reason='no CPU affinity here')
def test_pinned_by_default_only_in_realtime_with_a_cpu_per_process() -> None:
    """Without --[no-]pin-cpus: realtime loops of >= 2 processes on as many CPUs are pinned."""
    from fost_study.graph_processes import pin_by_default

    assert pin_by_default('realtime', 2, {0, 1})
    assert not pin_by_default('lockstep', 2, {0, 1})
    assert not pin_by_default('realtime', 1, {0, 1})  # in_driver: its threads would share a core
    assert not pin_by_default('realtime', 3, {0, 1})  # separate on 2 CPUs: would share anyway


def test_run_graph_pin_flags_resolve() -> None:
    """--pin-cpus / --no-pin-cpus are explicit; neither leaves the choice to the default."""
    from fost_study.run_graph import make_parser

    p = make_parser()
    assert p.parse_args([]).pin_cpus is None
    assert p.parse_args(['--pin-cpus']).pin_cpus is True
    assert p.parse_args(['--no-pin-cpus']).pin_cpus is False


@pytest.mark.skipif(not hasattr(os, 'sched_setaffinity'), reason='no CPU affinity here')
def test_child_pinned_before_exec() -> None:
    """A child started with cpus runs (and reports, from inside) exactly on those CPUs."""
    import sys

    from fost_study.graph_processes import Child

    cpu = min(os.sched_getaffinity(0))
    probe = 'import os; print(sorted(os.sched_getaffinity(0)))'
    c = Child('probe', [], [sys.executable, '-c', probe])
    c.start(dict(os.environ), echo=False, cpus=frozenset({cpu}))
    assert c.proc is not None and c.proc.wait(timeout=30) == 0
    assert c.reader is not None
    c.reader.join(timeout=10)
    assert c.tail == [f'[{cpu}]']


def test_busy_poll_reaches_the_controller_process_only_where_it_has_one(tmp_path: Path) -> None:
    """--busy-poll: the controller's own process gets busy_poll; in a container it is refused."""
    children, specs = _children(tmp_path, '--busy-poll')
    ctrl = next(c for c in children if c.name == 'fost_controller')
    params = Path(ctrl.cmd[ctrl.cmd.index('--params-file') + 1]).read_text()
    assert 'busy_poll: true' in params
    assert [s.name for s in specs if s.parameters.get('busy_poll')] == ['fost_controller']
    for deployment in ('in_driver', 'driver', 'composed'):
        with pytest.raises(GraphError, match='busy-poll needs the controller in a process'):
            _children(tmp_path, '--busy-poll', '--deployment', deployment)


def test_no_busy_poll_by_default(tmp_path: Path) -> None:
    """Without --busy-poll no node is given busy_poll (the controller sleeps until woken)."""
    _, specs = _children(tmp_path)
    assert not any('busy_poll' in s.parameters for s in specs)
