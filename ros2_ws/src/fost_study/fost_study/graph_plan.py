"""The plan of a study's node graph: nodes, parameters, topic remaps (one description for all).

:func:`plan_graph` is the one description of the graph of ``docs/design.md`` for a study case:
which nodes run, their parameters and their topic remaps. ``scripts/run_graph`` starts one
process per :class:`NodeSpec` from it, ``launch/study.launch.py`` turns it into ``launch_ros``
``Node`` actions and :mod:`fost_study.graph_container` creates the nodes in one process.

Stages per study (``--all-stages`` starts all of them, the idle ones with amplitude 0, which is
exactly transparent):

=====================  ==========================================================
tracking, mass         plant, reference, controller (mass: ``m3 = magnitude``)
loop_delay             plant, reference, controller; the plant's ``command_delay = magnitude``
                       (``d`` steps: it applies at step ``k`` the command for step ``k - d``)
input_disturbance      + disturbance node, input path (eq. 48, ``A = magnitude``)
output_disturbance     + disturbance node, output path (eq. 49, ``A = magnitude``)
noise                  + noise node (eq. 50, ``per = magnitude``, ``seed``)
=====================  ==========================================================

The magnitudes follow :class:`fost_study.simulator.StudyCase` (validated by it) and
the signal defaults are the simulator's, so a lockstep run equals
``simulate(gains, StudyCase(study, magnitude, seed, duration), engine='classes')``.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fost_controller import registry

from fost_study.readings import (
    DEFAULT,
    Reading,
    add_reading_arguments,
    node_parameters,
    reading_from_args,
)
from fost_study.writer_wiring import wire_writers

__all__ = [
    'CLOCK_PERIOD',
    'HANDLERS',
    'KNOWN_NODES',
    'MODES',
    'NOISE_PER_MAX',
    'RATES',
    'REALTIME_MAX_GAP',
    'RECORDER_WINDOW',
    'GraphOptions',
    'NodeSpec',
    'add_graph_arguments',
    'arm_urdf',
    'effective_gains',
    'options_from_args',
    'params_yaml',
    'plan_graph',
    'recorder_spec',
]

MODES = ('lockstep', 'realtime')
#: Input role -> handler method of the consuming node (in-process delivery).
HANDLERS = {'commands': 'on_command', 'joint_states': 'on_joint_state',
            'reference': 'on_reference'}
#: Largest sensor-noise level the noise node accepts (its parameter range).
NOISE_PER_MAX = 1e6
#: Realtime mode: largest step gap the streaming stages bridge (a lost message).
REALTIME_MAX_GAP = 1000
#: Lockstep with a recorder: steps the plant may run ahead of the recorder's progress.
RECORDER_WINDOW = 200
#: Loop rates (Hz) a graph may run at (``--rate``): h = 1 / rate in every node.
RATES = (1000, 500, 250)
#: ``/clock`` period (s of simulated time) at 1 kHz; at another rate the nearest multiple of h
#: at or above it.
CLOCK_PERIOD = 0.01
#: Every node a plan may hold (the recorder and the live view are never planned).
KNOWN_NODES = ('reference', 'disturbance', 'noise', 'fost_controller', 'state_publisher',
               'plant')


@dataclass(frozen=True)
class GraphOptions:
    """What to run: a study case, a controller and how.

    Parameters
    ----------
    study, magnitude, seed : see :class:`fost_study.simulator.StudyCase`.
    controller : str
        A registered controller (:mod:`fost_controller.registry`); one that ``needs_model``
        (``computed_torque``) is given arm_sim's installed ``urdf/three_link_arm.urdf`` as its
        nominal model.
    gains_file : str or None
        ROS 2 parameters file of the controller node (``fost_controller: ros__parameters:
        joint1: {kp, kd, kupd, kupi, mu, lambda} ...``); None: the node's defaults
        (``simulator.DEFAULT_GAINS``).
    mode : str
        ``lockstep`` or ``realtime``.
    duration : float
        Simulated seconds (a multiple of ``h``); 0 = unbounded.
    h : float
        Step (s): the period of the loop, ``1 / rate`` (``--rate``, :data:`RATES`), the same in
        every node (the controller's GL operators, the plant's RK4 step and hold, the signal
        stages' sample times); :class:`~fost_study.simulator.StudyCase` validates it.
    all_stages : bool
        Start the disturbance (both paths) and noise nodes whatever the study.
    use_sim_time : bool
        Nodes other than the plant run on ``/clock``.
    record : str or None
        Bag directory for ``recorder_node`` (started by ``scripts/run_graph``, never composed).
    extra_subscribers : int
        Subscribers of ``/joint_states`` outside the graph the plant waits for (a test's).
    realtime_loop : str
        The plant's real-time loop (``thread`` or ``timer``).
    realtime_spin : float
        The plant's ``realtime_spin`` (s): the thread loop waits actively this long before
        each slot (0 = sleep only; must be < ``h``).
    busy_poll : bool
        The controller's ``busy_poll`` parameter: its process polls for messages instead of
        sleeping until woken (a core busy; meant for a controller pinned to a core of its own).
    recorder_window : int
        Lockstep: steps the plant may run ahead of a recorder's progress (0 = do not wait;
        ``record`` implies :data:`RECORDER_WINDOW`; a container whose recorder runs in another
        process is told so with ``--recorder-window``).
    reading : Reading
        The reading of the paper (:mod:`fost_study.readings`): mapped onto the controller,
        noise and plant parameters by :func:`fost_study.readings.node_parameters`, recorded
        in the bag's run configuration.

    """

    study: str = 'tracking'
    magnitude: float = 0.0
    controller: str = 'fostfpid'
    gains_file: str | None = None
    mode: str = 'lockstep'
    duration: float = 10.0
    seed: int = 0
    h: float = 1e-3
    all_stages: bool = False
    use_sim_time: bool = True
    record: str | None = None
    extra_subscribers: int = 0
    realtime_loop: str = 'thread'
    realtime_spin: float = 0.0
    busy_poll: bool = False
    recorder_window: int = 0
    reading: Reading = DEFAULT

    def __post_init__(self) -> None:
        from fost_study.simulator import StudyCase

        if self.controller not in registry.names():
            raise ValueError(f'controller = {self.controller!r} is not one of '
                             f'{registry.names()}')
        if self.mode not in MODES:
            raise ValueError(f'mode = {self.mode!r} is not one of {MODES}')
        if not (math.isfinite(self.duration) and self.duration >= 0):
            raise ValueError(f'duration = {self.duration!r} must be finite >= 0 (0 = unbounded)')
        if self.extra_subscribers < 0:
            raise ValueError(f'extra_subscribers = {self.extra_subscribers!r} must be >= 0')
        if not 0 <= self.recorder_window <= 1_000_000:
            raise ValueError(f'recorder_window = {self.recorder_window!r} is not in 0..1000000')
        if self.realtime_loop not in ('thread', 'timer'):
            raise ValueError(f'realtime_loop = {self.realtime_loop!r} is not thread or timer')
        from arm_sim.plant_params import check_realtime_spin

        check_realtime_spin(self.realtime_spin, self.h)
        # the study case validates study, magnitude, seed, h and duration (a multiple of h)
        StudyCase(self.study, self.magnitude, self.seed, self.duration or self.h, self.h)
        if self.study == 'noise' and self.magnitude > NOISE_PER_MAX:
            raise ValueError(f'magnitude (study noise) = {self.magnitude!r} is out of range; '
                             f"valid range: 0 ... {NOISE_PER_MAX:g} (the noise node's 'per')")
        if self.gains_file is not None:  # what the node would refuse or ignore, said now
            from fost_controller.params_file import check_params_file

            check_params_file(Path(self.gains_file), self.controller)
        if not isinstance(self.reading, Reading):
            raise ValueError(f'reading must be a Reading, got {type(self.reading).__name__}')
        node_parameters(self.reading, duration=self.duration, h=self.h)  # ReadingError if bad

    def reading_parameters(self) -> dict[str, dict[str, Any]]:
        """Return the nodes' parameters of :attr:`reading` (``node_parameters``)."""
        return node_parameters(self.reading, duration=self.duration, h=self.h)

    @property
    def stages(self) -> tuple[bool, bool, bool]:
        """``(input disturbance, output disturbance, noise)`` nodes/paths present."""
        a = self.all_stages
        return (a or self.study == 'input_disturbance', a or self.study == 'output_disturbance',
                a or self.study == 'noise')


@dataclass
class NodeSpec:
    """One node of the graph: where its executable is, its parameters and topics."""

    name: str
    package: str
    executable: str
    module: str
    cls: str
    parameters: dict[str, Any]
    remaps: list[tuple[str, str]] = field(default_factory=list)
    params_files: list[str] = field(default_factory=list)
    #: input role -> topic it reads (after remapping)
    inputs: dict[str, str] = field(default_factory=dict)
    #: Outlet attribute -> topic it publishes
    outputs: dict[str, str] = field(default_factory=dict)
    wired_inputs: tuple[str, ...] = ()

    def ros_args(self, params_file: str | None = None, *, targeted: bool = False) -> list[str]:
        """``--ros-args`` for this node (``targeted``: remaps prefixed ``<name>:``)."""
        args = ['--ros-args']
        for f in ([params_file] if params_file else []) + self.params_files:
            args += ['--params-file', f]
        for a, b in self.remaps:
            args += ['-r', f'{self.name}:{a}:={b}' if targeted else f'{a}:={b}']
        return args


def plan_graph(opts: GraphOptions, *, composed: bool = False, intra_process: bool = False,
               wired: Collection[str] | None = None) -> list[NodeSpec]:
    """Return the nodes of ``opts``'s graph, the plant last (it starts the clock).

    ``wired`` names the nodes that share one process with in-process delivery (the plant's
    process of the ``split`` deployment, :mod:`fost_study.deployment`): each of them gets in
    :attr:`NodeSpec.wired_inputs` the inputs another of them produces; every other input goes
    over DDS. ``intra_process`` (composed only) wires all the nodes (``wired`` = every node).
    """
    if intra_process and not composed:
        raise ValueError('intra_process needs composed')
    s_in, s_out, s_noise = opts.stages
    study, mag, h = opts.study, float(opts.magnitude), float(opts.h)
    by_reading = opts.reading_parameters()
    ust = bool(opts.use_sim_time)
    gap = REALTIME_MAX_GAP if opts.mode == 'realtime' else 0
    specs: list[NodeSpec] = []

    specs.append(NodeSpec(
        'reference', 'arm_sim', 'reference_node', 'arm_sim.reference_node', 'ReferenceNode',
        {'h': h, 'use_sim_time': ust}, inputs={'joint_states': '/joint_states'},
        outputs={'reference_out': '/reference'}))

    meas = '/joint_states'
    if s_in or s_out:
        d = NodeSpec('disturbance', 'arm_sim', 'disturbance_node', 'arm_sim.disturbance_node',
                     'DisturbanceNode',
                     {'h': h, 'use_sim_time': ust, 'max_gap': gap, 'input_enabled': s_in,
                      'output_enabled': s_out,
                      'input_amplitude': mag if study == 'input_disturbance' else 0.0,
                      'output_amplitude': mag if study == 'output_disturbance' else 0.0})
        if s_in:  # the node's relative 'commands' and 'commands/disturbed'
            d.inputs['commands'] = '/fost_controller/commands'
            d.outputs['commands_out'] = '/fost_controller/commands/disturbed'
            d.remaps += [('/commands', '/fost_controller/commands'),
                         ('/commands/disturbed', '/fost_controller/commands/disturbed')]
        if s_out:
            d.inputs['joint_states'] = '/joint_states'
            d.outputs['joint_states_out'] = '/joint_states/disturbed'
            meas = '/joint_states/disturbed'
        specs.append(d)
    if s_noise:
        nz = NodeSpec('noise', 'arm_sim', 'noise_node', 'arm_sim.noise_node', 'NoiseNode',
                      {'h': h, 'use_sim_time': ust, 'max_gap': gap, 'seed': int(opts.seed),
                       'per': mag if study == 'noise' else 0.0, **by_reading['noise']},
                      inputs={'joint_states': meas, 'reference': '/reference'},
                      outputs={'joint_states_out': '/joint_states/measured'})
        if meas != '/joint_states/disturbed':
            nz.remaps.append(('/joint_states/disturbed', meas))
        specs.append(nz)
        meas = '/joint_states/measured'

    ctrl = NodeSpec('fost_controller', 'fost_controller', 'controller_node',
                    'fost_controller.controller_node', 'ControllerNode',
                    # the graph's contract (docs/design.md): commands tagged with the stamp they
                    # answer, the reference paired by stamp (the node's defaults are a deployed
                    # controller's: untagged, latest reference or trajectory)
                    {'controller_type': opts.controller, 'h': h, 'lockstep': True,
                     'reference_mode': 'paired', 'use_sim_time': ust,
                     **({'busy_poll': True} if opts.busy_poll else {}),
                     **by_reading['fost_controller']},
                    inputs={'joint_states': meas, 'reference': '/reference'},
                    outputs={'commands_out': '/fost_controller/commands',
                             'state_out': '/fost_controller/state'})
    if meas != '/joint_states':
        ctrl.remaps.append(('/joint_states', meas))
    if registry.get(opts.controller).needs_model:
        ctrl.parameters['robot_description_file'] = arm_urdf()
    if opts.gains_file:
        ctrl.params_files.append(str(Path(opts.gains_file).resolve()))
    specs.append(ctrl)

    # the URDF and link frames for viewers of the bag (Foxglove); a container is told of the
    # recorder of another process by its recorder_window
    if opts.record or opts.recorder_window:
        from arm_sim.state_publisher_node import tf_available

        sp = NodeSpec('state_publisher', 'arm_sim', 'state_publisher_node',
                      'arm_sim.state_publisher_node', 'StatePublisherNode', {'use_sim_time': ust},
                      outputs={'description_out': '/robot_description'})
        if tf_available():  # else the recorder derives /tf (fost_study.derived_tf)
            sp.inputs['joint_states'] = '/joint_states'
            sp.outputs['tf_out'] = '/tf'
        specs.append(sp)

    commands = '/fost_controller/commands/disturbed' if s_in else '/fost_controller/commands'
    plant_params: dict[str, Any] = {
        'mode': opts.mode, 'duration': float(opts.duration), 'h': h, 'commands_topic': commands,
        'use_sim_time': False, 'realtime_loop': opts.realtime_loop,
        'realtime_spin': float(opts.realtime_spin), **by_reading['plant'],
    }
    if h != 1e-3:  # another rate: /clock on a multiple of h, late = half a period after the slot
        plant_params['clock_period'] = h * math.ceil(CLOCK_PERIOD / h - 1e-9)
        plant_params['late_threshold'] = h / 2.0
    if study == 'mass':
        plant_params['m3'] = mag
    if study == 'loop_delay':  # the plant applies at step k the command for step k - d
        if not (mag >= 0 and mag == int(mag)):
            raise ValueError(f'magnitude (study loop_delay) = {mag!r} must be a whole number '
                             'of steps >= 0')
        plant_params['command_delay'] = int(mag)
    window = opts.recorder_window or (RECORDER_WINDOW if opts.record else 0)
    if window and opts.mode == 'lockstep':
        # flow control: the plant stays within this many steps of what the recorder has
        # written (the data publishers keep 1000 samples, so nothing a recorder misses is lost)
        plant_params['recorder_window'] = int(window)
    plant = NodeSpec('plant', 'arm_sim', 'plant_node', 'arm_sim.plant_node', 'PlantNode',
                     plant_params, inputs={'commands': commands},
                     outputs={'clock_out': '/clock', 'joint_states_out': '/joint_states'})
    specs.append(plant)

    names = [s.name for s in specs]
    held = set(names if intra_process and wired is None else (wired or ()))
    unknown = held - set(KNOWN_NODES)
    if unknown:
        raise ValueError(f'wired = {sorted(unknown)} are not nodes of a graph; valid: '
                         f'{list(KNOWN_NODES)}')
    produced = {t for s in specs if s.name in held for t in s.outputs.values()}
    for s in specs:
        if s.name in held:
            s.wired_inputs = tuple(r for r, t in s.inputs.items() if t in produced)
    # subscribers of /joint_states the plant waits for before it publishes state 0
    subs = sum(1 for s in specs if '/joint_states' in
               [t for r, t in s.inputs.items() if r not in s.wired_inputs])
    plant.parameters['wait_for_subscribers'] = (subs + (1 if opts.record else 0)
                                                + int(opts.extra_subscribers))
    wire_writers(specs)  # allowed_writers: the wiring (README, "Reliability and security")
    return specs


def arm_urdf() -> str:
    """Return the path of arm_sim's installed URDF of the arm (``share/arm_sim/urdf``)."""
    from ament_index_python.packages import get_package_share_directory

    path = Path(get_package_share_directory('arm_sim')) / 'urdf' / 'three_link_arm.urdf'
    if not path.is_file():
        raise ValueError(f'{path} is not installed (rebuild the workspace: scripts/setup)')
    return str(path)


def effective_gains(gains_file: str | Path | None,
                    controller: str) -> dict[str, dict[str, float]]:
    """Return ``{joint: {ROS name: value}}`` the controller node runs with ``gains_file``.

    The node's defaults (:func:`fost_controller.controller_params.gain_layout`) with what the
    file sets on top (:func:`fost_controller.params_file.check_params_file`; ValueError: a file
    the node would refuse or ignore).
    """
    from fost_controller.controller_params import gain_layout
    from fost_controller.core.gains import JOINTS, ROS_NAMES
    from fost_controller.params_file import check_params_file

    _, values = gain_layout(controller, JOINTS)
    out = {j: {ROS_NAMES[f]: v for f, v in g.items()} for j, g in zip(JOINTS, values,
                                                                       strict=True)}
    if gains_file:
        for joint, block in check_params_file(Path(gains_file), controller).items():
            if joint in out:
                out[joint].update({k: v for k, v in block.items() if k in out[joint]})
    return out


def _gains_of(opts: GraphOptions) -> dict[str, dict[str, float]]:
    """Return the run's gains (:func:`effective_gains` of ``opts.gains_file``)."""
    return effective_gains(opts.gains_file, opts.controller)


def recorder_spec(opts: GraphOptions) -> NodeSpec:
    """Return the recorder node of ``opts.record`` (a process of its own, never composed)."""
    if not opts.record:
        raise ValueError('no record path')
    config = {'study': opts.study, 'magnitude': opts.magnitude, 'controller': opts.controller,
              'seed': opts.seed, 'duration': opts.duration, 'h': opts.h, 'mode': opts.mode,
              'all_stages': opts.all_stages,
              'gains_file': str(Path(opts.gains_file).resolve()) if opts.gains_file else None,
              'gains': _gains_of(opts), 'effort_limit': 200.0,
              'reading': opts.reading.to_dict()}
    return NodeSpec('recorder', 'fost_study', 'recorder_node',
                    'fost_study.recorder_node', 'RecorderNode',
                    {'output': str(Path(opts.record).resolve()), 'use_sim_time': opts.use_sim_time,
                     'run_config': json.dumps(config, sort_keys=True)})


def params_yaml(specs: Sequence[NodeSpec]) -> str:
    """Return a ROS 2 parameters file (YAML): a ``<node>: ros__parameters:`` per spec."""
    import yaml

    doc = {s.name: {'ros__parameters': dict(s.parameters)} for s in specs}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)


