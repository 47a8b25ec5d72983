"""Offline tuning of one controller's gains (``scripts/tune``, ``fost_study.tune``).

Minimises the tracking OBF (eqs. 46-47, ``OBF = 0.999 IAE + 0.001 IACCO``) or a variant
(``--objective deployable | delay``) over each controller's search box, with IPOP-CMA-ES
(default), the paper's cuckoo search or differential evolution, on the batched simulator; writes
a ``controller_node`` params YAML and a JSON record. The options, the search boxes and their
reasons, the outputs and the exit statuses: ``docs/tuning.md`` (and ``scripts/tune --help``).

Modules: :mod:`.space` (bounds, the search box), :mod:`.objective`, :mod:`.sensitivity`,
:mod:`.converged` (seeds and the convergence verdict), :mod:`.progress`, :mod:`.records` (YAML,
JSON record, re-simulation), :mod:`.apply` (``--apply``), :mod:`.arguments` (the parser),
:mod:`.cli` (the run), :mod:`.baselines`; the tuning protocol: :mod:`.protocol` and its kin.
"""

from __future__ import annotations
