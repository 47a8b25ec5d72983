"""The simulator's Python loop for specs without a batch kernel, against the built-in kernels.

A spec with ``kernel = None`` runs :mod:`fost_study.simulation.python_loop`: the law of
``spec.make_law`` (the node's) in a plain loop. Copies of the built-in ``pid`` and
``computed_torque`` specs without their kernel must give what the fused numba kernels give
(the second implementation): PID bit for bit (the same operations), computed torque to 1e-12
(its model products are summed in another order); a diverging candidate is flagged in the batch
at the step the kernel reports. Every study's disturbances (output pulse, noise, input
disturbance, loop delay) pass through the loop as through the kernel.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from arm_sim.dynamics import PlantDivergedError
from fost_controller import registry
from fost_study.simulation.config import SimulationConfig, resolve_config
from fost_study.simulation.python_loop import python_batch, python_episode
from fost_study.simulator import EpisodeResult, StudyCase, simulate, simulate_batch

PID_GAINS = np.array([[200.0, 400.0, 10.0, 0.002], [150.0, 250.0, 5.0, 0.002],
                      [50.0, 100.0, 1.5, 0.002]])
CT_GAINS = np.array([[1200.0, 8000.0, 60.0]] * 3)
GAINS = {'pid': PID_GAINS, 'computed_torque': CT_GAINS}
CASES = [StudyCase('tracking', duration=0.5), StudyCase('noise', 0.005, seed=3, duration=0.5),
         StudyCase('input_disturbance', -3.0, duration=0.5),
         StudyCase('output_disturbance', 0.2, duration=0.5),
         StudyCase('loop_delay', 2.0, duration=0.5), StudyCase('mass', 0.125, duration=0.5)]


def _no_kernel(name: str) -> registry.ControllerSpec:
    """Return the built-in spec ``name`` without its batch kernel."""
    return dataclasses.replace(registry.get(name), kernel=None)


@pytest.mark.parametrize('case', CASES, ids=lambda c: c.case_id)
@pytest.mark.parametrize('name', sorted(GAINS))
def test_python_loop_equals_kernel(name: str, case: StudyCase) -> None:
    """The Python loop over the node's law equals the fused kernel on every log."""
    cfg = resolve_config(case, None, name)
    a = python_episode(_no_kernel(name), GAINS[name], case, cfg)
    b = simulate(GAINS[name], case, controller_type=name)
    for sig in EpisodeResult.SIGNALS:
        x, y = getattr(a, sig), getattr(b, sig)
        if name == 'pid':
            assert np.array_equal(x, y, equal_nan=True), sig
        else:
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12, err_msg=sig)
    assert float(a.metrics.obf) == pytest.approx(float(b.metrics.obf), rel=1e-12)


def test_python_batch_equals_kernel_batch_and_flags_divergence() -> None:
    """python_batch: per candidate the kernel batch's metrics; a diverging one at its step."""
    case = StudyCase('tracking', duration=0.5)
    cfg = SimulationConfig(effort_limit=1e6, max_velocity=50.0)
    wild = np.array([[1e6, 0.0, 1e6, 0.0]] * 3)
    G = np.stack([PID_GAINS, 0.5 * PID_GAINS, wild])
    ours = python_batch(_no_kernel('pid'), G, case, resolve_config(case, cfg, 'pid'))
    want = simulate_batch('pid', G, case, cfg)
    assert ours.diverged.tolist() == want.diverged.tolist() == [False, False, True]
    assert ours.steps.tolist() == want.steps.tolist()
    np.testing.assert_allclose(ours.obf[:2], want.obf[:2], rtol=1e-12)
    np.testing.assert_allclose(ours.iae[:2], want.iae[:2], rtol=1e-12)
    assert ours.obf[2] == np.inf


def test_python_episode_raises_on_divergence() -> None:
    """A single diverging episode raises PlantDivergedError, as the kernel path does."""
    case = StudyCase('tracking', duration=0.5)
    cfg = resolve_config(case, SimulationConfig(effort_limit=1e6, max_velocity=50.0), 'pid')
    with pytest.raises(PlantDivergedError, match='plant diverged|diverged'):
        python_episode(_no_kernel('pid'), np.array([[1e6, 0.0, 1e6, 0.0]] * 3), case, cfg)
