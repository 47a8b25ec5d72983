"""The five built-in controller types as :class:`~fost_controller.registry.ControllerSpec`.

The paper's fuzzy family (FOSTFPID eq. 41, FOFPID eq. 36 with ``alpha = 1``, IOSTFPID eq. 42
with ``mu = lambda = 1``; gains per joint ``kp, kd, kupd, kupi, mu, lam``) and the baselines on
the same plant: a discrete PID per joint (``u = kp e + ki I[e] + kd D_f[e]``) and computed
torque on the nominal arm (``tau = M(q) (rdd + kp e + kd ed + ki I[e]) + b(q, qd)``). The
registry (:mod:`fost_controller.registry`) lists them in this order. An in-tree controller is
one more entry of :data:`BUILTIN_SPECS` (with its core module and its config YAML).
"""

from __future__ import annotations

from fost_controller.control_laws import computed_torque_law, fuzzy_law, pid_law
from fost_controller.core.baselines_packed import pack_computed_torque, pack_pid
from fost_controller.core.controllers import GAIN_MAX, pack
from fost_controller.core.gains import DEFAULT_GAINS
from fost_controller.core.kernels_baselines import ct_step, pid_step
from fost_controller.core.kernels_controller import controller_step
from fost_controller.registry import STATE_FIELDS, ControllerSpec, GainSpec, KernelSpec

__all__ = ['BUILTIN_SPECS', 'COMPUTED_TORQUE', 'FOFPID', 'FOSTFPID', 'IOSTFPID', 'PID']

_FUZZY_GAINS = (
    ('kp', 'kp', '1/rad', GAIN_MAX, (10.0, 1e5), 'log10',
     'error gain kp (1/rad): E = sat(kp * e), e = reference - measured',
     'E = sat(kp e) saturates for |e| > 1/kp: 1/kp from 0.1 rad down to 1e-5 rad, a decade '
     'below the paper-level mean error ~1e-4 rad (IAE ~1e-3 rad*s per link over 10 s)'),
    ('kd', 'kd', 's^mu/rad', GAIN_MAX, (1e-3, 1e3), 'log10',
     'derivative gain kd (s^mu/rad): DE = sat(kd * D^mu e)',
     'D^mu e ~ omega^mu e for error content at 10 (1/(L h)) to 1000 (1/h) rad/s; six '
     'decades around kd ~ kp / omega^mu'),
    ('kupd', 'kupd', 'N*m', GAIN_MAX, (0.1, 200.0), 'log10',
     'output gain kupd on the layer-I output U (N*m): u = alpha (kupd U + kupi I)',
     '|U| <= 1, so kupd is the largest proportional torque; above the 200 N*m limit it '
     'only steepens the slope (kp does that); 0.1 lets the integral carry the load'),
    ('kupi', 'kupi', 'N*m/s^lambda', GAIN_MAX, (1.0, 2000.0), 'log10',
     'output gain kupi on I^lambda U (N*m/s^lambda): u = alpha (kupd U + kupi I)',
     'I^lam of a constant U is U (L h)^lam / Gamma(1 + lam) in [0.1 U, U]: up to 2000 '
     'reaches the 200 N*m limit at lam = 1; the joint-1 gravity torque is <= 3.3 N*m'),
    ('mu', 'mu', '1', 1.0, (0.01, 0.99), 'linear',
     'order mu of the Grunwald-Letnikov derivative D^mu e (dimensionless; iostfpid forces 1)',
     'fractional order in (0, 1), clear of 0 (no derivative) and 1 (integer order)'),
    ('lam', 'lambda', '1', 1.0, (0.01, 0.99), 'linear',
     'order lambda of the Grunwald-Letnikov integral I^lambda U (dimensionless; '
     'iostfpid forces 1)',
     'fractional order in (0, 1), clear of 0 (no integral) and 1 (integer order)'),
)


def _fuzzy_gains() -> tuple[GainSpec, ...]:
    return tuple(
        GainSpec(name=name, ros_name=ros, unit=unit, bounds=(0.0, hi),
                 default=tuple(getattr(g, name) for g in DEFAULT_GAINS), description=text,
                 search=box, scale=scale, rationale=why)
        for name, ros, unit, hi, box, scale, text, why in _FUZZY_GAINS)


_FUZZY_KERNEL = KernelSpec(pack=pack, step=controller_step)


def _fuzzy(name: str, label: str, summary: str, color: str, linestyle: object,
           fixed: dict[str, float] | None = None, fixed_reason: str = '') -> ControllerSpec:
    return ControllerSpec(
        name=name, label=label, summary=summary, family='fuzzy', gains=_fuzzy_gains(),
        make_law=fuzzy_law, log_rows=STATE_FIELDS, kernel=_FUZZY_KERNEL, saturates=False,
        fixed=fixed or {}, fixed_reason=fixed_reason, color=color, linestyle=linestyle)


