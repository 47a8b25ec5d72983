"""Live tuning: a running controller's gains tuned episode by episode on the arm.

``scripts/tune_live`` (:mod:`fost_study.tune_live`) drives it. Modules, one concern each:

* :mod:`.config`: the validated settings (episode timing, safety limits, search);
* :mod:`.plan`: the tuning trajectory (the paper's reference as knots) and the return move;
* :mod:`.safety`: the per-sample limit check that aborts an episode;
* :mod:`.scoring`: the paper's OBF of an episode (``compute_metrics``);
* :mod:`.search`: local CMA-ES (pycma) and Bayesian optimization (optuna TPE) in step units,
  clipped into the box;
* :mod:`.record`: the JSON record, written atomically after every episode, resumable;
* :mod:`.runner`: the episode loop, the safe policy, the return to the start, resuming;
* :mod:`.backend`: the :class:`~.backend.Arm` protocol; :mod:`.ros_arm` (a running
  controller node through its parameter services and topics) and :mod:`.direct_arm` (the
  driver's and the controller's cores in one loop, for the measurement);
* :mod:`.mismatch` and :mod:`.measure`: the sim-to-real measurement.
"""
