"""Cuckoo-search tuning of one controller's gains (``scripts/tune``, ``fost_study.tune``).

The search minimises the tracking OBF (eqs. 46-47, ``OBF = 0.999 IAE + 0.001 IACCO``) of
``fost_study.simulator.make_objective(controller, case)`` with
``fost_study.cuckoo_search.CuckooSearch`` (Yang & Deb 2009; defaults: the paper's Table 4,
25 nests, pa 0.25, beta 1.5, 100 iterations, tol 1e-9; two population evaluations per
iteration, ``25 * (1 + 2 * 100) = 5025`` episodes). Populations are split over ``--workers``
(default ``os.cpu_count()``) through a ``concurrent.futures.ThreadPoolExecutor``: the fused
episode kernel is ``@njit(nogil=True)``, so threads run the episodes in parallel
(``--executor process`` uses a ``ProcessPoolExecutor`` instead). The result does not depend on
the executor or the worker count (the cost of a candidate does not depend on its batch).

Optimizers, seeds and convergence
---------------------------------
``--optimizer cuckoo`` (default) is the paper's protocol above, unchanged. ``--optimizer de``
is scipy's differential evolution (:mod:`fost_study.differential_evolution`; ``--popsize``,
``--generations``, ``--mutation``, ``--recombination``, ``--de-tol``, ``--strategy``), one
generation per batched population evaluation. ``--seeds 0,1,2`` runs one search per seed and
writes the best seed's gains; the record's ``convergence`` block holds each seed's best value,
their spread ``max/min - 1`` and ``converged`` (>= 3 seeds within 5 %,
:mod:`.converged`), ``runs`` each seed's summary. Population blocks run through
:func:`fost_study.executors.open_executor` (``--executor serial|thread|process|dask``,
``--workers``, ``--scheduler ADDRESS``); the result does not depend on it. ``--reading
FILE.yaml`` / ``--set KEY=VALUE`` select the reading of the paper
(:func:`fost_study.readings.simulation_config`; a reading the simulator cannot compute is
refused), recorded as ``reading``. :func:`.converged.tune_converged` is the same as a function
(the reproduction campaign's entry).

Search space
------------
Decision variables are the 18 per-joint gains ``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``
(:func:`~fost_study.simulator.parameter_names`). The four gains ``kp, kd, kupd, kupi``
are searched as ``log10(gain)`` (``--gain-scale log10``, the default): they act as scale
factors and their useful values span decades, so a uniform initial population and the Lévy
steps cover every decade alike. ``mu`` and ``lam`` are searched linearly. The bounds are always
given and reported in natural units; the checkpoint holds the search-space (log10) box.
IOSTFPID has ``mu = lam = 1`` fixed (its controller forces them), so its search has 12
dimensions; FOSTFPID and FOFPID have 18.

Default bounds (the same for every joint), from the physics of the loop
(``E = sat(kp e)``, ``DE = sat(kd D^mu e)``, ``u = alpha (kupd U + kupi I^lam U)``, U in [-1, 1],
applied torque clipped to 200 N·m, joint-1 gravity torque <= m g (3 l1 + 2 l2 + l3)
= 3.3 N·m, paper IAE ~1e-3 rad·s per link, i.e. a mean |e| ~1e-4 rad over 10 s):

* ``kp`` in [10, 1e5] 1/rad: E saturates for |e| > 1/kp; 1/kp from 0.1 rad (a soft loop) down
  to 1e-5 rad, a decade below the paper's mean error (a nearly relay-like loop).
* ``kd`` in [1e-3, 1e3] s^mu/rad: for error content at angular frequencies 1/(L h) = 10 rad/s
  to 1/h = 1000 rad/s, ``D^mu e ~ omega^mu e``, so DE is graded on the same scale as E for
  kd ~ kp / omega^mu; six decades around that, with kd << kp allowed (derivative term off).
* ``kupd`` in [0.1, 200] N·m: ``kupd`` is the largest torque of the proportional path
  (|U| <= 1); more than the 200 N·m limit only steepens the slope, which kp already does.
  0.1 N·m lets the integral path carry the load alone.
* ``kupi`` in [1, 2000] N·m/s^lam: the short-memory integral of a constant U is
  ``U (L h)^lam / Gamma(1 + lam)``, 0.1 U to U, so ``kupi`` up to 2000 can reach the 200 N·m
  limit even with lam = 1. The lower end, 1, leaves the integral path nearly off (the
  proportional path alone can carry joint 1's <= 3.3 N·m gravity torque).

Layer II's ``alpha`` (0.151 at E = DE = 0, range 0.076-0.924) scales the output of FOSTFPID
and IOSTFPID, so near zero error they command ~1/6 of ``kupd U + kupi I``. Widening kupd and
kupi tenfold for FOSTFPID was tried and did worse at the paper's budget (``docs/results.md``).
* ``mu``, ``lam`` in [0.01, 0.99] (fractional controllers only): the open interval (0, 1) of
  the paper, kept clear of 0 (no derivative / no integral) and 1 (the integer-order
  IOSTFPID).

``--bounds FILE.yaml`` (a mapping ``name: [lo, hi]``, optionally under a top-level ``bounds``
key) and repeated ``--bound name=lo:hi`` override them, the file first. A name is a field for
all joints (``kp``, ``lam`` or ``lambda``) or one joint's parameter (``kp1``, ``lambda3``).

Objective
---------
``--objective paper`` (default) is the paper's OBF above, unchanged. ``--objective
deployable`` minimises ``OBF + W * mean_i max(0, tv_ratio_i - 1)``
(:class:`~.objective.ChatterObjective`, ``W = --chatter-weight``, default 1e-3: the shipped
paper-tuned gains have penalties of 6 (FOFPID) to 210 (FOSTFPID) at OBF ~0.02, so a mean
excess ratio of 10 costs half the tracking OBF); the record always carries the paper OBF of
the tuned gains beside it (``chatter.paper_obf``, ``chatter.deployable_obf``).

Outputs
-------
* ``--out FILE.yaml``: a ``controller_node`` parameters file
  (``fost_controller: ros__parameters: controller_type, h, memory, effort_limit,
  joint1: {kp, kd, kupd, kupi, mu, lambda}, ...``; doubles always with a decimal point).
* ``--record FILE.json`` (default: ``FILE.json`` beside the YAML): bounds (natural units and
  scale), search space, seed, settings, case, convergence history (best OBF after each
  iteration), the best gains with their per-link IAE / IACCO / OBF re-simulated with
  ``simulate(engine='kernel')``, wall time, evaluations, evaluations/s, executor and workers,
  machine (cpu count, load), project revision (``git describe``) and the command line; and
  two figures of the best gains: ``chatter`` (per-link torque total variation
  ``tv_i = IACCO_i / h`` in N·m, its ratio ``tv_ratio_i`` to the total variation of the
  reference's inverse-dynamics torque on the nominal arm, ``penalty = mean_i max(0,
  tv_ratio_i - 1)``, the paper OBF and the deployable objective of the same gains) and
  ``sensitivity`` (max relative OBF change when every gain is perturbed by a relative 1e-12,
  over ``--sensitivity-patterns`` seeded sign patterns, default 4; ~1e-12..1e-10 for a loop
  that depends smoothly on its gains, ~1e-3 for a chaotic one, whose OBF is then not a
  reproducible property of the gains; details in ``sensitivity_detail``).
* ``--checkpoint FILE.npz`` is rewritten after every iteration (``FILE.npz.tune.json`` beside it
  records the controller and case); ``--resume`` continues it bit-identically.
  ``--stop-after K`` stops after iteration K, leaving the checkpoint (exit status 3).
* ``--apply NODE`` pushes the tuned gains to a running controller node with
  ``AsyncParameterClient.set_parameters_atomically`` and reports, per parameter, whether it
  was set (value read back) or why not.

Exit status: 0 done, 1 ``--apply`` failed, 2 bad arguments or input files, 3 stopped by
``--stop-after``, 130 interrupted (Ctrl-C; resumable when checkpointing).

Modules
-------
* :mod:`.space`: default bounds, ``--bound``/``--bounds`` overrides, the CSA box;
* :mod:`.objective`: the batched objectives on the CSA box (paper, deployable);
* :mod:`.sensitivity`: the 1e-12 gain-perturbation figure;
* :mod:`.converged`: several seeds, the convergence verdict, :func:`~.converged.tune_converged`;
* :mod:`.progress`: the progress bar (the search's callback);
* :mod:`.records`: the params YAML (through :mod:`fost_controller.params_file`), the JSON
  record, the re-simulation of the best gains;
* :mod:`.apply`: ``--apply`` (rclpy parameter client);
* :mod:`.cli`: the command line; ``fost_study.tune:main`` is its console-script entry point.
"""

from __future__ import annotations
