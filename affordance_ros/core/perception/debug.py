"""Colour debug image of a PerceptionResult for RViz / Foxglove (publish as encoding "bgr8")."""

from __future__ import annotations

import cv2
import numpy as np

from affordance_ros.core.perception.features import MAX_SURFACES, PerceptionResult

_N_OBJECT_COLOURS = 8


def _make_palette() -> np.ndarray:
    """BGR (8, 4, 3): row i = object i (cycled), columns 0..2 = its surfaces, 3 = its pixels
    without a surface (eroded border, pruned). 24 hues spaced so that neighbouring objects
    and neighbouring surfaces differ."""
    n = _N_OBJECT_COLOURS
    hsv = np.zeros((n, MAX_SURFACES + 1, 3), np.uint8)
    for i in range(n):
        for k in range(MAX_SURFACES):
            hsv[i, k] = (((i * 7 + k * 8) % 24) * 180 // 24, 230, 240)
        hsv[i, MAX_SURFACES] = ((i * 7 % 24) * 180 // 24, 200, 110)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


_PALETTE = _make_palette()

SELF_MASK_COLOR = (255, 0, 255)
"""BGR magenta: pixels the robot self-filter masked (the robot's own links)."""


def surface_color(object_index: int, surface_index: int | None) -> tuple[int, int, int]:
    """BGR colour of surface `surface_index` (0..2, None = no surface) of the
    `object_index`-th object (0-based, result order)."""
    k = MAX_SURFACES if surface_index is None else surface_index
    return tuple(int(v) for v in _PALETTE[object_index % len(_PALETTE), k])


def debug_image(result: PerceptionResult, depth_range: tuple[float, float] | None = None
                ) -> np.ndarray:
    """uint8 (H, W, 3) **BGR** image: background grey from depth (near = bright; NaN and
    low-confidence/outside-ROI pixels darker), table pixels slightly blue, pixels of the
    robot's own links (result.self_mask) SELF_MASK_COLOR, object pixels coloured by object and
    surface (see surface_color)."""
    depth = result.depth
    finite = np.isfinite(depth)
    if depth_range is None:
        if finite.any():
            lo, hi = float(np.min(depth[finite])), float(np.max(depth[finite]))
        else:
            lo, hi = 0.0, 1.0
    else:
        lo, hi = depth_range
    span = max(hi - lo, 1e-6)
    with np.errstate(invalid="ignore"):
        g = 230.0 - 170.0 * np.clip((depth - lo) / span, 0.0, 1.0)
    g = np.where(finite, g, 0.0)
    g = np.where(result.valid, g, g * 0.5).astype(np.uint8)
    img = np.repeat(g[..., None], 3, axis=2)
    img[result.table_mask, 0] = np.minimum(255, img[result.table_mask, 0].astype(np.int32) + 40)
    if result.self_mask is not None:
        img[result.self_mask] = SELF_MASK_COLOR
    lab, surf = result.labels, result.surface_labels
    if lab.any():
        obj = lab > 0
        oi = lab[obj] - 1
        si = np.where(surf[obj] > 0, surf[obj] - 1, MAX_SURFACES)
        img[obj] = _PALETTE[oi % len(_PALETTE), si]
    return img
