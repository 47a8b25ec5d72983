"""The tuner's objective: a picklable batched ``X (P, 3 F) -> OBF (P,)`` over one case."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from fost_controller import registry
from fost_controller.core.controllers import ControllerType
from numpy.typing import ArrayLike, NDArray

from .batch import check_n_threads, simulate_batch
from .cases import StudyCase
from .config import SimulationConfig, controller_name, resolve_config
from .gains import gain_fields

__all__ = ['BatchObjective', 'make_objective']


@dataclass(frozen=True)
class BatchObjective:
    """Picklable batched objective ``X (P, 3 F) -> OBF (P,)`` for the cuckoo search.

    Row layout: :func:`~.gains.parameter_names` of the controller (fuzzy, F = 6:
    ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``; pid, F = 4: ``kp1, ki1, kd1, tf1, ...``;
    computed_torque, F = 3: ``kp1, ki1, kd1, ...``). For IOSTFPID ``mu``/``lam`` are ignored
    (forced to 1). Diverged candidates cost ``inf``.
    """

    #: A :class:`ControllerType` for the fuzzy controllers, else the baseline's name.
    controller_type: ControllerType | str
    case: StudyCase
    config: SimulationConfig
    n_threads: int = 1
    #: The optimizers may pass ``stop_above`` (early stopping, :func:`simulate_batch`).
    supports_stop_above = True

    def __call__(self, X: ArrayLike, stop_above: ArrayLike | None = None) -> NDArray[np.float64]:
        """OBF of every row of ``X`` (a 1-D ``X`` of ``3 F`` values is one candidate).

        With ``stop_above`` (one bound per row) a row whose episode exceeds its bound costs
        its running OBF at the stop: above the bound, below its full OBF.
        """
        f = len(gain_fields(self.controller_type))
        a = np.array(X, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 3 * f:
            raise ValueError(f'X must have shape (P, {3 * f}), got {np.shape(X)}')
        G = a.reshape(a.shape[0], 3, f)
        if self.controller_type is ControllerType.IOSTFPID:
            G[:, :, 4:6] = 1.0
        res = simulate_batch(
            self.controller_type, G, self.case, self.config, n_threads=self.n_threads,
            stop_above=stop_above,
        )
        return res.obf


def make_objective(
    controller_type: ControllerType | str,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    n_threads: int = 1,
) -> BatchObjective:
    """Build the tuner's objective for ``controller_type`` on ``case`` (a BatchObjective).

    ``controller_type``: a registered controller (:mod:`fost_controller.registry`).
    """
    name = controller_name(controller_type)
    fuzzy = registry.get(name).family == 'fuzzy'
    ctype: ControllerType | str = ControllerType(name) if fuzzy else name
    cfg = resolve_config(case, config, ctype)
    return BatchObjective(ctype, case, cfg, check_n_threads(n_threads))
