"""Sensitivity of the OBF to a 1e-12 relative change of every gain (is the loop chaotic?).

For the gains ``x`` (18-vector) and ``K`` seeded random sign patterns ``s_j in {-1, +1}^18``,
the perturbed gains ``x_j = x (1 + rel s_j)`` are re-simulated with the tuner's batched
objective (``simulate_batch``, the paper's OBF) together with ``x``; the figure is

    sensitivity = max_j |OBF(x_j) - OBF(x)| / OBF(x).

A loop that depends smoothly on its gains moves the OBF by about ``rel`` times its
condition, ~1e-12..1e-10 for ``rel = 1e-12``; a chaotic loop (sliding/chattering on the
saturations, where rounding differences grow) moves it by ~1e-3, i.e. its OBF is not a
reproducible property of the gains at that precision.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ['SENSITIVITY_PATTERNS', 'SENSITIVITY_REL', 'obf_sensitivity']

#: Relative perturbation of every gain.
SENSITIVITY_REL = 1e-12
#: Number of random sign patterns (seed 0).
SENSITIVITY_PATTERNS = 4


def obf_sensitivity(controller: str, x18: Sequence[float], case: Any, config: Any, *,
                    rel: float = SENSITIVITY_REL, patterns: int = SENSITIVITY_PATTERNS,
                    seed: int = 0) -> dict[str, Any]:
    """Return the relative OBF change of ``x18`` under ``patterns`` perturbations by ``rel``.

    Parameters
    ----------
    controller : str
        Controller type of the gains.
    x18 : sequence of 18 floats
        Gains ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...`` (natural units).
    case, config
        :class:`~fost_study.simulator.StudyCase` and ``SimulationConfig`` of the tuning.
    rel : float
        Relative perturbation, finite > 0 (default 1e-12).
    patterns : int
        Number of sign patterns, >= 1 (default 4).
    seed : int
        Seed of ``numpy.random.default_rng`` drawing the patterns (default 0).

    Returns
    -------
    dict
        ``sensitivity`` (max relative change; ``None`` if the unperturbed run or any
        perturbed run diverged), ``changes`` (per pattern; ``None`` where the perturbed run
        diverged), ``perturbed_diverged`` (count), ``rel``,
        ``patterns``, ``seed``, ``obf`` (unperturbed) and ``method``.

    """
    from fost_controller.core.controllers import GAIN_MAX

    from fost_study.simulator import make_objective

    if not (math.isfinite(rel) and rel > 0.0):
        raise ValueError(f'rel = {rel!r} must be finite > 0')
    if isinstance(patterns, bool) or not isinstance(patterns, int) or patterns < 1:
        raise ValueError(f'patterns = {patterns!r} must be an integer >= 1')
    x = np.asarray(x18, dtype=np.float64)
    if x.shape != (18,):
        raise ValueError(f'x18 must have 18 values, got shape {x.shape}')
    signs = np.random.default_rng(seed).choice([-1.0, 1.0], size=(patterns, 18))
    X = np.vstack([x, x * (1.0 + rel * signs)])
    orders = np.tile([False] * 4 + [True] * 2, 3)
    X = np.clip(X, 0.0, np.where(orders, 1.0, GAIN_MAX))  # stay in the valid gain ranges
    obf = make_objective(controller, case, config)(X)
    base = float(obf[0])
    changes = [abs(float(v) - base) / base if math.isfinite(v) else None for v in obf[1:]]
    ok = math.isfinite(base) and base > 0.0
    diverged = sum(c is None for c in changes)
    return {
        'sensitivity': max(changes) if ok and not diverged else None,  # type: ignore[type-var]
        'changes': changes if ok else None,
        'perturbed_diverged': diverged,
        'obf': base if math.isfinite(base) else None,
        'rel': rel,
        'patterns': patterns,
        'seed': seed,
        'method': 'max_j |OBF(x (1 + rel s_j)) - OBF(x)| / OBF(x), s_j random signs per gain '
                  '(numpy default_rng(seed)), simulate_batch',
    }
