"""ROS-free simulated cell: PyBullet world, SR-4000-like range camera, trajectory follower."""

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.sim.camera import CameraIntrinsics, RangeCamera, RangeImage
from affordance_ros.core.sim.cell import JointLimit, JointState, SimCell, TactileReading
from affordance_ros.core.sim.objects import SHAPES, STATUSES, ObjectState
from affordance_ros.core.sim.trajectory_follower import TrajectoryFollower, TrajectoryPoint

__all__ = [
    "CameraIntrinsics",
    "JointLimit",
    "JointState",
    "ObjectState",
    "RangeCamera",
    "RangeImage",
    "SHAPES",
    "STATUSES",
    "SimCell",
    "SimCellConfig",
    "TactileReading",
    "TrajectoryFollower",
    "TrajectoryPoint",
]
