"""Cross-check: the controller's generic arm model from the URDF against the plant's equations.

``fost_controller.core.arm_model.ArmModel.from_urdf`` (mass matrix from the point-mass
Jacobians, bias by recursive Newton-Euler, parameters read from
``ros2_ws/src/arm_sim/urdf/three_link_arm.urdf``) and ``arm_sim.dynamics`` (eqs. 1-19 as
printed in the paper) are written independently; their forward dynamics agreeing at random
states checks both, and the URDF. Done at the nominal m3 = 0.1 kg and at m3 = 0.125 kg (the
end of the mass-uncertainty study), editing the URDF text. Optionally (skipped when
``pinocchio`` is not importable; it is not a project requirement) the same URDF is also run
through Pinocchio's ABA as a third, external implementation.

This folder may import both packages; the packages' own tests never import each other.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / 'ros2_ws' / 'src'
URDF = SRC / 'arm_sim' / 'urdf' / 'three_link_arm.urdf'

for _name in ('fost_controller', 'arm_sim'):
    if importlib.util.find_spec(_name) is None:
        sys.path.insert(0, str(SRC / _name))

from arm_sim import dynamics  # noqa: E402
from fost_controller.core.arm_model import ArmModel  # noqa: E402

N_STATES = 20
RTOL = 1e-12


def _urdf_with_m3(m3: float) -> str:
    """Return the URDF text with the mass of link3 replaced by ``m3`` (kg)."""
    text = URDF.read_text(encoding='utf-8')
    pattern = re.compile(r'(<link name="link3">.*?<mass value=")([^"]+)(")', re.S)
    new, count = pattern.subn(lambda m: f'{m.group(1)}{m3!r}{m.group(3)}', text, count=1)
    assert count == 1
    return new


def _states(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (N_STATES, 3))
    qd = rng.uniform(-3.0, 3.0, (N_STATES, 3))
    tau = rng.uniform(-10.0, 10.0, (N_STATES, 3))
    return q, qd, tau


def _assert_rows_close(actual: np.ndarray, expected: np.ndarray) -> None:
    """Per state: |actual - expected| <= RTOL * max|expected| (relative to the row's scale)."""
    scale = np.max(np.abs(expected), axis=-1, keepdims=True)
    err = np.abs(actual - expected) / scale
    assert np.max(err) <= RTOL, f'max relative error {np.max(err):.3e} > {RTOL:g}'


@pytest.mark.parametrize('m3', [0.1, 0.125])
def test_urdf_model_forward_dynamics_equals_plant(m3: float) -> None:
    """ArmModel.from_urdf's M^-1 (tau - bias) equals arm_sim's eqs. 1-19 at 20 states to 1e-12."""
    model = ArmModel.from_urdf(_urdf_with_m3(m3))
    params = dynamics.ArmParams(m3=m3)
    assert tuple(model.masses) == (params.m1, params.m2, params.m3)
    assert tuple(model.lengths) == (params.l1, params.l2, params.l3)
    q, qd, tau = _states(seed=int(m3 * 1000))
    ours = model.forward_dynamics(q, qd, tau, g=params.g)
    plant = dynamics.forward_dynamics(q, qd, tau, params)
    _assert_rows_close(ours, plant)


@pytest.mark.parametrize('m3', [0.1, 0.125])
def test_urdf_model_terms_equal_plant_terms(m3: float) -> None:
    """M = D (eqs. 2-10), bias = P + R + g (eqs. 11-19) and the tip positions agree to 1e-12."""
    model = ArmModel.from_urdf(_urdf_with_m3(m3))
    params = dynamics.ArmParams(m3=m3)
    q, qd, _ = _states(seed=7)
    np.testing.assert_allclose(
        model.mass_matrix(q), dynamics.mass_matrix(q, params), rtol=RTOL, atol=1e-15
    )
    plant_bias = (
        dynamics.centrifugal(q, qd, params)
        + dynamics.coriolis(q, qd, params)
        + dynamics.gravity(q, params)
    )
    _assert_rows_close(model.bias(q, qd, g=params.g), plant_bias)
    np.testing.assert_allclose(
        model.forward_kinematics(q), dynamics.link_tip_positions(q, params), atol=1e-15
    )
    np.testing.assert_allclose(
        model.kinetic_energy(q, qd), dynamics.kinetic_energy(q, qd, params), rtol=RTOL
    )


@pytest.mark.parametrize('m3', [0.1, 0.125])
def test_urdf_model_and_plant_equal_pinocchio(m3: float) -> None:
    """Pinocchio's ABA on the same URDF (gravity (0, -9.8, 0)) equals both to 1e-12."""
    pin = pytest.importorskip('pinocchio')
    text = _urdf_with_m3(m3)
    pmodel = pin.buildModelFromXML(text)
    pmodel.gravity.linear = np.array([0.0, -9.8, 0.0])
    assert [pmodel.names[i] for i in range(1, pmodel.njoints)] == ['joint1', 'joint2', 'joint3']
    pdata = pmodel.createData()
    q, qd, tau = _states(seed=11)
    ref = np.array(
        [np.array(pin.aba(pmodel, pdata, q[k], qd[k], tau[k])) for k in range(N_STATES)]
    )
    params = dynamics.ArmParams(m3=m3)
    _assert_rows_close(ArmModel.from_urdf(text).forward_dynamics(q, qd, tau), ref)
    _assert_rows_close(dynamics.forward_dynamics(q, qd, tau, params), ref)
