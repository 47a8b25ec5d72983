"""Tests of the simulator's reading options: IAE signal, sensor-noise hold and law, full memory.

Oracles: the IAE recomputed from the logged signals and an independently built output
disturbance; the sensor noise rebuilt from ``default_rng(seed)`` draws held by hand; explicit
``ControllerConfig(memory=N)`` runs for the full memory; ``simulate`` per candidate for the batch.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from arm_sim.signals import OutputDisturbance
from fost_controller.core.controllers import ControllerConfig, JointGains
from fost_study.simulator import (
    DEFAULT_GAINS,
    SimulationConfig,
    StudyCase,
    make_objective,
    simulate,
    simulate_batch,
)

H = 1e-3
PID_GAINS = np.array([[200.0, 400.0, 10.0, 0.002], [150.0, 250.0, 5.0, 0.002],
                      [50.0, 100.0, 1.5, 0.002]])


def _garray(gains) -> np.ndarray:
    return np.array([[g.as_tuple() for g in gains]], dtype=np.float64)


def test_plant_output_iae_from_logs() -> None:
    """plant_output: IAE = h sum |r - (theta + od)|, od of eq. 49 built here; 'true' on theta."""
    case = StudyCase('output_disturbance', 0.3, duration=3.0)
    n = case.n_steps
    od = OutputDisturbance(0.3, h=H).trajectory(n)[:, None]
    for engine in ('kernel', 'classes'):
        res = simulate(DEFAULT_GAINS, case, SimulationConfig(output_metric='plant_output'),
                       engine=engine)
        iae = H * np.sum(np.abs(res.r - (res.theta + od)), axis=0)
        np.testing.assert_allclose(res.metrics.iae, iae, rtol=1e-13)
        np.testing.assert_allclose(res.y - res.theta, np.repeat(od, 3, axis=1), atol=1e-15)
        true = simulate(DEFAULT_GAINS, case, engine=engine)
        np.testing.assert_array_equal(true.theta, res.theta)  # the metric changes nothing else
        np.testing.assert_allclose(true.metrics.iae, H * np.sum(np.abs(res.r - res.theta), axis=0),
                                   rtol=1e-13)
        assert np.all(np.abs(true.metrics.iae - res.metrics.iae) > 1e-3)
        np.testing.assert_array_equal(true.metrics.iacco, res.metrics.iacco)


def test_plant_output_reaches_batch_and_baselines() -> None:
    """The batch, the objective and the baselines take the plant_output IAE too."""
    case = StudyCase('output_disturbance', 0.5, duration=2.0)
    cfg = SimulationConfig(output_metric='plant_output')
    single = simulate(DEFAULT_GAINS, case, cfg, record=False).metrics
    batch = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case, cfg)
    np.testing.assert_allclose(batch.iae[0], single.iae, rtol=1e-13)
    obj = make_objective('fostfpid', case, cfg)
    assert obj(_garray(DEFAULT_GAINS).reshape(1, 18))[0] == batch.obf[0]
    od = OutputDisturbance(0.5, h=H).trajectory(case.n_steps)[:, None]
    for engine in ('kernel', 'classes'):
        res = simulate(PID_GAINS, case, cfg, engine=engine, controller_type='pid')
        iae = H * np.sum(np.abs(res.r - (res.theta + od)), axis=0)
        np.testing.assert_allclose(res.metrics.iae, iae, rtol=1e-13)
    pb = simulate_batch('pid', PID_GAINS[None], case, cfg)
    np.testing.assert_allclose(pb.iae[0], iae, rtol=1e-13)


def test_plant_output_leaves_noise_out() -> None:
    """Sensor noise is not part of the plant output: in the noise study both metrics agree."""
    case = StudyCase('noise', 0.01, seed=2, duration=1.0)
    a = simulate(DEFAULT_GAINS, case, SimulationConfig(output_metric='plant_output'))
    b = simulate(DEFAULT_GAINS, case)
    np.testing.assert_array_equal(a.metrics.iae, b.metrics.iae)
    assert np.max(np.abs(a.y - a.theta)) > 1e-3


@pytest.mark.parametrize(('hold', 'law', 'lo'), [(0.01, 'uniform_pm1', -1.0),
                                                  (0.1, 'uniform_01', 0.0),
                                                  (None, 'uniform_01', 0.0)])
def test_noise_hold_and_law_reach_the_episode(hold, law, lo) -> None:
    """The logged noise y - theta is r per rand, rand from default_rng(seed) held hold/h steps."""
    case = StudyCase('noise', 0.008, seed=9, duration=1.0)
    cfg = SimulationConfig(noise_hold=hold, noise_law=law)
    n_hold = 1 if hold is None else round(hold / H)
    rng = np.random.default_rng(9)
    rand = np.empty((case.n_steps, 3))
    for k in range(case.n_steps):
        if k % n_hold == 0:
            cur = rng.uniform(lo, 1.0, 3)
        rand[k] = cur
    for engine in ('kernel', 'classes'):
        res = simulate(DEFAULT_GAINS, case, cfg, engine=engine)
        np.testing.assert_allclose(res.y - res.theta, res.r * 0.008 * rand, rtol=0, atol=1e-15)
    batch = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case, cfg)
    np.testing.assert_allclose(batch.obf[0], res.obf, rtol=1e-13)


def test_full_memory_equals_explicit_memory() -> None:
    """full_memory runs with L = N steps: bitwise the run with ControllerConfig(memory=N)."""
    case = StudyCase('tracking', duration=0.7)
    for scheme in ('direct', 'blocked'):
        ctrl = ControllerConfig(gl_scheme=scheme)
        full = SimulationConfig(controller=ctrl, full_memory=True)
        expl = SimulationConfig(controller=dataclasses.replace(ctrl, memory=700))
        a = simulate(DEFAULT_GAINS, case, full)
        b = simulate(DEFAULT_GAINS, case, expl)
        assert a.config.controller.memory == 700
        np.testing.assert_array_equal(a.theta, b.theta)
        ba = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case, full)
        bb = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case, expl)
        np.testing.assert_array_equal(ba.obf, bb.obf)
        np.testing.assert_allclose(ba.obf[0], a.obf, rtol=1e-13)


def test_full_memory_blocked_ten_thousand_samples() -> None:
    """L = 10,000 (10 s, full memory): blocked batch == kernel episode, close to direct."""
    case = StudyCase('tracking')
    cfg = SimulationConfig(controller=ControllerConfig(gl_scheme='blocked'), full_memory=True)
    res = simulate(DEFAULT_GAINS, case, cfg, record=False)
    assert res.config.controller.memory == 10_000
    batch = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case, cfg)
    assert batch.obf[0] == res.obf
    direct = simulate_batch('fostfpid', _garray(DEFAULT_GAINS), case,
                            SimulationConfig(full_memory=True))
    # Same L products in another grouping: the closed loop amplifies the rounding, so the OBF
    # agrees to ~1e-4 (relative), not to 1e-13.
    np.testing.assert_allclose(batch.obf, direct.obf, rtol=1e-3)


@pytest.mark.parametrize(('kwargs', 'name'), [
    ({'output_metric': 'measured'}, 'output_metric'),
    ({'noise_law': 'normal'}, 'noise_law'),
    ({'noise_hold': 0.0025}, 'noise_hold'),
    ({'noise_hold': -0.1}, 'noise_hold'),
    ({'full_memory': 1}, 'full_memory'),
])
def test_option_validation(kwargs: dict, name: str) -> None:
    """Invalid option values raise ValueError naming the field."""
    with pytest.raises(ValueError, match=name):
        SimulationConfig(**kwargs)


def test_option_defaults_are_the_documented_ones() -> None:
    """Defaults: IAE on theta, a U[-1, 1] draw every step, controller.memory, alpha inside."""
    cfg = SimulationConfig()
    assert (cfg.output_metric, cfg.noise_hold, cfg.noise_law, cfg.full_memory) == (
        'true', None, 'uniform_pm1', False)
    assert (cfg.controller.alpha_integral, cfg.controller.gl_scheme) == ('inside', 'direct')
    case = StudyCase('noise', 0.01, seed=1, duration=0.5)
    explicit = SimulationConfig(noise_hold=H, noise_law='uniform_pm1')
    np.testing.assert_array_equal(simulate(DEFAULT_GAINS, case).theta,
                                  simulate(DEFAULT_GAINS, case, explicit).theta)
    assert isinstance(DEFAULT_GAINS[0], JointGains)
