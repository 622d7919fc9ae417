"""Seeded cluttered table scenes with per-object ground truth, for perception tests and
benchmarks (the paper's multi-object test scene, its Figures 7-8).

`cluttered_scene(cell, rng)` places 2-5 boxes, cylinders and spheres of 8-25 cm resting on
the table of a SimCell (exact rest poses, no physics steps, so a scene is a pure function of
the seed), at least `min_gap` apart (PyBullet's closest-point distance between the shapes),
many of them exactly a few centimetres from a neighbour so that occlusion and touching
silhouettes are common. It renders one frame with the cell's camera (its pose, intrinsics and
noise) together with a segmentation render, and returns per object: centre, shape,
dimensions, visible pixel count and, for boxes, the visible faces with their normals and
pixel counts. `score_scene` matches a PerceptionResult to that truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from affordance_ros.core.cell.geometry import quaternion_to_matrix
from affordance_ros.core.sim import objects as obj
from affordance_ros.core.sim.camera import RangeImage

CONFIDENT = 0.15  # RangeFeaturesConfig.confidence_threshold's default


@dataclass(frozen=True)
class FaceTruth:
    """One box face turned towards the camera: outward unit normal (world and camera optical
    frame), how many valid pixels lie on it and how many of them have a confidence of at
    least CONFIDENT (a face seen at a grazing angle has pixels but no usable ones)."""

    normal_world: np.ndarray
    normal_camera: np.ndarray
    pixels: int
    confident_pixels: int = 0


@dataclass(frozen=True)
class SceneObject:
    body: int
    shape: str
    dimensions: tuple[float, ...]
    position: np.ndarray  # (3,) centre, world frame [m]
    orientation: np.ndarray  # (4,) xyzw
    visible_pixels: int  # pixels of this body with a valid depth
    faces: tuple[FaceTruth, ...] = ()  # boxes only: faces towards the camera with pixels


@dataclass
class Scene:
    image: RangeImage
    objects: list[SceneObject]
    segmentation: np.ndarray  # (H, W) int32: index into `objects` per valid pixel, -1 = none
    gaps: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # [m] pairwise


def _distance(client, a: int, b: int, limit: float = 1.0) -> float:
    pts = p.getClosestPoints(a, b, limit, physicsClientId=client)
    return min((float(c[8]) for c in pts), default=limit)


def cluttered_scene(cell, rng: np.random.Generator, n_objects: int | None = None,
                    size_range=(0.08, 0.25), min_gap: float = 0.03,
                    near_gap=(0.03, 0.06), near_probability: float = 0.7,
                    table_margin: float = 0.03, noise: bool = True,
                    max_attempts: int = 200) -> Scene:
    """Clear `cell`'s objects and place `n_objects` (default 2-5 from `rng`) new ones, each
    resting on the table (random yaw; cylinders lie with the cell's probability), inside the
    table top by `table_margin`, at least `min_gap` from every other object and the robot.
    With probability `near_probability` an object is put next to an earlier one, its gap drawn
    from `near_gap`. The frame's noise is drawn from `rng` too."""
    n = int(rng.integers(2, 6)) if n_objects is None else int(n_objects)
    for _ in range(20):  # a crowded draw (no free place left) is drawn again
        placed = _place(cell, rng, n, size_range, min_gap, near_gap, near_probability,
                        table_margin, max_attempts)
        if placed is not None:
            break
    else:
        raise RuntimeError(f"could not place {n} objects of {size_range} m on the table")
    bodies, recs = placed
    cell.camera.rng = np.random.default_rng(rng.integers(0, 2**63))
    img = cell.render_camera(noise=noise, segmentation=True)
    return scene_truth(img, bodies, recs, cell.client)


def _place(cell, rng, n, size_range, min_gap, near_gap, near_probability, table_margin,
           max_attempts):
    """One placement draw -> (bodies, [(shape, dims, position, orientation)]) or None."""
    cfg, t = cell.config.objects, cell.config.table
    c = cell.client
    cell.remove_objects()
    bodies, recs = [], []
    x_lo, x_hi = t.near_edge_x + table_margin, t.near_edge_x + t.depth_x - table_margin
    y_lo = t.center_y - t.width_y / 2 + table_margin
    y_hi = t.center_y + t.width_y / 2 - table_margin
    for _ in range(n):
        shape = obj.sample_shape(rng, cfg)
        dims = tuple(float(v) for v in rng.uniform(*size_range, obj._N_DIMS[shape]))
        orn = obj.sample_orientation(rng, shape, cfg)
        z = t.height + obj.half_height(shape, dims, orn)
        rad = obj.footprint_radius(shape, dims, orn)
        body = cell.spawn_object(shape, dims, position=(0.0, 0.0, -5.0), orientation=orn)
        for _attempt in range(max_attempts):
            if bodies and rng.random() < near_probability:
                anchor = bodies[int(rng.integers(len(bodies)))]
                gap = float(rng.uniform(*near_gap))
                ang = rng.uniform(-math.pi, math.pi)
                d = np.array([math.cos(ang), math.sin(ang)])
                ax, ay = p.getBasePositionAndOrientation(anchor, physicsClientId=c)[0][:2]
                lo, hi = 0.0, 0.8  # bisection on the distance along d for the wanted gap
                for _step in range(20):
                    mid = 0.5 * (lo + hi)
                    xy = (ax + mid * d[0], ay + mid * d[1])
                    p.resetBasePositionAndOrientation(body, (*xy, z), orn, physicsClientId=c)
                    if _distance(c, body, anchor) < gap:
                        lo = mid
                    else:
                        hi = mid
                xy = (ax + hi * d[0], ay + hi * d[1])
            else:
                xy = (rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi))
            if not (x_lo + rad <= xy[0] <= x_hi - rad and y_lo + rad <= xy[1] <= y_hi - rad):
                continue
            p.resetBasePositionAndOrientation(body, (*xy, z), orn, physicsClientId=c)
            if all(_distance(c, body, o) >= min_gap - 1e-4 for o in bodies) and \
                    _distance(c, body, cell.robot) >= min_gap:
                break
        else:
            return None
        bodies.append(body)
        recs.append((shape, dims, np.asarray((*xy, z), float), np.asarray(orn, float)))
    return bodies, recs


