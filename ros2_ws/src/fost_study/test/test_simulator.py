"""Tests of the offline closed-loop simulator (``fost_study.simulator``).

Oracles: the step-by-step loop over the node classes (``engine='classes'``, the design.md order)
for the fused kernel; per-step calls of the arm_sim signal classes for the precomputed signals;
single-episode runs for the batch; direct sums over the logs (IAE on the true position) and an
explicitly built plant (``ArmParams(m3=...)``) for the study semantics; numba's allocation
counters for "no allocation per step".
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from arm_sim.dynamics import ArmParams, PlantDivergedError
from arm_sim.signals import Reference, ReferenceConfig
from fost_controller.core.controllers import ControllerConfig, ControllerType, JointGains
from fost_study.simulator import (
    DEFAULT_GAINS,
    STUDIES,
    EpisodeResult,
    SimulationConfig,
    StudyCase,
    gains_from_vector,
    gains_to_vector,
    make_objective,
    parameter_names,
    precompute_signals,
    simulate,
    simulate_batch,
    study_cases,
)

CTYPES = tuple(ControllerType)
#: Bounds stated for DEFAULT_GAINS on the 10 s tracking run (measured: IAE 0.0196 / 0.0081 /
#: 0.0200 rad·s, OBF 0.0198 / 0.0272 / 0.0436 for FOSTFPID / FOFPID / IOSTFPID).
IAE_BOUND = 0.05
OBF_BOUND = 0.1
ABSURD = JointGains(kp=1e3, kd=1e-3, kupd=1e6, kupi=0.0, mu=0.5, lam=0.5)


def _garray(gains) -> np.ndarray:
    return np.array([[g.as_tuple() for g in gains]], dtype=np.float64)


def _max_log_diff(a: EpisodeResult, b: EpisodeResult) -> dict[str, float]:
    return {
        name: float(np.max(np.abs(getattr(a, name) - getattr(b, name))))
        for name in EpisodeResult.SIGNALS
    }


# ------------------------------------------------------------------------------ study cases
def test_study_case_counts() -> None:
    """study_cases gives 1, 20, 10, 10 and 5 cases with the paper's sweep values."""
    counts = {s: len(study_cases(s)) for s in STUDIES}
    assert counts == {
        'tracking': 1,
        'input_disturbance': 20,
        'output_disturbance': 10,
        'noise': 10,
        'mass': 5,
    }
    mags = [c.magnitude for c in study_cases('input_disturbance')]
    assert mags[:10] == [0.5 * i for i in range(1, 11)]
    assert mags[10:] == [-0.5 * i for i in range(1, 11)]
    assert [c.magnitude for c in study_cases('output_disturbance')][::9] == [0.05, 0.5]
    assert [c.magnitude for c in study_cases('noise')][::9] == [0.001, 0.01]
    assert [c.magnitude for c in study_cases('mass')] == [0.105, 0.11, 0.115, 0.12, 0.125]


def test_case_ids_unique_and_file_safe() -> None:
    """Every case of every study has a distinct case_id made of file-name-safe characters."""
    ids = [c.case_id for s in STUDIES for c in study_cases(s)]
    assert len(set(ids)) == len(ids) == 46
    assert all(set(i) <= set('abcdefghijklmnopqrstuvwxyzAm0123456789._') for i in ids)
    assert StudyCase('input_disturbance', -5.0).case_id == 'input_disturbance_Am5.00'
    assert StudyCase('mass', 0.125, seed=3).case_id == 'mass_m3_0.125_s3'


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        ({'study': 'wind'}, 'study'),
        ({'study': 'tracking', 'magnitude': 0.1}, 'magnitude'),
        ({'study': 'noise', 'magnitude': -0.001}, 'magnitude'),
        ({'study': 'mass', 'magnitude': 0.0}, 'magnitude'),
        ({'study': 'input_disturbance', 'magnitude': math.nan}, 'magnitude'),
        ({'study': 'output_disturbance', 'magnitude': '0.1'}, 'magnitude'),
        ({'study': 'tracking', 'seed': -1}, 'seed'),
        ({'study': 'tracking', 'seed': True}, 'seed'),
        ({'study': 'tracking', 'duration': 0.0}, 'duration'),
        ({'study': 'tracking', 'duration': 1.0005}, 'duration'),
        ({'study': 'tracking', 'h': -1e-3}, 'h'),
    ],
)
def test_study_case_validation(kwargs: dict, match: str) -> None:
    """Invalid StudyCase fields raise ValueError naming the field."""
    with pytest.raises(ValueError, match=match):
        StudyCase(**kwargs)


