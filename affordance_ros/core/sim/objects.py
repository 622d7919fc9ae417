"""Phase II objects: boxes, cylinders and spheres of random size (8-40 cm) on the table.

Dimensions convention (same as affordance_interfaces/ObjectState): box (x, y, z) edge lengths;
cylinder (diameter, height), axis = body z; sphere (diameter,). All in metres.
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

SHAPES: tuple[str, ...] = ("box", "cylinder", "sphere")
STATUSES: tuple[str, ...] = ("on_table", "fallen", "in_hand", "moving")
_N_DIMS = {"box": 3, "cylinder": 2, "sphere": 1}
_COLORS = {"box": (0.85, 0.35, 0.2, 1.0), "cylinder": (0.2, 0.7, 0.3, 1.0),
           "sphere": (0.9, 0.8, 0.2, 1.0)}


def check_shape_dimensions(shape: str, dimensions) -> tuple[float, ...]:
    """Validate a shape name and its dimensions; returns the dimensions as a float tuple."""
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}; expected one of {SHAPES}")
    dims = tuple(float(d) for d in np.asarray(dimensions, dtype=float).reshape(-1))
    if len(dims) != _N_DIMS[shape]:
        raise ValueError(f"{shape} needs {_N_DIMS[shape]} dimension(s), got {len(dims)}")
    if not all(math.isfinite(d) and d > 0 for d in dims):
        raise ValueError(f"{shape} dimensions must be finite and > 0, got {dims}")
    return dims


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


def sample_shape(rng: np.random.Generator, cfg: ObjectConfig) -> str:
    w = np.asarray(cfg.shape_weights, float)
    return SHAPES[int(rng.choice(len(SHAPES), p=w / w.sum()))]


def sample_dimensions(rng: np.random.Generator, shape: str, cfg: ObjectConfig) -> tuple:
    """Each dimension uniform in [size_min, size_max]."""
    return tuple(float(v) for v in rng.uniform(cfg.size_min, cfg.size_max, _N_DIMS[shape]))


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
