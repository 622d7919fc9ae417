"""Robot self-filter: the pixels of a range image that see the robot's own links.

The practice of ROS cells' robot_self_filter / robot_body_filter, for a depth image: every
link's collision geometry from the URDF (boxes, cylinders, spheres; a mesh as the box around
its vertices), posed by the link frames (forward kinematics of `/joint_states`, done by the
caller: core.perception.robot_self_filter) and inflated by `padding`, is projected into the camera
(pinhole intrinsics, optical frame pose in the URDF root's frame). A pixel is masked only where
the **measured depth is consistent with a link**: its measured point (or that point moved
`depth_margin` further along the ray, for sensor noise) lies inside an inflated link, i.e. the
return is within the padding of the link's surface. So an object seen past the hand's
silhouette, or behind or under it by more than the padding, keeps its pixels. The extractor
treats masked pixels as no return, before Algorithm 1.

Per frame each shape's candidate pixels are the convex hull of its inflated bounding box's
projected corners (cv2.fillConvexPoly; a superset of the shape's silhouette), and the
containment test of all candidates runs batched in numpy (0.5-1.4 ms a frame for the cell's 25
shapes, link frames included; scripts/benchmark_perception.py). stdlib XML + numpy + OpenCV:
no ROS, no simulator.

Conventions: frames as 4x4 homogeneous matrices (parent <- child); depth = z along the optical
axis [m] (REP 118); pixel (u, v) = (column, row) with pixel centres at integer coordinates.
"""

from __future__ import annotations

import math
import struct
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from affordance_ros.core.common.config import setting
from affordance_ros.core.perception.features import PerceptionInputError
from affordance_ros.core.perception.stages import Pinhole, as_pinhole, as_pose

__all__ = [
    "LinkShape",
    "RobotBody",
    "SelfFilter",
    "SelfFilterConfig",
    "SelfMask",
    "URDFGeometryError",
    "parse_collision_shapes",
]

SHAPE_KINDS = ("box", "cylinder", "sphere")


class URDFGeometryError(ValueError):
    """The URDF cannot be read or holds no usable collision geometry."""


@dataclass(frozen=True)
class SelfFilterConfig:
    padding: float = setting(0.02, "[m] every link shape is inflated by this much on each "
                             "side (its silhouette grows, and the measured depth may lie this "
                             "far from the link surface and still count as the link)", lo=0.0,
                             live=True)
    depth_margin: float = setting(0.02, "[m] extra tolerance on the camera side only: a return "
                                  "up to this far in front of the inflated link still counts "
                                  "as the link (depth noise: the sim's sigma is 1-2 cm)",
                                  lo=0.0, live=True)

    def __post_init__(self):
        if not (math.isfinite(self.padding) and self.padding >= 0):
            raise ValueError(f"self-filter padding must be >= 0, got {self.padding}")
        if not (math.isfinite(self.depth_margin) and self.depth_margin >= 0):
            raise ValueError(f"self-filter depth_margin must be >= 0, got {self.depth_margin}")


@dataclass(frozen=True)
class LinkShape:
    """One collision element: `kind` in SHAPE_KINDS; `half_extents` [m] = box half sizes,
    (r, r, length / 2) for a cylinder along its z axis, (r, r, r) for a sphere; `origin` =
    4x4 link <- shape."""

    link: str
    kind: str
    half_extents: tuple[float, float, float]
    origin: np.ndarray = field(repr=False)


@dataclass
class RobotBody:
    """The collision shapes of a URDF, the root link's name, and what was skipped (warnings)."""

    shapes: list[LinkShape]
    root_link: str
    warnings: list[str]

    @property
    def links(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s.link for s in self.shapes))


@dataclass
class SelfMask:
    """Output of SelfFilter.mask: `mask` (H, W) bool = masked pixels (the measured point lies
    on an inflated link); `silhouette` (H, W) bool = the candidates: pixels inside the
    projected hull of an inflated link's bounding box (a superset of the link's silhouette)."""

    mask: np.ndarray
    silhouette: np.ndarray


# ----------------------------------------------------------------------------- URDF parsing


