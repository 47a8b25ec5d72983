"""Tests of the Section 6-7 signal generators.

Reference (eqs. 43-45), input disturbance (eq. 48), filtered output disturbance (eq. 49, vs.
the closed-form response of 1/(s+1)) and sensor noise (eq. 50).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_sim.signals import (
    InputDisturbance,
    InputDisturbanceConfig,
    OutputDisturbance,
    OutputDisturbanceConfig,
    Reference,
    ReferenceConfig,
    SensorNoise,
    SensorNoiseConfig,
    reference,
)

H = 1e-3


# ---------------------------------------------------------------------------------------------
# Reference
# ---------------------------------------------------------------------------------------------


def test_reference_matches_eqs_43_45():
    """reference(t) is sin(0.2 pi t + (0, -pi/4, -pi/2)) and vectorises to shape (..., 3)."""
    t = np.arange(10_001) * H
    r = reference(t)
    assert r.shape == (10_001, 3)
    w = 0.2 * math.pi
    for i, k in enumerate([0, 1234, 5000, 10_000]):
        tk = k * H
        expected = [math.sin(w * tk), math.sin(w * tk - math.pi / 4),
                    math.sin(w * tk - math.pi / 2)]
        np.testing.assert_allclose(r[k], expected, rtol=0, atol=1e-15, err_msg=str(i))
    assert reference(0.5).shape == (3,)
    np.testing.assert_allclose(r[0], [0.0, -math.sqrt(0.5), -1.0], atol=1e-15)


def test_reference_class_uses_config():
    """Reference(ReferenceConfig()) equals the paper reference; omega = 2 pi f."""
    ref = Reference(ReferenceConfig())
    assert ref.config.omega == pytest.approx(0.2 * math.pi, rel=1e-15)
    k = np.arange(0, 10_000, 7)
    np.testing.assert_allclose(ref.at_step(k, H), reference(k * H), rtol=0, atol=1e-15)
    half = Reference(ReferenceConfig(amplitude=0.5, frequency_hz=0.2, phases=(0.1, 0.2, 0.3)))
    np.testing.assert_allclose(
        half.value(1.0), 0.5 * np.sin(0.4 * math.pi + np.array([0.1, 0.2, 0.3])), atol=1e-15
    )


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [({'amplitude': math.nan}, 'amplitude'), ({'frequency_hz': -0.1}, 'frequency_hz'),
     ({'phases': (0.0, 1.0)}, 'phases'), ({'phases': (0.0, math.inf, 1.0)}, 'phases')],
)
def test_reference_config_rejects_bad_values(kwargs, name):
    """ReferenceConfig raises ValueError naming the parameter."""
    with pytest.raises(ValueError, match=name):
        ReferenceConfig(**kwargs)


# ---------------------------------------------------------------------------------------------
# Input disturbance (eq. 48)
# ---------------------------------------------------------------------------------------------


def test_input_disturbance_on_off_exact_steps():
    """D = A on all joints exactly for steps 2000..5999 (2 s <= t < 6 s) at h = 1 ms, else 0."""
    dist = InputDisturbance(amplitude=-3.5)
    k = np.arange(10_001)
    d = dist.at_step(k, H)
    assert d.shape == (10_001, 3)
    on = (k >= 2000) & (k < 6000)
    np.testing.assert_array_equal(d, np.where(on, -3.5, 0.0)[:, None] * np.ones(3))
    np.testing.assert_array_equal(dist.value(2.0), [-3.5] * 3)
    np.testing.assert_array_equal(dist.value(np.nextafter(2.0, 0.0)), [0.0] * 3)
    np.testing.assert_array_equal(dist.value(6.0), [0.0] * 3)
    np.testing.assert_array_equal(dist.value(np.nextafter(6.0, 0.0)), [-3.5] * 3)


def test_input_disturbance_scalar_equals_array_path():
    """scalar(k * h) equals every joint of at_step(k, h) at each step and at the switch times."""
    dist = InputDisturbance(amplitude=-3.5)
    k = np.arange(10_001)
    d = dist.at_step(k, H)
    got = np.array([dist.scalar(int(i) * H) for i in k])
    np.testing.assert_array_equal(got[:, None] * np.ones(3), d)
    for t in (2.0, np.nextafter(2.0, 0.0), 6.0, np.nextafter(6.0, 0.0)):
        assert dist.scalar(float(t)) == dist.value(t)[0]


def test_input_disturbance_zero_amplitude_transparent():
    """Amplitude 0 gives exact zeros at every step."""
    d = InputDisturbance(0.0).at_step(np.arange(10_001), H)
    assert np.all(d == 0.0)


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [({'amplitude': math.inf}, 'amplitude'), ({'t_on': -1.0}, 't_on'),
     ({'t_on': 3.0, 't_off': 2.0}, 't_off'), ({'t_off': math.nan}, 't_off')],
)
def test_input_disturbance_rejects_bad_config(kwargs, name):
    """InputDisturbance and its config raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=name):
        InputDisturbance(**kwargs)
    with pytest.raises(ValueError, match=name):
        InputDisturbanceConfig(**kwargs)