def test_config_validation() -> None:
    """Bad SimulationConfig fields and a controller h different from the case h are rejected."""
    with pytest.raises(ValueError, match='initial_state'):
        SimulationConfig(initial_state='rest')
    with pytest.raises(ValueError, match='effort_limit'):
        SimulationConfig(effort_limit=0.0)
    cfg = SimulationConfig(controller=ControllerConfig(h=2e-3))
    with pytest.raises(ValueError, match='controller.h'):
        simulate(DEFAULT_GAINS, StudyCase('tracking', duration=0.1), cfg)
    with pytest.raises(ValueError, match='engine'):
        simulate(DEFAULT_GAINS, StudyCase('tracking', duration=0.1), engine='fast')


def test_gain_vector_round_trip() -> None:
    """gains_to_vector / gains_from_vector are inverse and follow parameter_names."""
    x = gains_to_vector(DEFAULT_GAINS)
    assert gains_from_vector(x) == DEFAULT_GAINS
    names = parameter_names()
    assert len(names) == 18 and names[:7] == ('kp1', 'kd1', 'kupd1', 'kupi1', 'mu1', 'lam1', 'kp2')
    assert x[names.index('kupi3')] == DEFAULT_GAINS[2].kupi


# ------------------------------------------------------------------------------ signals
@pytest.mark.parametrize(
    'case',
    [
        StudyCase('noise', 0.01, seed=7, duration=1.5),
        StudyCase('output_disturbance', 0.5, duration=1.5),
        StudyCase('input_disturbance', -2.5, duration=2.5),
    ],
    ids=lambda c: c.case_id,
)
def test_precomputed_signals_equal_per_step_classes(case: StudyCase) -> None:
    """The kernel's precomputed signals equal the per-step calls of the signal classes bitwise."""
    sig = precompute_signals(case)
    ref, od, noise, ind = (
        Reference(),
        case.output_disturbance(),
        case.sensor_noise(),
        (case.input_disturbance()),
    )
    for k in range(case.n_steps):
        r = ref.at_step(k, case.h)
        assert np.array_equal(sig['r'][k], r)
        assert np.array_equal(sig['od'][k], od.sample(k))
        assert np.array_equal(sig['noise'][k], noise.sample(r))
        assert np.array_equal(sig['d'][k], ind.at_step(k, case.h))


