"""RobotSelfFilter: joint positions -> the camera pixels that see the robot's own links.

Joins the URDF's collision shapes and the camera projection (`core.perception.self_filter`)
with the forward kinematics the motion controller uses (`core.cell.kinematics.ArmKinematics`,
loaded from the same URDF), so the range_features node, the benchmarks and the tests pose the
links one way. It sits above perception and motion, which stay independent of each other.

    body = RobotSelfFilter(Path("urdf/cell.urdf"), SelfFilterConfig(padding=0.02))
    m = body.mask(depth, intrinsics, camera_pose, {"arm_joint_1": 0.3, ...})   # SelfMask
    extractor.process(depth, confidence, intrinsics, camera_pose, self_mask=m.mask)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.perception.self_filter import (
    SelfFilter,
    SelfFilterConfig,
    SelfMask,
    URDFGeometryError,
    parse_collision_shapes,
)

__all__ = ["RobotSelfFilter", "URDFGeometryError"]


class RobotSelfFilter:
    """`urdf`: URDF text (starting with '<') or a file path. Raises URDFGeometryError when the
    URDF is unreadable or has no usable collision geometry, ValueError when it lacks the arm's
    joints. `warnings` lists collision elements that were skipped."""

    def __init__(self, urdf: str | Path, config: SelfFilterConfig | None = None,
                 resolve_package: Callable[[str], Path] | None = None):
        body = parse_collision_shapes(urdf, resolve_package)
        self.root_link = body.root_link
        self.warnings = list(body.warnings)
        self.filter = SelfFilter(body.shapes, config)
        try:
            self.kinematics = ArmKinematics(urdf)
        except Exception as exc:  # PyBullet raises plain errors for URDFs it cannot load
            raise URDFGeometryError(f"forward kinematics cannot load the URDF: {exc}") from exc
        self.joint_names = self.kinematics.movable_joint_names

    @property
    def config(self) -> SelfFilterConfig:
        return self.filter.config

    def reconfigure(self, config: SelfFilterConfig) -> None:
        """Use `config` from the next mask on (the inflated shapes are rebuilt)."""
        self.filter = SelfFilter(self.filter.shapes, config)

    def close(self) -> None:
        self.kinematics.close()

    def link_frames(self, joint_positions: Mapping[str, float]) -> dict[str, np.ndarray]:
        """4x4 root <- link frames for joint positions by name; names the URDF lacks are
        ignored (a JointState may carry other joints), ValueError if none is known."""
        names = set(self.joint_names)
        known = {n: v for n, v in joint_positions.items() if n in names}
        if joint_positions and not known:
            raise ValueError(f"none of the joint names {sorted(joint_positions)[:5]} is a "
                             f"movable joint of the URDF")
        return self.kinematics.link_frames(known)

    def mask(self, depth, intrinsics, camera_pose, joint_positions: Mapping[str, float],
             region=None) -> SelfMask:
        """SelfMask of one depth image: links posed by `joint_positions`, camera_pose = the
        optical frame in the URDF root's frame, `region` = optional (lo, hi) box in that
        frame outside which links are not projected (see SelfFilter.mask)."""
        return self.filter.mask(depth, intrinsics, camera_pose,
                                self.link_frames(joint_positions), region)
