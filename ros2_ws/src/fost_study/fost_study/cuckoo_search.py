"""Cuckoo search (Yang & Deb 2009) for gain tuning: batched, parallelisable and resumable.

The optimiser minimises a *batched* objective ``f(X) -> costs`` over a box. It follows Yang's
reference implementation (``cuckoo_search.m``, Yang & Deb, "Cuckoo search via Lévy flights",
NaBIC 2009, pp. 210-214) step for step, vectorised over the nests:

1. Initial nests uniform in the box, ``x_i = lb + (ub - lb) * U(0, 1)``, evaluated once.
2. Each iteration (two population evaluations):

   a. Lévy flights around every nest (Mantegna's algorithm for the Lévy step ``L``)::

          L_ij  = u_ij / |v_ij|^(1/beta),   u_ij ~ N(0, sigma^2),  v_ij ~ N(0, 1)
          x'_ij = clip(x_ij + alpha0 * L_ij * (x_ij - x_best,j) * r_ij),  r_ij ~ N(0, 1)

      evaluated, and each nest replaced greedily where ``f(x'_i) <= f(x_i)``.
   b. Discovery of alien eggs (biased random walk)::

          K_ij   = 1[U_ij > pa],  U_ij ~ U(0, 1)
          x''_i  = clip(x_i + eps * (x_perm1(i) - x_perm2(i)) * K_i),  eps ~ U(0, 1) (one scalar)

      evaluated, with the same greedy replacement.
   c. The best nest so far is updated when the population's best cost is strictly lower.

3. Stop after ``max_iter`` iterations, or early when the best cost is ``<= tol`` (Yang's
   ``while fmin > Tol`` loop, checked before every iteration).

``clip`` is Yang's ``simplebounds``: components are clamped to ``[lb, ub]``.

Notes on fidelity to the reference code
---------------------------------------
* ``K = rand > pa`` (reference code) *moves* each component with probability ``1 - pa``; the
  paper's prose says "a fraction pa of the worse nests is abandoned". The reference code is what
  Yang published and what the tuning literature runs, so it is used here unchanged.
* ``eps`` in the discovery step is one scalar per iteration (MATLAB's bare ``rand``), not a
  matrix, exactly as in the reference.
* Replacement uses ``<=`` as in the reference (ties move the nest).
* Non-finite costs (NaN, +-inf) are mapped to ``+inf``, so they never become the best while any
  finite cost exists.
* ``n_evaluations`` counts the initial population as well (the reference's ``N_iter`` does not).

Parallelism
-----------
With an ``executor`` (anything with ``submit(fn, *args) -> future`` whose futures have
``result()``: ``concurrent.futures`` pools, Dask and Ray executors), each population is split into
``chunks`` contiguous blocks, ``executor.submit(objective, block)`` is called for each, and the
results are concatenated in submission order. All random numbers are drawn in the calling
process in a fixed order, so the run is bit-identical with or without an executor, provided the
objective's cost for a row does not depend on the other rows of its batch. For process pools
the objective must be picklable: a module-level function, a ``functools.partial`` of one, or an
instance of a module-level class (no lambdas or closures).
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
