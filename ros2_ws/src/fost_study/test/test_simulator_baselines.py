"""Tests of the baselines (``pid``, ``computed_torque``) in the offline simulator.

Oracles: the step-by-step loop over the baseline classes (``engine='classes'``) for the fused
kernel (PID bit-identical; computed torque to rounding, its model products being BLAS sums in
the class and sequential sums in the kernel); an explicitly written closed loop (the plant with
the true ``m3``, the controller with the paper's nominal model, the analytic reference velocity,
the plant's true velocity) for the signal wiring and the nominal model; single episodes for the
batch; the fuzzy controller's default-gain run for the tracking claim.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from arm_sim.dynamics import ArmParams, Plant, PlantConfig
from arm_sim.signals import Reference
from fost_controller.core.arm_model import ArmModel
from fost_controller.core.computed_torque import ComputedTorqueConfig, ComputedTorqueController
from fost_study.simulator import (
    DEFAULT_GAINS,
    EpisodeResult,
    SimulationConfig,
    StudyCase,
    gain_fields,
    gains_from_vector,
    gains_to_vector,
    make_objective,
    parameter_names,
    precompute_signals,
    simulate,
    simulate_batch,
)

#: A hand-tuned computed-torque gain set: closed-loop poles at -20 rad/s, (s + 20)^3 per joint
#: (kp = 3 p^2, ki = p^3, kd = 3 p), rows kp, ki, kd.
CT_GAINS = np.array([[1200.0, 8000.0, 60.0]] * 3)
#: A moderate PID gain set (kp, ki, kd, tf per joint).
PID_GAINS = np.array([[200.0, 400.0, 10.0, 0.002], [150.0, 250.0, 5.0, 0.002],
                      [50.0, 100.0, 1.5, 0.002]])
GAINS = {'pid': PID_GAINS, 'computed_torque': CT_GAINS}
CASES = [StudyCase('tracking', duration=2.0), StudyCase('mass', 0.125, duration=2.0),
         StudyCase('noise', 0.005, seed=4, duration=1.0),
         StudyCase('output_disturbance', 0.2, duration=1.0)]


@pytest.mark.parametrize('case', CASES, ids=lambda c: c.case_id)
@pytest.mark.parametrize('name', sorted(GAINS))
def test_baseline_kernel_equals_classes(name: str, case: StudyCase) -> None:
    """Kernel == classes: PID bit for bit on every log, computed torque to 1e-12."""
    a = simulate(GAINS[name], case, controller_type=name)
    b = simulate(GAINS[name], case, controller_type=name, engine='classes')
    assert a.config.controller_type == name and a.engine == 'kernel'
    for sig in EpisodeResult.SIGNALS:
        x, y = getattr(a, sig), getattr(b, sig)
        if name == 'pid':
            assert np.array_equal(x, y, equal_nan=True), sig
        else:
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12, err_msg=sig)
    for sig in ('E', 'DE', 'U', 'alpha'):
        assert np.isnan(a.logs()[sig]).all()


def _explicit_ct_run(case: StudyCase, model: ArmModel) -> np.ndarray:
    """Run the closed loop written out: the case's true plant, computed torque on ``model``."""
    n, h = case.n_steps, case.h
    ref = Reference()
    x0 = ref.value(0.0)
    plant = Plant(PlantConfig(case.arm_params(ArmParams()), h, 200.0, 1e3), x0, np.zeros(3))
    ctrl = ComputedTorqueController(ComputedTorqueConfig(
        model=model, kp=CT_GAINS[:, 0], ki=CT_GAINS[:, 1], kd=CT_GAINS[:, 2], h=h))
    od, noise = case.output_disturbance(), case.sensor_noise()
    c = ref.config
    w = 2.0 * math.pi * c.frequency_hz
    theta = np.empty((n, 3))
    for k in range(n):
        theta[k] = plant.q
        r = ref.at_step(k, h)
        rd = c.amplitude * w * np.cos(w * (k * h) + np.array(c.phases))
        y = plant.q + od.sample(k) + noise.sample(r)
        plant.step(ctrl.step(r, rd, None, y, plant.qd))
    return theta


@pytest.mark.parametrize('case', [StudyCase('mass', 0.125, duration=1.0),
                                  StudyCase('noise', 0.01, seed=2, duration=1.0)],
                         ids=lambda c: c.case_id)
def test_computed_torque_wiring_and_nominal_model(case: StudyCase) -> None:
    """CT gets y, the true velocity, r, rd and the nominal m3 = 0.1 model (not the plant's)."""
    res = simulate(CT_GAINS, case, controller_type='computed_torque')
    nominal = _explicit_ct_run(case, ArmModel.from_lengths())
    np.testing.assert_allclose(res.theta, nominal, rtol=0, atol=1e-12)
    assert SimulationConfig().nominal_model().masses.tolist() == [0.1, 0.1, 0.1]
    if case.study == 'mass':
        informed = _explicit_ct_run(case, ArmModel.from_lengths(masses=(0.1, 0.1, 0.125)))
        assert np.max(np.abs(res.theta - informed)) > 1e-6


