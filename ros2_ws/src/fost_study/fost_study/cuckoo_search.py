"""Cuckoo search (Yang & Deb 2009) for gain tuning: batched, parallelisable and resumable.

The optimiser minimises a *batched* objective ``f(X) -> costs`` over a box, following Yang's
reference implementation (``cuckoo_search.m``, NaBIC 2009, pp. 210-214) step for step,
vectorised over the nests: initial nests ``x_i = lb + (ub - lb) * U(0, 1)``; then per
iteration (two population evaluations, each with greedy replacement where ``f(x'_i) <=
f(x_i)``):

* Lévy flights (Mantegna's algorithm, :func:`levy_steps`, :func:`mantegna_sigma`)::

      L_ij  = u_ij / |v_ij|^(1/beta),   u_ij ~ N(0, sigma^2),  v_ij ~ N(0, 1)
      x'_ij = clip(x_ij + alpha0 * L_ij * (x_ij - x_best,j) * r_ij),  r_ij ~ N(0, 1)

* discovery of alien eggs: ``x''_i = clip(x_i + eps * (x_perm1(i) - x_perm2(i)) * K_i)``,
  ``K_ij = 1[U_ij > pa]``, ``eps ~ U(0, 1)`` one scalar;

until ``max_iter`` iterations or a best cost ``<= tol``; ``clip`` clamps to ``[lb, ub]``.
Entry points: :class:`CuckooSearch`, :class:`CuckooSettings`, :class:`Bounds`,
:class:`CuckooResult`. Fidelity to the reference code and parallelism (``executor``,
``chunks``): ``docs/tuning.md``, "The cuckoo search".
"""

from __future__ import annotations

from fost_study.cuckoo.checkpoint import CheckpointMismatchError
from fost_study.cuckoo.config import Bounds, CuckooResult, CuckooSettings
from fost_study.cuckoo.levy import levy_steps, mantegna_sigma
from fost_study.cuckoo.search import CuckooSearch, SupportsSubmit

__all__ = [
    'Bounds',
    'CheckpointMismatchError',
    'CuckooResult',
    'CuckooSearch',
    'CuckooSettings',
    'SupportsSubmit',
    'levy_steps',
    'mantegna_sigma',
]
