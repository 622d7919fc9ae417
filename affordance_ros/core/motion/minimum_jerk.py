"""Minimum-jerk point-to-point profiles (Flash & Hogan 1985), in joint space.

    x(tau) = x0 + (x1 - x0) s(tau),   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = t / T

starts and ends at rest (zero velocity and acceleration at both ends); its speed peaks at
tau = 1/2 at 15/8 = 1.875 times the mean speed |x1 - x0| / T. Pure numpy; times in seconds,
positions in the caller's unit (rad for joints, m for Cartesian points).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

PEAK_TO_MEAN_SPEED = 1.875
"""Peak over mean speed of a minimum-jerk profile: max ds/dtau = s'(1/2) = 15/8."""

PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)
"""max |d2s/dtau2| = 10 / sqrt(3) ~= 5.774, at tau = 1/2 -+ sqrt(3)/6."""


def profile(tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s, ds/dtau, d2s/dtau2) of the normalised profile; tau is clipped to [0, 1]."""
    t = np.clip(np.asarray(tau, float), 0.0, 1.0)
    t2 = t * t
    s = t2 * t * (10.0 - 15.0 * t + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - t) ** 2
    dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    return s, ds, dds


def duration_for_peak_speed(distance: float, peak_speed: float,
                            min_duration: float = 0.0, max_duration: float = math.inf) -> float:
    """Duration T [s] of a minimum-jerk move of length `distance` whose peak speed is
    `peak_speed` (T = 1.875 distance / peak_speed), clipped to [min_duration, max_duration]
    (a zero or negative speed gives max_duration)."""
    if distance < 0 or not math.isfinite(distance):
        raise ValueError(f"distance must be finite and >= 0, got {distance}")
    if min_duration > max_duration:
        raise ValueError("min_duration > max_duration")
    if peak_speed <= 0:
        t = max_duration
    else:
        t = PEAK_TO_MEAN_SPEED * distance / peak_speed
    t = min(max(t, min_duration), max_duration)
    if not math.isfinite(t) or t <= 0:
        raise ValueError(f"no finite positive duration for distance {distance}, "
                         f"speed {peak_speed} (set max_duration / min_duration)")
    return t


@dataclass(frozen=True)
class MinimumJerkSegment:
    """One minimum-jerk move from `start` to `end` (vectors) over [t0, t0 + duration]."""

    start: np.ndarray
    end: np.ndarray
    duration: float  # [s] > 0
    t0: float = 0.0  # [s] start time

    def __post_init__(self):
        a = np.atleast_1d(np.asarray(self.start, float))
        b = np.atleast_1d(np.asarray(self.end, float))
        if a.shape != b.shape:
            raise ValueError(f"start {a.shape} and end {b.shape} differ in shape")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be finite and > 0, got {self.duration}")
        object.__setattr__(self, "start", a)
        object.__setattr__(self, "end", b)

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    @property
    def peak_speed(self) -> np.ndarray:
        """Per-coordinate peak |velocity| (at mid-time)."""
        return PEAK_TO_MEAN_SPEED * np.abs(self.end - self.start) / self.duration

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at time(s) t; arrays of shape (len(t), n) for a
        vector t, (n,) for a scalar. Before t0 / after t1 the segment rests at start / end."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, float))
        tau = (tt - self.t0) / self.duration
        s, ds, dds = profile(tau)
        inside = (tau > 0) & (tau < 1)
        ds, dds = ds * inside, dds * inside
        delta = self.end - self.start
        pos = self.start + s[:, None] * delta
        vel = (ds / self.duration)[:, None] * delta
        acc = (dds / self.duration**2)[:, None] * delta
        if scalar:
            return pos[0], vel[0], acc[0]
        return pos, vel, acc


def minimum_jerk(start: Sequence[float], end: Sequence[float], duration: float,
                 t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shortcut: MinimumJerkSegment(start, end, duration).sample(t)."""
    return MinimumJerkSegment(np.asarray(start, float), np.asarray(end, float),
                              float(duration)).sample(t)


def sample_times(duration: float, dt: float) -> np.ndarray:
    """0, dt, 2 dt, ..., duration (the last sample exactly at `duration`)."""
    if not (dt > 0 and duration > 0):
        raise ValueError("duration and dt must be > 0")
    n = max(1, int(math.ceil(duration / dt - 1e-9)))
    return np.linspace(0.0, duration, n + 1)