# ---------------------------------------------------------------------------------------------
# Output disturbance (eq. 49)
# ---------------------------------------------------------------------------------------------


def test_output_disturbance_pulse_edges():
    """The gated pulse is high on [1, 4), [5, 8), [9, 12) s and low elsewhere, at exact steps."""
    od = OutputDisturbance(amplitude=0.5)
    k = np.arange(12_001)
    p = od.pulse(k)
    expected = ((k >= 1000) & (k < 4000)) | ((k >= 5000) & (k < 8000)) | (
        (k >= 9000) & (k < 12_000))
    np.testing.assert_array_equal(p, np.where(expected, 0.5, 0.0))


def test_output_disturbance_matches_first_order_step_response():
    """Filtered output equals A(1 - e^-(t-1)) in the first high phase and decays as e^-(t-4)."""
    a = 0.35
    y = OutputDisturbance(amplitude=a).trajectory(5001)
    t = np.arange(5001) * H
    np.testing.assert_array_equal(y[:1001], 0.0)  # nothing before the gate at t = 1 s
    rise = a * -np.expm1(-(t[1000:4001] - 1.0))
    np.testing.assert_allclose(y[1000:4001], rise, rtol=1e-12, atol=1e-12 * a)
    fall = a * -math.expm1(-3.0) * np.exp(-(t[4000:5001] - 4.0))
    np.testing.assert_allclose(y[4000:5001], fall, rtol=1e-12, atol=1e-12 * a)


def test_output_disturbance_tau_filter_scales_time():
    """With tau_filter = 0.5 the first rise is A(1 - e^-(t-1)/0.5) to 1e-12."""
    y = OutputDisturbance(amplitude=0.2, tau_filter=0.5).trajectory(3001)
    t = np.arange(1000, 3001) * H
    np.testing.assert_allclose(y[1000:], 0.2 * -np.expm1(-(t - 1.0) / 0.5), rtol=1e-12,
                               atol=2e-13)


def test_output_disturbance_streaming_equals_trajectory():
    """sample(k) for k = 0, 1, ... is bit-equal to trajectory() on all 3 joints."""
    od = OutputDisturbance(amplitude=0.5)
    n = 9500
    traj = od.trajectory(n)
    streamed = np.array([od.sample(k) for k in range(n)])
    assert streamed.shape == (n, 3)
    np.testing.assert_array_equal(streamed, np.repeat(traj[:, None], 3, axis=1))
    od.reset()
    np.testing.assert_array_equal(od.sample(0), [0.0, 0.0, 0.0])


def test_output_disturbance_sample_order_enforced():
    """Sample raises ValueError naming the expected step when called out of order."""
    od = OutputDisturbance(amplitude=0.1)
    od.sample(0)
    od.sample(1)
    with pytest.raises(ValueError, match='expected step 2'):
        od.sample(3)
    with pytest.raises(ValueError, match='expected step 2'):
        od.sample(1)
    od.sample(2)  # still usable in order


