"""Pure per-stage functions of the range-image perception pipeline (paper Sec. II-B-2).

Each stage works on plain arrays so it can be tested on hand-built images. Conventions: depth
(H, W) float32 z-depth [m] along the optical axis (REP 118), NaN = invalid; pixel (u, v) =
(column, row); points in the camera optical frame (x right, y down, z forward) unless a name
says otherwise; masks are bool or uint8 (H, W); label images int32 with 0 = background.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from affordance_ros.core.perception.features import PerceptionInputError, Surface

# ----------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class Pinhole:
    """Pinhole intrinsics [px]."""

    fx: float
    fy: float
    cx: float
    cy: float


def as_pinhole(intrinsics) -> Pinhole:
    """Accepts anything with fx, fy, cx, cy attributes (e.g. sim CameraIntrinsics), a
    (fx, fy, cx, cy) sequence or a 3x3 camera matrix K."""
    try:
        if all(hasattr(intrinsics, a) for a in ("fx", "fy", "cx", "cy")):
            vals = [intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy]
        else:
            a = np.asarray(intrinsics, dtype=float)
            if a.shape == (3, 3):
                vals = [a[0, 0], a[1, 1], a[0, 2], a[1, 2]]
            elif a.shape == (4,):
                vals = list(a)
            else:
                raise PerceptionInputError(
                    f"intrinsics must have fx, fy, cx, cy, be (fx, fy, cx, cy) or a 3x3 K; "
                    f"got shape {a.shape}")
        fx, fy, cx, cy = (float(v) for v in vals)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, PerceptionInputError):
            raise
        raise PerceptionInputError(f"unusable camera intrinsics: {exc}") from exc
    if not all(math.isfinite(v) for v in (fx, fy, cx, cy)) or fx <= 0 or fy <= 0:
        raise PerceptionInputError(
            f"intrinsics need finite values and fx, fy > 0; got fx={fx} fy={fy} cx={cx} cy={cy}")
    return Pinhole(fx, fy, cx, cy)


def quaternion_matrix(q) -> np.ndarray:
    """Unit quaternion (x, y, z, w) -> 3x3 rotation."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def as_pose(camera_pose) -> tuple[np.ndarray, np.ndarray]:
    """Camera pose in the world -> (R, t) with p_world = R @ p_optical + t.

    Accepts (position (3,), quaternion xyzw (4,)) as SimCell.camera_pose() returns, or a 4x4
    homogeneous matrix world <- optical."""
    try:
        if isinstance(camera_pose, tuple | list) and len(camera_pose) == 2:
            t = np.asarray(camera_pose[0], float).reshape(3)
            q = np.asarray(camera_pose[1], float).reshape(4)
            if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
                raise ValueError("quaternion must be finite and non-zero")
            r = quaternion_matrix(q)
        else:
            m = np.asarray(camera_pose, float)
            if m.shape != (4, 4):
                raise ValueError(f"expected (position, quaternion) or 4x4, got shape {m.shape}")
            r, t = m[:3, :3].copy(), m[:3, 3].copy()
            if not np.allclose(r @ r.T, np.eye(3), atol=1e-5):
                raise ValueError("the 4x4 pose's rotation block is not orthonormal")
    except (TypeError, ValueError) as exc:
        raise PerceptionInputError(f"unusable camera pose: {exc}") from exc
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(t))):
        raise PerceptionInputError("camera pose must be finite")
    return r, t


def validate_frame(depth, confidence) -> tuple[np.ndarray, np.ndarray]:
    """Check shapes/types; returns float32 (depth, confidence). Raises PerceptionInputError
    for non-2-D or mismatched arrays, non-numeric data, confidence outside [0, 1] (NaN
    confidence counts as 0) and frames without a finite depth."""
    d = np.asarray(depth)
    c = np.asarray(confidence)
    if d.ndim != 2 or d.shape[0] < 3 or d.shape[1] < 3:
        raise PerceptionInputError(f"depth must be a 2-D (H, W) image, got shape {d.shape}")
    if c.shape != d.shape:
        raise PerceptionInputError(
            f"confidence shape {c.shape} does not match depth shape {d.shape}")
    if d.dtype.kind not in "fiu" or c.dtype.kind not in "fiub":
        raise PerceptionInputError(
            f"depth and confidence must be numeric, got {d.dtype} and {c.dtype}")
    d = d.astype(np.float32, copy=False)
    c = c.astype(np.float32, copy=False)
    if np.any((c < 0.0) | (c > 1.0)):
        raise PerceptionInputError(
            f"confidence must be in [0, 1], got values in [{np.nanmin(c)}, {np.nanmax(c)}]")
    if not np.isfinite(d).any():
        raise PerceptionInputError("depth frame has no finite pixel (all NaN/inf)")
    return d, c


def ray_grid(shape: tuple[int, int], pinhole: Pinhole) -> tuple[np.ndarray, np.ndarray]:
    """Normalised image coordinates ((u - cx) / fx, (v - cy) / fy), each (H, W) float32."""
    h, w = shape
    xn = ((np.arange(w, dtype=np.float64) - pinhole.cx) / pinhole.fx).astype(np.float32)
    yn = ((np.arange(h, dtype=np.float64) - pinhole.cy) / pinhole.fy).astype(np.float32)
    return np.broadcast_to(xn, (h, w)).copy(), np.broadcast_to(yn[:, None], (h, w)).copy()


def rows(a: np.ndarray, index: np.ndarray) -> np.ndarray:
    """a[mask] for an (..., C) array given index = np.flatnonzero(mask): the same rows in the
    same order, ~4x faster here than boolean row selection."""
    return a.reshape(-1, a.shape[-1]).take(index, axis=0)


