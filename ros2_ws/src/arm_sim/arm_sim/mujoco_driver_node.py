"""A stand-in arm driver on MuJoCo: the arm as a ros2_control user's driver presents it.

A thin adapter over :class:`arm_sim.mujoco_arm.ArmDriver` (the engine and the cycle live
there; MuJoCo loads ``urdf/three_link_arm.urdf``). It behaves like a ros2_control hardware
driver with ``joint_state_broadcaster`` and ``forward_command_controller`` loaded:
``/joint_states`` (``sensor_msgs/JointState``: position rad, velocity rad/s, effort N·m) once
per cycle at ``rate`` (default 1 kHz), stamped with this node's clock, and one effort per joint
taken from ``/<controller_name>/commands`` (``std_msgs/Float64MultiArray``, default
``/fost_controller/commands``); bad commands are rejected, logged and counted. When commands
are lost (none yet, or the latest older than ``command_timeout``) ``timeout_action`` applies,
``brake`` by default; ``synchronous`` makes it a simulated arm that waits for the answer to
each state. With ``wired_inputs=('commands',)`` a controller in the same process
(``driver_host --controller TYPE``) is fed through :attr:`MujocoDriverNode.joint_states_out`
and answers through :meth:`MujocoDriverNode.on_command`.

Parameters: :data:`PARAMETERS` (``config/mujoco_driver.yaml`` lists them all, with units and
ranges); ``mujoco_driver_node --help`` prints them. ``command_timeout`` and
``timeout_action`` can change while it runs; the rest is read-only. Behaviour in detail:
``docs/design.md``, "Nodes in detail", and README, "On a real arm".
"""

from __future__ import annotations

import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

from fost_ros.cdr import decode_command
from fost_ros.composition import Outlet
from fost_ros.graph_node import GraphNode
from fost_ros.params import declare
from fost_ros.qos import QOS_CLOCK, QOS_DATA
from fost_ros.runtime import node_main
from fost_ros.validation import Rejected, check_values
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_sim.command_delay import MAX_COMMAND_DELAY
from arm_sim.dynamics import PlantDivergedError
from arm_sim.mujoco_arm import (
    INTEGRATORS,
    TIMEOUT_ACTIONS,
    ArmDriver,
    DriverConfig,
    MujocoArm,
    MujocoArmConfig,
)
from arm_sim.plant_timing import reduce_timer_slack, wait_until

__all__ = ['PARAMETERS', 'MujocoDriverNode', 'default_urdf', 'main']