# ---------------------------------------------------------------------------------------------
# command line (shared with scripts/run_graph)
# ---------------------------------------------------------------------------------------------

def add_graph_arguments(p: argparse.ArgumentParser) -> None:
    """Add the study/graph options (those of :class:`GraphOptions`) to a parser."""
    from fost_study.simulator import ALL_STUDIES

    p.add_argument('--study', choices=ALL_STUDIES, default='tracking')
    p.add_argument('--magnitude', type=float, default=0.0,
                   help='study magnitude (A in N*m, A in rad, per, m3 in kg, or the loop '
                        'delay d in steps)')
    p.add_argument('--controller', choices=registry.names(), default='fostfpid')
    p.add_argument('--params-file', dest='gains_file', default=None,
                   help='ROS 2 parameters file of the controller (its gains)')
    p.add_argument('--mode', choices=MODES, default='lockstep')
    p.add_argument('--duration', type=float, default=10.0,
                   help='simulated s (0 = unbounded; a multiple of 1 / rate)')
    p.add_argument('--rate', type=int, choices=RATES, default=1000, metavar='HZ',
                   help=f'loop rate, one of {", ".join(map(str, RATES))} Hz (default 1000): h = '
                        '1 / rate in the controller (its GL operators) and the plant (its step '
                        'and hold) and the stages, as in the offline simulator at that h')
    p.add_argument('--seed', type=int, default=0, help='sensor-noise seed')
    p.add_argument('--all-stages', action='store_true',
                   help='start the disturbance and noise nodes whatever the study')
    p.add_argument('--no-sim-time', dest='use_sim_time', action='store_false',
                   help='nodes run on wall time instead of /clock')
    p.add_argument('--extra-subscribers', type=int, default=0,
                   help='external /joint_states subscribers the plant waits for')
    p.add_argument('--realtime-loop', choices=('thread', 'timer'), default='thread')
    p.add_argument('--realtime-spin', type=float, default=0.0, metavar='S',
                   help="realtime, thread loop: the plant waits actively the last S seconds "
                        'before each slot instead of sleeping (0: sleep only; < h)')
    p.add_argument('--busy-poll', action='store_true',
                   help="the controller's process polls for messages instead of sleeping until "
                        'woken (controller_node busy_poll: one core busy; with the default '
                        'realtime pinning that core is its own)')
    p.add_argument('--recorder-window', type=int, default=0,
                   help='lockstep: steps the plant may run ahead of a recorder in another '
                        'process (0: no recorder; run_graph --record sets it)')
    add_reading_arguments(p)


def options_from_args(ns: argparse.Namespace, record: str | None = None) -> GraphOptions:
    """Build :class:`GraphOptions` from parsed :func:`add_graph_arguments` options.

    At a rate other than 1 kHz the reading's default ``noise_hold`` (1 ms, one draw per step at
    1 kHz) becomes one step, ``h``, as the offline simulator draws it (a hold set explicitly is
    kept, and must be a multiple of ``h``).
    """
    h = 1.0 / getattr(ns, 'rate', 1000)
    reading = reading_from_args(ns)
    if h != 1e-3 and reading.noise_hold == DEFAULT.noise_hold:
        import dataclasses

        reading = dataclasses.replace(reading, noise_hold=h)
    return GraphOptions(study=ns.study, magnitude=ns.magnitude, controller=ns.controller,
                        gains_file=ns.gains_file, mode=ns.mode, duration=ns.duration,
                        seed=ns.seed, h=h,
                        all_stages=ns.all_stages, use_sim_time=ns.use_sim_time,
                        record=record, extra_subscribers=ns.extra_subscribers,
                        realtime_loop=ns.realtime_loop, realtime_spin=ns.realtime_spin,
                        busy_poll=ns.busy_poll, recorder_window=ns.recorder_window,
                        reading=reading)
