"""The arm on MuJoCo: the engine of the stand-in arm driver (``mujoco_driver_node``).

:class:`MujocoArm` loads ``urdf/three_link_arm.urdf`` with MuJoCo's URDF importer
(``mujoco.MjSpec.from_file``) and makes of it the arm of the paper's Section 3 as a simulator
no one here wrote computes it; :class:`ArmDriver` is what a driver does with it each cycle
(wall-clock physics, command timeout, command delay, jitter), without ROS.

What MuJoCo needs, and what that changes (in full: ``docs/design.md``, "Nodes in detail",
``mujoco_driver_node``):

* inertia: each link gets ``min_inertia`` (``boundinertia``, default 1e-12 kg·m^2) on every
  axis, which adds ``min_inertia * N``, ``N = [[3, 2, 1], [2, 2, 1], [1, 1, 1]]``, to the mass
  matrix D of eqs. 2-10 (forward dynamics equal to eqs. 1-19 to ~1e-9 relative);
* gravity ``(0, -g, 0)`` in ``base_link``; ``rk4`` at ``timestep`` = 1 ms; contacts off;
* one ``motor`` actuator per joint: applied torque ``clip(c, -effort_limit, effort_limit)``;
* a real arm's options: viscous ``damping`` (N·m·s/rad), Coulomb ``friction`` (N·m, MuJoCo's
  soft ``frictionloss``, ``friction_timeconst``), encoder quantization
  ``round(q / encoder_resolution) * encoder_resolution`` of the positions.

Units: s, rad, rad/s, N·m, kg·m^2.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from arm_sim.command_delay import MAX_COMMAND_DELAY
from arm_sim.dynamics import PlantDivergedError, vec3

__all__ = ['INTEGRATORS', 'TIMEOUT_ACTIONS', 'ArmDriver', 'CycleResult', 'DriverConfig',
           'MujocoArm', 'MujocoArmConfig', 'inertia_pattern']

#: Integrator name -> MuJoCo's integrator.
INTEGRATORS = {
    'rk4': mujoco.mjtIntegrator.mjINT_RK4,
    'euler': mujoco.mjtIntegrator.mjINT_EULER,
    'implicitfast': mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    'implicit': mujoco.mjtIntegrator.mjINT_IMPLICIT,
}
#: What the driver does while no fresh command is there (:class:`DriverConfig`).
TIMEOUT_ACTIONS = ('brake', 'zero', 'hold')
#: MuJoCo's smallest accepted body inertia (``mjMINVAL``, kg·m^2).
MJ_MINVAL = 1e-15


def _real(name: str, value: object, low: float, high: float = math.inf, *,
          strict_low: bool = False, strict_high: bool = False, unit: str = '') -> float:
    """Return ``value`` as a float in the range, else raise ``ValueError`` naming it."""
    lo, hi = ('(' if strict_low else '['), (')' if strict_high else ']')
    rng = f'{lo}{low:g}, {high:g}{hi}{" " + unit if unit else ""}'
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f'{name} = {value!r} is not a number; valid range: {rng}')
    v = float(value)
    if not (math.isfinite(v) or (v == math.inf and high == math.inf and not strict_high)) or (
            v <= low if strict_low else v < low) or (v >= high if strict_high else v > high):
        raise ValueError(f'{name} = {value!r} is out of range; valid range: {rng}')
    return v


def _triple(name: str, value: object, unit: str) -> tuple[float, float, float]:
    """Return three finite values >= 0 (one per joint), else raise ``ValueError``."""
    try:
        vals = tuple(value)  # type: ignore[arg-type]
    except TypeError:
        raise ValueError(f'{name} = {value!r} must be 3 values (one per joint)') from None
    if len(vals) != 3:
        raise ValueError(f'{name} = {list(vals)!r} must be 3 values (one per joint)')
    out = tuple(_real(f'{name}[{i}]', v, 0.0, unit=unit) for i, v in enumerate(vals))
    if not all(map(math.isfinite, out)):
        raise ValueError(f'{name} = {list(vals)!r} must be finite')
    return out  # type: ignore[return-value]


def inertia_pattern() -> np.ndarray:
    """Return ``N``: the mass-matrix term of a rotational inertia ``I`` per link is ``I * N``.

    Link ``b`` (1-based) turns at ``thetadot_1 + ... + thetadot_b`` (relative angles about
    parallel z axes), so its rotational energy ``I/2 (sum_{i<=b} thetadot_i)^2`` adds ``I`` to
    ``D_ij`` for every link ``b >= max(i, j)``: ``N_ij = 3 - max(i, j) + 1``.
    """
    return np.array([[3.0, 2.0, 1.0], [2.0, 2.0, 1.0], [1.0, 1.0, 1.0]])


@dataclass(frozen=True)
class MujocoArmConfig:
    """Configuration of :class:`MujocoArm`.

    Parameters
    ----------
    urdf : str
        Path of the arm's URDF (``arm_sim``'s ``urdf/three_link_arm.urdf``).
    joints : tuple of 3 str
        Joint names in command order (``joint1..3``, as the URDF and ``/joint_states`` name
        them).
    timestep : float
        Physics step (s), in (0, 0.01].
    integrator : str
        One of :data:`INTEGRATORS` (``rk4``: the plant's scheme).
    g : float
        Gravitational acceleration along ``-y`` of ``base_link`` (m/s^2), >= 0.
    effort_limit : float
        Torque saturation (N·m), > 0.
    damping : 3 floats
        Viscous joint damping (N·m·s/rad), >= 0.
    friction : 3 floats
        Coulomb friction torque (N·m), >= 0 (MuJoCo ``frictionloss``).
    friction_timeconst : float
        Time constant (s) of MuJoCo's soft friction constraint (``solref_friction``), in
        [2 timestep, 1]: below its friction torque a joint creeps at a speed proportional to
        it (measured: ~0.02 rad/s for 3.3 N·m of gravity against 5 N·m of friction at 2 ms).
    encoder_resolution : float
        Position quantum of the encoders (rad), >= 0; 0 = exact.
    min_inertia : float
        Rotational inertia given to each link (kg·m^2), ``1e-15 < I <= 1e-6`` (MuJoCo refuses
        less; the paper's arm has none).
    max_velocity : float
        Divergence threshold on ``|thetadot_i|`` (rad/s), > 0.

    """

    urdf: str
    joints: tuple[str, ...] = ('joint1', 'joint2', 'joint3')
    timestep: float = 1e-3
    integrator: str = 'rk4'
    g: float = 9.8
    effort_limit: float = 200.0
    damping: tuple[float, ...] = (0.0, 0.0, 0.0)
    friction: tuple[float, ...] = (0.0, 0.0, 0.0)
    friction_timeconst: float = 2e-3
    encoder_resolution: float = 0.0
    min_inertia: float = 1e-12
    max_velocity: float = 1e3

    def __post_init__(self) -> None:
        if not isinstance(self.urdf, str) or not self.urdf:
            raise ValueError(f'urdf = {self.urdf!r} must be the path of a URDF file')
        joints = tuple(self.joints)
        if len(joints) != 3 or len(set(joints)) != 3 or not all(
                isinstance(j, str) and j for j in joints):
            raise ValueError(f'joints = {list(joints)!r}: the arm has 3 distinct, non-empty '
                             'joint names')
        object.__setattr__(self, 'joints', joints)
        if self.integrator not in INTEGRATORS:
            raise ValueError(f'integrator = {self.integrator!r} is not one of '
                             f'{tuple(INTEGRATORS)}')
        real = object.__setattr__
        real(self, 'timestep', _real('timestep', self.timestep, 0.0, 0.01, strict_low=True,
                                     unit='s'))
        g = _real('g', self.g, 0.0, unit='m/s^2')
        if not math.isfinite(g):
            raise ValueError(f'g = {self.g!r} must be finite')
        real(self, 'g', g)
        for name in ('effort_limit', 'max_velocity'):
            v = _real(name, getattr(self, name), 0.0, strict_low=True)
            if not math.isfinite(v):
                raise ValueError(f'{name} = {v!r} must be finite')
            real(self, name, v)
        real(self, 'damping', _triple('damping', self.damping, 'N*m*s/rad'))
        real(self, 'friction', _triple('friction', self.friction, 'N*m'))
        real(self, 'friction_timeconst', _real(
            'friction_timeconst', self.friction_timeconst, 2.0 * self.timestep, 1.0, unit='s'))
        res = _real('encoder_resolution', self.encoder_resolution, 0.0, 1.0, unit='rad')
        real(self, 'encoder_resolution', res)
        real(self, 'min_inertia', _real('min_inertia', self.min_inertia, MJ_MINVAL, 1e-6,
                                        strict_low=True, unit='kg*m^2'))



class MujocoArm:
    """The arm of the URDF in MuJoCo, stepped with a held, saturated torque.

    Parameters
    ----------
    config : MujocoArmConfig
        The URDF, the physics and the options.
    q0, qd0 : array_like, shape (3,)
        Initial joint angles (rad) and velocities (rad/s).

    Raises
    ------
    ValueError
        A URDF MuJoCo cannot load, or one without the configured joints (named).

    """

    def __init__(self, config: MujocoArmConfig, q0: object = (0.0, 0.0, 0.0),
                 qd0: object = (0.0, 0.0, 0.0)) -> None:
        if not isinstance(config, MujocoArmConfig):
            raise ValueError(f'config = {config!r} must be a MujocoArmConfig instance')
        self._config = config
        self.model = self._build(config)
        self.data = mujoco.MjData(self.model)
        m = self.model
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in config.joints]
        self._qadr = np.array([m.jnt_qposadr[i] for i in ids])
        self._vadr = np.array([m.jnt_dofadr[i] for i in ids])
        self._limit = config.effort_limit
        self._applied = np.zeros(3)
        self._steps = 0
        self.reset(q0, qd0)

    @staticmethod
    def _build(config: MujocoArmConfig) -> Any:
        try:
            spec = mujoco.MjSpec.from_file(config.urdf)
        except Exception as exc:  # noqa: BLE001 - MuJoCo raises plain exceptions
            raise ValueError(f'urdf = {config.urdf!r}: MuJoCo cannot load it ({exc})') from None
        spec.compiler.boundinertia = config.min_inertia
        spec.option.gravity = [0.0, -config.g, 0.0]
        spec.option.timestep = config.timestep
        spec.option.integrator = INTEGRATORS[config.integrator]
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        by_name = {j.name: j for j in spec.joints}
        for i, name in enumerate(config.joints):
            joint = by_name.get(name)
            if joint is None or joint.type != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f'joints[{i}] = {name!r} is not a revolute joint of '
                                 f'{config.urdf} (it has {sorted(by_name)})')
            joint.damping = [config.damping[i], 0.0, 0.0]  # linear term a of a v + b v|v| + c v^3
            joint.frictionloss = config.friction[i]
            joint.solref_friction = [config.friction_timeconst, 1.0]
            act = spec.add_actuator()
            act.name = f'{name}_motor'
            act.target = name
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.gainprm[0] = 1.0
            act.ctrlrange = [-config.effort_limit, config.effort_limit]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        if len(by_name) != 3:
            raise ValueError(f'{config.urdf}: {len(by_name)} moving joints, the arm has 3')
        try:
            return spec.compile()
        except Exception as exc:  # noqa: BLE001
            raise ValueError(f'urdf = {config.urdf!r}: MuJoCo cannot compile it ({exc})') from None

    # ------------------------------------------------------------------ state
    @property
    def config(self) -> MujocoArmConfig:
        """The configuration."""
        return self._config

    @property
    def steps(self) -> int:
        """Physics steps taken since the last reset (braked ones included)."""
        return self._steps

    @property
    def t(self) -> float:
        """Simulated time ``steps * timestep`` (s)."""
        return self._steps * self._config.timestep

    @property
    def q(self) -> np.ndarray:
        """Joint angles (rad), a copy, in ``joints`` order."""
        return self.data.qpos[self._qadr].copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities (rad/s), a copy."""
        return self.data.qvel[self._vadr].copy()

    @property
    def applied(self) -> np.ndarray:
        """The torque applied over the last step (N·m; zero while braked), a copy."""
        return self._applied.copy()

    def measured_position(self) -> np.ndarray:
        """Joint angles as the encoders read them (rad): quantized to ``encoder_resolution``."""
        q = self.q
        res = self._config.encoder_resolution
        return np.round(q / res) * res if res > 0.0 else q

    def reset(self, q0: object = (0.0, 0.0, 0.0), qd0: object = (0.0, 0.0, 0.0)) -> None:
        """Set the state to ``(q0, qd0)``, the time to zero and the torque to zero."""
        q, qd = vec3('q0', q0), vec3('qd0', qd0)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._vadr] = qd
        mujoco.mj_forward(self.model, self.data)
        self._applied = np.zeros(3)
        self._steps = 0

    # ------------------------------------------------------------------ stepping
    def step(self, tau: object, n: int = 1) -> np.ndarray:
        """Apply ``clip(tau, +-effort_limit)`` held for ``n`` physics steps; return it.

        Raises
        ------
        ValueError
            ``tau`` not a finite array of shape (3,), or ``n < 0``.
        PlantDivergedError
            A non-finite state or some ``|thetadot_i| > max_velocity``.

        """
        if n < 0:
            raise ValueError(f'n = {n!r} steps must be >= 0')
        applied = np.clip(vec3('tau', tau), -self._limit, self._limit)
        d = self.data
        d.ctrl[:] = applied  # actuator i drives joints[i]
        vmax = self._config.max_velocity
        for _ in range(n):
            mujoco.mj_step(self.model, d)
            self._steps += 1
            qd = d.qvel[self._vadr]
            if not (np.all(np.isfinite(d.qpos)) and np.all(np.abs(qd) <= vmax)):
                raise PlantDivergedError(
                    f'MuJoCo arm diverged at t = {self.t:.6g} s: q = {self.q.tolist()} rad, '
                    f'qd = {qd.tolist()} rad/s (limit |qd| <= {vmax:g} rad/s), torque '
                    f'{applied.tolist()} N*m')
        self._applied = applied
        return applied.copy()

    def brake(self, n: int = 1) -> None:
        """Hold the joints where they are (brakes engaged) for ``n`` steps: at rest, no torque."""
        if n < 0:
            raise ValueError(f'n = {n!r} steps must be >= 0')
        d = self.data
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        d.time += n * self._config.timestep
        self._steps += n
        mujoco.mj_forward(self.model, d)
        self._applied = np.zeros(3)

    # ------------------------------------------------------------------ model queries
    def forward_dynamics(self, q: object, qd: object, tau: object) -> np.ndarray:
        """MuJoCo's joint accelerations (rad/s^2) at ``(q, qd)`` under ``tau`` (not saturated).

        The state of the arm is restored afterwards.
        """
        d = mujoco.MjData(self.model)
        d.qpos[self._qadr] = vec3('q', q)
        d.qvel[self._vadr] = vec3('qd', qd)
        d.qfrc_applied[self._vadr] = vec3('tau', tau)
        mujoco.mj_forward(self.model, d)
        return d.qacc[self._vadr].copy()

    def mass_matrix(self, q: object) -> np.ndarray:
        """MuJoCo's joint-space mass matrix (kg·m^2) at ``q``, in ``joints`` order."""
        d = mujoco.MjData(self.model)
        d.qpos[self._qadr] = vec3('q', q)
        mujoco.mj_forward(self.model, d)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, full)
        return full[np.ix_(self._vadr, self._vadr)]


