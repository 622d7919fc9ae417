"""Phase II objects: boxes, cylinders and spheres of random size (8-40 cm) on the table.

Shapes and the dimensions convention: core.cell.shapes (shared with the stand-in driver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from affordance_ros.core.cell.config import ObjectConfig
from affordance_ros.core.cell.geometry import (
    matrix_to_quaternion,
    quaternion_to_matrix,
    rot_x,
    rot_z,
)
from affordance_ros.core.cell.shapes import (  # noqa: F401 (core.sim.cell calls obj.check_...)
    DIMENSION_COUNTS,
    SHAPES,
    check_shape_dimensions,
)

STATUSES: tuple[str, ...] = ("on_table", "fallen", "in_hand", "moving")
_N_DIMS = DIMENSION_COUNTS  # the name core.phase2.exploration reads
_COLORS = {"box": (0.85, 0.35, 0.2, 1.0), "cylinder": (0.2, 0.7, 0.3, 1.0),
           "sphere": (0.9, 0.8, 0.2, 1.0)}


def volume(shape: str, dims) -> float:
    """Volume [m^3]."""
    if shape == "box":
        return float(np.prod(dims))
    if shape == "cylinder":
        return math.pi * (dims[0] / 2) ** 2 * dims[1]
    return math.pi * dims[0] ** 3 / 6


def default_mass(shape: str, dims, cfg: ObjectConfig) -> float:
    """density x volume, clipped to [mass_min, mass_max] [kg]."""
    return float(np.clip(cfg.density * volume(shape, dims), cfg.mass_min, cfg.mass_max))


def half_height(shape: str, dims, orientation) -> float:
    """Half extent [m] along world z of the shape in `orientation` (xyzw)."""
    r = quaternion_to_matrix(orientation)
    if shape == "box":
        return 0.5 * float(np.abs(r[2, :]) @ np.asarray(dims))
    if shape == "cylinder":
        c = abs(r[2, 2])  # |cos| of the axis tilt
        return c * dims[1] / 2 + math.sqrt(max(0.0, 1.0 - c * c)) * dims[0] / 2
    return dims[0] / 2


def footprint_radius(shape: str, dims, orientation) -> float:
    """Radius [m] of a circle about the centre that holds the shape's footprint on the table
    in `orientation` (xyzw): two objects whose circles are apart do not touch."""
    r = quaternion_to_matrix(orientation)
    if shape == "box":
        return 0.5 * math.hypot(*(np.abs(r[:2, :]) @ np.asarray(dims)))
    if shape == "sphere":
        return dims[0] / 2
    if abs(r[2, 2]) > 0.5:  # upright cylinder
        return dims[0] / 2
    return 0.5 * math.hypot(dims[0], dims[1])


def sample_shape(rng: np.random.Generator, cfg: ObjectConfig) -> str:
    w = np.asarray(cfg.shape_weights, float)
    return SHAPES[int(rng.choice(len(SHAPES), p=w / w.sum()))]


def sample_dimensions(rng: np.random.Generator, shape: str, cfg: ObjectConfig) -> tuple:
    """Each dimension uniform in [size_min, size_max]."""
    return tuple(float(v) for v in rng.uniform(cfg.size_min, cfg.size_max, DIMENSION_COUNTS[shape]))


def sample_orientation(rng: np.random.Generator, shape: str, cfg: ObjectConfig) -> np.ndarray:
    """Random yaw; cylinders lie on their side with probability cylinder_lying_probability."""
    r = rot_z(rng.uniform(-math.pi, math.pi))
    if shape == "cylinder" and rng.random() < cfg.cylinder_lying_probability:
        r = r @ rot_x(math.pi / 2)
    return matrix_to_quaternion(r)


@dataclass
class ObjectState:
    """Ground truth of one object (world frame, SI units)."""

    id: int
    shape: str
    dimensions: tuple[float, ...]
    mass: float
    position: np.ndarray  # (3,) [m] centre of mass
    orientation: np.ndarray  # (4,) quaternion xyzw
    linear_velocity: np.ndarray  # (3,) [m/s]
    angular_velocity: np.ndarray  # (3,) [rad/s]
    status: str  # one of STATUSES
    hand_zones: tuple[str, ...] = field(default_factory=tuple)  # tactile zones touching it
    touching_table: bool = False