_INF = math.inf
#: name -> (default, description with unit and range, read_only, limits or None)
PARAMETERS: dict[str, tuple[Any, str, bool, tuple[float, float] | None]] = {
    'joints': (['joint1', 'joint2', 'joint3'], 'Joint names of the URDF, in the order of '
               '/joint_states and of the command vector.', True, None),
    'urdf_file': ('', "The arm's URDF; '' = arm_sim's share/arm_sim/urdf/three_link_arm.urdf.",
                  True, None),
    'controller_name': ('fost_controller', 'Commands are taken on /<controller_name>/commands '
                        '(std_msgs/Float64MultiArray, as forward_command_controller).', True,
                        None),
    'rate': (1000.0, 'Cycles per second (Hz), [1, 10000]: one /joint_states per cycle.', True,
             (1.0, 10_000.0)),
    'timestep': (1e-3, 'Physics step (s), (0, 0.01]; the physics follows the wall clock.',
                 True, (1e-6, 0.01)),
    'integrator': ('rk4', f'MuJoCo integrator, one of {tuple(INTEGRATORS)} (rk4 = the '
                   "plant's scheme).", True, None),
    'g': (9.8, 'Gravitational acceleration along -y of base_link (m/s^2), >= 0.', True,
          (0.0, 1000.0)),
    'effort_limit': (200.0, 'Torque saturation: tau = clip(c, -limit, limit) (N*m), > 0.',
                     True, (1e-9, 1e6)),
    'joint_damping': ([0.0, 0.0, 0.0], 'Viscous damping per joint (N*m*s/rad), >= 0.', True,
                      None),
    'joint_friction': ([0.0, 0.0, 0.0], 'Coulomb friction torque per joint (N*m), >= 0 '
                       "(MuJoCo frictionloss, a soft constraint).", True, None),
    'friction_timeconst': (2e-3, 'Time constant of the soft friction constraint (s), [2 '
                           'timestep, 1]: a joint loaded below its friction creeps at a '
                           'speed proportional to it.', True, (2e-6, 1.0)),
    'encoder_resolution': (0.0, 'Position quantum of the encoders (rad), [0, 1]; 0 = exact.',
                           True, (0.0, 1.0)),
    'min_inertia': (1e-12, 'Rotational inertia given to each link (kg*m^2), (1e-15, 1e-6]: '
                    'MuJoCo refuses the point masses\' zero.', True, (1e-15, 1e-6)),
    'max_velocity': (1e3, 'Divergence threshold on |thetadot_i| (rad/s), > 0: beyond it the '
                     'node exits with code 1.', True, (1e-9, 1e9)),
    'initial_position': ([0.0, 0.0, 0.0], 'theta at start (rad); the arm starts at rest and '
                         'braked.', True, None),
    'command_delay': (0, 'A command received by cycle n acts from cycle n + d (cycles), '
                      f'[0, {MAX_COMMAND_DELAY}].', True, (0, MAX_COMMAND_DELAY)),
    'period_jitter': (0.0, 'Each cycle starts up to this long after its slot (s, uniform, '
                      'seeded), [0, 1/rate).', True, (0.0, 1.0)),
    'seed': (0, 'Seed of the jitter draws, >= 0.', True, (0, 2**31 - 1)),
    'max_catch_up': (0.05, 'A cycle later than this (s) re-anchors the physics clock instead '
                     'of integrating the gap (counted resyncs), (0, 10].', True, (1e-6, 10.0)),
    'synchronous': (False, 'False: the physics follows the wall clock (a real arm: a late '
                    'command is applied late). True: a simulated arm that waits for its '
                    'controller (as ros2_control simulation back ends step the controller '
                    'inside the simulation): each cycle integrates one period (1/rate, a whole '
                    'number of timesteps) with the first command received after the state it '
                    'published, waiting up to command_timeout; delay-free under any load, at '
                    'most rate cycles per second; stamps on the driver\'s clock (start + k / '
                    'rate).', True, None),
    'paced': (True, 'With synchronous: true, at most rate cycles per second of wall time; false, '
              'each cycle as soon as the previous one is answered (a simulated arm faster '
              'than real time: the same loop, stamps on its own clock). Ignored without '
              'synchronous.', True, None),
    'publish_clock': (False, 'Also publish /clock (rosgraph_msgs/Clock) with the stamp of '
                      'each state, for nodes with use_sim_time (with synchronous: the '
                      'controller then times its trajectories on the arm\'s clock), every '
                      'clock_period.', True, None),
    'clock_period': (0.0, 'publish_clock: publish /clock every this many seconds of the '
                     'arm\'s clock (rounded to whole cycles; 0 = every cycle), [0, 1]. A '
                     'use_sim_time controller samples its trajectory at its clock: a coarser '
                     'clock makes its reference a staircase.', True, (0.0, 1.0)),
    'command_timeout': (0.1, 'A command older than this (s, wall) is lost: timeout_action; '
                        '0 = never, [0, 3600].', False, (0.0, 3600.0)),
    'timeout_action': ('brake', f'On loss of commands, one of {TIMEOUT_ACTIONS}: brake (hold '
                       'the joints where they are, at rest), zero (zero torque: the arm '
                       'falls), hold (the last torque). Before the first command: brake.',
                       False, None),
}

_COUNTER_NAMES = ('cycles', 'steps', 'accepted', 'rejected_length', 'rejected_nonfinite',
                  'rejected_encoding', 'rejected_tag', 'timeouts', 'timeout_cycles',
                  'braked_cycles', 'late_cycles', 'resyncs')
_LIVE = ('command_timeout', 'timeout_action')


def default_urdf() -> str:
    """Return arm_sim's installed URDF (``share/arm_sim/urdf/three_link_arm.urdf``)."""
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory('arm_sim')) / 'urdf' / 'three_link_arm.urdf')


def parameters_help() -> str:
    """Return the ``--help`` text: usage and every parameter with its default."""
    lines = ['usage: mujoco_driver_node [--help] [--ros-args -p NAME:=VALUE ... '
             '--params-file FILE]', '',
             'A stand-in arm driver on MuJoCo: /joint_states out, effort commands in on',
             '/<controller_name>/commands. Parameters (ro = start-up only):', '']
    for name, (default, desc, ro, _) in PARAMETERS.items():
        lines.append(f'  {name} = {default!r}{" (ro)" if ro else ""}')
        lines.append(f'      {desc}')
    return '\n'.join(lines)


