"""The tuner's objective: a picklable batched ``X (P, 18) -> OBF (P,)`` over one case."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from fost_controller.core.controllers import ControllerType
from numpy.typing import ArrayLike, NDArray

from .batch import check_n_threads, simulate_batch
from .cases import StudyCase
from .config import SimulationConfig, resolve_config

__all__ = ['BatchObjective', 'make_objective']


@dataclass(frozen=True)
class BatchObjective:
    """Picklable batched objective ``X (P, 18) -> OBF (P,)`` for the cuckoo search.

    Row layout: :func:`parameter_names` (``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``).
    For IOSTFPID ``mu``/``lam`` are ignored (forced to 1). Diverged candidates cost ``inf``.
    """

    controller_type: ControllerType
    case: StudyCase
    config: SimulationConfig
    n_threads: int = 1

    def __call__(self, X: ArrayLike) -> NDArray[np.float64]:
        """OBF of every row of ``X`` (a 1-D ``X`` of 18 values is one candidate)."""
        a = np.array(X, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != 18:
            raise ValueError(f'X must have shape (P, 18), got {np.shape(X)}')
        G = a.reshape(a.shape[0], 3, 6)
        if self.controller_type is ControllerType.IOSTFPID:
            G[:, :, 4:6] = 1.0
        res = simulate_batch(
            self.controller_type, G, self.case, self.config, n_threads=self.n_threads
        )
        return res.obf


def make_objective(
    controller_type: ControllerType | str,
    case: StudyCase,
    config: SimulationConfig | None = None,
    *,
    n_threads: int = 1,
) -> BatchObjective:
    """Build the tuner's objective for ``controller_type`` on ``case`` (a BatchObjective)."""
    ctype = ControllerType(controller_type)
    cfg = resolve_config(case, config, ctype)
    return BatchObjective(ctype, case, cfg, check_n_threads(n_threads))
