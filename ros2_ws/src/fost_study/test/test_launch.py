"""launch/study.launch.py and the graph plan: only real executables, only declared parameters.

``launch``/``launch_ros`` cannot be installed here, so the launch file is (1) parsed with ``ast``
and (2) executed against minimal stand-ins of the launch API that record the ``Node`` actions
it creates, for every study, both modes and with recording. Every action must name a console
script of its package's ``setup.py`` and only parameters the node really declares: the
declared set is read from live node instances (a private rclpy Context), not from the source.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip('rclpy')
from fost_study.graph_container import GraphOptions, plan_graph  # noqa: E402
from fost_study.simulator import STUDIES  # noqa: E402

SRC = Path(__file__).resolve().parents[2]
LAUNCH = SRC / 'fost_study' / 'launch' / 'study.launch.py'
RCLPY_OWN = {'use_sim_time', 'start_type_description_service'}


def console_scripts(package: str) -> set[str]:
    """Return the executable names declared in ``<package>/setup.py``."""
    tree = ast.parse((SRC / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    return {e.split('=')[0].strip() for e in ast.literal_eval(value)}
    raise AssertionError(f'{package}/setup.py declares no console_scripts')


class _Recorded:
    """Stand-in for a launch action: keeps its constructor arguments."""

    instances: list[_Recorded] = []

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs
        type(self).instances.append(self)


class _Config:
    values: dict[str, str] = {}

    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: Any) -> str:
        return context[self.name]


def load_launch_module() -> types.ModuleType:
    """Import the launch file with stand-ins for the launch API."""
    names = {
        'launch': {'LaunchDescription': type('LaunchDescription', (_Recorded,), {})},
        'launch.actions': {n: type(n, (_Recorded,), {}) for n in (
            'DeclareLaunchArgument', 'EmitEvent', 'OpaqueFunction', 'RegisterEventHandler')},
        'launch.event_handlers': {'OnProcessExit': type('OnProcessExit', (_Recorded,), {})},
        'launch.events': {'Shutdown': type('Shutdown', (_Recorded,), {})},
        'launch.substitutions': {'LaunchConfiguration': _Config},
        'launch_ros': {},
        'launch_ros.actions': {'Node': type('Node', (_Recorded,), {'instances': []})},
    }
    saved = {n: sys.modules.get(n) for n in names}
    try:
        for n, attrs in names.items():
            mod = types.ModuleType(n)
            for k, v in attrs.items():
                setattr(mod, k, v)
            sys.modules[n] = mod
        spec = importlib.util.spec_from_file_location('study_launch', LAUNCH)
        module = importlib.util.module_from_spec(spec)
        assert spec.loader is not None
        spec.loader.exec_module(module)
        module._node_class = sys.modules['launch_ros.actions'].Node  # type: ignore[attr-defined]
        return module
    finally:
        for n, m in saved.items():
            if m is None:
                sys.modules.pop(n, None)
            else:
                sys.modules[n] = m


def launched_nodes(module: types.ModuleType, **args: str) -> list[dict[str, Any]]:
    """Run the launch description's OpaqueFunction with these arguments; the Node kwargs."""
    desc = module.generate_launch_description()
    entities = desc.args[0]
    context = {name: default for name, (default, _) in module.ARGUMENTS.items()}
    context.update(args)
    declared = [e.args[0] if e.args else e.kwargs.get('name') for e in entities
                if type(e).__name__ == 'DeclareLaunchArgument']
    assert set(declared) == set(module.ARGUMENTS)
    opaque = [e for e in entities if type(e).__name__ == 'OpaqueFunction']
    assert len(opaque) == 1
    node_cls = module._node_class
    node_cls.instances = []
    actions = opaque[0].kwargs['function'](context)
    nodes = [a for a in actions if isinstance(a, node_cls)]
    assert any(type(a).__name__ == 'RegisterEventHandler' for a in actions)
    return [n.kwargs for n in nodes]