def back_project(depth: np.ndarray, xn: np.ndarray, yn: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 points in the optical frame [m]; NaN where depth is NaN."""
    return np.stack([xn * depth, yn * depth, depth], axis=-1)


# ----------------------------------------------------------------------------- 1-2 masks


def mask_u8(mask: np.ndarray) -> np.ndarray:
    """A bool mask as the uint8 mask OpenCV takes (a view when it is contiguous)."""
    m = np.asarray(mask)
    if m.dtype == bool and m.flags.c_contiguous:
        return m.view(np.uint8)
    return np.ascontiguousarray(m != 0, np.uint8)


def confidence_mask(depth: np.ndarray, confidence: np.ndarray, threshold: float) -> np.ndarray:
    """Stage 1: finite depth with confidence >= threshold (bool (H, W))."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (confidence >= threshold)


def classification_depth(depth: np.ndarray, valid: np.ndarray, median_size: int = 5,
                         max_change: float = 0.05) -> np.ndarray:
    """Depth used for the ROI and table tests: the median_size x median_size median of the
    valid pixels (the table's noise drops ~4x, so a tight table tolerance removes it without
    eating the objects' lower parts), except where the median moved the depth by more than
    `max_change` [m] (next to invalid pixels or depth edges: raw depth); NaN where invalid."""
    # cv2.copyTo for the masked selections: ~5x faster than np.where on a frame here
    valid8 = mask_u8(valid)
    out = np.full(depth.shape, np.nan, np.float32)
    if median_size <= 1:
        return cv2.copyTo(depth, valid8, out)
    z = cv2.copyTo(depth, valid8, np.zeros(depth.shape, np.float32))
    med = cv2.medianBlur(z, median_size)
    with np.errstate(invalid="ignore"):
        near = cv2.absdiff(med, depth) <= max_change  # NaN depth: False
    return cv2.copyTo(cv2.copyTo(med, mask_u8(near), depth.copy()), valid8, out)


def transform_maps(xn: np.ndarray, yn: np.ndarray, rotation: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-pixel coefficients A_i with (R @ p_optical)_i = A_i * depth (float32 (H, W) each), so
    a frame is transformed by three multiply-adds per pixel."""
    r = np.asarray(rotation, np.float64)
    return tuple((r[i, 0] * xn + r[i, 1] * yn + r[i, 2]).astype(np.float32) for i in range(3))


def transform_depth(depth: np.ndarray, maps, translation) -> np.ndarray:
    """(H, W, 3) points R @ p + t for every pixel, from transform_maps coefficients."""
    t = np.asarray(translation, np.float32)
    return np.stack([maps[i] * depth + t[i] for i in range(3)], axis=-1)


def roi_mask(points: np.ndarray, lo, hi) -> np.ndarray:
    """Stage 2: points (H, W, 3) inside the axis-aligned box [lo, hi] (NaN -> False)."""
    lo = np.asarray(lo, np.float32)
    hi = np.asarray(hi, np.float32)
    with np.errstate(invalid="ignore"):
        m = (points[..., 0] >= lo[0]) & (points[..., 0] <= hi[0])
        m &= (points[..., 1] >= lo[1]) & (points[..., 1] <= hi[1])
        m &= (points[..., 2] >= lo[2]) & (points[..., 2] <= hi[2])
    return m


def roi_mask_transformed(depth: np.ndarray, maps, translation, lo, hi
                         ) -> tuple[np.ndarray, np.ndarray]:
    """roi_mask of transform_depth(depth, maps, translation) without building the (H, W, 3)
    point image, one coordinate at a time -> (in-box mask, third coordinate (H, W) float32)."""
    t = np.asarray(translation, np.float32)
    lo = np.asarray(lo, np.float32)
    hi = np.asarray(hi, np.float32)
    inside = None
    with np.errstate(invalid="ignore"):
        for i in range(3):
            c = maps[i] * depth
            c += t[i]
            m = c >= lo[i]
            m &= c <= hi[i]
            if inside is None:
                inside = m
            else:
                inside &= m
    return inside, c


def above_table_mask(height: np.ndarray, table_height: float, tolerance: float) -> np.ndarray:
    """Stage 2, table removal: points more than `tolerance` above the table plane (height =
    coordinate along the table normal, e.g. world z)."""
    with np.errstate(invalid="ignore"):
        return height > table_height + tolerance


def fit_plane_ransac(points: np.ndarray, tolerance: float, iterations: int = 64,
                     samples: int = 1500, seed: int = 0) -> tuple[np.ndarray, float, np.ndarray]:
    """Dominant plane of points (N, 3) in the camera frame: RANSAC on a strided subsample,
    then a least-squares refit on all inliers. Returns (n, d, inliers) with n . p + d = 0,
    |n| = 1 and d > 0 (the normal points towards the camera at the origin)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    if len(p) < 3:
        raise PerceptionInputError("plane fit needs at least 3 points in the region of interest")
    stride = max(1, len(p) // samples)
    sub = p[::stride]
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(sub), size=(iterations, 3))
    a, b, c = sub[idx[:, 0]], sub[idx[:, 1]], sub[idx[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-9
    if not ok.any():
        raise PerceptionInputError("plane fit: region of interest points are degenerate")
    n = n[ok] / norm[ok, None]
    d = -np.einsum("ij,ij->i", n, a[ok])
    scores = (np.abs(sub @ n.T + d) <= tolerance).sum(axis=0)
    best = int(np.argmax(scores))
    nb, db = n[best], d[best]
    inl = np.abs(p @ nb + db) <= tolerance
    if inl.sum() >= 3:  # least-squares refit: smallest principal axis of (<= 4 x samples)
        q = p[inl][::max(1, int(inl.sum()) // (4 * samples))]  # inliers
        centre = q.mean(axis=0)
        d0 = q - centre
        nb = np.linalg.eigh(d0.T @ d0)[1][:, 0]
        db = -float(nb @ centre)
        inl = np.abs(p @ nb + db) <= tolerance
    if db < 0:
        nb, db = -nb, -db
    return nb, float(db), inl


def plane_frame(normal, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Table frame of a fitted plane n . p + d = 0: (R, t) with p_table = R @ p_camera + t,
    table z = height above the plane (towards the camera), x/y in the plane."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    hint = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = hint - (hint @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return np.vstack([e1, e2, n]), np.array([0.0, 0.0, float(offset)])


# ----------------------------------------------------------------------------- 3 components


def depth_jump_mask(depth: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels (bool (H, W)) farther than `threshold` [m] behind one of their 8 neighbours:
    the occluded side of a depth discontinuity. Removing them from the object mask keeps an
    object and one it partly hides in separate components. NaN never marks."""
    z = np.ascontiguousarray(depth, np.float32)
    if threshold <= 0:
        return np.zeros(z.shape, bool)
    # behind some neighbour by more than threshold <=> behind the nearest of them: one 3x3
    # minimum filter (NaN -> +inf never is the minimum; outside the image counts as +inf)
    zf = z.copy()
    cv2.patchNaNs(zf, np.inf)
    nearest = cv2.erode(zf, _square(3))
    with np.errstate(invalid="ignore"):
        return z - nearest > threshold


def label_components(mask: np.ndarray, min_pixels: int, connectivity: int = 8
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Stage 3: connected components of `mask` with at least `min_pixels` pixels.

    Returns (labels (H, W) int32, stats (n, 5) int: x, y, width, height, area per kept
    component); component i + 1 in `labels` is stats[i]; components are numbered by area,
    largest first (ties: raster order of their first pixel)."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    # BBDT: the same labels as OpenCV's default (Spaghetti) here, in ~0.4x its time
    n, labels, stats, _ = cv2.connectedComponentsWithStatsWithAlgorithm(
        m, connectivity, cv2.CV_32S, cv2.CCL_BBDT)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.nonzero(areas >= min_pixels)[0]
    order = keep[np.argsort(-areas[keep], kind="stable")]
    lut = np.zeros(n, np.int32)
    lut[order + 1] = np.arange(1, len(order) + 1, dtype=np.int32)
    return lut[labels], stats[order + 1].copy()


def split_bridged_components(labels: np.ndarray, stats: np.ndarray, core: np.ndarray,
                             min_pixels: int, connectivity: int = 8
                             ) -> tuple[np.ndarray, np.ndarray]:
    """Stage 3b (not in the paper): split components that hold two or more separate *cores*.

    Objects a few centimetres apart are joined by the strip of table between them when the
    table test runs on a median-filtered depth (the median pulls the strip's pixels up to the
    objects' depth). `core` = the object pixels clearly above the table on the unfiltered
    depth; a component whose core falls into several pieces of at least `min_pixels` each is
    split, every pixel going to the nearest piece (L2 in the image). Components with at most
    one such piece keep exactly their pixels. Returns (labels, stats) as label_components
    does (numbered by area, largest first)."""
    if len(stats) < 1:
        return labels, stats
    core_lab, core_stats = label_components(core & (labels > 0), min_pixels, connectivity)
    if len(core_stats) < 2:
        return labels, stats
    # parent component of each core piece (a core piece lies inside one component)
    in_core = np.flatnonzero(core_lab)
    parent = np.zeros(len(core_stats), np.int64)
    # every pixel of a piece has the same parent
    parent[core_lab.ravel().take(in_core) - 1] = labels.ravel().take(in_core)
    split = np.nonzero(np.bincount(parent, minlength=len(stats) + 1) >= 2)[0]
    if not len(split):
        return labels, stats
    out = labels.copy()
    seeds = np.isin(core_lab, np.nonzero(np.isin(parent, split))[0] + 1)
    _, near = cv2.distanceTransformWithLabels(np.ascontiguousarray(~seeds, np.uint8),
                                              cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL)
    lut = np.zeros(int(near.max()) + 1, np.int32)
    lut[near[seeds]] = core_lab[seeds]
    nxt = len(stats) + 1
    for comp in split:
        m = labels == comp
        piece = lut[near[m]]  # core piece nearest to each pixel
        new = np.zeros(len(piece), np.int32)
        for k in np.unique(piece):
            new[piece == k] = nxt
            nxt += 1
        out[m] = new
    # renumber by area, largest first; stats from the new label image
    ids = np.unique(out[out > 0])
    rows = []
    for i in ids:
        yy, xx = np.nonzero(out == i)
        rows.append((xx.min(), yy.min(), xx.max() - xx.min() + 1, yy.max() - yy.min() + 1,
                     len(yy), i))
    rows = [r for r in rows if r[4] >= min_pixels]
    rows.sort(key=lambda r: (-r[4], r[1], r[0]))
    lut2 = np.zeros(int(out.max()) + 1, np.int32)
    for rank, r in enumerate(rows, start=1):
        lut2[r[5]] = rank
    return lut2[out], np.array([r[:5] for r in rows], dtype=stats.dtype).reshape(-1, 5)


# ----------------------------------------------------------------------------- 4-5 filters


@functools.lru_cache(maxsize=16)
def _square(size: int) -> np.ndarray:
    """A size x size structuring element of ones (uint8; shared: do not modify)."""
    k = np.ones((size, size), np.uint8)
    k.flags.writeable = False
    return k


def erode_mask(mask: np.ndarray, kernel_size: int = 3, iterations: int = 1) -> np.ndarray:
    """Stage 4: binary erosion with a kernel_size square (uint8 0/1). Pixels outside the
    image count as set (OpenCV's default), so a mask is not eroded from the image border."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    if iterations <= 0 or kernel_size <= 1:
        return m.copy()
    return cv2.erode(m, _square(kernel_size), iterations=iterations)


def fill_outside(depth: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Depth (float32) with every pixel outside `mask` set to the depth of its nearest mask
    pixel (cv2.distanceTransformWithLabels, L2). Keeps the background (table, NaN) out of
    the median/Gaussian windows at object borders."""
    m = np.asarray(mask, bool)
    z = cv2.copyTo(np.ascontiguousarray(depth, np.float32), mask_u8(m),
                   np.zeros(m.shape, np.float32))
    if not m.any() or m.all():
        return z
    _, lab = cv2.distanceTransformWithLabels(np.ascontiguousarray(~m, np.uint8), cv2.DIST_L2,
                                             3, labelType=cv2.DIST_LABEL_PIXEL)
    lut = np.zeros(int(lab.max()) + 1, np.float32)
    inside = np.flatnonzero(m)
    lut[lab.ravel().take(inside)] = z.ravel().take(inside)
    return lut[lab]


def smooth_depth(depth: np.ndarray, mask: np.ndarray, median_size: int = 5,
                 gaussian_size: int = 5, gaussian_sigma: float = 1.0) -> np.ndarray:
    """Stage 5: median then Gaussian filter of the depth inside `mask` (float32; values
    outside the mask are filler). cv2.medianBlur takes float32 for ksize 3 and 5 (checked
    against numpy on OpenCV 5.0)."""
    z = fill_outside(depth, mask)
    if median_size > 1:
        z = cv2.medianBlur(z, median_size)
    if gaussian_size > 1:
        z = cv2.GaussianBlur(z, (gaussian_size, gaussian_size), gaussian_sigma,
                             borderType=cv2.BORDER_REPLICATE)
    return z


# ----------------------------------------------------------------------------- 6 normals


def point_normals(points: np.ndarray, step: int = 1) -> np.ndarray:
    """Stage 6: unit normals (H, W, 3) float32 of an organised point image (H, W, 3), from the
    cross product of central differences (+-step pixels, edge-replicated) along u and v,
    oriented towards the camera (n . p <= 0). Degenerate pixels get NaN. Works on the three
    coordinate planes (cv2.split / merge): numpy is ~2x slower on the interleaved channels
    and on reductions over their length-3 axis."""
    s = int(step)
    p = cv2.copyMakeBorder(np.ascontiguousarray(points, np.float32), s, s, s, s,
                           cv2.BORDER_REPLICATE)
    x, y, z = cv2.split(p)
    mid = (slice(s, -s), slice(s, -s))

    def d_u(a):
        return a[s:-s, 2 * s:] - a[s:-s, :-2 * s]

    def d_v(a):
        return a[2 * s:, s:-s] - a[:-2 * s, s:-s]

    ux, uy, uz = d_u(x), d_u(y), d_u(z)
    vx, vy, vz = d_v(x), d_v(y), d_v(z)
    nx = vy * uz
    nx -= vz * uy
    ny = vz * ux
    ny -= vx * uz
    nz = vx * uy
    nz -= vy * ux
    norm = nx * nx
    norm += ny * ny
    norm += nz * nz
    np.sqrt(norm, out=norm)
    dot = nx * x[mid]
    dot += ny * y[mid]
    dot += nz * z[mid]
    with np.errstate(invalid="ignore", divide="ignore"):
        # 1 / |n|, negative where n points away from the camera (n . p > 0); 0 - dot is +0
        # for dot = +-0, which keeps the sign positive there
        inv = np.copysign(np.float32(1.0) / norm, np.float32(0.0) - dot)
    inv[~(norm > 1e-12)] = np.nan
    nx *= inv
    ny *= inv
    nz *= inv
    return cv2.merge([nx, ny, nz])


# ----------------------------------------------------------------------------- 7 surfaces


def cluster_normals(normals: np.ndarray, k: int = 3, attempts: int = 2, max_iter: int = 20,
                    epsilon: float = 1e-4, seed: int = 0, max_samples: int = 1500
                    ) -> np.ndarray:
    """Stage 7a: k-means (cv2.kmeans, k-means++ init, cv2.setRNGSeed(seed)) of unit normals
    (N, 3) -> labels (N,) int32 in 0..k-1. At most `max_samples` normals (strided subsample)
    are clustered; every normal then gets its nearest centre."""
    x = np.ascontiguousarray(normals, dtype=np.float32).reshape(-1, 3)
    n = len(x)
    if n == 0:
        return np.zeros(0, np.int32)
    if n < 2 * k or k == 1:
        return np.zeros(n, np.int32)
    sub = x[::max(1, -(-n // max_samples))]
    cv2.setRNGSeed(int(seed))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, int(max_iter),
                float(epsilon))
    _, lab, centres = cv2.kmeans(sub, int(k), None, criteria, int(attempts),
                                 cv2.KMEANS_PP_CENTERS)
    if len(sub) == n:
        return lab.reshape(-1).astype(np.int32)
    d = (centres * centres).sum(axis=1)[None, :] - 2.0 * (x @ centres.T)
    return np.argmin(d, axis=1).astype(np.int32)


def _mean_direction(v: np.ndarray) -> np.ndarray:
    m = v.sum(axis=0, dtype=np.float64)
    n = float(np.sqrt(m @ m))
    return m / n if n > 0 else m


def merge_clusters(normals: np.ndarray, labels: np.ndarray, angle_deg: float) -> np.ndarray:
    """Stage 7b: repeatedly merge the two clusters whose mean normals (normalised sums) are
    closest while their angle is below `angle_deg`. Returns int32 labels renumbered 0..m-1 by
    size (largest first; ties by the original label)."""
    lab = np.asarray(labels, np.int64).reshape(-1)
    if len(lab) == 0:
        return lab.astype(np.int32)
    k = int(lab.max()) + 1
    sums = label_sums(lab, normals, k).tolist()
    counts = np.bincount(lab, minlength=k).tolist()
    group = list(range(k))  # original label -> representative
    alive = [i for i in range(k) if counts[i] > 0]
    cos_thr = math.cos(math.radians(angle_deg))
    while len(alive) > 1:
        dirs = {}
        for i in alive:
            x, y, z = sums[i]
            n = max(math.sqrt(x * x + y * y + z * z), 1e-300)
            dirs[i] = (x / n, y / n, z / n)
        best, pair = -2.0, None
        for a_i, a in enumerate(alive):
            da = dirs[a]
            for b in alive[a_i + 1:]:
                db = dirs[b]
                c = da[0] * db[0] + da[1] * db[1] + da[2] * db[2]
                if c > best:
                    best, pair = c, (a, b)
        if best <= cos_thr:
            break
        a, b = pair
        sums[a] = [u + v for u, v in zip(sums[a], sums[b])]
        counts[a] += counts[b]
        alive.remove(b)
        group = [a if g == b else g for g in group]
    order = sorted(alive, key=lambda i: (-counts[i], i))
    rank = {g: r for r, g in enumerate(order)}
    lut = np.array([rank[group[i]] if group[i] in rank else 0 for i in range(k)], np.int32)
    return lut[lab]


def label_sums(labels: np.ndarray, values: np.ndarray, n_labels: int) -> np.ndarray:
    """Per-label sums (n_labels, c) float64 of the rows of `values` (N, c) by `labels` (N,)
    int in 0..n_labels-1: one bincount over the flattened values (summed in row order, as
    a bincount per column would)."""
    v = np.ascontiguousarray(values)
    c = v.shape[1]
    idx = (np.asarray(labels, np.intp) * c)[:, None] + np.arange(c)
    return np.bincount(idx.ravel(), weights=v.ravel(), minlength=n_labels * c
                       ).reshape(n_labels, c)


def prune_surface_pixels(surface_labels: np.ndarray, min_neighbours: int = 3) -> np.ndarray:
    """Stage 7c: pixels (label > 0) with fewer than `min_neighbours` of their 8 neighbours on
    the same surface are set to 0 (one pass; outside the image counts as another surface)."""
    s = np.asarray(surface_labels, np.int32)
    own = np.zeros(s.shape, np.int16)  # same-surface pixels in each pixel's 3x3 (with itself)
    for lab in range(1, int(s.max()) + 1 if s.size else 1):
        m = (s == lab).view(np.uint8)
        own += cv2.boxFilter(m, cv2.CV_16S, (3, 3), normalize=False,
                             borderType=cv2.BORDER_CONSTANT) * m
    return s * (own > min_neighbours)


def absorb_thin_surfaces(surface_labels: np.ndarray, normals: np.ndarray,
                         min_core_fraction: float = 0.4, between_deg: float = 10.0
                         ) -> np.ndarray:
    """Stage 7d (not in the paper): absorb the strip of normals blended across the edge
    between two faces, which k = 3 turns into a "surface" when only two faces are seen. A
    surface is such a strip if less than `min_core_fraction` of it survives a 3x3 erosion
    (at most ~3 px thick) and its mean normal lies between those of two other surfaces
    (angle(t, a) + angle(t, b) < angle(a, b) + between_deg); a thin real face (small box,
    three faces seen) is not between the other two and stays. The strip's pixels go to the
    closer of the two by normal. Labels (H, W) int32 (0 = none), unit normals (H, W, 3)."""
    s = np.asarray(surface_labels, np.int32)
    if min_core_fraction <= 0 or s.max() < 3:
        return s
    # a pixel survives the 3x3 erosion of its surface's mask (outside the image: not set)
    # iff the 3x3 minimum and maximum of the label image are both its label
    kernel = _square(3)
    s16 = s.astype(np.uint16)
    core = (cv2.erode(s16, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0) == s16)
    core &= cv2.dilate(s16, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0) == s16
    flat = s.ravel()
    n_all = np.bincount(flat).tolist()
    n_core = np.bincount(flat, weights=core.ravel(), minlength=len(n_all)).tolist()
    labs = [lab for lab in range(1, len(n_all)) if n_all[lab] > 0]
    thin = [n_core[lab] < min_core_fraction * n_all[lab] for lab in labs]
    if not any(thin) or len(labs) < 3:
        return s
    pixels = np.flatnonzero(flat)  # normals of the labelled pixels only (NaN elsewhere)
    nv = rows(np.asarray(normals, np.float32), pixels)
    sums = label_sums(flat.take(pixels), nv, len(n_all)).tolist()
    means = []
    for lab in labs:
        x, y, z = sums[lab]
        n = max(math.sqrt(x * x + y * y + z * z), 1e-300)
        means.append((x / n, y / n, z / n))

    def angle(i, j):
        c = sum(u * v for u, v in zip(means[i], means[j]))
        return math.degrees(math.acos(min(1.0, max(-1.0, c))))

    out = s.copy()
    for t in (i for i, is_thin in enumerate(thin) if is_thin):
        others = [i for i in range(len(labs)) if i != t and not thin[i]]
        best = None
        for ia, a in enumerate(others):
            for b in others[ia + 1:]:
                excess = angle(t, a) + angle(t, b) - angle(a, b)
                if excess < between_deg and (best is None or excess < best[0]):
                    best = (excess, a, b)
        if best is None:
            continue
        _, a, b = best
        strip = np.flatnonzero(flat == labs[t])
        v = rows(np.asarray(normals, np.float32), strip)
        closer_a = v @ np.array(means[a]) >= v @ np.array(means[b])  # argmax: ties to a
        out.ravel()[strip] = np.where(closer_a, labs[a], labs[b])
    return out


# ----------------------------------------------------------------------------- 8 statistics


def _plane_axes(normal) -> tuple[np.ndarray, np.ndarray]:
    """In-plane unit axes: e_w = camera x projected onto the plane (camera y if the plane is
    seen edge-on along x), e_h = n x e_w (close to the image vertical)."""
    e_w, e_h = _plane_axes_f(*(float(v) for v in normal))
    return np.array(e_w), np.array(e_h)


# The per-surface geometry below runs on plain floats: ~a dozen surfaces a frame, where numpy
# calls on 3-vectors would cost more than the arithmetic.

def _plane_axes_f(nx: float, ny: float, nz: float):
    """_plane_axes on floats -> (e_w, e_h) as 3-tuples."""
    ex, ey, ez = 1.0 - nx * nx, -nx * ny, -nx * nz  # x - (x . n) n
    if ex * ex + ey * ey + ez * ez < 1e-6:
        ex, ey, ez = -ny * nx, 1.0 - ny * ny, -ny * nz
    k = 1.0 / math.sqrt(ex * ex + ey * ey + ez * ez)
    ex, ey, ez = ex * k, ey * k, ez * k
    return (ex, ey, ez), (ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex)


def _pixel_jacobian(centroid, normal, pinhole: Pinhole, e_w, e_h):
    """2x2 (nested tuples, [row][column]): in-plane displacement (along e_w, e_h) [m] per
    pixel step in u (column 0) and v (column 1), for rays through the plane (normal,
    centroid) near the centroid."""
    cx, cy, cz = centroid
    nx, ny, nz = normal
    rx, ry = cx / cz, cy / cz  # ray through the centroid, (rx, ry, 1)
    nc = nx * cx + ny * cy + nz * cz
    nr = nx * rx + ny * ry + nz
    cols = []
    for dx, dy in ((1.0 / pinhole.fx, 0.0), (0.0, 1.0 / pinhole.fy)):
        if abs(nr) > 1e-9:  # d/dr of r (n.c) / (n.r)
            ndr = nx * dx + ny * dy
            k1, k2 = nc / nr, nc * ndr / (nr * nr)
            dp = (k1 * dx - k2 * rx, k1 * dy - k2 * ry, -k2)
        else:
            dp = (dx * cz, dy * cz, 0.0)
        cols.append((dp[0] * e_w[0] + dp[1] * e_w[1] + dp[2] * e_w[2],
                     dp[0] * e_h[0] + dp[1] * e_h[1] + dp[2] * e_h[2]))
    return (cols[0][0], cols[1][0]), (cols[0][1], cols[1][1])


def _sym2_eig(a: float, b: float, d: float):
    """Eigenvalues (descending) and unit eigenvectors of [[a, b], [b, d]] -> ((l1, l2),
    ((v1x, v2x), (v1y, v2y))), the eigenvectors as columns."""
    half_tr, diff = 0.5 * (a + d), 0.5 * (a - d)
    rad = math.sqrt(diff * diff + b * b)
    l1, l2 = half_tr + rad, half_tr - rad
    if rad < 1e-18:
        return (l1, l2), ((1.0, 0.0), (0.0, 1.0))
    theta = 0.5 * math.atan2(2.0 * b, a - d)
    c, s_ = math.cos(theta), math.sin(theta)
    return (l1, l2), ((c, -s_), (s_, c))


def surface_extent(points: np.ndarray, normal: np.ndarray, pinhole: Pinhole | None = None,
                   padding_px: float = 0.0) -> tuple[float, float]:
    """(w, h) [m] of a surface: its points (N, 3) are projected into its plane (normal through
    their centroid) and measured along their principal axes as sqrt(12 * variance), the side
    of a uniformly covered rectangle with that spread. Exact for rectangles (any aspect, also
    squares, and independent of where the pixel centres fall), robust to stray pixels, and
    0.87 x the diameter for a disc. w = the axis closer to the image horizontal (camera x
    projected into the plane), h = the other. Each side is then lengthened by `padding_px`
    pixel footprints measured along it (pixels lost at the surface's border to low confidence,
    erosion and the table cut; needs `pinhole`)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    if len(p) < 2:
        return 0.0, 0.0
    c = p.mean(axis=0)
    d = p - c
    return _extent_from_moments(c, (d.T @ d) / len(p), normal, pinhole, padding_px)


def _extent_from_moments(centre, cov3, normal, pinhole, padding_px) -> tuple[float, float]:
    """surface_extent from the centroid and 3x3 covariance of the points (plain floats: this
    runs for every surface of every frame)."""
    centre = [float(v) for v in centre]
    normal = [float(v) for v in normal]
    e_w, e_h = _plane_axes_f(*normal)
    c = cov3.tolist() if isinstance(cov3, np.ndarray) else cov3
    cw = [c[i][0] * e_w[0] + c[i][1] * e_w[1] + c[i][2] * e_w[2] for i in range(3)]
    ch = [c[i][0] * e_h[0] + c[i][1] * e_h[1] + c[i][2] * e_h[2] for i in range(3)]
    a = e_w[0] * cw[0] + e_w[1] * cw[1] + e_w[2] * cw[2]
    b = e_w[0] * ch[0] + e_w[1] * ch[1] + e_w[2] * ch[2]
    d = e_h[0] * ch[0] + e_h[1] * ch[1] + e_h[2] * ch[2]
    (l1, l2), vecs = _sym2_eig(a, b, d)
    sides = (math.sqrt(12.0 * max(l1, 0.0)), math.sqrt(12.0 * max(l2, 0.0)))
    k = 0 if abs(vecs[0][0]) >= abs(vecs[0][1]) else 1  # eigenvector closest to e_w
    w, h = sides[k], sides[1 - k]
    if padding_px > 0 and pinhole is not None and centre[2] > 0:
        j = _pixel_jacobian(centre, normal, pinhole, e_w, e_h)
        # pixel footprint along d: the length of the projections of a one-pixel step in u and
        # v onto d, |J^T d|_2 (|J^T d|_1, the band a 3x3 erosion removes, overcorrects faces
        # seen at a slant: measured on the sim's boxes)
        for idx, col in ((0, k), (1, 1 - k)):
            d0, d1 = vecs[0][col], vecs[1][col]
            step = math.hypot(d0 * j[0][0] + d1 * j[1][0], d0 * j[0][1] + d1 * j[1][1])
            if idx == 0:
                w += padding_px * step
            else:
                h += padding_px * step
    return w, h


def robust_mean_normal(normals: np.ndarray, inlier_angle_deg: float = 0.0,
                       iterations: int = 2) -> np.ndarray:
    """Unit mean of unit normals (N, 3); with inlier_angle_deg > 0 re-estimated from the normals
    within that angle of the current mean (drops normals blended across creases)."""
    nv = np.asarray(normals, np.float64).reshape(-1, 3)
    mu = _mean_direction(nv)
    if inlier_angle_deg > 0:
        cos_thr = math.cos(math.radians(inlier_angle_deg))
        for _ in range(iterations):
            keep = nv @ mu >= cos_thr
            if keep.sum() < 3:
                break
            mu = _mean_direction(nv[keep])
    return mu


def surface_statistics(points: np.ndarray, normals: np.ndarray, pinhole: Pinhole | None = None,
                       padding_px: float = 0.0, inlier_angle_deg: float = 0.0) -> Surface:
    """Stage 8: Surface(a, w, h, mean unit normal, per-axis normal std) of one surface from its
    points and unit normals (N, 3), camera frame. The std is over all the surface's normals;
    the mean uses robust_mean_normal(inlier_angle_deg); w, h as in surface_extent."""
    nv = np.asarray(normals, np.float64).reshape(-1, 3)
    p = np.asarray(points, np.float64).reshape(-1, 3)
    n = len(nv)
    if n == 0:
        return Surface(0, 0.0, 0.0, np.zeros(3), np.zeros(3), np.zeros(3))
    mu = robust_mean_normal(nv, inlier_angle_deg)
    m1 = nv.sum(axis=0) / n
    sigma = np.sqrt(np.maximum(np.einsum("ij,ij->j", nv, nv) / n - m1 * m1, 0.0))
    centroid = p.sum(axis=0) / n
    if n < 2:
        return Surface(n, 0.0, 0.0, mu, sigma, centroid)
    d = p - centroid
    w, h = _extent_from_moments(centroid, (d.T @ d) / n, mu, pinhole, padding_px)
    return Surface(n, float(w), float(h), mu, sigma, centroid)


def labelled_surface_statistics(points: np.ndarray, normals: np.ndarray, labels: np.ndarray,
                                min_pixels: int = 1, pinhole: Pinhole | None = None,
                                padding_px: float = 0.0, inlier_angle_deg: float = 0.0
                                ) -> list[tuple[int, Surface]]:
    """surface_statistics of many surfaces at once: points and unit normals (..., 3), surface
    labels (...) int (0 = none). Returns [(label, Surface)] for the labels with at least
    `min_pixels` pixels, in label order. The per-label sums are bincounts over all pixels
    instead of a mask and a dozen small array calls per surface (on frames with several
    objects that overhead cost more than the arithmetic); agrees with surface_statistics to
    float rounding."""
    lab = np.asarray(labels).reshape(-1)
    nv = np.asarray(normals).reshape(-1, 3)  # bincount sums its weights in float64
    p = np.asarray(points).reshape(-1, 3)
    if not lab.all():  # (the extractor passes labelled pixels only)
        sel = np.flatnonzero(lab)
        if not len(sel):
            return []
        lab, nv, p = lab.take(sel), nv.take(sel, axis=0), p.take(sel, axis=0)
    present = np.bincount(lab)
    ids = np.flatnonzero(present)
    ids = ids[ids > 0]
    lut = np.zeros(len(present), np.intp)
    lut[ids] = np.arange(len(ids))
    inv = lut[lab]  # compact label 0..m-1 of each labelled pixel
    m = len(ids)
    cnt = present[ids].astype(np.float64)
    idx3 = (inv * 3)[:, None] + _AXES3  # flat bin of each (pixel, coordinate)

    def sums3(v):  # (m, 3) per-label sums of the rows of v (N, 3)
        return np.bincount(idx3.ravel(), weights=v.ravel(), minlength=3 * m).reshape(m, 3)

    nsum = sums3(nv)
    mu = _unit_rows(nsum)
    if inlier_angle_deg > 0:  # robust_mean_normal, every label at once
        cos_thr = math.cos(math.radians(inlier_angle_deg))
        active = np.ones(m, bool)
        nx, ny, nz = (np.ascontiguousarray(c) for c in nv.T)
        for _ in range(2):
            mx, my, mz = mu.T
            keep = nx * mx.take(inv) + ny * my.take(inv) + nz * mz.take(inv) >= cos_thr
            # the dropped normals go to an extra label m (adding zeros instead would give
            # the same sums)
            kept_as = np.where(keep, inv, m)
            ksum = label_sums(kept_as, nv, m + 1)[:m]
            active &= np.bincount(kept_as, minlength=m + 1)[:m] >= 3
            if not active.any():
                break
            mu[active] = _unit_rows(ksum[active])
    m1 = nsum / cnt[:, None]
    sigma = np.sqrt(np.maximum(sums3(np.square(nv, dtype=np.float64)) / cnt[:, None]
                               - m1 * m1, 0.0))
    centroid = sums3(p) / cnt[:, None]
    d = p - centroid[inv]
    cov = (label_sums(inv, d[:, _COV_I] * d[:, _COV_J], m) / cnt[:, None]).tolist()
    out = []
    min_n = max(1, min_pixels)
    # the extents on plain floats, surface by surface: faster than (m,) array arithmetic
    # for the dozen surfaces of a frame
    for r, (s, n, c, nrm) in enumerate(zip(ids.tolist(), present[ids].tolist(),
                                           centroid.tolist(), mu.tolist())):
        if n < min_n:
            continue
        w = h = 0.0
        if n >= 2:
            xx, xy, xz, yy, yz, zz = cov[r]
            w, h = _extent_from_moments(c, ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz)), nrm,
                                        pinhole, padding_px)
        out.append((s, Surface(int(n), float(w), float(h), mu[r].copy(), sigma[r].copy(),
                               centroid[r].copy())))
    return out


_AXES3 = np.arange(3)
# (xx, xy, xz, yy, yz, zz): the pairs of coordinates of a covariance's upper triangle
_COV_I, _COV_J = np.array([0, 0, 0, 1, 1, 2]), np.array([0, 1, 2, 1, 2, 2])


def _unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows of v (m, 3) scaled to unit length (zero rows stay zero)."""
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    return v / np.where(n > 0, n, 1.0)[:, None]


def occluded_border(mask: np.ndarray, depth: np.ndarray, others: np.ndarray,
                    reach_px: int = 2, min_step: float = 0.03) -> np.ndarray:
    """Pixels of `mask` (an object's component) within `reach_px` of a pixel of `others`
    (other objects' components) that is nearer to the camera by more than `min_step` [m]
    than the object's pixels around it: where another object hides this one. The occluder is
    a few pixels away, past the low-confidence and depth-jump pixels of the occlusion edge.
    All arrays (H, W) on the same crop; depth unfiltered (NaN outside its valid pixels)."""
    m = mask_u8(mask)
    k = _square(2 * reach_px + 1)
    ring = (cv2.dilate(m, k) > m) & others  # near the object, not on it
    if not ring.any():
        return np.zeros(mask.shape, bool)
    z_obj = cv2.copyTo(np.ascontiguousarray(depth, np.float32), m,
                       np.zeros(mask.shape, np.float32))
    cv2.patchNaNs(z_obj, 0.0)
    farthest = cv2.dilate(z_obj, k)  # deepest object pixel around each ring pixel
    with np.errstate(invalid="ignore"):
        occ = ring & (depth < farthest - min_step)
    if not occ.any():
        return np.zeros(mask.shape, bool)
    return (cv2.dilate(occ.view(np.uint8), k) > 0) & mask.astype(bool)


def object_centre(points: np.ndarray, rotation: np.ndarray | None = None,
                  translation=None, table_height: float = 0.0, method: str = "top",
                  top_band: float = 0.02, far_padding_px: float = 0.0, focal: float = 0.0,
                  support_margin: float = 0.04, support_fraction: float = 0.55,
                  occluded: np.ndarray | None = None, min_band_points: int = 20
                  ) -> tuple[np.ndarray, np.ndarray | None, bool]:
    """Centre of an object from its visible points (N, 3), camera frame.

    "centroid": mean of the points (biased towards the camera: only the near side is seen).
    "top" (needs the table frame p_table = rotation @ p + translation, z up, camera above):
    x, y = the mean of the points within `top_band` of the highest point (the top face of a
    box or an upright cylinder, the apex of a sphere, the top line of a lying cylinder: all
    above the centre; of the `min_band_points`-th highest when fewer are that close to the
    highest, which then is a noise spike) -- the middle of their smallest enclosing rectangle
    instead when another object hides part of the top (`occluded`): an L of a box's top
    seen around a nearer box keeps the rectangle's extent, its mean leans into the corner --
    pushed away from the camera by half of `far_padding_px` ground
    footprints of a pixel at that height times cos(elevation of the view) (the far edge of a
    top face is lost to low confidence and erosion; needs `focal` [px]). z = the middle
    between the highest point and the support: the table if the lowest point is within
    max(support_margin, support_fraction x the top's height) of it (spheres and lying
    cylinders hide their lower part), else the lowest point (a lifted object) -- unless
    another object hides the object's lowest visible part (`occluded`: bool (N,) per point,
    occluded_border): then the support is out of sight, not missing, and the object is taken
    as resting. Returns (centre in the camera frame, centre in the table frame or None,
    occlusion-limited: an occluder borders the object's top band or decided its support)."""
    p = np.asarray(points, np.float64).reshape(-1, 3)
    if method == "centroid" or rotation is None:
        c = p.mean(axis=0)
        if rotation is None:
            return c, None, False
        return c, np.asarray(rotation) @ c + np.asarray(translation, float), False
    r = np.asarray(rotation, float)
    t = np.asarray(translation, float)  # = the camera position in the table frame
    q = p @ r.T + t
    top, low = float(q[:, 2].max()), float(q[:, 2].min())
    resting = low - table_height <= max(support_margin, support_fraction * (top - table_height))
    limited = False
    if occluded is not None and occluded.any():
        zo = q[np.asarray(occluded, bool), 2]
        if not resting and float(zo.min()) <= low + top_band:
            resting = limited = True
        top_hidden = bool(float(zo.max()) >= top - top_band)
        limited |= top_hidden
    else:
        top_hidden = False
    bottom = table_height if resting else low
    z = q[:, 2]
    band = (z >= top - top_band).astype(np.float64)
    if band.sum() < min_band_points < len(z):
        top_n = float(np.partition(z, len(z) - min_band_points)[len(z) - min_band_points])
        band = (z >= top_n - top_band).astype(np.float64)
    if top_hidden and band.sum() >= 5:
        (cx_, cy_), _, _ = cv2.minAreaRect(np.ascontiguousarray(q[band > 0, :2], np.float32))
        xy = np.array([cx_, cy_], float)
    else:
        xy = (band @ q[:, :2]) / band.sum()  # mean x, y of the top band
    view = xy - t[:2]
    dist = math.hypot(float(view[0]), float(view[1]))
    height = t[2] - top
    if far_padding_px > 0 and focal > 0 and height > 1e-3 and dist > 1e-9:
        # ground footprint of a pixel along the view, range^2 / (f height), times
        # cos(elevation) = dist / range: no shift when looking straight down (then every edge
        # of the top is a silhouette and the losses cancel)
        rng = math.hypot(dist, height)
        xy = xy + (0.5 * far_padding_px * rng / (focal * height)) * view
    ct = np.array([xy[0], xy[1], 0.5 * (bottom + top)])
    return r.T @ (ct - t), ct, limited
