"""TrajectoryFollower: hand-computed interpolation values, hold at the end, input validation."""

import math

import numpy as np
import pytest

from affordance_ros.core.sim.trajectory_follower import TrajectoryFollower, TrajectoryPoint

NAMES = ["a", "b"]


def linear():
    # Starts at t = 1 s from q = (0, 0); points at +1 s and +3 s.
    return TrajectoryFollower(NAMES, [([1.0, 2.0], 1.0), ([1.0, 0.0], 3.0)], 1.0, [0.0, 0.0])


def test_linear_values_and_hold():
    f = linear()
    assert not f.cubic
    q, v = f.sample(1.5)
    np.testing.assert_allclose(q, [0.5, 1.0])
    np.testing.assert_allclose(v, [1.0, 2.0])
    q, v = f.sample(3.0)  # halfway through the second segment
    np.testing.assert_allclose(q, [1.0, 1.0])
    np.testing.assert_allclose(v, [0.0, -1.0])
    q, v = f.sample(10.0)
    np.testing.assert_allclose(q, [1.0, 0.0])
    np.testing.assert_allclose(v, [0.0, 0.0])
    q, v = f.sample(0.0)  # before the start: hold the start state
    np.testing.assert_allclose(q, [0.0, 0.0])
    np.testing.assert_allclose(v, [0.0, 0.0])
    assert f.end_time == pytest.approx(4.0)
    assert not f.done(3.99) and f.done(4.0)


def test_cubic_hermite_values():
    # q: 0 -> 1 in 2 s, zero end velocities: q(s) = 3 s^2 - 2 s^3.
    f = TrajectoryFollower(["j"], [{"positions": [1.0], "velocities": [0.0],
                                    "time_from_start": 2.0}], 0.0, [0.0])
    assert f.cubic
    q, v = f.sample(1.0)
    assert q[0] == pytest.approx(0.5) and v[0] == pytest.approx(0.75)
    q, _ = f.sample(0.5)
    assert q[0] == pytest.approx(0.15625)
    # End velocity 1 rad/s adds h11 * h * v1 = (s^3 - s^2) * 2 at s = 0.5 -> -0.25.
    f = TrajectoryFollower(["j"], [TrajectoryPoint([1.0], 2.0, [1.0])], 0.0, [0.0])
    assert f.sample(1.0)[0][0] == pytest.approx(0.25)
    assert f.sample(2.0 - 1e-9)[1][0] == pytest.approx(1.0, abs=1e-6)
    # Current velocity is the start tangent: q(1) = 0.5 + h10 * h * v0 = 0.5 + 0.125 * 2 * 2.
    f = TrajectoryFollower(["j"], [([1.0], 2.0, [0.0])], 0.0, [0.0], current_velocities=[2.0])
    assert f.sample(1.0)[0][0] == pytest.approx(1.0)


def test_first_point_at_zero_replaces_current_state():
    f = TrajectoryFollower(["j"], [([5.0], 0.0), ([7.0], 2.0)], 0.0, [0.0])
    assert f.sample(0.0)[0][0] == pytest.approx(5.0)
    assert f.sample(1.0)[0][0] == pytest.approx(6.0)


@pytest.mark.parametrize(
    "names, points, kwargs, message",
    [
        (["a", "a"], [([0, 0], 1.0)], {}, "duplicate"),
        ([], [], {}, "no joint names"),
        (NAMES, [], {}, "no points"),
        (NAMES, [([0, math.nan], 1.0)], {}, "NaN"),
        (NAMES, [([0, 0, 0], 1.0)], {}, "expected 2"),
        (NAMES, [([0, 0], 2.0), ([0, 0], 1.0)], {}, "not after"),
        (NAMES, [([0, 0], 1.0), ([0, 0], 1.0)], {}, "not after"),
        (NAMES, [([0, 0], -1.0)], {}, ">= 0"),
        (NAMES, [([0, 0], math.inf)], {}, "finite"),
        (NAMES, [([0, 0], 1.0, [0, 0]), ([0, 0], 2.0)], {}, "all points"),
        (NAMES, [([0, 0], 1.0)], {"allowed_names": ["a"]}, "unknown joint"),
        (NAMES, [([0, 3.0], 1.0)], {"limits": {"b": (-1.0, 1.0)}}, "outside"),
    ],
)
def test_rejects_bad_input(names, points, kwargs, message):
    with pytest.raises(ValueError, match=message):
        TrajectoryFollower(names, points, 0.0, [0.0] * len(names), **kwargs)


def test_rejects_bad_current_state():
    with pytest.raises(ValueError, match="current positions"):
        TrajectoryFollower(NAMES, [([0, 0], 1.0)], 0.0, [0.0])
