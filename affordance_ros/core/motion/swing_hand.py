"""swing-hand, the innate behaviour of the paper (Sec. III-A): reach to the object, pull back.

Geometry (world = robot base frame, metres). The approach direction is the horizontal unit
vector d(alpha) = (cos alpha, sin alpha, 0): alpha [rad] is the azimuth of the palm's motion
on the reach, measured in the table plane from +x (alpha = 0: straight out from the robot
towards the far side of the table; alpha > 0 turns it counter-clockwise seen from above).
During the swing the palm faces along d (palm_center +z = d), its fingers point along d x z
(horizontal, to the robot's right for alpha = 0) and the thumb is on top, so closing fingers
wrap around the object in the table plane. Waypoints of the palm centre, with c the object
centre and h the reach height (c_z, raised to table_height + palm_clearance):

    start    c - (half_extent + approach_distance) d     the swing's rest pose
    through  c + overshoot d                             palm swung through the object centre
    carry    c - withdraw_distance d + withdraw_lift z   pulled back towards the robot, lifted

(each shifted by grasp_offset against the finger direction, so the object centre sits
between the palm centre and the finger bases).

Timing. Phases: prepare (current pose -> start, `prepare_duration`, direction NONE), reach
(start -> through, TOWARDS_OBJECT), withdraw (through -> carry, TOWARDS_SELF), hold (still,
NONE). The prepare move is a minimum-jerk segment in joint space to a pose `prepare_clearance`
above the object's top, then a straight line down onto the start pose (a joint move straight
to the start pose would arc the hand through tall objects at the spot). Reach and withdraw are
minimum-jerk in time along straight palm lines at the fixed palm orientation, resolved into
joint space by IK at every trajectory point (a joint-space straight line between the two
IK solutions would sag ~1.5 cm mid-way, into the table): positions from IK continuation,
velocities from the Jacobian, so each move starts and ends at rest. **V** is the palm's peak
Cartesian speed on the reach [m/s]: for a minimum-jerk line of length L it is reached at
mid-time, T_reach = 1.875 L / V, clipped to [min_swing_duration, max_swing_duration] (and
lengthened if a joint would exceed 90 % of its velocity limit), so V -> 0 gives the slowest
swing (max_swing_duration); `reach_peak_speed` reports the speed actually planned. The
withdraw's palm peak speed is withdraw_speed_ratio x V, with the same bounds.

A `SwingHandPlan` holds no simulator or ROS reference: the motion_controller node sends
`trajectory_points()` as one JointTrajectory and samples phases / directions by time; batch
runs feed the same points to `SimCell.follow_trajectory`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from affordance_ros.core.cell.geometry import frame_from_axes, matrix_to_quaternion
from affordance_ros.core.cell.hand import ARM_JOINT_NAMES, FIST, OPEN_HAND, hand_vector
from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.motion.minimum_jerk import (
    PEAK_TO_MEAN_SPEED,
    MinimumJerkSegment,
    duration_for_peak_speed,
    profile,
    sample_times,
)
from affordance_ros.core.perception.tactile import TouchState

BEHAVIOR_NAME = "swing_hand"


class Direction(IntEnum):
    """Movement direction; values match affordance_interfaces/HandState DIRECTION_*."""

    NONE = 0
    TOWARDS_OBJECT = 1
    TOWARDS_SELF = 2


class PlanningError(ValueError):
    """The behaviour cannot be planned (bad parameter, unreachable waypoint)."""


@dataclass(frozen=True)
class Phase:
    name: str  # "prepare", "reach", "withdraw", "hold"
    start: float  # [s] from the plan's start
    end: float  # [s]
    direction: Direction

    @property
    def duration(self) -> float:
        return self.end - self.start


def approach_frame(alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d, finger direction, palm orientation xyzw) for approach azimuth alpha [rad]."""
    d = np.array([math.cos(alpha), math.sin(alpha), 0.0])
    fingers = np.cross(d, [0.0, 0.0, 1.0])
    orientation = matrix_to_quaternion(frame_from_axes(d, fingers))
    return d, fingers, orientation