@pytest.fixture(scope='module')
def declared_parameters() -> dict[str, set[str]]:
    """Parameters each node class declares, read from live instances."""
    from arm_sim.disturbance_node import DisturbanceNode
    from arm_sim.noise_node import NoiseNode
    from arm_sim.plant_node import PlantNode
    from arm_sim.reference_node import ReferenceNode
    from arm_sim.state_publisher_node import StatePublisherNode
    from fost_controller.controller_node import ControllerNode
    from fost_study.recorder_node import RecorderNode

    context = rclpy.Context()
    rclpy.init(context=context)
    out: dict[str, set[str]] = {}
    try:
        for name, cls, kw in (
            ('plant_node', PlantNode, {}), ('reference_node', ReferenceNode, {}),
            ('disturbance_node', DisturbanceNode, {}), ('noise_node', NoiseNode, {}),
            ('controller_node', ControllerNode, {}),
            ('state_publisher_node', StatePublisherNode, {}),
        ):
            node = cls(context=context, **kw)
            out[name] = set(node.list_parameters([], 0).names) - {
                n for n in node.list_parameters([], 0).names if n.startswith('qos_overrides.')}
            node.destroy_node()
        out['recorder_node'] = _recorder_parameters(RecorderNode)
    finally:
        rclpy.shutdown(context=context)
    return out


def _recorder_parameters(cls: type) -> set[str]:
    """Read the recorder's declare_parameter calls (it refuses to start without output)."""
    import inspect

    tree = ast.parse(inspect.getsource(cls))
    return {c.args[0].value for c in ast.walk(tree) if isinstance(c, ast.Call)
            and getattr(c.func, 'attr', '') == 'declare_parameter'
            and c.args and isinstance(c.args[0], ast.Constant)} | RCLPY_OWN


def test_launch_file_parses() -> None:
    """study.launch.py is valid Python defining generate_launch_description()."""
    tree = ast.parse(LAUNCH.read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in funcs
    literal_exes = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
                    and isinstance(n.value, str) and n.value.endswith(('_node', '_container'))}
    known = console_scripts('arm_sim') | console_scripts('fost_controller')
    assert literal_exes <= known, literal_exes - known


CASES = [dict(study=s, magnitude={'tracking': '0.0', 'mass': '0.12'}.get(s, '0.5'))
         for s in STUDIES]


@pytest.mark.parametrize('case', CASES, ids=[c['study'] for c in CASES])
@pytest.mark.parametrize('extra', [{}, {'mode': 'realtime', 'all_stages': 'true'},
                                   {'record': '/tmp/never_written_bag'}],
                         ids=['lockstep', 'realtime-all', 'record'])
def test_launch_names_real_executables_and_parameters(
        case: dict[str, str], extra: dict[str, str],
        declared_parameters: dict[str, set[str]]) -> None:
    """Each Node action names a console script and only parameters that node declares."""
    module = load_launch_module()
    nodes = launched_nodes(module, **case, **extra)
    names = {n['name'] for n in nodes}
    assert {'plant', 'reference', 'fost_controller'} <= names
    assert ('recorder' in names) == ('record' in extra)
    for n in nodes:
        assert n['executable'] in console_scripts(n['package']), n
        params = n['parameters'][0]
        unknown = {p for p in set(params) - declared_parameters[n['executable']]
                   if not p.startswith('qos_overrides.')}  # declared per resolved topic
        assert not unknown, f"{n['name']}: undeclared parameters {unknown}"
        for a, b in n['remappings']:
            assert a.startswith('/') and b.startswith('/')


def test_plan_topology_per_study() -> None:
    """The plan chains the stages of each study (design.md topics) and wires all inputs."""
    def by_name(opts: GraphOptions, **kw: Any) -> dict[str, Any]:
        return {s.name: s for s in plan_graph(opts, **kw)}

    g = by_name(GraphOptions('tracking'))
    assert set(g) == {'reference', 'fost_controller', 'plant'}
    assert g['fost_controller'].inputs['joint_states'] == '/joint_states'
    assert g['plant'].parameters['commands_topic'] == '/fost_controller/commands'
    g = by_name(GraphOptions('noise', 0.01, all_stages=True), composed=True, intra_process=True)
    assert g['noise'].inputs['joint_states'] == '/joint_states/disturbed'
    assert g['fost_controller'].remaps == [('/joint_states', '/joint_states/measured')]
    assert g['plant'].parameters['commands_topic'] == '/fost_controller/commands/disturbed'
    assert g['noise'].parameters['per'] == 0.01
    assert g['disturbance'].parameters['input_amplitude'] == 0.0
    for s in g.values():
        assert set(s.wired_inputs) == set(s.inputs), s.name
    g = by_name(GraphOptions('noise', 0.01))
    assert g['noise'].remaps == [('/joint_states/disturbed', '/joint_states')]
    g = by_name(GraphOptions('mass', 0.125))
    assert g['plant'].parameters['m3'] == 0.125
    with pytest.raises(ValueError, match='magnitude'):
        GraphOptions('tracking', 1.0)
    with pytest.raises(ValueError, match='duration'):
        GraphOptions('tracking', duration=0.0105)
