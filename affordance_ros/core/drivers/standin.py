"""ROS-free core of `standin_driver`: a stand-in for the Motoman / Gifu / SR-4000 drivers that is
not the simulator (numpy only, no PyBullet), for showing that the graph runs with `sim_bridge`
swapped out.

* `KinematicRobot`: the 7 arm + 16 hand joints in the `/joint_states` order of
  `core.cell.hand`. The arm follows a JointTrajectory by interpolation (linear on positions,
  cubic Hermite when every point has velocities, as a joint_trajectory_controller does); the
  hand moves towards the `/hand_controller/commands` targets at a capped speed. No dynamics,
  no contacts: the tactile zones never fire.
* `SyntheticRangeCamera`: an SR-4000-like camera with the sim camera's intrinsics and mount,
  ray-cast in numpy against the floor, the table and the objects an operator placed (boxes,
  cylinders, spheres that never move). Depth is z along the optical axis (REP 118, NaN = no
  return); confidence falls with incidence angle and at depth edges, like the sim's.

The camera's intrinsics are the sim camera's (`core/cell/intrinsics.py`); its mount is computed
here the way `core/sim/camera.py` computes it (importing that would load PyBullet through
`core.sim`); test/core/test_standin.py checks that they agree.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from affordance_ros.core.cell.hand import (
    ARM_JOINT_NAMES,
    HAND_JOINT_NAMES,
    JOINT_NAMES,
    TACTILE_ZONES,
)
from affordance_ros.core.cell.intrinsics import CameraIntrinsics
from affordance_ros.core.cell.shapes import DIMENSION_COUNTS, SHAPES, check_shape_dimensions
from affordance_ros.core.common.arrays import finite_vector
from affordance_ros.core.common.config import setting

CAMERA_FRAME = "camera_optical_frame"


@dataclass(frozen=True)
class StandinConfig:
    """Defaults equal config/sim_cell.yaml (camera, table, object spot, arm rest pose)."""

    # SR-4000-like camera: 176 x 144 px, 0.23 deg per pixel, mounted looking at the table
    camera_width: int = setting(176, "[px] range image width", lo=1)
    camera_height: int = setting(144, "[px] range image height", lo=1)
    deg_per_pixel: float = setting(0.23, "[deg] angular size of a pixel", lo=0.0)
    camera_position: tuple[float, float, float] = setting((1.85, 0.0, 2.0),
                                                          "[m] camera position, world frame")
    camera_target: tuple[float, float, float] = setting((0.65, 0.0, 0.8), "[m] look-at point "
                                                        "of the camera, world frame")
    min_range: float = setting(0.1, "[m] radial; returns outside [min_range, max_range] are "
                               "NaN", lo=0.0)
    max_range: float = setting(5.0, "[m] radial; see min_range", lo=0.0)
    noise_sigma: float = setting(0.01, "[m] depth noise at confidence 1 (0 = none)", lo=0.0)
    noise_low_confidence_gain: float = setting(1.0, "noise sigma x (1 + gain x (1 - "
                                               "confidence))", lo=0.0)
    grazing_angle_deg: float = setting(80.0, "[deg] confidence 0 at this incidence angle",
                                       lo=0.0)
    edge_jump_min: float = setting(0.02, "[m] depth second difference where confidence starts "
                                   "to drop", lo=0.0)
    edge_jump_max: float = setting(0.06, "[m] ... and reaches 0", lo=0.0)
    # scene: floor at z = 0, table top 100 x 70 cm at 0.75 m, 40 cm in front of the robot
    table_near_edge_x: float = setting(0.4, "[m] world x of the table's near edge")
    table_depth_x: float = setting(0.7, "[m] table depth along x", lo=0.0)
    table_width_y: float = setting(1.0, "[m] table width along y", lo=0.0)
    table_center_y: float = setting(0.0, "[m] world y of the table centre")
    table_height: float = setting(0.75, "[m] world z of the table top")
    table_thickness: float = setting(0.04, "[m] table top thickness", lo=0.0)
    object_spot: tuple[float, float] = setting((0.65, 0.0), "[m] x, y where 'place here' puts "
                                               "an object")
    object_size_min: float = setting(0.08, "[m] random dimensions when a request gives none: "
                                     "lower bound", lo=0.0)
    object_size_max: float = setting(0.4, "[m] random dimensions: upper bound", lo=0.0)
    # robot
    rest_pose: tuple[float, ...] = setting((-0.5, 0.4, 0.0, 2.0, 0.0, -0.83, 0.0),
                                           "[rad] arm joints 1..7 at start")
    hand_max_velocity: float = setting(2.0, "[rad/s] finger speed cap (the controller ramps "
                                       "its own, at up to 2 rad/s)", lo=0.0)
    seed: int = setting(0, "seed of camera noise and random object requests")


# ---------------------------------------------------------------------------- geometry
def quaternion_to_matrix(q) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_to_quaternion(m: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w) with w >= 0."""
    m = np.asarray(m, dtype=float)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2
    y = math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2
    z = math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2
    # signs from the off-diagonal terms, relative to the largest component (stable)
    q = np.array([x, y, z, w])
    k = int(np.argmax(q))
    if k == 3:
        q[:3] = np.copysign(q[:3], [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    elif k == 0:
        q[[1, 2, 3]] = np.copysign(q[[1, 2, 3]], [m[0, 1] + m[1, 0], m[0, 2] + m[2, 0],
                                                   m[2, 1] - m[1, 2]])
    elif k == 1:
        q[[0, 2, 3]] = np.copysign(q[[0, 2, 3]], [m[0, 1] + m[1, 0], m[1, 2] + m[2, 1],
                                                   m[0, 2] - m[2, 0]])
    else:
        q[[0, 1, 3]] = np.copysign(q[[0, 1, 3]], [m[0, 2] + m[2, 0], m[1, 2] + m[2, 1],
                                                   m[1, 0] - m[0, 1]])
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def look_at_optical(position, target) -> np.ndarray:
    """World <- optical rotation (REP 103 optical: z forward, x right, y down), world z up."""
    z = np.asarray(target, float) - np.asarray(position, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera looks straight up or down: no defined image x axis")
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def camera_intrinsics(cfg: StandinConfig) -> CameraIntrinsics:
    return CameraIntrinsics.from_pixel_angle(cfg.camera_width, cfg.camera_height,
                                             cfg.deg_per_pixel)


def camera_pose(cfg: StandinConfig) -> tuple[np.ndarray, np.ndarray]:
    """Optical frame in the world: (position, quaternion xyzw) = the extrinsic calibration."""
    r = look_at_optical(cfg.camera_position, cfg.camera_target)
    return np.asarray(cfg.camera_position, float), matrix_to_quaternion(r)


# ---------------------------------------------------------------------------- objects
@dataclass
class PlacedObject:
    """An object the operator put on the table (world frame, SI units; it never moves)."""

    id: int
    shape: str
    dimensions: tuple[float, ...]  # box (x, y, z); cylinder (diameter, height); sphere (d,)
    position: np.ndarray  # (3,) centre [m]
    orientation: np.ndarray  # (4,) xyzw


def half_height(shape: str, dims, rotation: np.ndarray) -> float:
    """Half extent [m] along world z (how high the centre sits above the support)."""
    if shape == "box":
        return 0.5 * float(np.abs(rotation[2, :]) @ np.asarray(dims))
    if shape == "cylinder":
        c = min(1.0, abs(rotation[2, 2]))
        return c * dims[1] / 2 + math.sqrt(1.0 - c * c) * dims[0] / 2
    return dims[0] / 2


# ---------------------------------------------------------------------------- ray casting
def _slab(o, d, half):
    """Ray/axis-aligned box (centred, half extents `half`) in local coordinates.
    o (3,), d (N, 3) -> t (N,) entry distance (inf = miss), axis index, sign of the face."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    tnear = np.fmin(t1, t2)
    tfar = np.nanmin(np.fmax(t1, t2), axis=1)
    axis = np.nanargmax(np.where(np.isnan(tnear), -np.inf, tnear), axis=1)
    tin = np.take_along_axis(tnear, axis[:, None], axis=1)[:, 0]
    hit = (tin <= tfar) & (tin > 0)
    sign = -np.sign(np.take_along_axis(d, axis[:, None], axis=1)[:, 0])
    return np.where(hit, tin, np.inf), axis, sign


def _box_hits(o, d, centre, rot, dims):
    ol = (o - centre) @ rot
    dl = d @ rot
    t, axis, sign = _slab(ol, dl, np.asarray(dims, float) / 2)
    n_local = np.zeros_like(dl)
    n_local[np.arange(len(dl)), axis] = sign
    return t, n_local @ rot.T


def _sphere_hits(o, d, centre, radius):
    oc = o - centre
    a = np.einsum("ij,ij->i", d, d)
    b = 2.0 * d @ oc
    c = oc @ oc - radius * radius
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    t = np.where((disc >= 0) & (t > 0), t, np.inf)
    with np.errstate(invalid="ignore"):
        n = (o + t[:, None] * d - centre) / radius
    return t, n


def _cylinder_hits(o, d, centre, rot, radius, half_len):
    ol = (o - centre) @ rot
    dl = d @ rot
    # side: (ox + t dx)^2 + (oy + t dy)^2 = r^2 with |z| <= half_len
    a = dl[:, 0] ** 2 + dl[:, 1] ** 2
    b = 2 * (ol[0] * dl[:, 0] + ol[1] * dl[:, 1])
    c = ol[0] ** 2 + ol[1] ** 2 - radius * radius
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        ts = (-b - np.sqrt(disc)) / (2 * a)
        zs = ol[2] + ts * dl[:, 2]
    ts = np.where((disc >= 0) & (ts > 0) & (np.abs(zs) <= half_len), ts, np.inf)
    # caps: z = +-half_len with x^2 + y^2 <= r^2; the near cap faces the ray
    with np.errstate(invalid="ignore", divide="ignore"):
        cap_z = -np.sign(dl[:, 2]) * half_len
        tc = (cap_z - ol[2]) / dl[:, 2]
        xc, yc = ol[0] + tc * dl[:, 0], ol[1] + tc * dl[:, 1]
    tc = np.where((tc > 0) & (xc * xc + yc * yc <= radius * radius), tc, np.inf)
    side = ts <= tc
    t = np.where(side, ts, tc)
    p = ol + np.nan_to_num(t, posinf=0.0)[:, None] * dl
    n_local = np.where(side[:, None], np.column_stack([p[:, 0], p[:, 1], np.zeros(len(p))])
                       / radius, np.column_stack([np.zeros((len(p), 2)), np.sign(cap_z)]))
    return t, n_local @ rot.T


class SyntheticRangeCamera:
    """Renders depth + confidence of the scene from the configured mount (~10 ms a frame)."""

    def __init__(self, config: StandinConfig | None = None):
        self.config = cfg = config or StandinConfig()
        if not 0 < cfg.min_range <= cfg.max_range:
            raise ValueError("camera needs 0 < min_range <= max_range")
        self.intrinsics = k = camera_intrinsics(cfg)
        self.position, self.orientation = camera_pose(cfg)
        self.rotation = quaternion_to_matrix(self.orientation)  # world <- optical
        xn, yn = k.ray_grid()
        rays_optical = np.stack([xn, yn, np.ones_like(xn)], axis=-1).reshape(-1, 3)
        # z component 1 in the optical frame: the ray parameter t is the z-depth itself
        self.rays = rays_optical @ self.rotation.T
        self._ray_norm = np.linalg.norm(rays_optical, axis=1)
        self.rng = np.random.default_rng(cfg.seed)
        c = cfg
        table_centre = (c.table_near_edge_x + c.table_depth_x / 2, c.table_center_y,
                        c.table_height - c.table_thickness / 2)
        self._table = (np.asarray(table_centre), np.eye(3),
                       (c.table_depth_x, c.table_width_y, c.table_thickness))

    def render(self, objects: Sequence[PlacedObject] = (), noise: bool = True
               ) -> tuple[np.ndarray, np.ndarray]:
        """(depth, confidence), each (H, W) float32: depth [m] with NaN = no return,
        confidence in [0, 1] (0 where depth is NaN)."""
        o, d = self.position, self.rays
        n = len(d)
        # floor z = 0 (normal +z), then the table and every object: keep the nearest hit
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf)
        normal = np.tile([0.0, 0.0, 1.0], (n, 1))
        hits = [_box_hits(o, d, *self._table)]
        for obj in objects:
            rot = quaternion_to_matrix(obj.orientation)
            if obj.shape == "box":
                hits.append(_box_hits(o, d, obj.position, rot, obj.dimensions))
            elif obj.shape == "sphere":
                hits.append(_sphere_hits(o, d, obj.position, obj.dimensions[0] / 2))
            else:
                hits.append(_cylinder_hits(o, d, obj.position, rot, obj.dimensions[0] / 2,
                                           obj.dimensions[1] / 2))
        for th, nh in hits:
            closer = th < t
            t = np.where(closer, th, t)
            normal[closer] = nh[closer]
        radial = t * self._ray_norm
        depth = np.where(np.isfinite(t) & (radial >= self.config.min_range)
                         & (radial <= self.config.max_range), t, np.nan)
        cos_inc = np.abs(np.einsum("ij,ij->i", normal, d)) / self._ray_norm
        k = self.intrinsics
        depth = depth.reshape(k.height, k.width)
        conf = self._confidence(depth, cos_inc.reshape(k.height, k.width))
        cfg = self.config
        if noise and cfg.noise_sigma > 0:
            sigma = cfg.noise_sigma * (1.0 + cfg.noise_low_confidence_gain * (1.0 - conf))
            depth = depth + self.rng.normal(0.0, 1.0, depth.shape) * sigma
        return depth.astype(np.float32), conf

    def _confidence(self, depth: np.ndarray, cos_inc: np.ndarray) -> np.ndarray:
        """Incidence term (1 facing the ray -> 0 at the grazing angle) x edge term (1 below
        edge_jump_min of depth second difference -> 0 at edge_jump_max); 0 next to NaN."""
        cfg = self.config
        cos_g = math.cos(math.radians(cfg.grazing_angle_deg))
        c_angle = np.clip((cos_inc - cos_g) / (1.0 - cos_g), 0.0, 1.0)
        zp = np.pad(depth, 1, mode="edge")
        h, w = depth.shape
        jump = np.zeros_like(depth)
        invalid = np.isnan(depth)
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = zp[1 + dr:1 + dr + h, 1 + dc:1 + dc + w]
            b = zp[1 - dr:1 - dr + h, 1 - dc:1 - dc + w]
            jump = np.fmax(jump, np.abs(a - 2 * depth + b))
            invalid |= np.isnan(a) | np.isnan(b)
        span = max(cfg.edge_jump_max - cfg.edge_jump_min, 1e-9)
        c_edge = np.clip((cfg.edge_jump_max - jump) / span, 0.0, 1.0)
        conf = np.where(invalid, 0.0, c_angle * c_edge)
        return conf.astype(np.float32)


# ---------------------------------------------------------------------------- robot
@dataclass
class _Trajectory:
    index: np.ndarray  # joint slots it drives
    start: float  # absolute time of time_from_start = 0
    times: np.ndarray  # (K,) from start, first = 0 (the current state)
    positions: np.ndarray  # (K, J)
    velocities: np.ndarray | None  # (K, J) for cubic Hermite, None = linear

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        tau = t - self.start
        q, v = self.positions, self.velocities
        if tau <= 0:
            return q[0].copy(), np.zeros(q.shape[1])
        if tau >= self.times[-1]:
            return q[-1].copy(), np.zeros(q.shape[1])
        i = int(np.searchsorted(self.times, tau, side="right")) - 1
        h = self.times[i + 1] - self.times[i]
        s = (tau - self.times[i]) / h
        if v is None:
            return q[i] + s * (q[i + 1] - q[i]), (q[i + 1] - q[i]) / h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, \
            s**3 - s**2
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, \
            3 * s**2 - 2 * s
        pos = h00 * q[i] + h10 * h * v[i] + h01 * q[i + 1] + h11 * h * v[i + 1]
        vel = (d00 * q[i] + d01 * q[i + 1]) / h + d10 * v[i] + d11 * v[i + 1]
        return pos, vel


@dataclass
class KinematicRobot:
    """Joint positions that follow commands exactly (a perfect position-controlled robot).

    Time is any monotonic clock in seconds (the node uses ROS time); call `update(t)` before
    reading `positions` / `velocities`."""

    config: StandinConfig = field(default_factory=StandinConfig)
    limits: Mapping[str, tuple[float, float]] | None = None  # name -> (lower, upper) [rad]
    names: tuple[str, ...] = JOINT_NAMES

    def __post_init__(self):
        self._slot = {n: i for i, n in enumerate(self.names)}
        self._hand = np.array([self._slot[n] for n in HAND_JOINT_NAMES])
        self.positions = np.zeros(len(self.names))
        self.positions[[self._slot[n] for n in ARM_JOINT_NAMES]] = finite_vector(
            self.config.rest_pose, len(ARM_JOINT_NAMES), "rest_pose")
        self.velocities = np.zeros(len(self.names))
        self.hand_goal = self.positions[self._hand].copy()
        self.time: float | None = None
        self.trajectory: _Trajectory | None = None

    def _check_limits(self, names, q, what: str) -> None:
        if self.limits is None:
            return
        for name, value in zip(names, q):
            if name in self.limits:
                lo, hi = self.limits[name]
                if not lo - 1e-6 <= value <= hi + 1e-6:
                    raise ValueError(f"{what}: {name} = {value:.4f} rad outside "
                                     f"[{lo:.4f}, {hi:.4f}]")

    def follow_trajectory(self, joint_names: Sequence[str], points: Sequence[Mapping],
                          start_time: float, now: float) -> float:
        """points: {positions, velocities (empty/None = none), time_from_start} per waypoint.
        The first segment starts from the current positions at `start_time` (a start in the
        past starts now). Replaces an active trajectory. Returns the end time.
        Raises ValueError with the reason on malformed input."""
        names = [str(n) for n in joint_names]
        if not names:
            raise ValueError("trajectory has no joint names")
        unknown = [n for n in names if n not in self._slot]
        if unknown:
            raise ValueError(f"unknown joint names: {unknown}")
        if len(set(names)) != len(names):
            raise ValueError("duplicate joint names")
        if not points:
            raise ValueError("trajectory has no points")
        self.update(now)
        idx = np.array([self._slot[n] for n in names])
        has_vel = [bool(p.get("velocities") is not None and len(p["velocities"])) for p in points]
        if any(has_vel) and not all(has_vel):
            raise ValueError("velocities must be given for all points or for none")
        times, pos, vel = [0.0], [self.positions[idx].copy()], [np.zeros(len(idx))]
        prev = -math.inf
        for i, p in enumerate(points):
            tp = float(p["time_from_start"])
            if not math.isfinite(tp) or tp <= prev or tp < 0:
                raise ValueError(f"point {i}: time_from_start {tp} s must be finite, >= 0 and "
                                 "after the previous point")
            prev = tp
            q = finite_vector(p["positions"], len(idx), f"point {i} positions")
            self._check_limits(names, q, f"point {i}")
            if tp == 0.0:  # a first point at 0 replaces the current state
                times, pos, vel = [], [], []
            times.append(tp)
            pos.append(q)
            vel.append(finite_vector(p["velocities"], len(idx), f"point {i} velocities")
                       if all(has_vel) else np.zeros(len(idx)))
        start = max(float(start_time), now)
        self.trajectory = _Trajectory(idx, start, np.asarray(times), np.asarray(pos),
                                      np.asarray(vel) if all(has_vel) else None)
        return start + times[-1]

    def set_hand_targets(self, values: Sequence[float]) -> None:
        """16 targets [rad] in HAND_JOINT_NAMES order; reached at hand_max_velocity."""
        q = finite_vector(values, len(HAND_JOINT_NAMES), "hand command")
        self._check_limits(HAND_JOINT_NAMES, q, "hand command")
        self.hand_goal = q

    def update(self, t: float) -> None:
        """Advance to time t [s]: trajectory joints to their sample, hand one rate-limited
        step towards its goal. Time going backwards (clock jump) only resets the step."""
        dt = 0.0 if self.time is None else max(0.0, t - self.time)
        self.time = t
        self.velocities[:] = 0.0
        tr = self.trajectory
        if tr is not None:
            q, v = tr.sample(t)
            self.positions[tr.index] = q
            self.velocities[tr.index] = v
            if t >= tr.start + tr.times[-1]:
                self.trajectory = None  # done: hold the last point
        if dt > 0:
            h = self._hand
            step = np.clip(self.hand_goal - self.positions[h], -self.config.hand_max_velocity * dt,
                           self.config.hand_max_velocity * dt)
            self.positions[h] += step
            self.velocities[h] = step / dt


def zone_names() -> list[str]:
    """The 16 tactile zones in /tactile/contacts order (same as sim_bridge)."""
    return list(TACTILE_ZONES)


def parse_urdf_limits(text: str) -> dict[str, tuple[float, float]]:
    """Position limits of the revolute/prismatic joints of a URDF document."""
    import xml.etree.ElementTree as ET

    limits = {}
    for joint in ET.fromstring(text).iter("joint"):
        lim = joint.find("limit")
        if joint.get("type") in ("revolute", "prismatic") and lim is not None:
            limits[joint.get("name")] = (float(lim.get("lower", "0")),
                                         float(lim.get("upper", "0")))
    return limits


class ObjectTable:
    """The objects an operator placed, with the validation of ~/place_object."""

    def __init__(self, config: StandinConfig | None = None):
        self.config = config or StandinConfig()
        self.objects: list[PlacedObject] = []
        self.rng = np.random.default_rng(self.config.seed + 1)
        self._next_id = 1

    def place(self, shape: str = "", dimensions: Sequence[float] = (),
              position: Sequence[float] | None = None,
              orientation: Sequence[float] | None = None,
              random_orientation: bool = False, clear_existing: bool = False) -> PlacedObject:
        """shape '' = random (weighted box 2000 : cylinder 400 : sphere 400 like the paper);
        no dimensions = each uniform in [object_size_min, object_size_max]; position None =
        resting on the table at object_spot, (x, y) = resting on the table there, (x, y, z) =
        centre exactly there; orientation None = identity (axis-aligned, a cylinder stands),
        or with random_orientation a random yaw with cylinders lying with p = 0.5 (as the sim
        spawns). clear_existing: remove the others (only if this one is valid). Raises
        ValueError on bad input."""
        cfg = self.config
        if not shape:
            shape = SHAPES[int(self.rng.choice(3, p=np.array([2000, 400, 400]) / 2800))]
        if shape not in SHAPES:
            raise ValueError(f"unknown shape {shape!r}; expected one of {SHAPES}")
        if dimensions is None or len(dimensions) == 0:
            dimensions = self.rng.uniform(cfg.object_size_min, cfg.object_size_max,
                                          DIMENSION_COUNTS[shape])
        dims = check_shape_dimensions(shape, dimensions, max_size=2.0)
        if orientation is not None:
            q = finite_vector(orientation, 4, "orientation")
        elif random_orientation:
            yaw = self.rng.uniform(-math.pi, math.pi)
            r = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                          [0, 0, 1.0]])
            if shape == "cylinder" and self.rng.random() < 0.5:
                r = r @ np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # lying: Rx(90 deg)
            q = matrix_to_quaternion(r)
        else:
            q = np.array([0.0, 0.0, 0.0, 1.0])
        if np.linalg.norm(q) < 1e-9:
            raise ValueError("orientation is a zero quaternion")
        q = q / np.linalg.norm(q)
        xy = cfg.object_spot if position is None else position
        if len(xy) == 2:
            x, y = finite_vector(xy, 2, "position")
            pos = np.array([x, y, cfg.table_height + half_height(shape, dims,
                                                                 quaternion_to_matrix(q))])
        else:
            pos = finite_vector(position, 3, "position")
        obj = PlacedObject(self._next_id, shape, dims, pos, q)
        self._next_id += 1
        if clear_existing:
            self.objects.clear()
        self.objects.append(obj)
        return obj

    def clear(self) -> int:
        n = len(self.objects)
        self.objects.clear()
        return n