@dataclass
class SwingHandPlan:
    """A planned swing-hand execution (times in seconds from the plan's start).

    `times`, `positions`, `velocities` are the arm trajectory samples (t = 0 is the start
    configuration; `trajectory_points()` leaves it out), `palm_positions` the planned palm
    centre at those times (FK)."""

    speed: float  # V requested [m/s]
    alpha: float  # [rad]
    hand_clenched: bool
    reflex_disable_time: float  # [s] from the plan's start, < 0 = never
    object_position: np.ndarray  # (3,) [m] object centre aimed at
    approach_direction: np.ndarray  # (3,) d(alpha)
    palm_orientation: np.ndarray  # (4,) xyzw, held during reach and withdraw
    waypoints: dict[str, np.ndarray]  # palm-centre positions: start, through, carry
    configurations: dict[str, np.ndarray]  # arm angles: initial, start, through, carry
    phases: tuple[Phase, ...]
    times: np.ndarray  # (N,) [s]
    positions: np.ndarray  # (N, 7) [rad]
    velocities: np.ndarray  # (N, 7) [rad/s]
    palm_positions: np.ndarray  # (N, 3) [m]
    reach_peak_speed: float  # [m/s] palm peak speed of the planned reach (= V unless clipped)
    withdraw_peak_speed: float  # [m/s]
    ik_error: float  # [m] largest palm position residual of the sampled reach / withdraw
    joint_names: tuple[str, ...] = ARM_JOINT_NAMES
    behavior: str = BEHAVIOR_NAME
    # A primitive's movement towards the object ends where its segment ended in Phase I:
    # when the touch state becomes this perception.tactile.TouchState value (-1: run it out).
    stop_touch_state: int = -1

    # ---------------------------------------------------------------- time queries
    @property
    def duration(self) -> float:
        return self.phases[-1].end

    def phase(self, name: str) -> Phase:
        for ph in self.phases:
            if ph.name == name:
                return ph
        raise KeyError(f"plan has no phase {name!r}")

    def phase_at(self, t: float) -> Phase:
        """Phase containing t (the first before 0, the last from its start on)."""
        for ph in self.phases:
            if t < ph.end:
                return ph
        return self.phases[-1]

    def direction_at(self, t: float) -> Direction:
        return self.phase_at(t).direction

    def progress(self, t: float) -> float:
        """Fraction [0, 1] of the plan's duration elapsed at t."""
        return float(np.clip(t / self.duration, 0.0, 1.0))

    @property
    def start_configuration(self) -> np.ndarray:
        """Arm angles at t = 0 (where the arm is when the plan starts)."""
        return self.positions[0].copy()

    @property
    def initial_hand_positions(self) -> np.ndarray:
        """16 hand joint positions at the start: the fist if clenched, else the open hand."""
        return np.asarray(hand_vector(FIST if self.hand_clenched else OPEN_HAND))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Arm (positions [rad], velocities [rad/s]) at plan time t: cubic Hermite between
        the samples (what a joint trajectory controller does with these points)."""
        ts = self.times
        t = float(t)
        if t <= ts[0]:
            return self.positions[0].copy(), np.zeros(len(self.joint_names))
        if t >= ts[-1]:
            return self.positions[-1].copy(), np.zeros(len(self.joint_names))
        i = int(np.searchsorted(ts, t, side="right")) - 1
        h = ts[i + 1] - ts[i]
        u = (t - ts[i]) / h
        q0, q1 = self.positions[i], self.positions[i + 1]
        v0, v1 = self.velocities[i] * h, self.velocities[i + 1] * h
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        d00, d10 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1
        d01, d11 = -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
        q = h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1
        v = (d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1) / h
        return q, v

    def stop_on_touch(self, t: float, touch_state: int, config) -> SwingHandPlan | None:
        """The rule of a primitive whose movement ends on touch (the grasp, as its Phase I
        segment ended): when the touch becomes `stop_touch_state` while the hand moves towards
        the object, the plan slows down along its path from plan time `t` and holds
        (`config`: MotionConfig touch_stop_hold / touch_stop_decel / trajectory_point_rate).
        The stopped plan, or None if the plan goes on; a plan stops once."""
        states = {self.stop_touch_state}
        if self.stop_touch_state == int(TouchState.ON) and config.touch_stop_on_contact:
            states.add(int(TouchState.PENDING))  # first contact, before ON is decided
        if self.stop_touch_state < 0 or int(touch_state) not in states or \
                self.direction_at(t) != Direction.TOWARDS_OBJECT:
            return None
        return self.stopped_at(t, config.touch_stop_hold, config.touch_stop_decel,
                               config.trajectory_point_rate, config.touch_stop_press)

    def stopped_at(self, t: float, hold: float, decel: float = 0.0,
                   point_rate: float = 60.0, press: float = 0.0) -> SwingHandPlan:
        """This plan cut at plan time t (the movement ended on touch): the arm slows down
        along its planned path to rest within `decel` [s] (speed falling linearly, so it
        travels half as far as it would have at full speed), the phase in flight ends there,
        the later ones are dropped, and a `hold` [s] phase follows in which the palm creeps
        `press` [m] further along the path (keeping the palm on what it touched while the
        hand closes)."""
        t = float(np.clip(t, 0.0, self.duration))
        decel = max(float(decel), 0.0)
        keep = self.times < t
        times, positions, velocities = [self.times[keep]], [self.positions[keep]], \
            [self.velocities[keep]]
        taus = np.append(np.arange(0.0, decel, 1.0 / point_rate), decel) if decel > 0 \
            else np.array([0.0])
        path_times = []
        for tau in taus:  # path time s(tau) = t + tau - tau^2 / (2 decel): ds/dtau 1 -> 0
            s_tau = t + tau - (tau * tau / (2 * decel) if decel > 0 else 0.0)
            path_times.append(s_tau)
            _, v = self.sample(s_tau)
            # positions interpolated linearly: they stay within the samples' range (limits)
            q = np.array([np.interp(s_tau, self.times, self.positions[:, j])
                          for j in range(self.positions.shape[1])])
            times.append([t + tau])
            positions.append(q[None])
            velocities.append((v * (1 - tau / decel) if decel > 0 else 0 * v)[None])
        t_end = t + decel
        phases = [p for p in self.phases if p.start < t]
        phases[-1] = dataclasses.replace(phases[-1], end=t_end)
        phases.append(Phase("hold", t_end, t_end + max(float(hold), 0.0), Direction.NONE))
        times.append([phases[-1].end])
        s_hold = self._path_time_after(path_times[-1], press) if press > 0 and hold > 0 \
            else path_times[-1]
        positions.append(np.array([[np.interp(s_hold, self.times, self.positions[:, j])
                                    for j in range(self.positions.shape[1])]]))
        velocities.append(np.zeros((1, len(self.joint_names))))
        positions = np.concatenate(positions)
        velocities = np.concatenate(velocities)
        velocities[-2] = 0.0
        path_times.append(s_hold)  # the hold
        palms = np.vstack([self.palm_positions[keep], np.column_stack(
            [np.interp(path_times, self.times, self.palm_positions[:, k]) for k in range(3)])])
        return dataclasses.replace(self, phases=tuple(phases), times=np.concatenate(times),
                                   positions=positions, velocities=velocities,
                                   palm_positions=palms, stop_touch_state=-1)

    def _path_time_after(self, s: float, distance: float) -> float:
        """Plan time at which the planned palm has travelled `distance` [m] beyond plan time
        `s` (the plan's end at most)."""
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(
            np.diff(self.palm_positions, axis=0), axis=1))])
        at = float(np.interp(s, self.times, arc))
        return float(np.interp(at + distance, arc, self.times)) if arc[-1] > at \
            else float(s)

    def trajectory_points(self, after: float = 0.0) -> list[dict]:
        """[{time_from_start, positions, velocities}] (joint_names order, t > `after`, times
        from `after`) for one trajectory_msgs/JointTrajectory or
        `SimCell.follow_trajectory(plan.joint_names, points)`; positions + velocities make the
        follower interpolate cubically. `after` > 0: the rest of a plan already running (a
        controller starts a trajectory stamped in the past now, not where it would be)."""
        keep = self.times > max(float(after), 0.0) + 1e-9  # t = 0: where the arm starts
        return [{"time_from_start": float(t - after), "positions": q.tolist(),
                 "velocities": v.tolist()}
                for t, q, v in zip(self.times[keep], self.positions[keep], self.velocities[keep])]

    def summary(self) -> str:
        ph = ", ".join(f"{p.name} {p.start:.2f}-{p.end:.2f} s" for p in self.phases)
        off = ("never" if self.reflex_disable_time < 0
               else f"at {self.reflex_disable_time:.2f} s")
        return (f"{self.behavior} V={self.speed:.3f} m/s "
                f"(planned peak {self.reach_peak_speed:.3f}),"
                f" alpha={self.alpha:.3f} rad, {'fist' if self.hand_clenched else 'open'} hand,"
                f" reflex disabled {off}; {ph}")


