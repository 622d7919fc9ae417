"""Parameters of the motion core (swing-hand planner + palmar grasp reflex).

`MotionConfig()` holds the defaults; `config/motion_controller.yaml` (ROS 2 params file of the
`motion_controller` node) repeats them under `motion_controller: ros__parameters:` with the same
names (a test keeps the two equal). Units: metres, seconds, radians, m/s, rad/s, Hz. Positions
are in the robot base frame (= the cell's world frame: +x towards the table, +z up).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from affordance_ros.core.common.config import Settings, config_from_yaml, setting

NODE_NAME = "motion_controller"


@dataclass(frozen=True)
class MotionConfig(Settings):
    # --- control and planning -------------------------------------------------------------
    control_rate: float = setting(240.0, "[Hz] reflex / hand-command tick of the node (sim: 1 "
                                  "step)", lo=0.0)
    trajectory_point_rate: float = setting(60.0, "[Hz] JointTrajectory point spacing of a "
                                           "plan", lo=0.0, live=True)
    ik_position_tolerance: float = setting(0.005, "[m] plan fails if a waypoint is missed by "
                                           "more", lo=0.0)
    ik_orientation_tolerance: float = setting(0.05, "[rad] plan fails if a waypoint's "
                                              "orientation is missed by more", lo=0.0)
    # --- timing ---------------------------------------------------------------------------
    # a floor: the move takes longer where a joint would pass 90 % of its URDF speed limit
    prepare_duration: float = setting(1.0, "[s] current pose -> swing start pose, at least "
                                      "(longer where a joint would pass 90 % of its speed "
                                      "limit; 0: start there)", lo=0.0, live=True)
    # a joint-space move straight to the start pose arcs the hand through the region in front
    # of the robot, into objects taller than ~15 cm at the spot
    prepare_clearance: float = setting(0.08, "[m] the prepare move reaches the start pose "
                                       "from above: first to this far over the object's top "
                                       "(2 x centre height above the table), then straight "
                                       "down (< 0: a joint move straight to it)", live=True)
    prepare_descent_speed: float = setting(0.4, "[m/s] palm peak speed of that descent",
                                           lo=0.0, live=True)
    hold_duration: float = setting(0.5, "[s] still at the end of the withdraw (outcome "
                                   "settles)", lo=0.0, live=True)
    touch_stop_hold: float = setting(1.0, "[s] still after a movement that ended on touch "
                                     "(grasp): the reflex closes the hand meanwhile", lo=0.0,
                                     live=True)
    # each 0.1 s of braking at V pushes the object V x 0.05 m further
    touch_stop_decel: float = setting(0.05, "[s] slowing down along the path to that stop",
                                      lo=0.0, live=True)
    touch_stop_on_contact: bool = setting(True, "a movement that ends when the touch turns "
                                          "ON stops at the first contact (touch PENDING), "
                                          "not 0.15 s later when ON is decided", live=True)
    touch_stop_press: float = setting(0.005, "[m] during the hold the palm creeps this far "
                                      "on along its path (stays on what it touched)", lo=0.0,
                                      live=True)
    min_swing_duration: float = setting(0.4, "[s] lower bound of the reach / withdraw "
                                        "durations", lo=0.0, live=True)
    max_swing_duration: float = setting(4.0, "[s] upper bound of the reach / withdraw "
                                        "durations (reached as V -> 0)", lo=0.0, live=True)
    max_speed: float = setting(0.7, "[m/s] largest accepted swing speed V", lo=0.0, live=True)
    # --- poses ----------------------------------------------------------------------------
    rest_pose: tuple[float, float, float, float, float, float, float] = setting(
        (-0.5, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0), "[rad] arm joints 1..7 at rest (= sim arm "
        "rest pose)")
    default_object_position: tuple[float, float, float] = setting(
        (0.65, 0.0, 0.785), "[m] object centre when a goal gives none (robot base frame)")
    default_object_half_extent: float = setting(0.025, "[m] half depth of the object along "
                                                "the approach", lo=0.0)
    table_height: float = setting(0.75, "[m] table top (world z)")
    palm_clearance: float = setting(0.055, "[m] min palm-centre height above the table top",
                                    lo=0.0)
    # --- swing-hand geometry (along the approach direction d(alpha)) -----------------------
    approach_distance: float = setting(0.175, "[m] palm start -> object's near face", lo=0.0)
    overshoot: float = setting(0.015, "[m] reach ends this far past the object centre")
    grasp_offset: float = setting(0.015, "[m] object centre this far from the palm centre, "
                                  "the fingers' way")
    withdraw_distance: float = setting(0.15, "[m] carry point: this far back from the object "
                                       "centre...", lo=0.0)
    withdraw_lift: float = setting(0.20, "[m] ...and this high above the reach height")
    withdraw_speed_ratio: float = setting(1.0, "withdraw peak palm speed = ratio x V", lo=0.0)
    # --- built-in home: first back off the object, then a joint move to home_pose ---------
    # home_pose is where the robot observes effects from: the rest pose turned further about
    # the S axis, palm at (0.23, -0.59, 1.32), so a carried object hangs beside the table
    # (x < 0.40), outside the camera's table region; at the rest pose (palm over the table's
    # corner) it hung 40 cm above the table top and was still perceived.
    home_pose: tuple[float, float, float, float, float, float, float] = setting(
        (-1.2, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0), "[rad] arm joints 1..7 of the home pose effects "
        "are observed from (palm at (0.23, -0.59, 1.32), beside the table)")
    home_retreat_distance: float = setting(0.10, "[m] palm back along its approach direction "
                                           "before the home move...", lo=0.0)
    home_retreat_lift: float = setting(0.10, "[m] ...and up (a joint move alone can sweep the "
                                       "object)", lo=0.0)
    home_retreat_speed: float = setting(0.3, "[m/s] palm peak speed of that retreat", lo=0.0)
    # --- palmar grasp reflex -------------------------------------------------------------
    closing_speed: float = setting(0.8, "[rad/s] omega: finger joint speed while the reflex "
                                   "closes", lo=0.0, live=True)
    opening_speed: float = setting(2.0, "[rad/s] finger speed when the disabled reflex opens "
                                   "the hand", lo=0.0, live=True)
    trigger_requires_binary: bool = setting(True, "reflex trigger = palm_contact and binary "
                                            "touch (else palm contact only)", live=True)
    max_lead: float = setting(0.3, "[rad] closing setpoints lead measured fingers by at most "
                              "this", lo=0.0, live=True)

    def __post_init__(self):
        positive = ("control_rate", "trajectory_point_rate", "min_swing_duration",
                    "max_swing_duration", "max_speed", "closing_speed", "opening_speed",
                    "max_lead", "ik_position_tolerance", "ik_orientation_tolerance",
                    "withdraw_speed_ratio", "home_retreat_speed", "prepare_descent_speed")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        non_negative = ("prepare_duration", "hold_duration", "touch_stop_hold", "touch_stop_decel",
                        "touch_stop_press",
                        "default_object_half_extent",
                        "palm_clearance", "approach_distance", "withdraw_distance",
                        "home_retreat_distance", "home_retreat_lift")
        for name in non_negative:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if self.min_swing_duration > self.max_swing_duration:
            raise ValueError("min_swing_duration > max_swing_duration")
        if len(self.rest_pose) != 7 or len(self.home_pose) != 7 \
                or len(self.default_object_position) != 3:
            raise ValueError("rest_pose and home_pose need 7 values, default_object_position 3")


    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = NODE_NAME) -> MotionConfig:
        """Load a ROS 2 params file (`<node>: ros__parameters: {...}`) or a flat mapping."""
        return config_from_yaml(cls, path, node_name)

    def to_dict(self) -> dict[str, Any]:
        """Flat mapping of plain values (tuples -> lists), as the node declares them."""
        out = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}
