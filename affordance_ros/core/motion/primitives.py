"""Executing a discovered behaviour primitive b_i(alpha).

A primitive is a segment type of swing-hand (core.phase1.discovery): a movement direction, a reflex
status, a hand state and the touch transition it produces. It is executed as that part of
the parent behaviour, with the parent's speed V at the median of the executions it was found
in (or a V the caller gives):

- towards the object (grasp, hit, tap, drag): prepare + reach of swing-hand along alpha,
  then hold still; the reflex armed if the primitive had it (disabled from the start if not).
  A primitive whose segments ended when the touch turned on (grasp, drag) ends there too:
  the executor stops the arm once the touch state is ON (`SwingHandPlan.stop_touch_state`,
  `SwingHandPlan.stopped_at`) and holds while the reflex closes the hand;
- towards self (carry, drop, release, move-hand): the withdraw line of swing-hand from where
  the palm is now, back along alpha and up, then hold; a hand that holds something keeps
  closing if the primitive has the reflex, opens if not (release).

The plan is a SwingHandPlan (same trajectory, phase and direction queries), so the
motion_controller and the batch executor run primitives exactly like swing-hand.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from affordance_ros.core.cell.geometry import quaternion_to_matrix
from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.motion.minimum_jerk import (
    PEAK_TO_MEAN_SPEED,
    MinimumJerkSegment,
    sample_times,
)
from affordance_ros.core.motion.swing_hand import (
    Direction,
    Phase,
    PlanningError,
    SwingHandPlan,
    _timed_line,
    approach_frame,
    plan_swing_hand,
)
from affordance_ros.core.perception.tactile import TouchState


def primitive_speed(primitive, speed: float | None, config: MotionConfig) -> float:
    v = float(primitive.parent_speed_median if speed is None else speed)
    if not math.isfinite(v) or v < 0:
        raise PlanningError(f"primitive speed must be finite and >= 0, got {v}")
    return min(v, config.max_speed)


def plan_primitive(kinematics: ArmKinematics, primitive, alpha: float = 0.0,
                   speed: float | None = None, config: MotionConfig | None = None,
                   start_configuration: Sequence[float] | None = None,
                   object_position: Sequence[float] | None = None,
                   object_half_extent: float | None = None) -> SwingHandPlan:
    """Plan primitive `primitive` (a core.phase1.discovery.Primitive) with approach azimuth alpha,
    towards `object_position` / `object_half_extent` (defaults: the Phase I object)."""
    cfg = config or MotionConfig()
    if not math.isfinite(float(alpha)):
        raise PlanningError("alpha must be finite")
    v = primitive_speed(primitive, speed, cfg)
    clenched = primitive.hand_state == "clenched"
    # Reflex off for the whole primitive: disable at t = 0 (no effect on a fist).
    disable_time = -1.0 if primitive.reflex else 0.0
    if primitive.direction == "towards_object":
        full = plan_swing_hand(kinematics, v, alpha, clenched, disable_time, cfg,
                               object_position=object_position,
                               object_half_extent=object_half_extent,
                               start_configuration=start_configuration, withdraw=False)
        reach = full.phase("reach")
        keep = full.times <= reach.end + 1e-9
        times = full.times[keep]
        positions, velocities = full.positions[keep], full.velocities[keep]
        palms = full.palm_positions[keep]
        phases = [p for p in full.phases if p.name in ("prepare", "reach")]
        waypoints = {k: full.waypoints[k] for k in ("start", "through")}
        configurations = {k: full.configurations[k] for k in ("initial", "start", "through")}
        peak = full.reach_peak_speed
        orientation = full.palm_orientation
        d = full.approach_direction
        obj = full.object_position
        ik_error = full.ik_error
    elif primitive.direction == "towards_self":
        q0 = np.asarray(cfg.rest_pose if start_configuration is None else start_configuration,
                        float).reshape(7)
        p0, orientation = kinematics.forward_kinematics(q0)
        p0, orientation = np.asarray(p0, float), np.asarray(orientation, float)
        d, _, _ = approach_frame(float(alpha))
        p1 = p0 - cfg.withdraw_distance * d + np.array([0.0, 0.0, cfg.withdraw_lift])
        (ts, positions, velocities, palms, ik_error), t_wd, peak = _timed_line(
            kinematics, q0, p0, p1, orientation, cfg.withdraw_speed_ratio * v, cfg)
        times = ts
        phases = [Phase("withdraw", 0.0, t_wd, Direction.TOWARDS_SELF)]
        waypoints = {"from": p0, "carry": p1}
        configurations = {"initial": q0, "carry": positions[-1].copy()}
        obj = np.asarray(cfg.default_object_position if object_position is None
                         else object_position, float)
    else:
        raise PlanningError(f"primitive {primitive.name!r} has no movement direction "
                            f"({primitive.direction!r})")
    t_end = float(times[-1])
    if cfg.hold_duration > 0:
        phases.append(Phase("hold", t_end, t_end + cfg.hold_duration, Direction.NONE))
        times = np.append(times, t_end + cfg.hold_duration)
        positions = np.vstack([positions, positions[-1:]])
        velocities = np.vstack([velocities, np.zeros((1, velocities.shape[1]))])
        palms = np.vstack([palms, palms[-1:]])
    return SwingHandPlan(
        speed=v, alpha=float(alpha), hand_clenched=clenched, reflex_disable_time=disable_time,
        object_position=np.asarray(obj, float), approach_direction=np.asarray(d, float),
        palm_orientation=np.asarray(orientation, float), waypoints=waypoints,
        configurations=configurations, phases=tuple(phases), times=np.asarray(times, float),
        positions=np.asarray(positions, float), velocities=np.asarray(velocities, float),
        palm_positions=np.asarray(palms, float), reach_peak_speed=float(peak),
        withdraw_peak_speed=float(peak) if primitive.direction == "towards_self" else 0.0,
        ik_error=float(ik_error), behavior=primitive.name,
        stop_touch_state=stop_touch_state(primitive))


def stop_touch_state(primitive) -> int:
    """The touch state that ends a primitive's movement: a towards-object primitive whose
    segments ended with the touch turning on (grasp, drag) stops once the touch is ON, as its
    Phase I segments did; -1 (run the planned line out) for the others."""
    if primitive.direction == "towards_object" and primitive.final_touch == "on" \
            and primitive.initial_touch != "on":
        return int(TouchState.ON)
    return -1



HOME_BEHAVIOR = "home"


def _retreat_line(kinematics: ArmKinematics, q0: np.ndarray, cfg: MotionConfig):
    """The palm line back along the palm's approach axis and up (a _timed_line result), or
    None when there is nothing to retreat from (home_retreat_* = 0, a palm pointing up or down,
    the arm already home) or the line leaves the workspace."""
    if cfg.home_retreat_distance <= 0 and cfg.home_retreat_lift <= 0:
        return None
    if np.allclose(q0, cfg.home_pose, atol=1e-3):
        return None
    p0, orientation = kinematics.forward_kinematics(q0)
    p0, orientation = np.asarray(p0, float), np.asarray(orientation, float)
    d = quaternion_to_matrix(orientation)[:, 2] * np.array([1.0, 1.0, 0.0])  # approach axis z
    if np.linalg.norm(d) < 0.5:
        return None
    d /= np.linalg.norm(d)
    p1 = p0 - cfg.home_retreat_distance * d + np.array([0.0, 0.0, cfg.home_retreat_lift])
    try:
        return _timed_line(kinematics, q0, p0, p1, orientation, cfg.home_retreat_speed, cfg)
    except PlanningError:
        return None


def plan_home(kinematics: ArmKinematics, start_configuration: Sequence[float],
              config: MotionConfig | None = None, duration: float | None = None,
              hold: float | None = None, hand_clenched: bool = False) -> SwingHandPlan:
    """To the home pose (MotionConfig.home_pose): a retreat (palm back along its approach
    axis and up, see MotionConfig.home_retreat_*), a minimum-jerk joint move like swing-hand's
    prepare phase, then hold still for `hold` [s] (default hold_duration). Not a discovered
    primitive: the posture the robot observes effects from (the arm and anything it carries
    are beside the table, out of the camera's table view). The
    reflex keeps whatever the hand holds (see GraspReflex.reset(holding=...))."""
    cfg = config or MotionConfig()
    # A measured configuration may sit a hair past a limit (an arm pressing on something).
    q0 = kinematics.clip(np.asarray(start_configuration, float).reshape(7))
    q1 = np.asarray(cfg.home_pose, float)
    dt = 1.0 / cfg.trajectory_point_rate
    ts, q, qd, phases, t = [], [], [], [], 0.0
    retreat = _retreat_line(kinematics, q0, cfg)
    if retreat is not None:  # back off the object first: a joint move can sweep through it
        (r_ts, r_q, r_qd, _, _), t_retreat, _ = retreat
        ts.append(r_ts[:-1])
        q.append(r_q[:-1])
        qd.append(r_qd[:-1])
        phases.append(Phase("retreat", 0.0, t_retreat, Direction.TOWARDS_SELF))
        t, q_from = t_retreat, r_q[-1]
    else:
        q_from = q0
    t_move = max(float(cfg.prepare_duration if duration is None else duration),
                 float(np.max(PEAK_TO_MEAN_SPEED * np.abs(q1 - q_from)
                              / (0.9 * kinematics.velocity_limits))), 0.1)
    m_ts = sample_times(t_move, dt)
    m_q, m_qd, _ = MinimumJerkSegment(q_from, q1, t_move).sample(m_ts)
    ts.append(t + m_ts)
    q.append(m_q)
    qd.append(m_qd)
    phases.append(Phase("home", t, t + t_move, Direction.NONE))
    t += t_move
    t_hold = float(cfg.hold_duration if hold is None else hold)
    if t_hold > 0:
        phases.append(Phase("hold", t, t + t_hold, Direction.NONE))
        ts.append([t + t_hold])
        q.append(m_q[-1:])
        qd.append(np.zeros((1, 7)))
    ts, q, qd = np.concatenate(ts), np.concatenate(q), np.concatenate(qd)
    palms = np.array([kinematics.forward_kinematics(qi)[0] for qi in q])
    orn = np.asarray(kinematics.forward_kinematics(q1)[1], float)
    return SwingHandPlan(
        speed=0.0, alpha=0.0, hand_clenched=bool(hand_clenched), reflex_disable_time=-1.0,
        object_position=np.asarray(cfg.default_object_position, float),
        approach_direction=np.array([1.0, 0.0, 0.0]), palm_orientation=orn,
        waypoints={"from": palms[0], "home": palms[-1]},
        configurations={"initial": q0, "home": q1}, phases=tuple(phases), times=ts,
        positions=q, velocities=qd, palm_positions=palms, reach_peak_speed=0.0,
        withdraw_peak_speed=0.0, ik_error=0.0, behavior=HOME_BEHAVIOR)