def _floats(text: str | None, n: int, what: str, default=None) -> tuple[float, ...]:
    if text is None:
        if default is None:
            raise URDFGeometryError(f"{what} is missing")
        return tuple(default)
    try:
        vals = tuple(float(v) for v in text.split())
    except ValueError as exc:
        raise URDFGeometryError(f"{what}: not numbers: {text!r}") from exc
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise URDFGeometryError(f"{what}: needs {n} finite numbers, got {text!r}")
    return vals


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(elem, what: str) -> np.ndarray:
    t = np.eye(4)
    o = elem.find("origin") if elem is not None else None
    if o is not None:
        t[:3, 3] = _floats(o.get("xyz"), 3, f"{what} origin xyz", (0, 0, 0))
        t[:3, :3] = _rpy_matrix(_floats(o.get("rpy"), 3, f"{what} origin rpy", (0, 0, 0)))
    return t


def _mesh_vertices(path: Path) -> np.ndarray:
    """(N, 3) vertices of an STL (binary or ASCII) or OBJ file."""
    data = path.read_bytes()
    suffix = path.suffix.lower()
    if suffix == ".stl":
        if len(data) >= 84:
            (count,) = struct.unpack_from("<I", data, 80)
            if len(data) == 84 + 50 * count:
                tri = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                    ("a", "<u2")]), count, 84)
                return tri["v"].reshape(-1, 3).astype(float)
        text = data.decode("ascii", "replace")
        verts = [line.split()[1:4] for line in text.splitlines()
                 if line.strip().startswith("vertex")]
        return np.array(verts, float).reshape(-1, 3)
    if suffix == ".obj":
        verts = [line.split()[1:4] for line in data.decode("utf-8", "replace").splitlines()
                 if line.startswith("v ")]
        return np.array(verts, float).reshape(-1, 3)
    raise URDFGeometryError(f"mesh format {suffix!r} is not supported (STL or OBJ)")


def _mesh_path(uri: str, base_dir: Path | None,
               resolve_package: Callable[[str], Path] | None) -> Path:
    """package:// through `resolve_package`; file:// URIs and paths (relative ones against
    the URDF's folder) directly."""
    if uri.startswith("package://"):
        if resolve_package is None:
            raise URDFGeometryError(f"cannot resolve {uri!r} without a package index")
        return resolve_package(uri)
    if uri.startswith("file://"):
        return Path(uri[len("file://"):])
    if "://" in uri:
        raise URDFGeometryError(f"unsupported mesh URI {uri!r}")
    path = Path(uri)
    return path if path.is_absolute() or base_dir is None else base_dir / path


def parse_collision_shapes(urdf: str | Path,
                           resolve_package: Callable[[str], Path] | None = None) -> RobotBody:
    """Collision shapes of every link of a URDF (XML text starting with '<', or a file path).

    Meshes (STL / OBJ) become the box around their scaled vertices; `resolve_package` maps a
    package:// URI to a file (the node uses the ament index). An element that cannot be
    used (unknown geometry, unreadable mesh) is skipped with a warning in RobotBody.warnings;
    unreadable XML or no usable collision element at all raises URDFGeometryError."""
    text = str(urdf)
    base_dir = None
    if not text.lstrip().startswith("<"):
        path = Path(text)
        try:
            text = path.read_text()
        except OSError as exc:
            raise URDFGeometryError(f"cannot read URDF {path}: {exc}") from exc
        base_dir = path.parent

    def resolve_mesh(uri: str) -> Path:
        return _mesh_path(uri, base_dir, resolve_package)

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFGeometryError(f"robot description is not valid XML: {exc}") from exc
    if root.tag != "robot":
        raise URDFGeometryError(f"robot description's root element is <{root.tag}>, not <robot>")
    links = [ln.get("name") for ln in root.findall("link")]
    children = {j.find("child").get("link") for j in root.findall("joint")
                if j.find("child") is not None}
    roots = [ln for ln in links if ln not in children]
    if len(roots) != 1:
        raise URDFGeometryError(f"URDF needs exactly one root link, found {roots}")
    shapes: list[LinkShape] = []
    warnings: list[str] = []
    for link in root.findall("link"):
        name = link.get("name")
        for k, col in enumerate(link.findall("collision")):
            what = f"link {name!r} collision {k}"
            try:
                shapes.append(_shape(name, col, what, resolve_mesh))
            except (URDFGeometryError, OSError, ValueError) as exc:
                warnings.append(f"{what} skipped: {exc}")
    if not shapes:
        raise URDFGeometryError("URDF has no usable collision geometry"
                                + (f" ({'; '.join(warnings)})" if warnings else ""))
    return RobotBody(shapes, roots[0], warnings)


