"""Deterministic URDF text for the cell (arm + hand + bar + TF frames) and the table.

Primitive geometry only (boxes, cylinders), inertia tensors computed from the same
dimensions. Two files because the table must be a separate PyBullet body: PyBullet does not
collide links of one multibody with each other, so a table inside the robot URDF would let the
hand pass through it. The cell URDF still carries massless `table_top`, `camera_link` and
`camera_optical_frame` frames so that robot_state_publisher/TF know the whole cell.

Frames (world = `base_link`, on the floor at the foot of the bar, +x towards the table):
  arm_joint_1..7   S (yaw z), L (pitch y), E (roll z), U (pitch y), R (roll z), B (pitch y),
                   T (roll z); all zero = arm pointing straight up.
  palm             fixed on the flange; z towards the fingers, x out of the palm's inner
                   surface, y towards the thumb/index side.
  palm_center      palm inner-surface centre; +z out of the palm, +x towards the fingertips.
  <finger>_link_k  k = 1 proximal .. 3 distal; flexion about link y, positive closes.
  thumb_base_link  thumb opposition link (thumb_joint_1, axis -palm z: + swings the thumb
                   out in front of the palm); thumb_link_1..3 flexion (about link x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import (
    OPTICAL_RPY_IN_BODY,
    box_inertia,
    cylinder_inertia,
    look_at_optical,
    matrix_to_rpy,
)
from affordance_ros.core.cell.hand import FINGERS, PALM_FRAME

DEG = math.pi / 180.0


@dataclass(frozen=True)
class ArmJointSpec:
    """Motoman SIA10-like axis: name, axis, |limit| [rad], velocity [rad/s], effort [N m]."""

    name: str
    axis: tuple[float, float, float]
    limit: float
    velocity: float
    effort: float


# Limits after the SIA10F data sheet (S +-180, L +-110, E +-170, U +-135, R +-180, B +-110,
# T +-180 deg; 130-200 deg/s), efforts sized to hold the stretched arm with margin.
ARM_JOINTS: tuple[ArmJointSpec, ...] = (
    ArmJointSpec("arm_joint_1", (0, 0, 1), 180 * DEG, 130 * DEG, 150.0),
    ArmJointSpec("arm_joint_2", (0, 1, 0), 110 * DEG, 130 * DEG, 150.0),
    ArmJointSpec("arm_joint_3", (0, 0, 1), 170 * DEG, 170 * DEG, 80.0),
    ArmJointSpec("arm_joint_4", (0, 1, 0), 135 * DEG, 130 * DEG, 80.0),
    ArmJointSpec("arm_joint_5", (0, 0, 1), 180 * DEG, 200 * DEG, 40.0),
    ArmJointSpec("arm_joint_6", (0, 1, 0), 110 * DEG, 200 * DEG, 30.0),
    ArmJointSpec("arm_joint_7", (0, 0, 1), 180 * DEG, 200 * DEG, 20.0),
)

FINGER_FLEX_LIMIT = 1.6  # [rad] per flexion joint; a fist is ~1.5
THUMB_OPPOSITION_LIMIT = 1.6
THUMB_FLEX_LIMIT = 1.4
THUMB_BASE_Z = 0.015  # [m] thumb base along the palm, from the wrist


def _f(value: float) -> str:
    value = float(value)
    if abs(value) < 5e-13:
        value = 0.0
    return f"{value:.9g}"


def _v(values) -> str:
    return " ".join(_f(v) for v in values)


class _Writer:
    def __init__(self, name: str):
        self.lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']

    def text(self) -> str:
        return "\n".join(self.lines + ["</robot>", ""])

    def material(self, name: str, rgba) -> None:
        self.lines += [f'  <material name="{name}"><color rgba="{_v(rgba)}"/></material>']

    def link(self, name: str, shapes=(), mass: float | None = None, com=(0, 0, 0),
             inertia=(0, 0, 0), material: str | None = None) -> None:
        """`shapes`: list of (kind, dims, xyz, rpy); kind 'box' dims=size, 'cylinder'
        dims=(radius, length). Visual == collision."""
        out = [f'  <link name="{name}">']
        if mass is not None:
            ixx, iyy, izz = inertia
            out += [
                "    <inertial>",
                f'      <origin xyz="{_v(com)}" rpy="0 0 0"/>',
                f'      <mass value="{_f(mass)}"/>',
                f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0"'
                f' izz="{_f(izz)}"/>',
                "    </inertial>",
            ]
        for kind, dims, xyz, rpy in shapes:
            if kind == "box":
                geom = f'<box size="{_v(dims)}"/>'
            else:
                geom = f'<cylinder radius="{_f(dims[0])}" length="{_f(dims[1])}"/>'
            origin = f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'
            mat = f'<material name="{material}"/>' if material else ""
            out += [f"    <visual>{origin}<geometry>{geom}</geometry>{mat}</visual>"]
            out += [f"    <collision>{origin}<geometry>{geom}</geometry></collision>"]
        out += ["  </link>"]
        self.lines += out

    def joint(self, name: str, kind: str, parent: str, child: str, xyz=(0, 0, 0),
              rpy=(0, 0, 0), axis=None, lower=0.0, upper=0.0, effort=0.0, velocity=0.0,
              damping: float | None = None) -> None:
        out = [
            f'  <joint name="{name}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
        ]
        if kind != "fixed":
            out += [
                f'    <axis xyz="{_v(axis)}"/>',
                f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}"'
                f' velocity="{_f(velocity)}"/>',
            ]
            if damping is not None:
                out += [f'    <dynamics damping="{_f(damping)}" friction="0"/>']
        out += ["  </joint>"]
        self.lines += out


def _cylinder_link(w: _Writer, name: str, radius: float, length: float, mass: float,
                   material: str) -> None:
    w.link(name, [("cylinder", (radius, length), (0, 0, length / 2), (0, 0, 0))], mass,
           (0, 0, length / 2), cylinder_inertia(mass, radius, length), material)


def _box_link(w: _Writer, name: str, size, center, mass: float, material: str) -> None:
    w.link(name, [("box", size, center, (0, 0, 0))], mass, center, box_inertia(mass, size),
           material)


FRAME_MASS = 1e-3  # [kg] PyBullet gives inertial-less links 1 kg, so frames get a token mass


def _frame_link(w: _Writer, name: str) -> None:
    w.link(name, mass=FRAME_MASS, inertia=(1e-8, 1e-8, 1e-8))


def camera_body_rpy(config: SimCellConfig) -> tuple[float, float, float]:
    """rpy of `camera_link` (x forward, z up) in the world frame, from the look-at config."""
    r_opt = look_at_optical(config.camera.position, config.camera.target)
    # body axes: x = optical z, y = -optical x, z = -optical y
    r_body = np.column_stack([r_opt[:, 2], -r_opt[:, 0], -r_opt[:, 1]])
    return matrix_to_rpy(r_body)


def cell_urdf(config: SimCellConfig | None = None) -> str:
    """URDF of the robot: bar, 7-DOF arm, 16-DOF hand, plus fixed TF-only frames."""
    cfg = config or SimCellConfig()
    arm, hand, table = cfg.arm, cfg.hand, cfg.table
    w = _Writer("affordance_cell")
    w.material("bar_grey", (0.5, 0.5, 0.55, 1))
    w.material("motoman_blue", (0.15, 0.3, 0.75, 1))
    w.material("hand_silver", (0.8, 0.8, 0.82, 1))

    # Bar: fixed base, its link frame is the world origin.
    _cylinder_link(w, "base_link", arm.bar_radius, arm.bar_height, arm.bar_mass, "bar_grey")

    lengths = (arm.shoulder_offset, *arm.link_lengths)
    parent, offset = "base_link", arm.bar_height
    for i, spec in enumerate(ARM_JOINTS):
        child = f"arm_link_{i + 1}"
        w.joint(spec.name, "revolute", parent, child, (0, 0, offset), axis=spec.axis,
                lower=-spec.limit, upper=spec.limit, effort=spec.effort,
                velocity=spec.velocity, damping=arm.joint_damping)
        _cylinder_link(w, child, arm.link_radii[i], lengths[i], arm.link_masses[i],
                       "motoman_blue")
        parent, offset = child, lengths[i]

    # Hand: palm box from the flange along z, inner surface at +x.
    pl, pw, pt = hand.palm_length, hand.palm_width, hand.palm_thickness
    w.joint("palm_joint", "fixed", parent, "palm", (0, 0, offset))
    _box_link(w, "palm", (pt, pw, pl), (0, 0, pl / 2), hand.palm_mass, "hand_silver")
    # palm_center axes in palm coordinates: x = palm z, y = -palm y, z = palm x.
    w.joint(f"{PALM_FRAME}_joint", "fixed", "palm", PALM_FRAME, (pt / 2, 0, pl / 2),
            rpy=matrix_to_rpy(np.array([[0, 0, 1], [0, -1, 0], [1, 0, 0]], float)))
    _frame_link(w, PALM_FRAME)

    fw, ft, fm = hand.finger_width, hand.finger_thickness, hand.finger_link_mass
    spacing = pw / len(FINGERS)
    flex = dict(effort=hand.joint_effort, velocity=hand.joint_velocity_limit,
                damping=hand.joint_damping)
    for k, finger in enumerate(FINGERS):
        y = (1.5 - k) * spacing  # index on the thumb (+y) side
        parent_link, xyz = "palm", (0, y, pl)
        for j, length in enumerate(hand.finger_lengths[k]):
            link = f"{finger}_link_{j + 1}"
            w.joint(f"{finger}_joint_{j + 1}", "revolute", parent_link, link, xyz,
                    axis=(0, 1, 0), lower=0.0, upper=FINGER_FLEX_LIMIT, **flex)
            _box_link(w, link, (ft, fw, length), (0, 0, length / 2), fm, "hand_silver")
            parent_link, xyz = link, (0, 0, length)

    # Thumb: opposition about -palm z at the palm's thumb side near the wrist, then three
    # flexion joints about link x; open thumb lies in the palm plane pointing to +y, tilted
    # by thumb_tilt towards the fingers.
    l0, l1, l2, l3 = hand.thumb_lengths
    w.joint("thumb_joint_1", "revolute", "palm", "thumb_base_link", (0, pw / 2, THUMB_BASE_Z),
            axis=(0, 0, -1), lower=0.0, upper=THUMB_OPPOSITION_LIMIT, **flex)
    _box_link(w, "thumb_base_link", (ft, l0, fw), (0, l0 / 2, 0), fm, "hand_silver")
    tilt_rpy = (-(math.pi / 2 - hand.thumb_tilt), 0, 0)
    parent_link, xyz, rpy = "thumb_base_link", (0, l0, 0), tilt_rpy
    for j, length in enumerate((l1, l2, l3)):
        link = f"thumb_link_{j + 1}"
        w.joint(f"thumb_joint_{j + 2}", "revolute", parent_link, link, xyz, rpy=rpy,
                axis=(1, 0, 0), lower=0.0, upper=THUMB_FLEX_LIMIT, **flex)
        _box_link(w, link, (ft, fw, length), (0, 0, length / 2), fm, "hand_silver")
        parent_link, xyz, rpy = link, (0, 0, length), (0, 0, 0)

    # TF-only frames (no geometry, token mass).
    table_center = (table.near_edge_x + table.depth_x / 2, table.center_y, table.height)
    w.joint("table_top_joint", "fixed", "base_link", "table_top", table_center)
    _frame_link(w, "table_top")
    w.joint("camera_joint", "fixed", "base_link", "camera_link", cfg.camera.position,
            rpy=camera_body_rpy(cfg))
    _frame_link(w, "camera_link")
    w.joint("camera_optical_joint", "fixed", "camera_link", "camera_optical_frame",
            rpy=OPTICAL_RPY_IN_BODY)
    _frame_link(w, "camera_optical_frame")
    return w.text()


TABLE_LEG_SIZE = 0.05  # [m] square legs at the corners


def table_urdf(config: SimCellConfig | None = None) -> str:
    """URDF of the table; its link frame is the centre of the top surface (load it there)."""
    table = (config or SimCellConfig()).table
    dx, dy, h, t = table.depth_x, table.width_y, table.height, table.thickness
    w = _Writer("table")
    w.material("table_wood", (0.6, 0.45, 0.3, 1))
    leg_h = h - t
    s = TABLE_LEG_SIZE
    shapes = [("box", (dx, dy, t), (0, 0, -t / 2), (0, 0, 0))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            shapes.append(("box", (s, s, leg_h),
                           (sx * (dx - s) / 2, sy * (dy - s) / 2, -t - leg_h / 2), (0, 0, 0)))
    mass = 20.0  # only used if the table is made dynamic; it is loaded as a fixed base
    w.link("table", shapes, mass, (0, 0, -t / 2), box_inertia(mass, (dx, dy, t)), "table_wood")
    return w.text()
