"""The reference trajectory core (fost_controller.core.trajectory), without ROS.

The cubic Hermite curve is checked against ``scipy.interpolate.CubicHermiteSpline`` (positions
and first derivative), the finite-difference knot velocities against ``numpy.gradient``'s
second-order formula and against the exact derivative of a parabola; the schedule's starting
knot, replacement, future and past starts against splines built independently from the knots
they must produce.
"""

from __future__ import annotations

import numpy as np
import pytest
from fost_controller.core.trajectory import (
    HermiteTrajectory,
    ReferenceSchedule,
    TrajectoryError,
    finite_difference_velocities,
    validate_points,
)
from scipy.interpolate import CubicHermiteSpline

JOINTS = ('joint1', 'joint2', 'joint3')
S = 1_000_000_000  # ns per s


def random_knots(rng: np.random.Generator, m: int = 6, n: int = 3) -> tuple[np.ndarray, ...]:
    """Return strictly increasing times and random positions and velocities."""
    t = np.cumsum(rng.uniform(0.05, 0.7, m))
    return t, rng.normal(size=(m, n)), rng.normal(size=(m, n))


def test_hermite_equals_scipy_spline() -> None:
    """Positions and velocities between the knots equal scipy's CubicHermiteSpline."""
    rng = np.random.default_rng(3)
    t, p, v = random_knots(rng)
    curve = HermiteTrajectory(t, p, v)
    oracle = CubicHermiteSpline(t, p, v, axis=0)
    for tq in np.linspace(t[0], t[-1], 257)[:-1]:
        pos, vel = curve.sample(float(tq))
        np.testing.assert_allclose(pos, oracle(tq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(vel, oracle(tq, 1), rtol=0, atol=1e-10)


def test_hermite_holds_outside_the_knots() -> None:
    """Before the first knot the first position, after the last the last one, velocity 0."""
    rng = np.random.default_rng(4)
    t, p, v = random_knots(rng)
    curve = HermiteTrajectory(t, p, v)
    pos, vel = curve.sample(t[-1] + 5.0)
    np.testing.assert_array_equal(pos, p[-1])
    np.testing.assert_array_equal(vel, np.zeros(3))
    pos, vel = curve.sample(t[0] - 1.0)
    np.testing.assert_array_equal(pos, p[0])
    np.testing.assert_array_equal(vel, np.zeros(3))
    pos, vel = curve.sample(float(t[2]))
    np.testing.assert_allclose(pos, p[2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, v[2], rtol=0, atol=1e-10)


def test_hermite_refuses_bad_knots() -> None:
    """Non-increasing times, NaN and shape mismatches are refused with their counter key."""
    with pytest.raises(TrajectoryError, match='increase strictly') as e:
        HermiteTrajectory([0.0, 1.0, 1.0], np.zeros((3, 1)), np.zeros((3, 1)))
    assert e.value.key == 'times'
    with pytest.raises(TrajectoryError) as e:
        HermiteTrajectory([0.0, 1.0], [[0.0], [np.nan]], np.zeros((2, 1)))
    assert e.value.key == 'nonfinite'
    with pytest.raises(TrajectoryError) as e:
        HermiteTrajectory([0.0, 1.0], np.zeros((2, 2)), np.zeros((2, 1)))
    assert e.value.key == 'length'


def test_finite_difference_velocities() -> None:
    """Interior knots: numpy.gradient's second-order formula, exact on a parabola; ends fixed."""
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.1, 0.9, 7))
    p = rng.normal(size=(7, 2))
    v0 = np.array([0.3, -0.4])
    v = finite_difference_velocities(t, p, v0)
    np.testing.assert_allclose(v[1:-1], np.gradient(p, t, axis=0)[1:-1], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(v[0], v0)
    np.testing.assert_array_equal(v[-1], np.zeros(2))
    q = 1.5 * t**2 - 2.0 * t + 0.25  # a parabola: the derivative 3 t - 2, exactly
    vq = finite_difference_velocities(t, q[:, None], np.zeros(1))
    np.testing.assert_allclose(vq[1:-1, 0], 3.0 * t[1:-1] - 2.0, rtol=0, atol=1e-12)


def test_validate_points_maps_names_and_refuses() -> None:
    """Names in any order map to the joint order; each malformed message names its reason."""
    pts = validate_points(['joint3', 'joint1', 'joint2'], JOINTS, [0.5, 1.0],
                          [[3.0, 1.0, 2.0], [30.0, 10.0, 20.0]], [[], []])
    np.testing.assert_array_equal(pts.positions, [[1.0, 2.0, 3.0], [10.0, 20.0, 30.0]])
    assert pts.velocities is None
    pts = validate_points(JOINTS[::-1], JOINTS, [1.0], [[3.0, 2.0, 1.0]], [[0.3, 0.2, 0.1]])
    np.testing.assert_array_equal(pts.velocities, [[0.1, 0.2, 0.3]])
    ok = (list(JOINTS), [0.5, 1.0], [[0.0] * 3, [1.0] * 3], [[], []])
    bad = {
        'names': [(['joint1', 'joint2', 'elbow'], *ok[1:]),
                  (['joint1', 'joint1', 'joint3'], *ok[1:]),
                  (['joint1', 'joint2'], ok[1], [[0.0] * 2, [1.0] * 2], ok[3])],
        'times': [(ok[0], [1.0, 0.5], *ok[2:]), (ok[0], [0.5, 0.5], *ok[2:]),
                  (ok[0], [-0.1, 0.5], *ok[2:])],
        'nonfinite': [(ok[0], [0.5, np.nan], *ok[2:]),
                      (ok[0], ok[1], [[0.0] * 3, [1.0, np.inf, 1.0]], ok[3]),
                      (ok[0], ok[1], ok[2], [[0.0] * 3, [np.nan] * 3])],
        'length': [(ok[0], ok[1], [[0.0] * 3, [1.0] * 2], ok[3]),
                   (ok[0], ok[1], ok[2], [[0.0] * 3, []]),
                   (ok[0], ok[1], ok[2], [[0.0] * 3, [0.0] * 2]),
                   (ok[0], [0.5], ok[2], [[]])],
        'empty': [(ok[0], [], [], [])],
    }
    for key, cases in bad.items():
        for case in cases:
            with pytest.raises(TrajectoryError) as e:
                validate_points(case[0], JOINTS, *case[1:])
            assert e.value.key == key, (key, case)
            assert str(e.value)


def test_schedule_starts_from_the_held_point() -> None:
    """A trajectory starts at the current reference (position, velocity) and is then held."""
    sched = ReferenceSchedule(3)
    assert sched.sample(0) is None
    q0 = np.array([0.1, -0.2, 0.3])
    sched.hold(q0, None, 1 * S, 'first_state')
    pt = sched.sample(2 * S)
    np.testing.assert_array_equal(pt.position, q0)
    assert pt.source == 'first_state'
    times = [0.5, 1.5]
    pos = [[0.5, 0.0, 0.0], [1.0, 1.0, -1.0]]
    vel = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    pts = validate_points(JOINTS, JOINTS, times, pos, vel)
    assert sched.accept(pts, 0, 2 * S) == 3  # zero stamp: starts now, from the held q0
    oracle = CubicHermiteSpline([0.0, *times], [q0, *pos], [np.zeros(3), *vel], axis=0)
    for tq in np.linspace(0.0, 1.5, 61)[:-1]:
        pt = sched.sample(2 * S + round(tq * S))
        np.testing.assert_allclose(pt.position, oracle(tq), rtol=0, atol=1e-9)
        np.testing.assert_allclose(pt.velocity, oracle(tq, 1), rtol=0, atol=1e-7)
        assert pt.source == 'trajectory'
    end = sched.sample(10 * S)
    np.testing.assert_array_equal(end.position, pos[-1])
    np.testing.assert_array_equal(end.velocity, np.zeros(3))
    assert end.source == 'trajectory_end'


def test_new_trajectory_replaces_the_rest() -> None:
    """A second message replaces the first from its start; a future start waits for it."""
    sched = ReferenceSchedule(1)
    sched.hold([0.0], None, 0, 'first_state')
    first = validate_points(['j'], ['j'], [0.0, 2.0], [[0.0], [2.0]], [[1.0], [1.0]])
    sched.accept(first, 0, 0)  # starts now (t = 0), first point at 0: no starting knot
    # a second trajectory stamped 1.5 s (future at reception t = 0.5 s)
    second = validate_points(['j'], ['j'], [1.0], [[-1.0]], [[]])
    sched.accept(second, round(1.5 * S), round(0.5 * S))
    p1 = sched.sample(round(1.0 * S))
    assert p1.position[0] == pytest.approx(1.0, abs=1e-9)  # still the first (p = t here)
    here = sched.sample(round(1.5 * S) - 1)
    assert here.position[0] == pytest.approx(1.5, abs=1e-8)
    oracle = CubicHermiteSpline([0.0, 1.0], [[1.5], [-1.0]], [[1.0], [0.0]], axis=0)
    for tq in (0.0, 0.25, 0.5, 0.99):
        pt = sched.sample(round((1.5 + tq) * S))
        assert pt.position[0] == pytest.approx(oracle(tq)[0], abs=1e-9)
        assert pt.source == 'trajectory'
    assert sched.sample(3 * S).position[0] == -1.0
    # a held point replaces the rest too
    sched.hold([0.7], [0.0], round(2.0 * S), 'latest')
    assert sched.sample(3 * S).position[0] == 0.7 and sched.sample(3 * S).source == 'latest'
    assert sched.sample(round(1.9 * S)).source == 'trajectory'


def test_queued_future_pieces_keep_the_present_one() -> None:
    """Two pieces queued for later leave the one in effect now in place until the first starts."""
    sched = ReferenceSchedule(1)
    sched.hold([0.3], None, 0, 'first_state')
    later = validate_points(['j'], ['j'], [0.0, 1.0], [[1.0], [2.0]], [[0.0], [0.0]])
    sched.accept(later, 2 * S, round(0.5 * S))  # from 2 s, received at 0.5 s
    sched.hold([5.0], None, 4 * S, 'latest', now_ns=round(0.6 * S))  # from 4 s, set at 0.6 s
    sched.accept(later, 6 * S, round(0.7 * S))  # from 6 s, received at 0.7 s
    for t, (value, source) in ((1.0, (0.3, 'first_state')), (2.0, (1.0, 'trajectory')),
                               (3.5, (2.0, 'trajectory_end')), (4.5, (5.0, 'latest')),
                               (6.0, (1.0, 'trajectory')), (9.0, (2.0, 'trajectory_end'))):
        pt = sched.sample(round(t * S))
        assert pt is not None and (pt.position[0], pt.source) == (value, source), t
    # time moving on: the spent pieces are dropped, so the schedule stays bounded (the piece
    # in effect and the one it replaced, for a sample just before now)
    for k in range(1000):
        sched.hold([float(k)], None, (10 + k) * S, 'latest')
    assert len(sched._entries) == 2 and sched.sample(1009 * S).position[0] == 999.0


def test_past_start_drops_elapsed_points_or_refuses() -> None:
    """A stamp in the past skips the elapsed points; one whose points all passed is refused."""
    sched = ReferenceSchedule(1)
    sched.hold([0.0], None, 0, 'first_state')
    pts = validate_points(['j'], ['j'], [0.5, 1.0, 2.0], [[5.0], [1.0], [2.0]],
                          [[0.0], [0.0], [0.0]])
    assert sched.accept(pts, 1 * S, round(1.8 * S)) == 3  # now is 0.8 s into it: 0.5 passed
    oracle = CubicHermiteSpline([0.8, 1.0, 2.0], [[0.0], [1.0], [2.0]], np.zeros((3, 1)),
                                axis=0)
    for tq in (0.8, 1.0, 1.5, 1.99):
        pt = sched.sample(round((1.0 + tq) * S))
        assert pt.position[0] == pytest.approx(oracle(tq)[0], abs=1e-9)
    with pytest.raises(TrajectoryError, match='in the past') as e:
        sched.accept(pts, 1 * S, 4 * S)
    assert e.value.key == 'past'
    assert sched.sample(5 * S).position[0] == 2.0  # the refused one changed nothing
    with pytest.raises(TrajectoryError) as e:
        ReferenceSchedule(1).accept(pts, 0, 0)  # nothing to start from, first point at 0.5 s
    assert e.value.key == 'empty'
