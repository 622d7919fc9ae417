"""ROS-free joint trajectory interpolation (what a joint_trajectory_controller does).

Semantics follow trajectory_msgs/JointTrajectory as ros2_control interprets it: the first
segment starts from the current joint positions at `start_time`; positions only -> linear
interpolation; positions + velocities on every point -> cubic Hermite (start velocity = the
current velocity, 0 if unknown); after the last point the follower holds it at zero velocity.
A first point with time_from_start == 0 replaces the current state (no start segment).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.common.arrays import finite_vector


@dataclass(frozen=True)
class TrajectoryPoint:
    """One waypoint: positions [rad], optional velocities [rad/s], time from start [s]."""

    positions: Sequence[float]
    time_from_start: float
    velocities: Sequence[float] | None = None


def _as_point(p) -> TrajectoryPoint:
    if isinstance(p, TrajectoryPoint):
        return p
    if isinstance(p, Mapping):
        try:
            return TrajectoryPoint(p["positions"], p["time_from_start"], p.get("velocities"))
        except KeyError as exc:
            raise ValueError(f"trajectory point is missing {exc.args[0]!r}") from None
    if isinstance(p, Sequence) and len(p) in (2, 3):
        return TrajectoryPoint(*p)
    raise ValueError(f"cannot interpret trajectory point {p!r}")


class TrajectoryFollower:
    """Samples a joint trajectory at any (sim) time.

    Args:
        joint_names: joints the trajectory drives (unique).
        points: TrajectoryPoint, mapping {positions, velocities?, time_from_start} or
            (positions, time_from_start[, velocities]) tuples; strictly increasing times.
        start_time: time [s] at which time_from_start = 0.
        current_positions: joint positions [rad] at start_time, same order as joint_names.
        current_velocities: optional joint velocities at start_time (cubic mode only).
        allowed_names: if given, every joint name must be in it.
        limits: optional name -> (lower, upper) position limits every point must respect.
    Raises:
        ValueError with a human-readable reason on any malformed input.
    """

    def __init__(self, joint_names: Sequence[str], points: Sequence, start_time: float,
                 current_positions: Sequence[float],
                 current_velocities: Sequence[float] | None = None,
                 allowed_names: Sequence[str] | None = None,
                 limits: Mapping[str, tuple[float, float]] | None = None):
        names = [str(n) for n in joint_names]
        if not names:
            raise ValueError("trajectory has no joint names")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"duplicate joint names: {dup}")
        if allowed_names is not None:
            unknown = [n for n in names if n not in set(allowed_names)]
            if unknown:
                raise ValueError(f"unknown joint names: {unknown}")
        if not math.isfinite(float(start_time)):
            raise ValueError("start_time must be finite")
        pts = [_as_point(p) for p in points]
        if not pts:
            raise ValueError("trajectory has no points")
        n = len(names)
        self.joint_names: tuple[str, ...] = tuple(names)
        self.start_time = float(start_time)
        q0 = finite_vector(current_positions, n, "current positions")

        times, pos, vel = [], [], []
        has_vel = [p.velocities is not None and len(p.velocities) > 0 for p in pts]
        if any(has_vel) and not all(has_vel):
            raise ValueError("velocities must be given for all points or for none")
        self.cubic = all(has_vel)
        prev = -math.inf
        for i, p in enumerate(pts):
            t = float(p.time_from_start)
            if not math.isfinite(t) or t < 0:
                raise ValueError(f"point {i}: time_from_start must be finite and >= 0, got {t}")
            if t <= prev:
                raise ValueError(
                    f"point {i}: time_from_start {t} s is not after the previous point ({prev} s)"
                )
            prev = t
            q = finite_vector(p.positions, n, f"point {i} positions")
            if limits is not None:
                for name, value in zip(names, q):
                    if name in limits:
                        lo, hi = limits[name]
                        if not lo - 1e-9 <= value <= hi + 1e-9:
                            raise ValueError(
                                f"point {i}: {name} = {value:.4f} outside [{lo:.4f}, {hi:.4f}]"
                            )
            times.append(t)
            pos.append(q)
            vel.append(finite_vector(p.velocities, n, f"point {i} velocities")
                       if self.cubic else np.zeros(n))

        if times[0] > 0.0:  # start segment from the current state
            v0 = (np.zeros(n) if current_velocities is None or not self.cubic
                  else finite_vector(current_velocities, n, "current velocities"))
            times.insert(0, 0.0)
            pos.insert(0, q0)
            vel.insert(0, v0)
        self._t = np.asarray(times)
        self._q = np.asarray(pos)
        self._v = np.asarray(vel)

    @property
    def end_time(self) -> float:
        """Absolute time [s] of the last point."""
        return self.start_time + float(self._t[-1])

    def done(self, t: float) -> bool:
        """True once `t` has reached the last point's time."""
        return t >= self.end_time

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Target (positions, velocities) at absolute time `t` [s]."""
        tau = float(t) - self.start_time
        if tau <= self._t[0]:
            return self._q[0].copy(), (self._v[0].copy() if tau == self._t[0]
                                       else np.zeros_like(self._q[0]))
        if tau >= self._t[-1]:
            return self._q[-1].copy(), np.zeros_like(self._q[-1])
        i = int(np.searchsorted(self._t, tau, side="right")) - 1
        t0, t1 = self._t[i], self._t[i + 1]
        h = t1 - t0
        s = (tau - t0) / h
        q0, q1 = self._q[i], self._q[i + 1]
        if not self.cubic:
            return q0 + s * (q1 - q0), (q1 - q0) / h
        v0, v1 = self._v[i], self._v[i + 1]
        # Cubic Hermite basis on s in [0, 1]; velocities scaled by the segment length h.
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        d00, d10 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1
        d01, d11 = -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        v = (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1
        return q, v
