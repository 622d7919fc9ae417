"""Names and canonical postures of the simulated Motoman arm + Gifu-like 16-DOF hand.

Plain constants only (no PyBullet, no ROS) so that the tactile preprocessor, the motion
controller and the simulator share one definition of the joint order and of the 16 tactile
zones (paper Sec. II-B-1: 5 fingers x 3 links + palm).
"""

from __future__ import annotations

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"arm_joint_{i}" for i in range(1, 8))
"""The 7 arm joints, base to flange (Motoman S, L, E, U, R, B, T axes)."""

FINGERS: tuple[str, ...] = ("index", "middle", "ring", "little")
"""The four non-thumb fingers, thumb side first."""

THUMB_JOINT_NAMES: tuple[str, ...] = tuple(f"thumb_joint_{i}" for i in range(1, 5))
"""thumb_joint_1 is the opposition rotation, thumb_joint_2..4 are flexion joints."""

HAND_JOINT_NAMES: tuple[str, ...] = THUMB_JOINT_NAMES + tuple(
    f"{finger}_joint_{i}" for finger in FINGERS for i in range(1, 4)
)
"""The 16 hand joints in command order (the `/hand_controller/commands` array order)."""

JOINT_NAMES: tuple[str, ...] = ARM_JOINT_NAMES + HAND_JOINT_NAMES
"""All 23 actuated joints: arm then hand (the `/joint_states` order)."""

TACTILE_ZONES: tuple[str, ...] = (
    "thumb_link_1",
    "thumb_link_2",
    "thumb_link_3",
    "index_link_1",
    "index_link_2",
    "index_link_3",
    "middle_link_1",
    "middle_link_2",
    "middle_link_3",
    "ring_link_1",
    "ring_link_2",
    "ring_link_3",
    "little_link_1",
    "little_link_2",
    "little_link_3",
    "palm",
)
"""The 16 tactile zones = URDF link names (`*_link_1` proximal .. `*_link_3` distal)."""

NUM_TACTILE_ZONES: int = len(TACTILE_ZONES)
"""16 zones: 5 fingers x 3 links + palm."""

PALM_ZONE: str = "palm"
"""Name of the palm zone (the grasp reflex trigger)."""

PALM_FRAME = "palm_center"
"""Fixed frame on the palm's inner surface; its +z axis points out of the palm (approach
direction), +x points towards the fingertips, +y towards the little finger."""

HAND_FLEXION_JOINT_NAMES: tuple[str, ...] = HAND_JOINT_NAMES[1:]
"""The 15 flexion joints (everything but the thumb opposition joint)."""

OPEN_HAND: dict[str, float] = {name: 0.0 for name in HAND_JOINT_NAMES}
"""Fingers extended, thumb in the palm plane (all hand joints at 0 rad)."""

FIST: dict[str, float] = {
    **{f"{finger}_joint_{i}": 1.5 for finger in FINGERS for i in range(1, 4)},
    "thumb_joint_1": 1.2,
    "thumb_joint_2": 0.6,
    "thumb_joint_3": 0.6,
    "thumb_joint_4": 0.6,
}
"""Clenched fist: finger flexion near the upper limits (rad)."""


def hand_vector(posture: dict[str, float]) -> list[float]:
    """Posture dict -> list of 16 positions in HAND_JOINT_NAMES order (missing joints = 0)."""
    return [float(posture.get(name, 0.0)) for name in HAND_JOINT_NAMES]