def _baseline_gain(name: str, unit: str, default: float, box: tuple[float, float], text: str,
                   why: str) -> GainSpec:
    return GainSpec(name=name, ros_name=name, unit=unit, bounds=(0.0, GAIN_MAX),
                    default=(default,), description=f'{text} ({unit})', search=box,
                    scale='log10', rationale=why)


FOSTFPID = _fuzzy('fostfpid', 'FOSTFPID', 'self-tuned, eq. 41', 'tab:blue', '-')
FOFPID = _fuzzy('fofpid', 'FOFPID', 'alpha = 1, eq. 36', 'tab:orange', '--')
IOSTFPID = _fuzzy('iostfpid', 'IOSTFPID', 'mu = lambda = 1, eq. 42', 'tab:green', '-.',
                  fixed={'mu': 1.0, 'lam': 1.0}, fixed_reason='iostfpid forces mu = lambda = 1')

#: pid defaults measured on the paper's arm and reference (10 s tracking, h = 1 ms): max |e|
#: 0.10 rad, 0.044 rad after 2 s.
PID = ControllerSpec(
    name='pid', label='PID', summary='baseline, per-joint PID', family='baseline',
    gains=(
        _baseline_gain('kp', 'N*m/rad', 50.0, (1.0, 1e5),
                       'proportional gain kp: u = kp e + ki I[e] + kd D_f[e], e = reference - '
                       'measured',
                       'torque per rad: 200 N*m at 2 rad (1e2) up to at 2 mrad (1e5); 1 N*m/rad '
                       'is a loop far below the 3.3 N*m joint-1 gravity load'),
        _baseline_gain('ki', 'N*m/(rad*s)', 5.0, (0.1, 1e6),
                       'integral gain ki on I[e] = sum e h (conditional anti-windup at '
                       '+-effort_limit)',
                       'integral gain up to kp^2/(4 kd)-scale values of a fast loop; 0.1 is no '
                       'integral'),
        _baseline_gain('kd', 'N*m*s/rad', 2.0, (1e-3, 1e3),
                       'derivative gain kd on the filtered derivative D_f[e]',
                       'damping per rad/s; kd/kp spans the 1 ms sample time to 1 s'),
        _baseline_gain('tf', 's', 0.002, (1e-3, 0.1),
                       'time constant tf of the derivative filter 1/(tf s + 1); 0 = backward '
                       'difference',
                       'derivative filter time constant from the sample time (1 ms) to 0.1 s'),
    ),
    make_law=pid_law, log_rows=('error', 'error_derivative', 'integral', 'effort_unsaturated'),
    kernel=KernelSpec(pack=pack_pid, step=pid_step), color='tab:red', linestyle=':')

#: computed_torque defaults: the core's, closed-loop poles at -10 rad/s ((s + 10)^3).
COMPUTED_TORQUE = ControllerSpec(
    name='computed_torque', label='computed torque',
    summary='baseline, inverse dynamics of robot_description', family='baseline',
    gains=(
        _baseline_gain('kp', '1/s^2', 300.0, (1.0, 1e6),
                       'position gain kp: tau = M(q) (rdd + kp e + kd ed + ki I[e]) + b(q, qd)',
                       'closed-loop (s + a)^3 has kp = 3 a^2: a from 0.6 to 600 rad/s '
                       '(h = 1 ms)'),
        _baseline_gain('ki', '1/s^3', 1000.0, (0.1, 1e6),
                       'integral gain ki on I[e] = sum e h (conditional anti-windup at '
                       '+-effort_limit)',
                       "ki = a^3: a from 0.5 to 100 rad/s (1e6 is the core's gain limit)"),
        _baseline_gain('kd', '1/s', 30.0, (0.1, 3e3),
                       'velocity gain kd on ed = reference velocity - measured velocity',
                       'kd = 3 a: a from 0.03 to 1000 rad/s'),
    ),
    make_law=computed_torque_law,
    log_rows=('error', 'error_derivative', 'integral', 'effort_unsaturated'),
    kernel=KernelSpec(pack=pack_computed_torque, step=ct_step), needs_model=True,
    needs_velocity=True, color='tab:purple', linestyle=(0, (5, 1, 1, 1)))

#: The built-in controllers, in the paper's order (fuzzy family, then the baselines).
BUILTIN_SPECS: tuple[ControllerSpec, ...] = (FOSTFPID, FOFPID, IOSTFPID, PID, COMPUTED_TORQUE)
