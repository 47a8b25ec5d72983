"""Chatter and sensitivity figures: ``fost_study.chatter``, the deployable objective, sensitivity.

Oracles: the closed-form inverse dynamics of one point-mass link
(``tau = m l^2 qdd + m g l cos q``) and the analytic derivatives of the paper's sine reference
(error bounds from the finite-difference truncation terms), the identity ``ratio = 1`` for a
torque equal to the reference torque, the torque log of an independent ``simulate`` episode
for the deployable objective, and the shipped tuned gains of a smooth (FOFPID) and a chaotic
(FOSTFPID) loop for the sensitivity figure.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fost_controller.core.arm_model import DEFAULT_G, ArmModel
from fost_controller.params_file import read_params_file
from fost_study.chatter import chatter_figures, reference_torque, reference_tv

CONFIG = Path(__file__).resolve().parents[2] / 'fost_controller' / 'config'
H = 1e-3


def test_reference_torque_of_one_link_closed_form() -> None:
    """One tip mass: tau = m l^2 qdd + m g l cos q, within the O(h^2) stencil error."""
    m, ln, amp, w, phi = 0.3, 0.7, 0.8, 2.0, 0.3
    t = np.arange(5000) * H
    q = amp * np.sin(w * t + phi)
    tau = reference_torque(q[:, None], H, ArmModel.from_lengths([ln], [m]))[:, 0]
    exact = m * ln**2 * (-amp * w**2 * np.sin(w * t + phi)) + m * DEFAULT_G * ln * np.cos(q)
    # worst stencil (one-sided, ends): |rdd error| <= 11/12 h^2 max|q''''| = 11/12 h^2 A w^4
    bound = m * ln**2 * 11.0 / 12.0 * H**2 * amp * w**4
    assert np.max(np.abs(tau - exact)) <= bound


def test_reference_torque_of_the_arm_matches_analytic_derivatives() -> None:
    """3 links, paper sine: finite differences agree with inverse dynamics of r, rd, rdd exact."""
    from arm_sim.signals import Reference

    ref = Reference()
    c = ref.config
    t = np.arange(10_000) * H
    r = ref.value(t)
    arg = c.omega * t[:, None] + np.asarray(c.phases)
    rd = c.amplitude * c.omega * np.cos(arg)
    rdd = -c.amplitude * c.omega**2 * np.sin(arg)
    arm = ArmModel.from_lengths()
    exact = arm.inverse_dynamics(r, rd, rdd)
    got = reference_torque(r, H)
    # truncation: |rd error| <= h^2 A w^3 (one-sided ends), |rdd error| <= 11/12 h^2 A w^4;
    # tau = M rdd + b(r, rd) with every entry of M and every Coriolis coefficient bounded by
    # I = sum_i m_i L_i^2 (L_i: distance of tip mass i from the base, links stretched), and
    # b quadratic in rd: |d tau| <= 3 I |d rdd| + 2 * 3 I max|rd| |d rd|.
    inertia = float(np.sum(arm.masses * np.cumsum(arm.lengths) ** 2))
    e_rd = H**2 * c.amplitude * c.omega**3
    e_rdd = 11.0 / 12.0 * H**2 * c.amplitude * c.omega**4
    bound = 3.0 * inertia * e_rdd + 6.0 * inertia * c.amplitude * c.omega * e_rd
    assert np.max(np.abs(got - exact)) <= bound
    assert reference_tv(r, H).shape == (3,)


def test_the_reference_torque_itself_has_ratio_one() -> None:
    """Applying exactly tau_ref gives tv = tv_ref, ratio 1 and no penalty."""
    from arm_sim.signals import Reference

    r = Reference().value(np.arange(2000) * H)
    ch = chatter_figures(reference_torque(r, H), r, H)
    np.testing.assert_allclose(ch['tv_ratio'], 1.0, rtol=1e-12)
    assert ch['penalty'] == 0.0 and ch['tv'] == ch['tv_ref']


def test_deployable_objective_equals_obf_plus_weighted_penalty_of_the_torque_log() -> None:
    """ChatterObjective = paper OBF + w * penalty, the penalty from an episode's tau log."""
    from fost_study.simulator import (
        SimulationConfig,
        StudyCase,
        gains_from_vector,
        gains_to_vector,
        make_objective,
        simulate,
    )
    from fost_study.tuning.objective import make_chatter_objective

    case = StudyCase('tracking', duration=0.5)
    cfg = SimulationConfig()
    x = gains_to_vector(read_params_file(CONFIG / 'fofpid.yaml').joint_gains())
    X = np.vstack([x, x * np.repeat([1.0, 2.0, 0.5], 6)])
    X[1, [4, 5, 10, 11, 16, 17]] = X[0, [4, 5, 10, 11, 16, 17]]
    obj = make_chatter_objective('fofpid', case, cfg, weight=0.01)
    got = obj(X)
    np.testing.assert_array_equal(obj.terms(X)[0], make_objective('fofpid', case, cfg)(X))
    for row, value in zip(X, got, strict=True):
        ep = simulate(gains_from_vector(row), case, cfg, engine='kernel', controller_type='fofpid')
        ch = chatter_figures(ep.tau, ep.r, case.h)
        assert math.isclose(value, float(ep.metrics.obf) + 0.01 * ch['penalty'], rel_tol=1e-9)


#: The paper-protocol FOSTFPID optimum (cuckoo search, seed 0, the earlier core): a chaotic,
#: chattering loop, kept here as the test's chaotic example (no longer the shipped gains).
PAPER_FOSTFPID = (144.6475833547146, 0.5458449099630986, 194.60093277773856, 808.6838354279107,
                  0.99, 0.8161377835407926, 456.22723527179556, 8.629547768330918,
                  6.797598094026466, 2.7589906549586627, 0.7592765324198121, 0.20418377138305643,
                  143.83923755934643, 6.236114872667927, 0.8184322117576632, 89.30742427394658,
                  0.9836444197525316, 0.7969288476736397)


@pytest.mark.parametrize(('controller', 'chaotic'), [('fofpid', False), ('fostfpid', False),
                                                     ('paper_fostfpid', True)])
def test_sensitivity_separates_smooth_and_chaotic_loops(controller: str, chaotic: bool) -> None:
    """1e-12 gain changes move the shipped loops' OBF by < 1e-9, a chaotic loop's by > 1e-6."""
    from fost_study.simulator import (
        SimulationConfig,
        StudyCase,
        gains_from_vector,
        gains_to_vector,
        simulate,
    )
    from fost_study.tuning.sensitivity import obf_sensitivity

    case, cfg = StudyCase('tracking'), SimulationConfig()
    if controller == 'paper_fostfpid':
        controller, x = 'fostfpid', np.array(PAPER_FOSTFPID)
    else:
        x = gains_to_vector(read_params_file(CONFIG / f'{controller}.yaml').joint_gains())
    out = obf_sensitivity(controller, x, case, cfg, patterns=2, seed=5)
    assert (out['sensitivity'] > 1e-6) if chaotic else (out['sensitivity'] < 1e-9)
    signs = np.random.default_rng(5).choice([-1.0, 1.0], size=(2, 18))
    base = float(simulate(gains_from_vector(x), case, cfg, engine='kernel', record=False,
                          controller_type=controller).metrics.obf)
    for s, change in zip(signs, out['changes'], strict=True):
        xs = np.minimum(x * (1.0 + 1e-12 * s), np.tile([np.inf] * 4 + [1.0] * 2, 3))
        obf = float(simulate(gains_from_vector(xs), case, cfg, engine='kernel', record=False,
                             controller_type=controller).metrics.obf)
        assert change == abs(obf - base) / base
