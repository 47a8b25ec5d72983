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
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

SRC = Path(__file__).resolve().parents[2]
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


L = (0.8, 0.4, 0.2)
M = (0.1, 0.1, 0.1)


def _urdf_text() -> str:
    return URDF.read_text(encoding='utf-8')


def _random_states(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-math.pi, math.pi, (n, 3)), rng.uniform(-3.0, 3.0, (n, 3))


def test_urdf_parses_to_the_paper_arm() -> None:
    """The URDF gives the paper's l, m (tip masses, izz = 0), +z axes, joint names, 200 N·m."""
    model = ArmModel.from_urdf(_urdf_text())
    assert model.joint_names == ('joint1', 'joint2', 'joint3')
    np.testing.assert_allclose(model.lengths, L, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.masses, M, rtol=0, atol=1e-15)
    np.testing.assert_allclose(model.com, [[0.8, 0.0], [0.4, 0.0], [0.2, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(model.izz, np.zeros(3))
    np.testing.assert_array_equal(model.axes, np.ones(3))
    np.testing.assert_array_equal(model.effort_limits, [200.0, 200.0, 200.0])
    ref = ArmModel.from_lengths(L, M)
    q, qd = _random_states(10)
    np.testing.assert_allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(model.bias(q, qd), ref.bias(q, qd), rtol=1e-13, atol=1e-14)


def test_urdf_fixed_frames_and_split_masses_are_merged() -> None:
    """A fixed intermediate frame and a mass split over welded links leave the dynamics as is."""
    text = _urdf_text()
    # Move joint3 behind a fixed 90-degree frame on link2 (rotated back by the joint's yaw)
    # and split m3 over link3 and a welded child at the same tip.
    text = text.replace(
        '<joint name="joint3" type="revolute">\n    <parent link="link2"/>',
        '<link name="link2b"/>\n'
        '  <joint name="link2_fix" type="fixed">\n    <parent link="link2"/>\n'
        '    <child link="link2b"/>\n    <origin xyz="0.3 0 0" rpy="0 0 1.5707963267948966"/>\n'
        '  </joint>\n'
        '  <joint name="joint3" type="revolute">\n    <parent link="link2b"/>',
    )
    text = text.replace(
        '<origin xyz="0.4 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>',
        '<origin xyz="0 -0.1 0" rpy="0 0 -1.5707963267948966"/>\n    <axis xyz="0 0 1"/>',
    )
    text = text.replace(
        '<link name="tool0"/>',
        '<link name="tool0"><inertial><origin xyz="0 0 0"/><mass value="0.04"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
    )
    text = text.replace(
        '<origin xyz="0.2 0 0" rpy="0 0 0"/>\n      <mass value="0.1"/>',
        '<origin xyz="0.2 0 0" rpy="0 0 0"/>\n      <mass value="0.06"/>',
    )
    model = ArmModel.from_urdf(text)
    ref = ArmModel.from_lengths(L, M)
    assert model.joint_names == ('joint1', 'joint2', 'joint3')
    np.testing.assert_allclose(model.lengths, L, atol=1e-15)
    np.testing.assert_allclose(model.masses, M, atol=1e-15)
    q, qd = _random_states(10)
    np.testing.assert_allclose(model.mass_matrix(q), ref.mass_matrix(q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(model.bias(q, qd), ref.bias(q, qd), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(model.forward_kinematics(q), ref.forward_kinematics(q), atol=1e-14)


@pytest.mark.parametrize(
    ('old', 'new', 'match'),
    [
        ('<robot name="three_link_arm">', '<robot name="x"', 'well-formed'),
        (
            'type="revolute">\n    <parent link="link1"/>',
            'type="prismatic">\n    <parent link="link1"/>',
            'prismatic',
        ),
        ('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', 'axis'),
        (
            '<origin xyz="0.8 0 0" rpy="0 0 0"/>\n    <axis',
            '<origin xyz="0.8 0 0" rpy="0.1 0 0"/>\n    <axis',
            'roll',
        ),
        ('<mass value="0.1"/>', '<mass value="-0.1"/>', 'mass'),
        ('<child link="link2"/>', '<child link="nowhere"/>', 'unknown link'),
    ],
)
def test_urdf_rejects_unsupported_models(old: str, new: str, match: str) -> None:
    """Malformed XML, non-planar or non-revolute joints and bad numbers raise ValueError."""
    text = _urdf_text()
    assert old in text
    with pytest.raises(ValueError, match=match):
        ArmModel.from_urdf(text.replace(old, new, 1))