def scene_truth(img: RangeImage, bodies, recs, client) -> Scene:
    """The Scene of a frame rendered with segmentation=True: `bodies` = the objects' PyBullet
    ids, `recs` = their (shape, dimensions, position, orientation xyzw), `client` = the
    physics client (for the gaps)."""
    seg_ids = img.segmentation
    # the ideal depth decides which pixels are valid (noise does not create returns)
    valid = np.isfinite(img.depth)
    seg = np.full(seg_ids.shape, -1, np.int32)
    cam_r = quaternion_to_matrix(img.orientation)
    pts_w = None
    objects = []
    for i, (body, (shape, dims, pos, orn)) in enumerate(zip(bodies, recs)):
        m = (seg_ids == body) & valid
        seg[m] = i
        faces = ()
        if shape == "box" and m.any():
            if pts_w is None:
                pts_w = img.points_world()
            r = quaternion_to_matrix(orn)
            local = (pts_w[m] - pos) @ r  # box frame
            confident = img.confidence[m] >= CONFIDENT
            half = np.asarray(dims) / 2
            ax = np.argmax(np.abs(local) / half, axis=1)
            sign = np.sign(local[np.arange(len(local)), ax])
            out = []
            for a in range(3):
                for s in (1.0, -1.0):
                    nw = s * r[:, a]
                    # only faces turned towards the camera: noise puts a few points of the
                    # visible faces' edges on the hidden ones
                    if nw @ (img.position - (pos + nw * half[a])) <= 0:
                        continue
                    on = (ax == a) & (sign == s)
                    if on.any():
                        out.append(FaceTruth(nw, cam_r.T @ nw, int(on.sum()),
                                             int((on & confident).sum())))
            faces = tuple(sorted(out, key=lambda f: -f.pixels))
        objects.append(SceneObject(body, shape, dims, pos, orn, int(m.sum()), faces))
    gaps = np.array([[_distance(client, a, b) if a != b else 0.0 for b in bodies]
                     for a in bodies])
    return Scene(img, objects, seg, gaps)


# ----------------------------------------------------------------------------- scoring


@dataclass
class SceneScore:
    """Perception of one scene against its truth. Per ground-truth object (index into
    Scene.objects): the perceived object that holds most of its visible pixels (None =
    missed), and the centre error [m]; `merged` = perceived objects holding >= 25 % of the
    pixels of two or more objects; `face_errors_deg` = per visible box face with
    >= min_face_pixels confident pixels, the angle between its normal and the mean normal of the
    perceived surface that covers most of it (NaN if none does)."""

    matched: list[int | None]
    centre_errors: list[float]
    merged: list[tuple[int, ...]]
    face_errors_deg: list[float]
    occlusion_limited: list[bool | None]


def score_scene(scene: Scene, result, min_face_pixels: int = 50) -> SceneScore:
    labels, surf = result.labels, result.surface_labels
    matched, errors, limited = [], [], []
    share = {}  # perceived id -> [gt indices holding >= 25 % of their pixels in it]
    for i, o in enumerate(scene.objects):
        m = scene.segmentation == i
        ids = labels[m]
        ids = ids[ids > 0]
        if not len(ids):
            matched.append(None)
            errors.append(math.nan)
            limited.append(None)
            continue
        counts = np.bincount(ids)
        for k in np.nonzero(counts >= 0.25 * o.visible_pixels)[0]:
            share.setdefault(int(k), []).append(i)
        k = int(np.argmax(counts))
        found = result.objects[k - 1]
        matched.append(k)
        errors.append(float(np.linalg.norm(found.position_world - o.position)))
        limited.append(bool(getattr(found, "occlusion_limited", False)))
    merged = [tuple(v) for v in share.values() if len(v) > 1]
    face_err = []
    cam_points = None
    for i, o in enumerate(scene.objects):
        if o.shape != "box" or matched[i] is None:
            continue
        found = result.objects[matched[i] - 1]
        if cam_points is None:
            cam_points = scene.image.points_world()
        r = quaternion_to_matrix(o.orientation)
        m = scene.segmentation == i
        local = (cam_points[m] - o.position) @ r
        half = np.asarray(o.dimensions) / 2
        ax = np.argmax(np.abs(local) / half, axis=1)
        sign = np.sign(local[np.arange(len(local)), ax])
        s_lab = surf[m] * (labels[m] == matched[i])
        for f in o.faces:
            if f.confident_pixels < min_face_pixels:
                continue
            a = int(np.argmax(np.abs(r.T @ f.normal_world)))
            s = float(np.sign((r.T @ f.normal_world)[a]))
            on = (ax == a) & (sign == s)
            cand = s_lab[on]
            cand = cand[cand > 0]
            if not len(cand):
                face_err.append(math.nan)
                continue
            sid = int(np.argmax(np.bincount(cand)))
            mu = np.asarray(found.surfaces[sid - 1].normal_mean, float)
            cos = float(np.clip(mu @ f.normal_camera / np.linalg.norm(mu), -1.0, 1.0))
            face_err.append(math.degrees(math.acos(cos)))
    return SceneScore(matched, errors, merged, face_err, limited)
