"""Score an episode with the paper's OBF: :func:`fost_controller.core.metrics.compute_metrics`.

``OBF = w1 sum_i IAE_i + w2 sum_i IACCO_i`` with ``IAE_i = h sum_k |r_ik - theta_ik|`` on the
arm's joint positions and ``IACCO_i = h sum_k |u_ik - u_i(k-1)|`` on the commands that answered
the states, ``u_{-1}`` the command before the episode's first sample (the offline tuner's
``u_{-1} = 0`` would charge the live episode, which starts from a held pose with the gravity
torque applied, a jump that never happened). Exactly that code, on these arrays.
"""

from __future__ import annotations

import numpy as np
from fost_controller.core.metrics import Metrics, compute_metrics
from numpy.typing import NDArray

__all__ = ['score']


def score(r: NDArray[np.float64], theta: NDArray[np.float64], u: NDArray[np.float64],
          h: float, u_before: NDArray[np.float64]) -> Metrics:
    """Metrics of one episode: ``r``, ``theta`` (n, 3) rad, ``u`` (n, 3) N·m, ``h`` s."""
    return compute_metrics(np.asarray(r), np.asarray(theta), np.asarray(u), h,
                           u_initial=np.asarray(u_before))