def _shape(link: str, col, what: str, resolve_mesh) -> LinkShape:
    geom = col.find("geometry")
    if geom is None or len(geom) == 0:
        raise URDFGeometryError("no <geometry>")
    g = geom[0]
    origin = _origin(col, what)
    if g.tag == "box":
        half = tuple(v / 2 for v in _floats(g.get("size"), 3, f"{what} box size"))
        kind = "box"
    elif g.tag in ("cylinder", "sphere"):
        (r,) = _floats(g.get("radius"), 1, f"{what} {g.tag} radius")
        if g.tag == "cylinder":
            (length,) = _floats(g.get("length"), 1, f"{what} cylinder length")
            half = (r, r, length / 2)
        else:
            half = (r, r, r)
        kind = g.tag
    elif g.tag == "mesh":
        uri = g.get("filename")
        if not uri:
            raise URDFGeometryError("mesh without filename")
        scale = np.array(_floats(g.get("scale"), 3, f"{what} mesh scale", (1, 1, 1)))
        verts = _mesh_vertices(resolve_mesh(uri)) * scale
        if len(verts) == 0:
            raise URDFGeometryError(f"mesh {uri} has no vertices")
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        centre = np.eye(4)
        centre[:3, 3] = (lo + hi) / 2
        origin = origin @ centre
        half = tuple(float(v) for v in (hi - lo) / 2)
        kind = "box"
    else:
        raise URDFGeometryError(f"unknown geometry <{g.tag}>")
    if not all(v >= 0 for v in half):
        raise URDFGeometryError(f"negative size {half}")
    return LinkShape(link, kind, tuple(float(v) for v in half), origin)


# ----------------------------------------------------------------------------- the filter

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