class MujocoDriverNode(GraphNode):
    """The MuJoCo arm driver node (its loop runs in a thread of its own).

    Parameters
    ----------
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``node_name`` defaults to ``'mujoco_driver'``).

    Raises
    ------
    ValueError
        A parameter the core rejects (named, with its value and valid range), or a URDF
        MuJoCo cannot load.

    """

    default_name = 'mujoco_driver'
    counter_names = _COUNTER_NAMES
    #: ``commands``: handed over in-process by a controller loaded into this process.
    wirable = ('commands',)

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(**node_kwargs)
        v = {name: declare(self, name, default, desc, read_only=ro, limits=rng)
             for name, (default, desc, ro, rng) in PARAMETERS.items()}
        try:
            self._configure(v)
        except ValueError:
            self.destroy_node()
            raise
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self._pub = self.create_publisher(JointState, 'joint_states', QOS_DATA)
        self.joint_states_out = Outlet(self._pub)
        self._clock_pub = (self.create_publisher(Clock, '/clock', QOS_CLOCK)
                           if v['publish_clock'] else None)
        self._clock_every = max(1, round(float(v['clock_period']) * float(v['rate'])))
        self._paced = bool(v['paced']) or not bool(v['synchronous'])
        self._sub = (None if 'commands' in self.wired else self.create_subscription(
            Float64MultiArray, self._topic, self.on_command, QOS_DATA))
        self._lock = threading.Lock()
        self._answer = threading.Event()  # a command came (synchronous: after the state)
        self._stop = threading.Event()
        self._failed = False
        self.start_counters()
        cfg, arm = self._driver.config, self._arm.config
        where = 'handed over in-process' if self._sub is None else f'on {self._topic!r}'
        self.get_logger().info(
            f'MuJoCo arm driver: {arm.urdf}, {arm.integrator} at {arm.timestep:g} s, '
            f'{cfg.rate:g} Hz, effort_limit {arm.effort_limit:g} N*m, damping '
            f'{list(arm.damping)} N*m*s/rad, friction {list(arm.friction)} N*m, encoder '
            f'{arm.encoder_resolution:g} rad, command_delay {cfg.command_delay} cycles, '
            f'jitter {cfg.period_jitter:g} s, '
            f'{"synchronous (waits for each answer)" if cfg.synchronous else "wall-clock"}'
            f'{", unpaced" if not self._paced else ""}'
            f'{", /clock out" if self._clock_pub is not None else ""}; '
            f'/joint_states out, commands {where}; '
            f'on loss of commands for {cfg.command_timeout:g} s: {cfg.timeout_action} '
            '(braked until the first command)')
        self._thread = threading.Thread(target=self._run, name='mujoco-driver', daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ configuration
    def _configure(self, v: dict[str, Any]) -> None:
        """Validate the declared values through the core and build the engine (ValueError)."""
        urdf = str(v['urdf_file']) or default_urdf()
        if not Path(urdf).is_file():
            raise ValueError(f'urdf_file = {urdf!r} does not exist')
        name = str(v['controller_name']).strip('/')
        if not name:
            raise ValueError("controller_name = '' must name the controller (its commands "
                             'topic is /<controller_name>/commands)')
        self._topic = f'/{name}/commands'
        arm_cfg = MujocoArmConfig(
            urdf, tuple(v['joints']), v['timestep'], v['integrator'], v['g'],
            v['effort_limit'], tuple(v['joint_damping']), tuple(v['joint_friction']),
            v['friction_timeconst'], v['encoder_resolution'], v['min_inertia'],
            v['max_velocity'])
        drv_cfg = DriverConfig(v['rate'], v['command_delay'], v['command_timeout'],
                               v['timeout_action'], v['period_jitter'], v['max_catch_up'],
                               v['seed'], bool(v['synchronous']))
        self._joints = list(arm_cfg.joints)
        self._arm = MujocoArm(arm_cfg, v['initial_position'])
        self._driver = ArmDriver(self._arm, drv_cfg)

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in _LIVE}
        try:
            if 'command_timeout' in changes:
                changes['command_timeout'] = float(changes['command_timeout'])
            DriverConfig(**{**self._live(), **changes})
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _live(self) -> dict[str, Any]:
        c = self._driver.config
        return {'rate': c.rate, 'command_delay': c.command_delay,
                'command_timeout': c.command_timeout, 'timeout_action': c.timeout_action,
                'period_jitter': c.period_jitter, 'max_catch_up': c.max_catch_up,
                'seed': c.seed, 'synchronous': c.synchronous}

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        changes = {p.name: p.value for p in params if p.name in _LIVE}
        if not changes:
            return
        if 'command_timeout' in changes:
            changes['command_timeout'] = float(changes['command_timeout'])
        old = {k: getattr(self._driver.config, k) for k in changes}
        with self._lock:
            self._driver.update(**changes)
        for k, value in changes.items():
            self.get_logger().info(f'{k}: {old[k]!r} -> {value!r}')

    # ------------------------------------------------------------------ properties
    @property
    def arm(self) -> MujocoArm:
        """The engine (read it under no assumption of a consistent snapshot while running)."""
        return self._arm

    @property
    def driver(self) -> ArmDriver:
        """The driver core."""
        return self._driver

    @property
    def commands_topic(self) -> str:
        """The topic the commands are taken on."""
        return self._topic

    # ------------------------------------------------------------------ input
    def on_command(self, msg: Float64MultiArray) -> None:
        """Take an effort command: 3 finite values, else rejected with the reason, counted."""
        now = time.perf_counter()
        try:
            values, _tag = decode_command(msg)
            values = check_values(values, len(self._joints))
        except Rejected as exc:
            self._counters.reject(exc.key, str(exc))
            return
        self._counters.inc('accepted')
        with self._lock:
            self._driver.command(values, now)
        self._answer.set()

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        reduce_timer_slack()
        sys.setswitchinterval(min(sys.getswitchinterval(), 5e-4))
        drv = self._driver
        period = drv.config.period
        sync = drv.config.synchronous
        clock0 = self.get_clock().now().nanoseconds  # the driver's clock (synchronous stamps)
        while not self._stop.is_set():
            due = drv.due
            if sync and due is not None:  # wait for the answer to the published state
                timeout = drv.config.command_timeout
                self._answer.wait(timeout if timeout > 0 else None)
                if self._stop.is_set():
                    return
            now = (time.perf_counter() if due is None or not self._paced
                   else wait_until(due, 0.0))
            if self._stop.is_set():
                return
            try:
                with self._lock:
                    res = drv.cycle(now)
                    pos = self._arm.measured_position().tolist()
                    vel = self._arm.qd.tolist()
                    t_arm = self._arm.t
            except PlantDivergedError as exc:
                self._failed = True
                self.get_logger().error(f'{exc}: the driver stops (exit code 1)')
                self.exit_request.request(1, str(exc))
                return
            self._count(res, period)
            msg = JointState(name=self._joints, position=pos, velocity=vel,
                             effort=res.applied.tolist())
            if sync:
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                    clock0 + round(t_arm * 1e9), 1_000_000_000)
            else:
                msg.header.stamp = self.get_clock().now().to_msg()
            self._answer.clear()
            with self._lock:
                drv.published(time.perf_counter())
            try:
                if self._clock_pub is not None and (drv.cycles - 1) % self._clock_every == 0:
                    self._clock_pub.publish(Clock(clock=msg.header.stamp))
                self.joint_states_out.publish(msg)
            except Exception as exc:  # noqa: BLE001 - the context is shutting down, or a sink
                if self.context.ok() and not self._stop.is_set():
                    self._failed = True
                    self.get_logger().error(f'publishing a state failed ({exc!r}): the driver '
                                            'stops (exit code 1)')
                    self.exit_request.request(1, f'publishing a state failed: {exc!r}')
                return

    def _count(self, res: Any, period: float) -> None:
        """Count what a cycle did; log a loss of commands once per loss."""
        c = self._counters
        c.inc('cycles')
        c.inc('steps', res.steps)
        if res.late > 0.5 * period:
            c.inc('late_cycles')
        if res.resynced:
            c.inc('resyncs')
        if res.action != 'command':
            c.inc('timeout_cycles')
        if res.action == 'brake':
            c.inc('braked_cycles')
        if res.timed_out:
            c.inc('timeouts')
            cfg = self._driver.config
            self.get_logger().warning(f'no command on {self._topic!r} for '
                                      f'{cfg.command_timeout:g} s: {cfg.timeout_action}')

    def close(self) -> None:
        """Stop the loop thread, then publish the final counters."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        super().close()

    def destroy_node(self) -> None:
        """Stop the loop before the node's entities go."""
        stop = getattr(self, '_stop', None)
        thread = getattr(self, '_thread', None)
        if stop is not None:
            stop.set()
        if thread is not None and thread.is_alive() and thread is not threading.current_thread():
            thread.join(timeout=1.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the driver until SIGINT or SIGTERM (``--help``: print the parameters and exit).

    Returns 0 on a clean stop, 1 when the engine diverged, 2 on a configuration error.
    """
    argv = list(sys.argv[1:] if args is None else args)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if '-h' in own or '--help' in own:
        print(parameters_help())
        return 0
    return node_main(MujocoDriverNode, 'mujoco_driver_node', args)


if __name__ == '__main__':
    sys.exit(main())