def test_computed_torque_tracks_better_than_fuzzy() -> None:
    """The hand-tuned CT's 10 s tracking OBF is below a quarter of FOSTFPID's default-gain OBF."""
    case = StudyCase('tracking')
    ct = simulate(CT_GAINS, case, controller_type='computed_torque', record=False).obf
    fuzzy = simulate(DEFAULT_GAINS, case, controller_type='fostfpid', record=False).obf
    assert ct < 0.25 * fuzzy, (ct, fuzzy)


@pytest.mark.parametrize('name', sorted(GAINS))
def test_baseline_batch_equals_single(name: str) -> None:
    """simulate_batch of a baseline equals simulate(record=False) per candidate, any threads."""
    case = StudyCase('input_disturbance', -3.0, duration=2.5)
    G = np.stack([GAINS[name], 0.5 * GAINS[name], 1.5 * GAINS[name]])
    one = simulate_batch(name, G, case)
    two = simulate_batch(name, G, case, n_threads=2)
    assert one.controller_type == name and not one.diverged.any()
    assert one.obf.tobytes() == two.obf.tobytes()
    for p in range(3):
        m = simulate(G[p], case, controller_type=name, record=False).metrics
        assert one.iae[p].tobytes() == m.iae.tobytes()
        assert float(one.obf[p]) == float(m.obf)


def test_baseline_batch_flags_divergence() -> None:
    """A destabilising PID candidate is flagged diverged with inf OBF, the others are finite."""
    case = StudyCase('tracking', duration=1.0)
    wild = np.array([[1e6, 0.0, 1e6, 0.0]] * 3)
    res = simulate_batch('pid', np.stack([PID_GAINS, wild]), case, SimulationConfig(
        effort_limit=1e6, max_velocity=50.0))
    assert res.diverged.tolist() == [False, True]
    assert math.isfinite(res.obf[0]) and res.obf[1] == math.inf


def test_baseline_vectors_objective_and_pickle() -> None:
    """Flat vectors follow parameter_names; make_objective maps (P, 3F) rows to the batch OBF."""
    assert gain_fields('pid') == ('kp', 'ki', 'kd', 'tf')
    assert parameter_names('computed_torque')[:4] == ('kp1', 'ki1', 'kd1', 'kp2')
    x = gains_to_vector(PID_GAINS, 'pid')
    assert x.shape == (12,) and x[parameter_names('pid').index('kd3')] == PID_GAINS[2, 2]
    assert np.array_equal(gains_from_vector(x, 'pid'), PID_GAINS)
    case = StudyCase('tracking', duration=0.5)
    f = pickle.loads(pickle.dumps(make_objective('computed_torque', case)))
    X = np.stack([CT_GAINS.ravel(), 0.7 * CT_GAINS.ravel()])
    expected = simulate_batch('computed_torque', X.reshape(2, 3, 3), case).obf
    assert f(X).tobytes() == expected.tobytes()
    with pytest.raises(ValueError, match=r'\(P, 9\)'):
        f(np.zeros((2, 12)))


def test_baseline_gain_and_config_validation() -> None:
    """Bad baseline gains and settings raise ValueError naming joint/candidate and field."""
    case = StudyCase('tracking', duration=0.1)
    bad = PID_GAINS.copy()
    bad[1, 1] = -1.0
    with pytest.raises(ValueError, match='joint 2: ki'):
        simulate(bad, case, controller_type='pid')
    with pytest.raises(ValueError, match='candidate 0, joint 2: ki'):
        simulate_batch('pid', bad[None], case)
    with pytest.raises(ValueError, match=r'shape \(3, 3\)'):
        simulate(PID_GAINS, case, controller_type='computed_torque')
    with pytest.raises(ValueError, match='controller_type'):
        simulate(PID_GAINS, case, controller_type='lqr')
    with pytest.raises(ValueError, match='baseline'):
        SimulationConfig(baseline='lqr')
    with pytest.raises(ValueError, match='tt'):
        SimulationConfig(antiwindup='back_calculation')
    cfg = SimulationConfig().with_controller_type('pid')
    assert cfg.controller_type == 'pid'
    assert cfg.with_controller_type('fofpid').controller_type == 'fofpid'
    assert cfg.with_controller_type('fofpid').baseline is None


def test_reference_velocity_signal() -> None:
    """precompute_signals' rd is the derivative of r (central difference agrees to h^2)."""
    case = StudyCase('tracking', duration=1.0)
    sig = precompute_signals(case)
    fd = (sig['r'][2:] - sig['r'][:-2]) / (2 * case.h)
    np.testing.assert_allclose(sig['rd'][1:-1], fd, rtol=0, atol=1e-6)


def test_baseline_kernel_allocation_does_not_grow_with_steps() -> None:
    """The baselines' fused episode loops allocate nothing per step (numba NRT counters)."""
    nrt = pytest.importorskip('numba.core.runtime._nrt_python')
    from numba.core.runtime import rtsys

    short, long_ = StudyCase('tracking', duration=0.01), StudyCase('tracking', duration=1.0)
    for name, g in GAINS.items():
        simulate_batch(name, g[None], short)
        counts = []
        nrt.memsys_enable_stats()
        try:
            for case in (short, long_):
                precompute_signals(case)
                before = rtsys.get_allocation_stats()
                simulate_batch(name, g[None], case)
                after = rtsys.get_allocation_stats()
                counts.append(after.alloc - before.alloc)
        finally:
            nrt.memsys_disable_stats()
        assert counts[0] == counts[1], (name, counts)