def _line(kin: ArmKinematics, q_start: np.ndarray, p0: np.ndarray, p1: np.ndarray,
          orientation: np.ndarray, duration: float, dt: float, tol: float):
    """Minimum-jerk palm line p0 -> p1 over `duration`, resolved by IK continuation from
    q_start: (times from 0, q (n, 7), qd (n, 7), palm (n, 3), worst position residual)."""
    ts = sample_times(duration, dt)
    s, ds, _ = profile(ts / duration)
    delta = p1 - p0
    qs, qds, palms, worst = [q_start.copy()], [np.zeros(7)], [p0.copy()], 0.0
    q = q_start
    for si, dsi in zip(s[1:], ds[1:]):
        target = p0 + si * delta
        res = kin.track(q, target, orientation)
        if res.position_error > tol or res.orientation_error > 10 * tol:
            raise PlanningError(f"palm line {np.round(p0, 3).tolist()} -> "
                                f"{np.round(p1, 3).tolist()} leaves the workspace near "
                                f"{np.round(target, 3).tolist()}")
        q = res.positions
        worst = max(worst, res.position_error)
        qs.append(q)
        qds.append(kin.joint_velocities(q, delta * dsi / duration))
        palms.append(target)
    qds[-1] = np.zeros(7)
    return ts, np.asarray(qs), np.asarray(qds), np.asarray(palms), worst


