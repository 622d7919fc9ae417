"""SR-4000-like range camera rendered with PyBullet's TinyRenderer.

Output follows REP 118: depth = z along the optical axis in metres (float32), NaN = no return.
Pixel (u, v) = (column, row), row 0 at the top, pixel centres at integer coordinates (OpenCV /
ROS CameraInfo convention). TinyRenderer samples the symmetric frustum at pixel corners and
flips rows, so the principal point of its images is (W/2, H/2 - 1), not ((W-1)/2, (H-1)/2):
measured to 1e-6 m on planes at several resolutions; half a pixel is ~3 mm of depth on the
table seen at 45 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.config import CameraConfig
from affordance_ros.core.cell.geometry import (
    look_at_optical,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from affordance_ros.core.cell.intrinsics import CameraIntrinsics


@dataclass
class RangeImage:
    """One frame. `position`/`orientation` = pose of the optical frame in the world
    (orientation quaternion xyzw, world <- optical); `stamp` = sim time [s]."""

    depth: np.ndarray  # (H, W) float32 [m], z-depth, NaN = invalid
    confidence: np.ndarray  # (H, W) float32 in [0, 1], 0 where depth is NaN
    intrinsics: CameraIntrinsics
    position: np.ndarray
    orientation: np.ndarray
    stamp: float
    frame_id: str = "camera_optical_frame"
    # (H, W) int32 PyBullet body id seen by each pixel (-1 = none); only when rendered with
    # segmentation=True (ground truth for tests; a real camera has none)
    segmentation: np.ndarray | None = None

    def points_optical(self) -> np.ndarray:
        """(H, W, 3) points in the optical frame [m] (NaN where invalid)."""
        xn, yn = self.intrinsics.ray_grid()
        z = self.depth.astype(np.float64)
        return np.stack([xn * z, yn * z, z], axis=-1)

    def points_world(self) -> np.ndarray:
        """(H, W, 3) points in the world frame [m] (NaN where invalid)."""
        r = quaternion_to_matrix(self.orientation)
        return self.points_optical() @ r.T + self.position


def project_points(points_world, position, orientation, intrinsics: CameraIntrinsics):
    """World points (N, 3) -> (u, v, z) arrays: pixel coordinates and optical-axis depth."""
    r = quaternion_to_matrix(orientation)
    p = (np.atleast_2d(np.asarray(points_world, float)) - np.asarray(position, float)) @ r
    z = p[:, 2]
    k = intrinsics
    return k.fx * p[:, 0] / z + k.cx, k.fy * p[:, 1] / z + k.cy, z


def depth_confidence(depth: np.ndarray, intrinsics: CameraIntrinsics,
                     cfg: CameraConfig) -> np.ndarray:
    """Confidence in [0, 1]: incidence-angle term x depth-discontinuity term.

    Angle: normals from the depth image (cross product of central differences of the
    back-projected points); 1 when the surface faces the ray, falling linearly in cos(angle) to
    0 at `grazing_angle_deg`. Edges: discontinuity d = max over the 4 pixel directions of
    |z(p-d) - 2 z(p) + z(p+d)| (about 0 on planes, ~jump height at depth edges), mapped
    linearly from 1 at `edge_jump_min` to 0 at `edge_jump_max`. NaN depth -> 0, and so are
    pixels next to a NaN (mixed pixels at silhouettes)."""
    # float32 and explicit component arithmetic: this runs for every rendered frame inside the
    # sim loop (np.cross / np.gradient on stacked float64 points cost ~3x more).
    z = depth.astype(np.float32)
    xn, yn = (g.astype(np.float32) for g in intrinsics.ray_grid())
    x, y = xn * z, yn * z
    ux, uy, uz = (np.gradient(c, axis=1) for c in (x, y, z))
    vx, vy, vz = (np.gradient(c, axis=0) for c in (x, y, z))
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_inc = np.abs(nx * xn + ny * yn + nz) / (
            np.sqrt(nx * nx + ny * ny + nz * nz) * np.sqrt(xn * xn + yn * yn + 1.0))
    cos_g = math.cos(math.radians(cfg.grazing_angle_deg))
    c_angle = np.clip((cos_inc - cos_g) / (1.0 - cos_g), 0.0, 1.0)

    zp = np.pad(z, 1, mode="edge")
    h, w = z.shape
    center2 = 2.0 * zp[1:-1, 1:-1]
    jump = np.zeros_like(z)
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = zp[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
        b = zp[1 - dr : 1 - dr + h, 1 - dc : 1 - dc + w]
        np.fmax(jump, np.abs(a - center2 + b), out=jump)  # fmax ignores NaN neighbours...
    jump[~np.isfinite(zp[:-2, 1:-1] + zp[2:, 1:-1] + zp[1:-1, :-2] + zp[1:-1, 2:]
                      + zp[:-2, :-2] + zp[2:, 2:] + zp[:-2, 2:] + zp[2:, :-2])] = np.inf
    span = max(cfg.edge_jump_max - cfg.edge_jump_min, 1e-9)  # ...so flag NaN neighbours here
    c_edge = np.clip((cfg.edge_jump_max - jump) / span, 0.0, 1.0)

    conf = np.nan_to_num(c_angle * c_edge, nan=0.0)
    conf[np.isnan(z)] = 0.0
    return conf.astype(np.float32, copy=False)


class RangeCamera:
    """Renders depth + confidence for a pose; rendering (~12.5 ms) only happens on request."""

    def __init__(self, config: CameraConfig | None = None,
                 rng: np.random.Generator | None = None):
        self.config = config or CameraConfig()
        self.intrinsics = CameraIntrinsics.from_config(self.config)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        c = self.config
        if not 0 < c.near_plane < c.min_range <= c.max_range < c.far_plane:
            raise ValueError("camera needs 0 < near_plane < min_range <= max_range < far_plane")
        xn, yn = self.intrinsics.ray_grid()
        self._ray_norm = np.sqrt(1.0 + xn * xn + yn * yn)  # radial range = z * this

    def default_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Optical-frame pose (position, quaternion xyzw) from the look-at configuration."""
        r = look_at_optical(self.config.position, self.config.target)
        return np.asarray(self.config.position, float), matrix_to_quaternion(r)

    def projection_matrix(self, pybullet) -> list[float]:
        c = self.config
        return pybullet.computeProjectionMatrixFOV(
            fov=math.degrees(self.intrinsics.vfov),
            aspect=c.width / c.height,
            nearVal=c.near_plane,
            farVal=c.far_plane,
        )

    @staticmethod
    def view_matrix(pybullet, position, orientation) -> list[float]:
        r = quaternion_to_matrix(orientation)
        eye = np.asarray(position, float)
        return pybullet.computeViewMatrix(
            cameraEyePosition=eye.tolist(),
            cameraTargetPosition=(eye + r[:, 2]).tolist(),
            cameraUpVector=(-r[:, 1]).tolist(),  # optical y points down
        )

    def render(self, client_id: int, position=None, orientation=None, stamp: float = 0.0,
               noise: bool = True, segmentation: bool = False) -> RangeImage:
        """Render one frame in physics client `client_id` from the optical-frame pose
        (defaults to the configured mount). `noise=False` gives the ideal depth;
        `segmentation=True` also fills RangeImage.segmentation (same render)."""
        import pybullet

        if position is None or orientation is None:
            dp, dq = self.default_pose()
            position = dp if position is None else position
            orientation = dq if orientation is None else orientation
        position = np.asarray(position, float)
        orientation = np.asarray(orientation, float)
        c = self.config
        _, _, _, zbuf, seg = pybullet.getCameraImage(
            c.width,
            c.height,
            viewMatrix=self.view_matrix(pybullet, position, orientation),
            projectionMatrix=self.projection_matrix(pybullet),
            renderer=pybullet.ER_TINY_RENDERER,
            shadow=0,
            flags=0 if segmentation else pybullet.ER_NO_SEGMENTATION_MASK,
            physicsClientId=client_id,
        )
        zbuf = np.reshape(np.asarray(zbuf, dtype=np.float64), (c.height, c.width))
        depth = self.depth_from_buffer(zbuf)
        conf = depth_confidence(depth, self.intrinsics, c)
        if noise and c.noise_sigma > 0:
            sigma = c.noise_sigma * (1.0 + c.noise_low_confidence_gain * (1.0 - conf))
            depth = depth + self.rng.normal(0.0, 1.0, depth.shape) * sigma
        seg = (np.reshape(np.asarray(seg, dtype=np.int32), (c.height, c.width))
               if segmentation else None)
        return RangeImage(depth.astype(np.float32), conf, self.intrinsics, position,
                          orientation / np.linalg.norm(orientation), float(stamp),
                          segmentation=seg)

    def depth_from_buffer(self, zbuf: np.ndarray) -> np.ndarray:
        """OpenGL depth buffer in [0, 1] -> metric z-depth; NaN for background and for radial
        ranges outside [min_range, max_range]."""
        c = self.config
        near, far = c.near_plane, c.far_plane
        with np.errstate(divide="ignore", invalid="ignore"):
            z = far * near / (far - (far - near) * zbuf)
        radial = z * self._ray_norm
        invalid = (zbuf >= 1.0 - 1e-7) | (radial < c.min_range) | (radial > c.max_range)
        return np.where(invalid, np.nan, z)
