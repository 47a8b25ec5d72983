"""The offline closed-loop simulator, one concern per module (public facade: ``simulator``).

* :mod:`.cases`: the paper's studies and :class:`~.cases.StudyCase`;
* :mod:`.config`: :class:`~.config.SimulationConfig` and the run checks;
* :mod:`.gains`: gain sets and the tuner's flat vectors;
* :mod:`.signals`: the per-case precomputed exogenous signals;
* :mod:`.results`: :class:`~.results.EpisodeResult`, :class:`~.results.BatchResult`;
* :mod:`.kernels`: the fused numba episode loops;
* :mod:`.episode`: :func:`~.episode.simulate`; :mod:`.batch`: :func:`~.batch.simulate_batch`;
* :mod:`.objective`: the tuner's objective :func:`~.objective.make_objective`.

Import the public API from :mod:`fost_study.simulator`.
"""