def _timed_line(kin, q_start, p0, p1, orientation, peak_speed, cfg: MotionConfig):
    """Line with palm peak speed `peak_speed` within the duration bounds and joint limits;
    returns (_line(...) result, duration, planned peak speed)."""
    length = float(np.linalg.norm(p1 - p0))
    t = duration_for_peak_speed(length, peak_speed, cfg.min_swing_duration,
                                cfg.max_swing_duration)
    dt = 1.0 / cfg.trajectory_point_rate
    for _ in range(3):
        out = _line(kin, q_start, p0, p1, orientation, t, dt, cfg.ik_position_tolerance)
        ratio = float(np.max(np.abs(out[2]) / (0.9 * kin.velocity_limits)))
        if ratio <= 1.0:
            break
        t *= ratio * 1.02  # joint speeds scale with 1 / T on a fixed path
    return out, t, PEAK_TO_MEAN_SPEED * length / t


def _prepare_descent(kin, start, orientation, q_start, via_height: float,
                     cfg: MotionConfig):
    """The end of the prepare move: the palm straight down from `via_height` onto the start
    pose (orientation held), as (_timed_line result, duration, peak speed) starting at the
    via pose; None when prepare_clearance < 0, the start pose is already that high, or no
    descent from there can be planned (then the prepare is one joint move, as without it)."""
    if cfg.prepare_clearance < 0 or via_height <= start[2] + 0.01:
        return None
    for height in np.linspace(via_height, start[2] + 0.01, 4):
        via = np.array([start[0], start[1], height])
        res = kin.solve(via, orientation, seed_configuration=q_start)
        if not res.ok(cfg.ik_position_tolerance, cfg.ik_orientation_tolerance):
            continue
        try:
            return _timed_line(kin, res.positions, via, np.asarray(start, float), orientation,
                               cfg.prepare_descent_speed, cfg)
        except PlanningError:
            continue
    return None


