"""Minimum-jerk profiles: boundary conditions, peak speed at mid-time, duration vs speed."""

import math

import numpy as np
import pytest

from affordance_ros.core.motion.minimum_jerk import (
    PEAK_ACCELERATION,
    PEAK_TO_MEAN_SPEED,
    MinimumJerkSegment,
    duration_for_peak_speed,
    minimum_jerk,
    profile,
    sample_times,
)


def test_profile_formula_and_boundaries():
    tau = np.linspace(0, 1, 101)
    s, ds, dds = profile(tau)
    np.testing.assert_allclose(s, 10 * tau**3 - 15 * tau**4 + 6 * tau**5, atol=1e-12)
    assert s[0] == 0 and s[-1] == pytest.approx(1.0)
    for arr in (ds, dds):
        assert arr[0] == pytest.approx(0, abs=1e-12) and arr[-1] == pytest.approx(0, abs=1e-12)
    assert np.all(np.diff(s) > 0)  # monotonic
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)  # point-symmetric about mid
    assert ds.max() == pytest.approx(PEAK_TO_MEAN_SPEED) and tau[ds.argmax()] == 0.5
    assert np.abs(dds).max() == pytest.approx(PEAK_ACCELERATION, rel=1e-3)
    s_out, ds_out, _ = profile([-0.5, 1.5])  # clipped outside [0, 1]
    np.testing.assert_allclose(s_out, [0, 1])
    np.testing.assert_allclose(ds_out, [0, 0])


def test_segment_rest_to_rest_and_peak_velocity():
    x0, x1, T = np.array([0.2, -1.0, 0.0]), np.array([1.2, 0.5, 0.0]), 1.6
    seg = MinimumJerkSegment(x0, x1, T, t0=0.3)
    for t in (seg.t0, seg.t1):
        _, v, a = seg.sample(t)
        np.testing.assert_allclose(v, 0, atol=1e-12)
        np.testing.assert_allclose(a, 0, atol=1e-12)
    np.testing.assert_allclose(seg.sample(seg.t0)[0], x0)
    np.testing.assert_allclose(seg.sample(seg.t1)[0], x1)
    np.testing.assert_allclose(seg.sample(seg.t1 + 1)[0], x1)  # rests after the end
    np.testing.assert_allclose(seg.sample(0.0)[0], x0)  # and before the start
    ts = np.linspace(seg.t0, seg.t1, 2001)
    q, v, a = seg.sample(ts)
    speed = np.abs(v[:, 0])
    assert ts[speed.argmax()] == pytest.approx(seg.t0 + T / 2, abs=1e-3)
    mean = np.abs(x1 - x0) / T
    np.testing.assert_allclose(np.abs(seg.sample(seg.t0 + T / 2)[1]), 1.875 * mean)
    np.testing.assert_allclose(seg.peak_speed, 1.875 * mean)
    np.testing.assert_allclose(seg.sample(seg.t0 + T / 2)[0], (x0 + x1) / 2)
    np.testing.assert_allclose(seg.sample(seg.t0 + T / 2)[2], 0, atol=1e-12)
    # velocity and acceleration are the derivatives of position
    np.testing.assert_allclose(np.gradient(q[:, 1], ts), v[:, 1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(v[:, 1], ts), a[:, 1], atol=2e-2)


def test_duration_follows_speed():
    d = 0.25
    for v in (0.1, 0.3, 0.7):
        t = duration_for_peak_speed(d, v)
        assert t == pytest.approx(1.875 * d / v)
        _, vel, _ = minimum_jerk([0.0], [d], t, t / 2)
        assert vel[0] == pytest.approx(v)
    assert duration_for_peak_speed(d, 0.0, 0.4, 4.0) == 4.0  # V -> 0: the slowest move
    assert duration_for_peak_speed(d, 1e-6, 0.4, 4.0) == 4.0
    assert duration_for_peak_speed(d, 50.0, 0.4, 4.0) == 0.4
    # halving the speed doubles the duration
    assert duration_for_peak_speed(d, 0.2) == pytest.approx(2 * duration_for_peak_speed(d, 0.4))
    with pytest.raises(ValueError):
        duration_for_peak_speed(d, 0.0)  # no upper bound
    with pytest.raises(ValueError):
        duration_for_peak_speed(-1.0, 0.3)
    with pytest.raises(ValueError):
        MinimumJerkSegment(np.zeros(2), np.ones(3), 1.0)
    with pytest.raises(ValueError):
        MinimumJerkSegment(np.zeros(2), np.ones(2), 0.0)


def test_sample_times_end_exactly():
    ts = sample_times(1.0, 0.3)
    assert ts[0] == 0 and ts[-1] == 1.0 and np.all(np.diff(ts) <= 0.3 + 1e-12)
    assert len(sample_times(0.6, 0.2)) == 4
    assert math.isclose(sample_times(0.05, 1 / 60)[-1], 0.05)