def test_output_disturbance_zero_amplitude_transparent():
    """Amplitude 0 yields exact zeros, streamed and vectorised."""
    od = OutputDisturbance(amplitude=0.0)
    assert np.all(od.trajectory(12_000) == 0.0)
    assert all(np.all(od.sample(k) == 0.0) for k in range(3000))


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [({'amplitude': math.nan}, 'amplitude'), ({'period': 0.0}, 'period'),
     ({'duty': 1.5}, 'duty'), ({'duty': -0.1}, 'duty'), ({'t_on': -1.0}, 't_on'),
     ({'tau_filter': 0.0}, 'tau_filter'), ({'h': math.inf}, 'h')],
)
def test_output_disturbance_rejects_bad_config(kwargs, name):
    """OutputDisturbance and its config raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=name):
        OutputDisturbance(**kwargs)
    with pytest.raises(ValueError, match=name):
        OutputDisturbanceConfig(**kwargs)


# ---------------------------------------------------------------------------------------------
# Sensor noise (eq. 50)
# ---------------------------------------------------------------------------------------------


def test_sensor_noise_bounded_by_reference_times_per():
    """|noise_i| <= |theta_r,i| * per on every sample, and it fills most of that band."""
    noise = SensorNoise(per=0.01, seed=3)
    refs = reference(np.arange(10_000) * H)
    n = np.array([noise.sample(r) for r in refs])
    assert np.all(np.abs(n) <= np.abs(refs) * 0.01)
    ratio = n[np.abs(refs) > 0.1] / (np.abs(refs[np.abs(refs) > 0.1]) * 0.01)
    assert ratio.min() < -0.99 and ratio.max() > 0.99


def test_sensor_noise_is_seeded_reproducible_and_draws_three_uniforms():
    """Same seed gives the same noise; it equals theta_r * per * rng.uniform(-1, 1, 3)."""
    r = np.array([0.5, -1.0, 0.25])
    a = SensorNoise(per=0.005, seed=42)
    b = SensorNoise(per=0.005, seed=42)
    xa = [a.sample(r) for _ in range(100)]
    xb = [b.sample(r) for _ in range(100)]
    np.testing.assert_array_equal(xa, xb)
    rng = np.random.default_rng(42)
    np.testing.assert_array_equal(xa, [r * 0.005 * rng.uniform(-1.0, 1.0, 3) for _ in range(100)])
    a.reset()
    np.testing.assert_array_equal(a.sample(r), xa[0])


def test_sensor_noise_injected_generator_and_reset():
    """An injected Generator is used as is, and reset restores its initial state."""
    gen = np.random.default_rng(9)
    noise = SensorNoise(per=0.002, rng=gen)
    r = np.ones(3)
    first = noise.sample(r)
    noise.sample(r)
    noise.reset()
    np.testing.assert_array_equal(noise.sample(r), first)
    np.testing.assert_array_equal(first, 0.002 * np.random.default_rng(9).uniform(-1, 1, 3))


def test_sensor_noise_zero_per_transparent():
    """Per = 0 adds exactly nothing: theta + noise == theta bit for bit."""
    noise = SensorNoise(per=0.0, seed=1)
    theta = np.array([0.3, -0.7, 1.1])
    for r in reference(np.arange(1000) * H):
        np.testing.assert_array_equal(theta + noise.sample(r), theta)


@pytest.mark.parametrize(
    ('kwargs', 'name'),
    [({'per': -0.001}, 'per'), ({'per': math.nan}, 'per'), ({'per': 0.01, 'seed': -1}, 'seed'),
     ({'per': 0.01, 'seed': 1.5}, 'seed')],
)
def test_sensor_noise_rejects_bad_config(kwargs, name):
    """SensorNoise and its config raise ValueError naming the parameter."""
    with pytest.raises(ValueError, match=name):
        SensorNoise(**kwargs)
    with pytest.raises(ValueError, match=name):
        SensorNoiseConfig(**kwargs)


def test_sensor_noise_rejects_bad_reference():
    """Sample raises ValueError naming theta_r for a non-finite or mis-shaped reference."""
    noise = SensorNoise(per=0.01, seed=0)
    for bad in ([0.0, math.nan, 0.0], [1.0, 2.0]):
        with pytest.raises(ValueError, match='theta_r'):
            noise.sample(bad)


def _held_rand(seed: int, n: int, n_hold: int, lo: float, hi: float) -> np.ndarray:
    """Independent reconstruction: one rng.uniform(lo, hi, 3) per hold interval, repeated."""
    rng = np.random.default_rng(seed)
    out = np.empty((n, 3))
    for k in range(n):
        if k % n_hold == 0:
            cur = rng.uniform(lo, hi, 3)
        out[k] = cur
    return out


@pytest.mark.parametrize(('hold', 'law', 'lo'), [
    (0.001, 'uniform_pm1', -1.0), (0.005, 'uniform_pm1', -1.0), (0.1, 'uniform_01', 0.0),
    (0.003, 'uniform_01', 0.0),
])
def test_sensor_noise_hold_and_law(hold, law, lo):
    """A draw of 3 uniforms of the law every hold/h steps, held; noise = current r * per * rand."""
    n, per = 700, 0.004
    refs = reference(np.arange(n) * H)
    noise = SensorNoise(per, 11, hold=hold, h=H, law=law)
    got = np.array([noise.sample(r) for r in refs])
    rand = _held_rand(11, n, round(hold / H), lo, 1.0)
    np.testing.assert_array_equal(got, refs * per * rand)
    assert noise.step == n
    if law == 'uniform_01':
        assert np.all(got * refs >= 0.0)  # rand >= 0: the noise has the sign of the reference


def test_sensor_noise_stream_independent_of_per():
    """The held rand (noise / (r per)) is the same for every per with one seed and hold."""
    refs = reference(np.arange(400) * H) + 2.0  # away from 0 so that the ratio is defined
    rands = []
    for per in (0.001, 0.01):
        noise = SensorNoise(per, 5, hold=0.01, h=H)
        rands.append(np.array([noise.sample(r) for r in refs]) / (refs * per))
    np.testing.assert_allclose(rands[0], rands[1], rtol=1e-14)
    np.testing.assert_allclose(rands[0][:10], np.repeat(rands[0][:1], 10, axis=0), rtol=1e-14)
    assert np.all(np.abs(rands[0][10] - rands[0][9]) > 1e-6)  # a new draw after 10 steps


@pytest.mark.parametrize('start', [0, 3, 7])
def test_sensor_noise_trajectory_equals_sample_calls(start):
    """trajectory(r) equals successive sample(r) bitwise (also mid-interval) and keeps state."""
    refs = reference(np.arange(200) * H)
    a = SensorNoise(0.01, 2, hold=0.007, h=H)
    b = SensorNoise(0.01, 2, hold=0.007, h=H)
    for r in refs[:start]:
        a.sample(r)
        b.sample(r)
    traj = a.trajectory(refs[start:150])
    np.testing.assert_array_equal(traj, [b.sample(r) for r in refs[start:150]])
    np.testing.assert_array_equal(a.sample(refs[150]), b.sample(refs[150]))


def test_sensor_noise_set_per_keeps_stream_and_reset_restarts():
    """set_per changes the level only (hold phase and draws kept); reset restarts at step 0."""
    refs = reference(np.arange(60) * H)
    a = SensorNoise(0.01, 4, hold=0.02, h=H)
    b = SensorNoise(0.01, 4, hold=0.02, h=H)
    for r in refs[:25]:
        a.sample(r)
        b.sample(r)
    a.set_per(0.03)
    np.testing.assert_allclose([a.sample(r) for r in refs[25:]],
                               [3.0 * b.sample(r) for r in refs[25:]], rtol=1e-15)
    first = SensorNoise(0.01, 4, hold=0.02, h=H).sample(refs[0])
    a.reset()
    a.set_per(0.01)
    np.testing.assert_array_equal(a.sample(refs[0]), first)


@pytest.mark.parametrize(('kwargs', 'name'), [
    ({'hold': 0.0015}, 'hold'), ({'hold': 0.0}, 'hold'), ({'hold': math.inf}, 'hold'),
    ({'law': 'gauss'}, 'law'), ({'h': -1.0}, 'h'),
])
def test_sensor_noise_rejects_bad_hold_or_law(kwargs, name):
    """A hold that is not a positive multiple of h, or an unknown law, is rejected by name."""
    with pytest.raises(ValueError, match=name):
        SensorNoiseConfig(0.01, 0, **kwargs)
    with pytest.raises(ValueError, match=name):
        SensorNoise(0.01, 0, **kwargs)