def plan_swing_hand(kinematics: ArmKinematics, speed: float, alpha: float = 0.0,
                    hand_clenched: bool = False, reflex_disable_time: float = -1.0,
                    config: MotionConfig | None = None,
                    object_position: Sequence[float] | None = None,
                    object_half_extent: float | None = None,
                    start_configuration: Sequence[float] | None = None,
                    withdraw: bool = True) -> SwingHandPlan:
    """Plan swing-hand with speed V = `speed` [m/s] (0 .. config.max_speed), approach azimuth
    `alpha` [rad], initial hand state and reflex-disable moment [s from the plan start, < 0 =
    never], towards `object_position` (centre, default config.default_object_position) whose
    half depth along the approach is `object_half_extent` [m]. The arm starts at
    `start_configuration` (default config.rest_pose); with prepare_duration = 0 the plan
    starts at the swing's start pose (the arm must be there). `withdraw=False` plans prepare +
    reach only (what a towards-object primitive executes). Raises PlanningError."""
    cfg = config or MotionConfig()
    v = float(speed)
    if not (math.isfinite(v) and 0.0 <= v <= cfg.max_speed + 1e-9):
        raise PlanningError(f"speed V must be in [0, {cfg.max_speed}] m/s, got {speed}")
    if not math.isfinite(float(alpha)):
        raise PlanningError("alpha must be finite")
    if not math.isfinite(float(reflex_disable_time)):
        raise PlanningError("reflex_disable_time must be finite")
    c = np.asarray(cfg.default_object_position if object_position is None
                   else object_position, float).reshape(3)
    if not np.all(np.isfinite(c)):
        raise PlanningError("object position must be finite")
    half = (cfg.default_object_half_extent if object_half_extent is None
            else float(object_half_extent))
    if not (math.isfinite(half) and half >= 0):
        raise PlanningError(f"object half extent must be >= 0, got {object_half_extent}")
    q_init = np.asarray(cfg.rest_pose if start_configuration is None else start_configuration,
                        float).reshape(7)

    d, fingers, orn = approach_frame(float(alpha))
    height = max(c[2], cfg.table_height + cfg.palm_clearance)
    centre = np.array([c[0], c[1], height]) - cfg.grasp_offset * fingers
    waypoints = {
        "start": centre - (half + cfg.approach_distance) * d,
        "through": centre + cfg.overshoot * d,
        "carry": centre - cfg.withdraw_distance * d + np.array([0.0, 0.0, cfg.withdraw_lift]),
    }
    res = kinematics.solve(waypoints["start"], orn, seed_configuration=q_init)
    if not res.ok(cfg.ik_position_tolerance, cfg.ik_orientation_tolerance):
        raise PlanningError(
            f"swing_hand start pose {np.round(waypoints['start'], 3).tolist()} (alpha "
            f"{alpha:.3f} rad) unreachable: IK error {res.position_error * 1000:.1f} mm, "
            f"{res.orientation_error:.3f} rad")
    q_start = res.positions

    times, qs, qds, palms, phases = [], [], [], [], []
    t = 0.0
    dt = 1.0 / cfg.trajectory_point_rate
    if cfg.prepare_duration > 0:
        descent = _prepare_descent(kinematics, waypoints["start"], orn, q_start,
                                   2.0 * c[2] - cfg.table_height + cfg.prepare_clearance, cfg)
        q_via = q_start if descent is None else descent[0][1][0]
        t_prep = max(cfg.prepare_duration,
                     float(np.max(PEAK_TO_MEAN_SPEED * np.abs(q_via - q_init)
                                  / (0.9 * kinematics.velocity_limits))))
        seg = MinimumJerkSegment(q_init, q_via, t_prep)
        ts = sample_times(t_prep, dt)
        q, qd, _ = seg.sample(ts)
        times.append(ts[:-1])
        qs.append(q[:-1])
        qds.append(qd[:-1])
        palms.append(np.array([kinematics.forward_kinematics(qi)[0] for qi in q[:-1]]))
        if descent is not None:  # straight down onto the start pose
            (ts, q, qd, palm, _), t_down, _ = descent
            times.append(t_prep + ts[:-1])
            qs.append(q[:-1])
            qds.append(qd[:-1])
            palms.append(palm[:-1])
            q_start = q[-1]
            t_prep += t_down
        phases.append(Phase("prepare", 0.0, t_prep, Direction.NONE))
        t = t_prep
    (ts, q, qd, palm, err_r), t_reach, v_reach = _timed_line(
        kinematics, q_start, waypoints["start"], waypoints["through"], orn, v, cfg)
    times.append(t + ts[:-1])
    qs.append(q[:-1])
    qds.append(qd[:-1])
    palms.append(palm[:-1])
    phases.append(Phase("reach", t, t + t_reach, Direction.TOWARDS_OBJECT))
    t += t_reach
    q_through = q[-1]
    configurations = {"initial": q_init, "start": q_start, "through": q_through}
    err_w, v_wd = 0.0, 0.0
    if not withdraw:  # the reach's end sample, which the withdraw line would start with
        times.append([t])
        qs.append(q[-1:])
        qds.append(np.zeros((1, 7)))
        palms.append(palm[-1:])
    else:
        (ts, q, qd, palm, err_w), t_wd, v_wd = _timed_line(
            kinematics, q_through, waypoints["through"], waypoints["carry"], orn,
            cfg.withdraw_speed_ratio * v, cfg)
        times.append(t + ts)
        qs.append(q)
        qds.append(qd)
        palms.append(palm)
        phases.append(Phase("withdraw", t, t + t_wd, Direction.TOWARDS_SELF))
        t += t_wd
        configurations["carry"] = q[-1].copy()
        if cfg.hold_duration > 0:
            phases.append(Phase("hold", t, t + cfg.hold_duration, Direction.NONE))
            t += cfg.hold_duration
            times.append([t])
            qs.append(q[-1:])
            qds.append(np.zeros((1, 7)))
            palms.append(palm[-1:])
    return SwingHandPlan(
        speed=v, alpha=float(alpha), hand_clenched=bool(hand_clenched),
        reflex_disable_time=float(reflex_disable_time), object_position=c,
        approach_direction=d, palm_orientation=orn, waypoints=waypoints,
        configurations=configurations,
        phases=tuple(phases), times=np.concatenate(times), positions=np.concatenate(qs),
        velocities=np.concatenate(qds), palm_positions=np.concatenate(palms),
        reach_peak_speed=v_reach, withdraw_peak_speed=v_wd, ik_error=max(err_r, err_w))