# ---------------------------------------------------------------------------------------------
# the driver's cycle
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DriverConfig:
    """What the driver does each cycle (:class:`ArmDriver`).

    Parameters
    ----------
    rate : float
        Cycles per second of wall time (Hz), in [1, 10000]: one ``/joint_states`` per cycle.
    command_delay : int
        A command received by cycle ``n`` acts from cycle ``n + d`` (cycles, 0 ... 10000).
    command_timeout : float
        A command older than this (s, wall) is no command: ``timeout_action`` applies; 0 =
        never time out.
    timeout_action : str
        ``brake`` (the joints are held where they are, at rest: what a real arm's brakes do),
        ``zero`` (zero torque: the arm falls under gravity) or ``hold`` (keep applying the last
        command). Before the first command the arm is braked whatever this is.
    period_jitter : float
        Each cycle starts up to this long (s) after its slot, uniformly drawn (seeded), in
        [0, 1 / rate); 0 = on the slot (as far as the OS allows).
    max_catch_up : float
        A cycle more than this late (s) does not integrate the lost time: the physics clock is
        re-anchored (counted ``resyncs``), the arm is not moved by a burst of steps.
    seed : int
        Seed of the jitter draws.
    synchronous : bool
        False (default): the physics follows the wall clock, whatever the controller does (a
        real arm). True: a simulated arm that waits for its controller, as ros2_control's
        simulation back ends run the controller inside the simulation step: each cycle
        integrates exactly one period (``1 / rate``, a whole number of timesteps) with the
        command answering the state it published (the first one received after it), waiting
        up to ``command_timeout`` for it; the loop is then delay-free whatever the machine's
        load, and runs at most at ``rate``.

    """

    rate: float = 1000.0
    command_delay: int = 0
    command_timeout: float = 0.1
    timeout_action: str = 'brake'
    period_jitter: float = 0.0
    max_catch_up: float = 0.05
    seed: int = 0
    synchronous: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.synchronous, bool):
            raise ValueError(f'synchronous = {self.synchronous!r} must be True or False')
        rate = _real('rate', self.rate, 1.0, 10_000.0, unit='Hz')
        object.__setattr__(self, 'rate', rate)
        d = self.command_delay
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or not (
                0 <= d <= MAX_COMMAND_DELAY):
            raise ValueError(f'command_delay = {d!r} is out of range; valid range: an integer '
                             f'0 ... {MAX_COMMAND_DELAY} (cycles)')
        object.__setattr__(self, 'command_delay', int(d))
        object.__setattr__(self, 'command_timeout', _real(
            'command_timeout', self.command_timeout, 0.0, 3600.0, unit='s'))
        if self.synchronous and not self.command_timeout:
            raise ValueError('command_timeout = 0 (never) cannot be used with synchronous: the '
                             'driver waits at most command_timeout for each answer')
        if self.timeout_action not in TIMEOUT_ACTIONS:
            raise ValueError(f'timeout_action = {self.timeout_action!r} is not one of '
                             f'{TIMEOUT_ACTIONS}')
        object.__setattr__(self, 'period_jitter', _real(
            'period_jitter', self.period_jitter, 0.0, 1.0 / rate, strict_high=True, unit='s'))
        object.__setattr__(self, 'max_catch_up', _real(
            'max_catch_up', self.max_catch_up, 0.0, 10.0, strict_low=True, unit='s'))
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f'seed = {s!r} must be an integer >= 0')

    @property
    def period(self) -> float:
        """``1 / rate`` (s)."""
        return 1.0 / self.rate


