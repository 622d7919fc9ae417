"""The report's range-image figure: the depth image (colour map) beside the perception debug
overlay (objects and their surfaces, paper Algorithm 1) for one frame.

    render_scene_figure(cell, "scene.png")                  # a SimCell scene, as it stands
    render_range_figure(depth, confidence, intrinsics, "scene.png", camera_pose=pose)
    demo_scene_figure("scene.png")                          # a fresh cell with a few objects
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from affordance_ros.core.cell.geometry import matrix_to_quaternion, rot_z
from affordance_ros.core.perception import RangeFeatureExtractor
from affordance_ros.core.perception.debug import debug_image, surface_color
from affordance_ros.core.perception.features import PerceptionResult
from affordance_ros.core.sim import SimCell

# A few objects of every shape spread over the table (shape, dims [m], (x, y), yaw [rad]).
DEMO_OBJECTS = (
    ("box", (0.20, 0.16, 0.14), (0.65, 0.0), math.radians(35)),
    ("sphere", (0.14,), (0.85, 0.30), 0.0),
    ("cylinder", (0.10, 0.20), (0.90, -0.15), 0.0),
    ("box", (0.12, 0.10, 0.10), (0.50, -0.30), 0.3),
)


def render_range_figure(depth, confidence, intrinsics, path: str | Path, *, camera_pose=None,
                        extractor: RangeFeatureExtractor | None = None, title: str = "",
                        result: PerceptionResult | None = None) -> PerceptionResult:
    """Run perception on one frame (unless `result` is given) and write the PNG: left the
    depth [m] (NaN / no return black), right the debug overlay with each object's id and
    surface count. Returns the perception result."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depth = np.asarray(depth, np.float32)
    if result is None:
        extractor = extractor or RangeFeatureExtractor()
        result = extractor.process(depth, confidence, intrinsics, camera_pose)
    overlay = debug_image(result)[..., ::-1]  # BGR -> RGB

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.3))
    cmap = matplotlib.colormaps["viridis_r"].with_extremes(bad="black")
    finite = depth[np.isfinite(depth)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    im = axes[0].imshow(np.ma.masked_invalid(depth), cmap=cmap, vmin=lo, vmax=hi,
                        interpolation="nearest")
    fig.colorbar(im, ax=axes[0], fraction=0.046, pad=0.03, label="depth [m]")
    axes[0].set_title(f"range image {depth.shape[1]} x {depth.shape[0]}")
    axes[1].imshow(overlay, interpolation="nearest")
    axes[1].set_title(f"{len(result.objects)} object(s): colour = object and surface")
    for i, obj in enumerate(result.objects):
        ys, xs = np.nonzero(result.labels == obj.id)
        if xs.size == 0:
            continue
        colour = np.array(surface_color(i, 0)[::-1]) / 255.0
        axes[1].annotate(f"{obj.id}: {len(obj.surfaces)} surf.", (xs.mean(), ys.min()),
                         xytext=(0, -4), textcoords="offset points", ha="center",
                         va="bottom", fontsize=8, color="white",
                         bbox={"boxstyle": "round,pad=0.2", "fc": colour, "alpha": 0.8})
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title or "Perception (Algorithm 1): range image and detected objects / "
                 "surfaces", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return result


def render_scene_figure(cell, path: str | Path, *, noise: bool = True, use_pose: bool = True,
                        extractor: RangeFeatureExtractor | None = None, title: str = ""
                        ) -> PerceptionResult:
    """Render `cell`'s camera (a SimCell) as it stands and write the figure."""
    img = cell.render_camera(noise=noise)
    pose = cell.camera_pose() if use_pose else None
    return render_range_figure(img.depth, img.confidence, img.intrinsics, path,
                               camera_pose=pose, extractor=extractor, title=title)


def demo_scene_figure(path: str | Path, *, seed: int = 0, objects=DEMO_OBJECTS,
                      sim_config=None) -> PerceptionResult:
    """A fresh SimCell with `objects` (shape, dims, (x, y), yaw) settled on the table, then
    render_scene_figure. About 1 s."""

    with SimCell(sim_config, seed=seed) as cell:
        for shape, dims, xy, yaw in objects:
            cell.spawn_object(shape, dims, position=xy,
                              orientation=matrix_to_quaternion(rot_z(yaw)))
        cell.step(120)  # let them settle
        return render_scene_figure(cell, path)


# --- the scene mode's figure (paper Figure 7): predictions drawn on the range image ----------

MATCH_BGR, MISMATCH_BGR, PENDING_BGR = (80, 200, 60), (60, 60, 230), (255, 255, 255)


def scene_label(record: dict) -> tuple[str, tuple[int, int, int]]:
    """The text and colour (BGR) of one scene record (core.phase2.scene): "k: predicted", and
    "-> observed" once grasped (" (not grasped)" for an object skipped); green = match, red =
    mismatch, white = not (yet) compared."""
    text = f"{record['object']}: {record['predicted']['label']}"
    obs = record.get("observed")
    if not obs:
        return text + (" (not grasped)" if record.get("skipped") else ""), PENDING_BGR
    text += f" -> {obs['label'] or 'uncategorised'}"
    if obs["id"] < 0:
        return text, PENDING_BGR
    return text, MATCH_BGR if record.get("match") else MISMATCH_BGR


def draw_scene_predictions(depth, records, path: str | Path, *, scale: int = 4,
                           title: str = "") -> Path:
    """Write a PNG of the range image `depth` [m] (colour map, NaN black, enlarged `scale`
    times) with every scene record's label (scene_label) at its pixel: the detected
    object's centre projected into the image (records without a pixel are listed under the
    image). Returns the path."""
    import cv2

    depth = np.asarray(depth, np.float32)
    finite = np.isfinite(depth)
    grey = np.zeros(depth.shape, np.uint8)
    if finite.any():
        lo, hi = float(depth[finite].min()), float(depth[finite].max())
        grey[finite] = np.clip(255 * (hi - depth[finite]) / max(hi - lo, 1e-6), 0, 255)
        # equalised: the objects stand a few centimetres off the table, a small part of
        # the image's depth range
        grey = cv2.equalizeHist(grey)
    img = cv2.applyColorMap(grey, cv2.COLORMAP_VIRIDIS)
    img[~finite] = 0
    img = cv2.resize(img, (depth.shape[1] * scale, depth.shape[0] * scale),
                     interpolation=cv2.INTER_NEAREST)
    font, unplaced, boxes = cv2.FONT_HERSHEY_SIMPLEX, [], []
    dots = [None if r.get("pixel") is None else
            tuple(int(round(c * scale)) for c in r["pixel"]) for r in records]
    for rec, dot in zip(records, dots):
        if dot is not None:
            cv2.circle(img, dot, 6, scene_label(rec)[1], -1)
            cv2.circle(img, dot, 6, (0, 0, 0), 1)
    for rec, dot in zip(records, dots):
        text, colour = scene_label(rec)
        if dot is None:
            unplaced.append((text, colour))
            continue
        (w, h), _ = cv2.getTextSize(text, font, 0.45, 1)
        x = int(np.clip(dot[0] - w // 2, 2, img.shape[1] - w - 2))
        # above the dot, else below, else further out: no label covers another
        for dy in (-12, h + 14, -12 - (h + 10), 2 * h + 24, -12 - 2 * (h + 10)):
            y = int(np.clip(dot[1] + dy, h + 2, img.shape[0] - 4))
            box = (x - 2, y - h - 3, x + w + 2, y + 4)
            if not any(box[0] < b[2] and b[0] < box[2] and box[1] < b[3] and b[1] < box[3]
                       for b in boxes):
                break
        boxes.append(box)
        cv2.rectangle(img, box[:2], box[2:], (0, 0, 0), -1)
        cv2.putText(img, text, (x, y), font, 0.45, colour, 1, cv2.LINE_AA)
    lines = ([title] if title else []) + [t for t, _ in unplaced]
    if lines:
        band = np.zeros((18 * len(lines) + 6, img.shape[1], 3), np.uint8)
        for i, line in enumerate(lines):
            cv2.putText(band, line, (4, 16 + 18 * i), font, 0.45,
                        PENDING_BGR if i < (1 if title else 0) else unplaced[i - bool(title)][1],
                        1, cv2.LINE_AA)
        img = np.vstack([img, band])
    path = Path(path)
    if not cv2.imwrite(str(path), img):
        raise OSError(f"cannot write {path}")
    return path