# ------------------------------------------------------------------------------ engines
@pytest.mark.parametrize(
    'case',
    [
        StudyCase('tracking'),
        StudyCase('input_disturbance', -5.0, duration=3.0),
        StudyCase('output_disturbance', 0.5, duration=3.0),
        StudyCase('noise', 0.01, seed=3, duration=3.0),
        StudyCase('mass', 0.125, duration=3.0),
    ],
    ids=lambda c: c.case_id,
)
def test_kernel_equals_classes(case: StudyCase) -> None:
    """The fused kernel equals the step-by-step node-class loop to <= 1e-12 on every log."""
    a = simulate(DEFAULT_GAINS, case, engine='kernel')
    b = simulate(DEFAULT_GAINS, case, engine='classes')
    diff = _max_log_diff(a, b)
    assert diff['theta'] <= 1e-12 and diff['thetadot'] <= 1e-9, diff
    assert max(diff.values()) <= 1e-9, diff
    assert np.isclose(a.obf, b.obf, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize('ctype', [ControllerType.FOFPID, ControllerType.IOSTFPID])
def test_kernel_equals_classes_other_controllers(ctype: ControllerType) -> None:
    """Kernel == classes (<= 1e-12 rad) for FOFPID and IOSTFPID too (2 s tracking)."""
    case = StudyCase('tracking', duration=2.0)
    a = simulate(DEFAULT_GAINS, case, controller_type=ctype)
    b = simulate(DEFAULT_GAINS, case, engine='classes', controller_type=ctype)
    assert _max_log_diff(a, b)['theta'] <= 1e-12
    assert a.config.controller.controller_type is ctype


_OPTION_RUNS = {
    'alpha_inside': (StudyCase('input_disturbance', 3.0, duration=2.0),
                     SimulationConfig(controller=ControllerConfig(alpha_integral='inside'))),
    'plant_output': (StudyCase('output_disturbance', 0.4, duration=2.0),
                     SimulationConfig(output_metric='plant_output')),
    'noise_hold_01': (StudyCase('noise', 0.01, seed=4, duration=2.0),
                      SimulationConfig(noise_hold=0.1, noise_law='uniform_01')),
    'full_memory_blocked': (StudyCase('tracking', duration=1.5), SimulationConfig(
        controller=ControllerConfig(gl_scheme='blocked', alpha_integral='inside'),
        full_memory=True)),
    'zero_start_memory_1000': (StudyCase('mass', 0.11, duration=1.5), SimulationConfig(
        controller=ControllerConfig(memory=1000), initial_state='zero')),
}


@pytest.mark.parametrize('name', sorted(_OPTION_RUNS))
@pytest.mark.parametrize('ctype', CTYPES)
def test_kernel_equals_classes_with_reading_options(name: str, ctype: ControllerType) -> None:
    """Kernel == classes (<= 1e-12 rad) and batch == episode under every reading option."""
    case, cfg = _OPTION_RUNS[name]
    a = simulate(DEFAULT_GAINS, case, cfg, controller_type=ctype)
    b = simulate(DEFAULT_GAINS, case, cfg, engine='classes', controller_type=ctype)
    diff = _max_log_diff(a, b)
    assert diff['theta'] <= 1e-12 and max(diff.values()) <= 1e-9, diff
    assert np.isclose(a.obf, b.obf, rtol=1e-12, atol=0.0)
    batch = simulate_batch(ctype, _garray(DEFAULT_GAINS), case, cfg)
    np.testing.assert_allclose(batch.obf[0], a.obf, rtol=1e-13, atol=0)


def test_initial_state_options() -> None:
    """'reference' starts at r(0) at rest; 'zero' starts at the origin."""
    case = StudyCase('tracking', duration=0.01)
    a = simulate(DEFAULT_GAINS, case)
    np.testing.assert_array_equal(a.theta[0], Reference().value(0.0))
    np.testing.assert_array_equal(a.thetadot[0], 0.0)
    b = simulate(DEFAULT_GAINS, case, SimulationConfig(initial_state='zero'))
    np.testing.assert_array_equal(b.theta[0], 0.0)


# ------------------------------------------------------------------------------ batch
def test_batch_equals_single_per_candidate() -> None:
    """simulate_batch equals simulate(kernel).metrics per candidate, for any thread count."""
    case = StudyCase('input_disturbance', 2.0, duration=2.5)
    rng = np.random.default_rng(0)
    base = _garray(DEFAULT_GAINS)[0]
    G = np.stack([base * np.r_[rng.uniform(0.7, 1.3, 4), 1.0, 1.0] for _ in range(3)])
    G[:, :, 4:] = rng.uniform(0.3, 1.0, (3, 3, 2))
    for ctype in CTYPES:
        one = simulate_batch(ctype, G, case, n_threads=1)
        two = simulate_batch(ctype, G, case, n_threads=3)
        for res in (one, two):
            assert not res.diverged.any()
        np.testing.assert_array_equal(one.obf, two.obf)
        for p in range(G.shape[0]):
            gains = [JointGains.from_sequence(G[p, j]) for j in range(3)]
            m = simulate(gains, case, controller_type=ctype).metrics
            np.testing.assert_allclose(one.iae[p], m.iae, rtol=1e-13, atol=0)
            np.testing.assert_allclose(one.iacco[p], m.iacco, rtol=1e-13, atol=0)
            np.testing.assert_allclose(one.obf[p], m.obf, rtol=1e-13, atol=0)
            if p == 0:
                m2 = simulate(gains, case, controller_type=ctype, record=False).metrics
                assert float(m2.obf) == float(one.obf[p])


def test_batch_gain_validation_names_candidate_and_field() -> None:
    """Out-of-range batch gains raise ValueError naming the candidate index and the field."""
    G = np.repeat(_garray(DEFAULT_GAINS), 3, axis=0)
    G[2, 0, 1] = -1.0
    with pytest.raises(ValueError, match=r'candidate 2, joint 1: kd'):
        simulate_batch('fostfpid', G, StudyCase('tracking', duration=0.1))
    G[2, 0, 1] = 1.0
    G[1, 2, 4] = 1.5
    with pytest.raises(ValueError, match=r'candidate 1, joint 3: mu'):
        simulate_batch('fostfpid', G, StudyCase('tracking', duration=0.1))
    with pytest.raises(ValueError, match='shape'):
        simulate_batch('fostfpid', G[:, :2], StudyCase('tracking', duration=0.1))


def test_objective_maps_flat_vectors_and_pickles() -> None:
    """make_objective maps (P, 18) rows to the batch OBF, pickles, and IOSTFPID ignores mu/lam."""
    case = StudyCase('tracking', duration=1.0)
    x = gains_to_vector(DEFAULT_GAINS)
    X = np.stack([x, x * np.r_[[1.1, 0.9, 1.0, 1.2, 1.0, 1.0] * 3]])
    f = pickle.loads(pickle.dumps(make_objective('fostfpid', case)))
    expected = simulate_batch('fostfpid', X.reshape(2, 3, 6), case).obf
    np.testing.assert_array_equal(f(X), expected)
    g = make_objective(ControllerType.IOSTFPID, case)
    X2 = X.copy()
    X2[:, 4::6] = 0.3
    X2[:, 5::6] = 0.1
    np.testing.assert_array_equal(g(X), g(X2))


# ------------------------------------------------------------------------------ studies
@pytest.mark.parametrize('ctype', CTYPES)
def test_default_gains_track_stably(ctype: ControllerType) -> None:
    """DEFAULT_GAINS track the 10 s reference with IAE < 0.05 rad·s and OBF < 0.1."""
    res = simulate(DEFAULT_GAINS, StudyCase('tracking'), controller_type=ctype)
    assert float(res.metrics.iae_total) < IAE_BOUND
    assert res.obf < OBF_BOUND
    assert np.max(np.abs(res.r - res.theta)) < 0.05


def test_input_disturbance_worsens_iae() -> None:
    """A +-5 N·m input pulse raises the IAE above the undisturbed tracking IAE."""
    G = _garray(DEFAULT_GAINS)
    for ctype in CTYPES:
        base = simulate_batch(ctype, G, StudyCase('tracking')).iae.sum()
        for a in (5.0, -5.0):
            dist = simulate_batch(ctype, G, StudyCase('input_disturbance', a)).iae.sum()
            assert dist > base, (ctype, a)


def test_metrics_use_true_positions() -> None:
    """With sensor noise the IAE is h sum |r - theta| on the true position, not on y."""
    case = StudyCase('noise', 0.01, seed=1, duration=3.0)
    res = simulate(DEFAULT_GAINS, case)
    h = case.h
    noise = res.y - res.theta
    assert np.max(np.abs(noise)) > 1e-3
    np.testing.assert_allclose(noise, precompute_signals(case)['noise'], rtol=0, atol=1e-15)
    true_iae = h * np.sum(np.abs(res.r - res.theta), axis=0)
    meas_iae = h * np.sum(np.abs(res.r - res.y), axis=0)
    np.testing.assert_allclose(res.metrics.iae, true_iae, rtol=1e-14)
    # the IAE on y differs by far more than the rtol above, so that check tells them apart
    assert np.all(np.abs(meas_iae - true_iae) > 1e-8 * true_iae)
    iacco = h * np.sum(np.abs(np.diff(res.tau, axis=0, prepend=0.0)), axis=0)
    np.testing.assert_allclose(res.metrics.iacco, iacco, rtol=1e-14)


def test_mass_case_uses_m3() -> None:
    """The mass case runs the plant with m3 replaced: it equals tracking on ArmParams(m3=...)."""
    case = StudyCase('mass', 0.125, duration=3.0)
    assert case.arm_params().m3 == 0.125 and case.arm_params().m1 == 0.1
    a = simulate(DEFAULT_GAINS, case)
    b = simulate(
        DEFAULT_GAINS,
        StudyCase('tracking', duration=3.0),
        SimulationConfig(arm=ArmParams(m3=0.125)),
    )
    c = simulate(DEFAULT_GAINS, StudyCase('tracking', duration=3.0))
    np.testing.assert_array_equal(a.theta, b.theta)
    assert np.max(np.abs(a.theta - c.theta)) > 1e-6


def test_reference_config_is_used() -> None:
    """A non-default ReferenceConfig changes the reference the episode tracks."""
    cfg = SimulationConfig(reference=ReferenceConfig(amplitude=0.5))
    res = simulate(DEFAULT_GAINS, StudyCase('tracking', duration=0.5), cfg)
    np.testing.assert_array_equal(res.r, Reference(cfg.reference).at_step(np.arange(500), 1e-3))


# ------------------------------------------------------------------------------ divergence
def test_divergence_is_flagged_and_raised() -> None:
    """Absurd gains (kupd = 1e6, tiny kd) end the run: inf OBF in a batch, an error in simulate."""
    case = StudyCase('tracking')
    G = np.concatenate([_garray(DEFAULT_GAINS), _garray([ABSURD] * 3)])
    res = simulate_batch('fostfpid', G, case, n_threads=2)
    assert res.diverged.tolist() == [False, True]
    assert math.isfinite(res.obf[0]) and res.obf[1] == math.inf
    assert np.all(np.isinf(res.iae[1])) and 0 < res.steps[1] < case.n_steps
    for engine in ('kernel', 'classes'):
        with pytest.raises(PlantDivergedError, match=r'diverged at t = .* \(step \d+\)'):
            simulate([ABSURD] * 3, case, engine=engine)
    obj = make_objective('fostfpid', case)
    assert obj(np.tile(gains_to_vector([ABSURD] * 3), (2, 1))).tolist() == [math.inf] * 2


# ------------------------------------------------------------------------------ numba
def test_kernel_allocation_does_not_grow_with_steps() -> None:
    """The fused episode loop allocates nothing per step (numba NRT counters, short vs long)."""
    nrt = pytest.importorskip('numba.core.runtime._nrt_python')
    from numba.core.runtime import rtsys

    G = _garray(DEFAULT_GAINS)
    short, long_ = StudyCase('tracking', duration=0.01), StudyCase('tracking', duration=1.0)
    simulate_batch('fostfpid', G, short)  # compile / load outside the counted region
    counts = []
    nrt.memsys_enable_stats()
    try:
        for case in (short, long_):
            precompute_signals(case)
            before = rtsys.get_allocation_stats()
            simulate_batch('fostfpid', G, case)
            after = rtsys.get_allocation_stats()
            counts.append(after.alloc - before.alloc)
    finally:
        nrt.memsys_disable_stats()
    assert counts[0] == counts[1], counts