class SelfFilter:
    """Mask of the pixels whose measured depth lies on the robot (see the module docstring).

    `shapes`: LinkShape list (RobotBody.shapes). `mask(depth, intrinsics, camera_pose,
    link_frames)` with link_frames = {link name: 4x4 root <- link} (every shape's link must be
    there) and camera_pose = optical frame in the root frame ((position, quaternion xyzw) or
    4x4)."""

    def __init__(self, shapes: list[LinkShape], config: SelfFilterConfig | None = None):
        if not shapes:
            raise URDFGeometryError("the self-filter needs at least one link shape")
        self.config = config or SelfFilterConfig()
        self.shapes = list(shapes)
        self.links = tuple(dict.fromkeys(s.link for s in self.shapes))
        self._half = np.array([s.half_extents for s in self.shapes], float) + self.config.padding
        self._origins = np.stack([s.origin for s in self.shapes])
        self._kind = np.array([SHAPE_KINDS.index(s.kind) for s in self.shapes])
        self._link_of = [s.link for s in self.shapes]
        self._corners = _CORNERS[None] * self._half[:, None, :]  # (S, 8, 3) in shape frames
        self._ray_key = None

    def _rays(self, shape, pinhole: Pinhole):
        key = (shape, pinhole)
        if key != self._ray_key:
            h, w = shape
            self._xn = (np.arange(w) - pinhole.cx) / pinhole.fx
            self._yn = (np.arange(h) - pinhole.cy) / pinhole.fy
            self._ray_key = key
        return self._xn, self._yn

    def mask(self, depth: np.ndarray, intrinsics, camera_pose,
             link_frames: Mapping[str, np.ndarray], region=None) -> SelfMask:
        """SelfMask for one depth image (H, W) [m]. `region` = optional (lo, hi) box in the
        root frame: shapes whose inflated bounds miss it are skipped (the extractor drops
        pixels outside its region of interest anyway)."""
        depth = np.asarray(depth)
        if depth.ndim != 2:
            raise PerceptionInputError(f"depth must be (H, W), got shape {depth.shape}")
        pinhole = as_pinhole(intrinsics)
        rc, tc = as_pose(camera_pose)
        h, w = depth.shape
        xn, yn = self._rays(depth.shape, pinhole)
        missing = [ln for ln in self.links if ln not in link_frames]
        if missing:
            raise PerceptionInputError(f"no frame for links {missing}")
        t_ws = np.stack([link_frames[ln] for ln in self._link_of]) @ self._origins
        keep = np.arange(len(self.shapes))
        if region is not None:  # world bounds of the inflated shapes against the region
            cw = np.einsum("nij,nkj->nki", t_ws[:, :3, :3], self._corners) + t_ws[:, None, :3, 3]
            lo, hi = (np.asarray(b, float) for b in region)
            keep = keep[np.all((cw.max(axis=1) >= lo) & (cw.min(axis=1) <= hi), axis=1)]
        sil = np.zeros(depth.shape, bool)
        out_mask = np.zeros(depth.shape, bool)
        if len(keep) == 0:
            return SelfMask(out_mask, sil)
        t_ws = t_ws[keep]
        # shape frames in the optical frame: R_os = Rc^T R_ws, t_os = Rc^T (t_ws - tc)
        r_os = np.einsum("ji,njk->nik", rc, t_ws[:, :3, :3])
        t_os = (t_ws[:, :3, 3] - tc) @ rc
        corners = np.einsum("nij,nkj->nki", r_os, self._corners[keep]) + t_os[:, None, :]
        z = corners[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = pinhole.fx * corners[..., 0] / z + pinhole.cx
            v = pinhole.fy * corners[..., 1] / z + pinhole.cy
        front = z.min(axis=1) > 1e-3
        u0 = np.where(front, np.floor(u.min(axis=1)), 0).clip(0, w).astype(int)
        u1 = np.where(front, np.ceil(u.max(axis=1)), w - 1).clip(-1, w - 1).astype(int)
        v0 = np.where(front, np.floor(v.min(axis=1)), 0).clip(0, h).astype(int)
        v1 = np.where(front, np.ceil(v.max(axis=1)), h - 1).clip(-1, h - 1).astype(int)
        visible = (z.max(axis=1) > 1e-3) & (u0 <= u1) & (v0 <= v1)
        rows, cols, counts = [], [], np.zeros(len(keep), int)
        with np.errstate(invalid="ignore"):
            uv = np.round(np.stack([u - u0[:, None], v - v0[:, None]], axis=-1))
        uv = np.where(front[:, None, None], uv, 0).astype(np.int32)
        for i in np.flatnonzero(visible):
            if front[i]:  # the silhouette of a convex body lies in its box's projected hull
                patch = np.zeros((v1[i] - v0[i] + 1, u1[i] - u0[i] + 1), np.uint8)
                cv2.fillConvexPoly(patch, cv2.convexHull(uv[i]), 1)
                rr, cc = np.nonzero(patch)
                rr += v0[i]
                cc += u0[i]
            else:  # straddles the camera plane: every pixel is a candidate
                rr, cc = np.divmod(np.arange(h * w), w)
            rows.append(rr)
            cols.append(cc)
            counts[i] = len(rr)
        if not rows:
            return SelfMask(out_mask, sil)
        rows = np.concatenate(rows)
        cols = np.concatenate(cols)
        flat = rows * w + cols
        sil.reshape(-1)[flat] = True
        zm = depth.reshape(-1)[flat].astype(float)
        px, py = xn[cols], yn[rows]
        # measured point p = z (xn, yn, 1) in its shape's frame: p_s = R_os^T p - R_os^T t_os;
        # candidates come in blocks per shape, so the coefficients are repeated, not gathered
        rt = np.transpose(r_os, (0, 2, 1))
        coef = np.concatenate([rt.reshape(-1, 9), -np.einsum("nij,nj->ni", rt, t_os),
                               self._half[keep], self._kind[keep, None]], axis=1)
        c = np.repeat(coef.T, counts, axis=1)  # (16, N), rows contiguous
        half, kind = c[12:15].T, c[15]
        ds = [c[3 * k] * px + c[3 * k + 1] * py + c[3 * k + 2] for k in range(3)]
        ps = [ds[k] * zm + c[9 + k] for k in range(3)]
        ok = _inside(ps, half, kind)
        m = self.config.depth_margin
        if m > 0:
            ok |= _inside([ps[k] + m * ds[k] for k in range(3)], half, kind)
        out_mask.reshape(-1)[flat[ok]] = True
        return SelfMask(out_mask, sil)


def _inside(ps, half: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Points (3 arrays x, y, z) in their shape frames inside shapes of these half extents
    (N, 3) and kinds (N,) (NaN -> False)."""
    x, y, z = ps
    hx, hy, hz = half.T
    with np.errstate(invalid="ignore"):
        az = np.abs(z) <= hz
        radial = x * x + y * y
        box = (np.abs(x) <= hx) & (np.abs(y) <= hy) & az
        round_ = np.where(kind == 1, az & (radial <= hx * hx), radial + z * z <= hx * hx)
    return np.where(kind == 0, box, round_)