@dataclass
class CycleResult:
    """What one cycle did: physics steps, the action, the torque applied, its lateness."""

    steps: int
    action: str  # 'command', 'brake', 'zero', 'hold'
    applied: np.ndarray = field(default_factory=lambda: np.zeros(3))
    timed_out: bool = False  # the held command became too old in this cycle
    resynced: bool = False
    late: float = 0.0  # s after the cycle's slot (jitter included)


class ArmDriver:
    """The driver's cycle over a :class:`MujocoArm`: wall-clock physics and command handling.

    Cycle ``n`` is due at ``t0 + n / rate + U(0, period_jitter)`` (:attr:`due`). The physics
    follows the wall clock: a cycle at wall time ``now`` integrates the steps due since the
    start, ``floor((now - t0) / timestep)``, with the command it applies held over them (a
    zero-order hold over an irregular period when the cycles jitter or run late). The command
    it applies is the one the driver held ``command_delay`` cycles earlier; a held command
    older than ``command_timeout`` is no command, and no command means ``timeout_action``
    (``brake`` before the first one). ``synchronous``: each cycle integrates one period with the
    command received after the state it published (:meth:`published`, :meth:`answered`; the
    caller waits up to ``command_timeout`` for it), else ``timeout_action``.

    Parameters
    ----------
    arm : MujocoArm
        The engine.
    config : DriverConfig
        Rate, delay, timeout, jitter.

    """

    def __init__(self, arm: MujocoArm, config: DriverConfig) -> None:
        if not isinstance(arm, MujocoArm):
            raise ValueError(f'arm = {arm!r} must be a MujocoArm instance')
        if not isinstance(config, DriverConfig):
            raise ValueError(f'config = {config!r} must be a DriverConfig instance')
        self.arm = arm
        self._config = config
        self._rng = np.random.default_rng(config.seed)
        self._latest: tuple[np.ndarray, float] | None = None
        self._line: deque[np.ndarray | None] = deque([None] * config.command_delay)
        self._t0: float | None = None  # the cycles' schedule
        self._phys0 = 0.0  # the physics clock's origin (wall s)
        self._n = 0
        self._due: float | None = None
        self._last_applied: np.ndarray | None = None
        self._stale = False
        self._published = -math.inf  # wall time of the last published state (synchronous)
        self._sync_steps = round(config.period / arm.config.timestep)
        if config.synchronous and (self._sync_steps < 1 or abs(
                self._sync_steps * arm.config.timestep - config.period) > 1e-9 * config.period):
            raise ValueError(f'synchronous: 1 / rate = {config.period:g} s must be a whole '
                             f'number of timesteps ({arm.config.timestep:g} s)')

    @property
    def config(self) -> DriverConfig:
        """The configuration."""
        return self._config

    def update(self, **changes: Any) -> DriverConfig:
        """Change ``command_timeout`` and/or ``timeout_action`` live (validated); return it."""
        bad = set(changes) - {'command_timeout', 'timeout_action'}
        if bad:
            raise ValueError(f'{sorted(bad)} cannot change while the driver runs')
        self._config = dataclasses.replace(self._config, **changes)
        return self._config

    @property
    def cycles(self) -> int:
        """Cycles run so far."""
        return self._n

    @property
    def due(self) -> float | None:
        """Wall time (s) the next cycle is due at (None before the first cycle)."""
        return self._due

    def command(self, values: Sequence[float], now: float) -> None:
        """Take a validated command (3 finite N·m) received at wall time ``now`` (s)."""
        self._latest = (np.array(values, dtype=np.float64), float(now))

    def published(self, now: float) -> None:
        """Note that the state of this cycle went out at wall time ``now`` (s).

        Synchronous: only a command received at or after it answers it.
        """
        self._published = float(now)

    def answered(self) -> bool:
        """Return True when a command arrived at or after the last published state."""
        latest = self._latest
        return latest is not None and latest[1] >= self._published

    def cycle(self, now: float) -> CycleResult:
        """Run one cycle at wall time ``now`` (s): choose the command, integrate, return it."""
        cfg = self._config
        ts = self.arm.config.timestep
        if self._t0 is None:
            self._t0 = self._phys0 = now
        late = now - (self._due if self._due is not None else now)
        resynced = False
        latest = self._latest
        fresh: np.ndarray | None = None
        if cfg.synchronous:  # one period per cycle, with the answer to the published state
            steps = self._sync_steps
            if self.answered():
                fresh = latest[0]  # type: ignore[index]
            if late > cfg.max_catch_up:  # slower than rate: re-anchor the cap (not a fault)
                self._t0 = now - self._n * cfg.period
            late = 0.0  # the schedule only caps the rate: waiting for answers is the mode
        else:
            steps = math.floor((now - self._phys0) / ts + 1e-9) - self.arm.steps
            if steps * ts > cfg.max_catch_up:  # re-anchor: integrate one period, not the gap
                steps = max(1, round(cfg.period / ts))
                self._phys0 = now - (self.arm.steps + steps) * ts
                self._t0 = now - (self._n + 1) * cfg.period
                resynced = True
            steps = max(steps, 0)
            if latest is not None and (not cfg.command_timeout
                                       or now - latest[1] <= cfg.command_timeout):
                fresh = latest[0]
        stale = latest is not None and fresh is None
        self._line.append(fresh)
        cmd = self._line.popleft()
        if cmd is not None:
            action = 'command'
        else:
            action = 'brake' if self._last_applied is None else cfg.timeout_action
        if action == 'brake':
            self.arm.brake(steps)
            applied = np.zeros(3)
        else:
            tau = (cmd if action == 'command' else np.zeros(3) if action == 'zero'
                   else self._last_applied)
            applied = self.arm.step(tau, steps)
            if action == 'command':
                self._last_applied = applied
        self._n += 1
        j = cfg.period_jitter
        self._due = self._t0 + self._n * cfg.period + (float(self._rng.uniform(0.0, j)) if j
                                                       else 0.0)
        newly = stale and not self._stale
        self._stale = stale
        return CycleResult(steps, action, applied, newly, resynced, late)
