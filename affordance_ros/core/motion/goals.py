"""Behaviour requests: which goals the motion controller takes, and the plan each one gets.

ROS-free, so the goal rules are unit-tested without DDS: `validate_request` holds every check
that needs no robot state (the node's goal callback rejects a goal that fails it, with the
reason), `plan_request` turns an accepted request into a SwingHandPlan from the measured arm
and hand configuration (swing_hand, `home`, or a discovered primitive).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.motion.grasp_reflex import hand_closure
from affordance_ros.core.motion.primitives import HOME_BEHAVIOR, plan_home, plan_primitive
from affordance_ros.core.motion.swing_hand import SwingHandPlan, plan_swing_hand

SWING_HAND = "swing_hand"


class GoalError(ValueError):
    """A request the controller refuses (the message is the reason)."""


@dataclass(frozen=True)
class BehaviorRequest:
    """The fields of an ExecuteBehavior goal (see affordance_interfaces/action)."""

    behavior: str
    parameters: tuple[float, ...] = ()
    hand_clenched: bool = False
    disable_reflex: bool = False
    reflex_disable_time: float = 0.0
    reflex_disable_fraction: float = -1.0  # >= 0: at this fraction of the swing instead
    target: tuple[float, float, float] | None = None  # [m] aim here, robot base frame
    target_half_extent: float = 0.0  # [m] 0 = the configured one

    @property
    def uses_fraction(self) -> bool:
        return self.disable_reflex and self.reflex_disable_fraction >= 0


def known_behaviors(primitives: Mapping) -> list[str]:
    return [SWING_HAND, HOME_BEHAVIOR, *sorted(primitives)]


def validate_request(req: BehaviorRequest, primitives: Mapping,
                     config: MotionConfig) -> None:
    """Raise GoalError with the reason if the request cannot be executed whatever the robot's
    state: an unknown behaviour, the wrong number of parameters, non-finite values, a speed
    beyond config.max_speed, a reflex-disable setting that does not apply."""
    primitive = primitives.get(req.behavior)
    if req.behavior not in (SWING_HAND, HOME_BEHAVIOR) and primitive is None:
        raise GoalError(f"unknown behaviour '{req.behavior}' (known: "
                        f"{', '.join(known_behaviors(primitives))})")
    params = list(req.parameters)
    if not all(math.isfinite(v) for v in (*params, req.reflex_disable_time,
                                           req.reflex_disable_fraction)):
        raise GoalError("parameters must be finite")
    if req.target is not None and not all(
            math.isfinite(v) for v in (*req.target, req.target_half_extent)):
        raise GoalError("target must be finite")
    if req.target_half_extent < 0:
        raise GoalError(f"target_half_extent must be >= 0, got {req.target_half_extent}")
    if req.behavior == HOME_BEHAVIOR and params:
        raise GoalError(f"{HOME_BEHAVIOR} takes no parameters")
    speed = None
    if req.behavior == SWING_HAND:
        if len(params) not in (1, 2):
            raise GoalError(f"{SWING_HAND} takes parameters [V (m/s), alpha (rad)], got "
                            f"{len(params)} values")
        speed = params[0]
    elif primitive is not None:
        if len(params) > 2:
            raise GoalError(f"primitive {req.behavior} takes parameters [alpha (rad)] or "
                            f"[alpha, V (m/s)], got {len(params)} values")
        speed = params[1] if len(params) == 2 else None
    if speed is not None and not 0.0 <= speed <= config.max_speed + 1e-9:
        raise GoalError(f"speed V must be in [0, {config.max_speed}] m/s, got {speed}")
    if req.uses_fraction and (primitive is not None or req.reflex_disable_fraction > 1):
        raise GoalError(f"reflex_disable_fraction must be in [0, 1] and applies to "
                        f"{SWING_HAND} only")
    if req.disable_reflex and not req.uses_fraction and req.reflex_disable_time < 0:
        raise GoalError(f"reflex_disable_time must be >= 0, got {req.reflex_disable_time}")


def swing_disable_time(phases: Sequence, fraction: float) -> float:
    """Reflex-disable moment [s from the plan start] at `fraction` of the swing proper
    (reach start .. withdraw end); < 0 (never) for a negative fraction. `phases` are the
    plan's phases (objects with name / start / end)."""
    if fraction < 0:
        return -1.0
    by_name = {p.name: p for p in phases}
    start, end = by_name["reach"].start, by_name["withdraw"].end
    return float(start + min(max(fraction, 0.0), 1.0) * (end - start))


def plan_request(req: BehaviorRequest, primitives: Mapping, kinematics: ArmKinematics,
                 config: MotionConfig, q_arm: Sequence[float], q_hand: Sequence[float] | None,
                 holding_closure: float = 0.2) -> tuple[SwingHandPlan, np.ndarray | None]:
    """(plan, holding): the plan of a validated request from the measured arm configuration,
    and the hand configuration the reflex keeps (a towards-self movement or `home` that
    starts with the hand this closed holds something), else None. Raises PlanningError."""
    validate_request(req, primitives, config)
    params = list(req.parameters)
    target = None if req.target is None else list(req.target)
    half = req.target_half_extent if req.target_half_extent > 0 else None
    disable_time = req.reflex_disable_time if req.disable_reflex and not req.uses_fraction \
        else -1.0
    holds = q_hand is not None and hand_closure(q_hand) > holding_closure
    primitive = primitives.get(req.behavior)
    holding = None
    if req.behavior == HOME_BEHAVIOR:
        plan = plan_home(kinematics, q_arm, config)
        holding = np.array(q_hand, float) if holds else None
    elif primitive is None:
        speed, alpha = params[0], (params[1] if len(params) == 2 else 0.0)
        plan = plan_swing_hand(kinematics, speed, alpha, req.hand_clenched, disable_time,
                               config, object_position=target, object_half_extent=half,
                               start_configuration=q_arm)
        if req.uses_fraction:
            plan = dataclasses.replace(plan, reflex_disable_time=swing_disable_time(
                plan.phases, req.reflex_disable_fraction))
    else:
        alpha = params[0] if params else 0.0
        plan = plan_primitive(kinematics, primitive, alpha,
                              params[1] if len(params) == 2 else None, config,
                              start_configuration=q_arm, object_position=target,
                              object_half_extent=half)
        if req.disable_reflex:
            plan = dataclasses.replace(plan, reflex_disable_time=disable_time)
        if primitive.direction == "towards_self" and holds:
            holding = np.array(q_hand, float)
    return plan, holding
