"""ROS-free motion core: arm kinematics, minimum-jerk trajectories, the swing-hand behaviour,
the palmar grasp reflex and in-process batch execution on the simulated cell.

The motion_controller node is a thin adapter around these objects: `plan_swing_hand` ->
`SwingHandPlan.trajectory_points()` as one JointTrajectory, `GraspReflex.update(t, sample)`
per /tactile/signal sample -> /hand_controller/commands, `plan.phase_at(t)` for feedback.
"""

from affordance_ros.core.cell.kinematics import ArmKinematics, IKResult
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.motion.execution import (
    DEFAULT_TRIAL_OBJECT,
    ExecutionRecord,
    TrialObject,
    execute_swing_hand,
    placement_jitter,
    run_primitive_trial,
    run_swing_hand_trial,
)
from affordance_ros.core.motion.grasp_reflex import GraspReflex, ReflexStatus, hand_closure
from affordance_ros.core.motion.minimum_jerk import (
    PEAK_TO_MEAN_SPEED,
    MinimumJerkSegment,
    duration_for_peak_speed,
    minimum_jerk,
)
from affordance_ros.core.motion.swing_hand import (
    Direction,
    Phase,
    PlanningError,
    SwingHandPlan,
    approach_frame,
    plan_swing_hand,
)

__all__ = [
    "DEFAULT_TRIAL_OBJECT",
    "PEAK_TO_MEAN_SPEED",
    "ArmKinematics",
    "Direction",
    "ExecutionRecord",
    "GraspReflex",
    "IKResult",
    "MinimumJerkSegment",
    "MotionConfig",
    "Phase",
    "PlanningError",
    "ReflexStatus",
    "SwingHandPlan",
    "TrialObject",
    "approach_frame",
    "duration_for_peak_speed",
    "execute_swing_hand",
    "hand_closure",
    "minimum_jerk",
    "plan_swing_hand",
    "placement_jitter",
    "run_primitive_trial",
    "run_swing_hand_trial",
]
