"""The reproduction campaign (``scripts/reproduce``): every reading, tuned, five studies, vs paper.

For each reading of the paper (:mod:`fost_study.readings`; one-at-a-time ablations from the
as-printed reading, plus the best combination) the campaign tunes every controller on the
tracking case to convergence (differential evolution, >= 3 seeds within 5 %,
:mod:`fost_study.tuning.converged`), runs the five studies with those gains (tuned once, never
re-tuned, as the paper) and compares per-link IAE and OBF with the paper's tables
(:mod:`fost_study.analysis.paper`). The controllers are the paper's three fuzzy ones plus the
baselines (``pid``, ``computed_torque``) that the simulator's ``make_objective`` and the tuner's
search space accept (probed at start; the paper has no numbers for them, so they enter the
CSV but not the comparison figures). Outputs: ``DIR/reproduction.csv``, ``DIR/summary.md``,
the comparison figures, ``DIR/campaign.json`` and one JSON per finished unit under
``DIR/units/`` (a killed campaign continues where it stopped).

Modules
-------
* :mod:`.plan`: readings, settings, case selection, baselines probe, unit hashes;
* :mod:`.units`: the picklable unit functions and the unit store;
* :mod:`.campaign`: the run order, the executor, the progress line and ETA, the estimate;
* :mod:`.compare`: the cells, the log ratios and the controllers' order;
* :mod:`.report`: the CSV, figures and summary;
* :mod:`.cli`: the command line (``fost_study.reproduce:main``).
"""

from __future__ import annotations
