"""One run's per-step signals, from a recorded bag or an offline simulation.

Both sources are turned into the same :class:`RunData` (``docs/design.md``, one step ``k`` at
``t_k = k h``, ``k = 0 .. N-1``), so tables and figures never care where a run came from:

* :func:`fost_study.analysis.bag.read_bag` aligns the topics by ``header.stamp``;
* :func:`run_from_episode` wraps ``fost_study.simulator.EpisodeResult``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from fost_controller.core.metrics import Metrics, compute_metrics
from numpy.typing import NDArray

__all__ = ['INTERNALS', 'RunData', 'arm_params_of', 'run_from_episode']

#: Controller internals per joint (``fost_msgs/JointControllerState`` / ``EpisodeResult``).
INTERNALS = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral')

Array = NDArray[np.float64]


@dataclass
class RunData:
    """Signals of one closed-loop run, shape ``(N,)`` for ``t`` and ``(N, 3)`` otherwise.

    Attributes
    ----------
    t : time ``t_k`` (s)
    r : reference ``r_k`` (rad)
    theta : true joint position ``theta_k`` (rad)
    y : measured position fed to the controller ``y_k`` (rad)
    u : controller output ``u_k`` (N·m, clipped to the effort limit)
    tau : applied torque ``tau_k`` held over ``[t_k, t_k+1]`` (N·m)
    internals : ``e, de, E, DE, U, alpha, integral`` per joint, where recorded
    h : sample time (s)
    controller : ``fostfpid`` | ``fofpid`` | ``iostfpid``
    study, magnitude, case_id, seed : the study case, where known
    arm : ``ArmParams`` fields (kg, m, m/s^2) used for the end-effector path
    source : bag path or ``'offline'``
    config : the run configuration (bag ``run_config.json``)
    status : ``FINISHED`` | ``FAILED`` | ``RUNNING`` | ``unknown``
    notes : warnings met while extracting the run

    """

    t: Array
    r: Array
    theta: Array
    y: Array
    u: Array
    tau: Array
    h: float
    controller: str
    internals: dict[str, Array] = field(default_factory=dict)
    joint_names: tuple[str, ...] = ('joint1', 'joint2', 'joint3')
    study: str | None = None
    magnitude: float | None = None
    case_id: str | None = None
    seed: int | None = None
    arm: dict[str, float] = field(default_factory=dict)
    source: str = ''
    config: dict[str, Any] = field(default_factory=dict)
    status: str = 'unknown'
    notes: list[str] = field(default_factory=list)

    @property
    def n(self) -> int:
        """Number of steps N."""
        return int(self.t.shape[0])

    @property
    def label(self) -> str:
        """``<study>/<case_id>/<controller>`` (what is known of it)."""
        parts = [p for p in (self.study, self.case_id) if p]
        return '/'.join([*parts, self.controller])

    @property
    def reading(self) -> dict[str, Any]:
        """The reading of the paper the run was made under (``config['reading']``).

        A run without one (an older bag) is taken as the as-printed reading.
        """
        from fost_study.readings import AS_PRINTED

        rec = self.config.get('reading')
        return {**AS_PRINTED.to_dict(), **(rec if isinstance(rec, dict) else {})}

    @property
    def iae_on(self) -> str:
        """Return the signal the IAE is taken on: ``'theta'`` or ``'y'``.

        ``'y'`` in the output-disturbance study under ``output_metric = 'plant_output'``
        (there ``y = theta + od``: the graph has no noise stage).
        """
        if self.study == 'output_disturbance' and \
                self.reading.get('output_metric') == 'plant_output':
            return 'y'
        return 'theta'

    def metrics(self) -> Metrics:
        """IAE on ``theta`` (or ``y``, see :attr:`iae_on`), IACCO on ``tau`` (applied), OBF.

        ``IAE_i = h sum_k |r_ik - x_ik|`` with ``x = theta`` (true position) or ``x = y``
        (the plant output ``theta + od`` of the output-disturbance study, the reading
        ``output_metric = 'plant_output'``); ``docs/design.md``.
        """
        x = self.y if self.iae_on == 'y' else self.theta
        return compute_metrics(self.r, x, self.tau, self.h)

    def end_effector(self) -> tuple[Array, Array]:
        """End-effector ``(x, y)`` paths (m) of the actual and the reference motion."""
        from arm_sim.dynamics import forward_kinematics

        p = arm_params_of(self.arm)
        return forward_kinematics(self.theta, p), forward_kinematics(self.r, p)


def arm_params_of(arm: dict[str, float]) -> Any:
    """``arm_sim.dynamics.ArmParams`` from a dict of its fields (missing fields: defaults)."""
    from arm_sim.dynamics import ArmParams

    names = ('m1', 'm2', 'm3', 'l1', 'l2', 'l3', 'g')
    return ArmParams(**{k: float(v) for k, v in arm.items() if k in names})


def _field(obj: Any, name: str) -> Any:
    return obj[name] if isinstance(obj, dict) else getattr(obj, name, None)


def _case_attrs(case: Any) -> dict[str, Any]:
    if case is None:
        return {}
    out = {}
    for name in ('study', 'magnitude', 'seed', 'case_id'):
        value = _field(case, name)
        if value is not None:
            out[name] = value
    return out


def run_from_episode(result: Any, *, controller: str, case: Any = None, h: float | None = None,
                     arm: dict[str, float] | None = None,
                     config: dict[str, Any] | None = None) -> RunData:
    """Wrap an offline ``EpisodeResult`` as :class:`RunData`.

    The result needs the fields ``t, r, theta, y, u, tau`` and may have ``e, de, E, DE, U,
    alpha, integral``.

    Parameters
    ----------
    result : EpisodeResult
        Output of ``fost_study.simulator.simulate``.
    controller : str
        Controller type of the run.
    case : StudyCase, optional
        The case simulated (study, magnitude, seed, case_id, h).
    h : float, optional
        Sample time (s); default ``case.h``, else the spacing of ``result.t``.
    arm : dict, optional
        ArmParams fields; default: paper values, with ``m3 = magnitude`` for the mass study.
    config : dict, optional
        Run configuration to carry along (gains, ...).

    """
    if case is None:
        case = getattr(result, 'case', None)
    if result is not None and getattr(result, 't', None) is None and hasattr(result, 'case'):
        raise ValueError('the EpisodeResult has no logs (simulate(..., record=False))')
    t = np.asarray(_field(result, 't'), dtype=np.float64)
    sig = {name: np.asarray(_field(result, name), dtype=np.float64)
           for name in ('r', 'theta', 'y', 'u', 'tau')}
    internals = {}
    for name in INTERNALS:
        value = _field(result, name)
        if value is not None:
            internals[name] = np.asarray(value, dtype=np.float64)
    attrs = _case_attrs(case)
    if h is None:
        h = _field(case, 'h') if case is not None else None
    if h is None:
        h = float(np.median(np.diff(t))) if t.size > 1 else math.nan
    study = attrs.get('study')
    magnitude = attrs.get('magnitude')
    if arm is None:
        sim_cfg = getattr(result, 'config', None)
        if case is not None and hasattr(case, 'arm_params') and sim_cfg is not None:
            arm = dataclasses.asdict(case.arm_params(sim_cfg.arm))
        elif study == 'mass' and magnitude is not None:
            arm = {'m3': float(magnitude)}
        else:
            arm = {}
    case_id = attrs.get('case_id')
    return RunData(t=t, internals=internals, h=float(h), controller=str(controller).lower(),
                   study=study, magnitude=None if magnitude is None else float(magnitude),
                   case_id=None if case_id is None else str(case_id),
                   seed=attrs.get('seed'), arm=dict(arm), source='offline',
                   config=dict(config or {}), status='FINISHED', **sig)
