"""Pinhole intrinsics of the SR-4000-like range camera, shared by the simulated camera
(core.sim.camera, PyBullet) and the stand-in driver's ray-caster (core.drivers.standin, numpy
only): the attribute names are those range_features and CameraInfo expect."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.config import CameraConfig


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels (square pixels: fx == fy)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_pixel_angle(cls, width: int, height: int, deg_per_pixel: float) -> CameraIntrinsics:
        """fx = fy from `deg_per_pixel` across the width; the principal point where PyBullet's
        TinyRenderer puts it, (W/2, H/2 - 1), so the sim's images and the stand-in driver's
        ray-cast ones line up pixel for pixel."""
        hfov = math.radians(width * deg_per_pixel)
        f = (width / 2.0) / math.tan(hfov / 2.0)
        return cls(width, height, f, f, width / 2.0, height / 2.0 - 1.0)

    @classmethod
    def from_config(cls, cfg: CameraConfig) -> CameraIntrinsics:
        return cls.from_pixel_angle(cfg.width, cfg.height, cfg.deg_per_pixel)

    @property
    def hfov(self) -> float:
        """Horizontal field of view [rad]."""
        return 2.0 * math.atan((self.width / 2.0) / self.fx)

    @property
    def vfov(self) -> float:
        """Vertical field of view [rad] (33.6 deg: slightly above 144 * 0.23 = 33.1 deg
        because fx = fy and 0.23 deg/px is exact horizontally)."""
        return 2.0 * math.atan((self.height / 2.0) / self.fy)

    @property
    def k(self) -> np.ndarray:
        """3x3 camera matrix K."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def ray_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Normalised image coordinates ((u - cx) / fx, (v - cy) / fy), each (H, W)."""
        u = (np.arange(self.width) - self.cx) / self.fx
        v = (np.arange(self.height) - self.cy) / self.fy
        return np.meshgrid(u, v)
