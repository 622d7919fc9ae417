"""Parameters of the range-image perception core (paper Sec. II-B-2, Algorithm 1).

`RangeFeaturesConfig()` holds the defaults; `config/range_features.yaml` repeats them in the
ROS 2 parameter-file format (a test keeps the two equal), so the `range_features` node can
declare one ROS parameter per field. Units: metres, pixels, degrees where a name says `_deg`.
Frames: *world/table frame* = the frame the camera pose is given in (the sim's world: +z up,
table top at z = `table_height`); *camera frame* = REP 103 optical frame (x right, y down,
z forward).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from affordance_ros.core.common.config import Settings, config_from_yaml

CENTRE_METHODS = ("top", "centroid")


def _vec3(name: str, value) -> tuple[float, float, float]:
    v = tuple(float(x) for x in value)
    if len(v) != 3:
        raise ValueError(f"{name} needs 3 values, got {len(v)}")
    return v  # type: ignore[return-value]


@dataclass(frozen=True)
class RangeFeaturesConfig(Settings):
    # OpenCV worker threads, set process-wide (cv2.setNumThreads) when an extractor is made;
    # 0 = leave OpenCV's setting. Its thread pool costs more than it gains on 176 x 144
    # frames: on the loaded 2-core machine 1 thread gave a ~20 % lower median and a p99 of
    # ~1.1x the median (OpenCV's default 2 threads: ~1.3-1.5x).
    opencv_threads: int = 1
    # 1. confidence: pixels with confidence < threshold (or non-finite depth) are dropped.
    #    The sim's confidence is ~0.4 on box sides seen at 60 deg incidence: keep it low.
    confidence_threshold: float = 0.15
    # 2. region of interest, world/table frame (used when the camera pose is given):
    #    the 100 x 70 cm table top of config/sim_cell.yaml, up to 0.5 m above it.
    roi_world_min: tuple[float, float, float] = (0.40, -0.50, 0.73)
    roi_world_max: tuple[float, float, float] = (1.10, 0.50, 1.25)
    table_height: float = 0.75  # [m] world z of the table top
    table_tolerance: float = 0.012  # [m] points up to this far above the table are table
    table_median_size: int = 5  # ROI/table test on a median-filtered depth (1 = raw depth)
    table_median_max_change: float = 0.05  # [m] larger median changes (edges): raw depth
    #    without a camera pose: a camera-frame box, and the table plane is fitted (RANSAC)
    roi_camera_min: tuple[float, float, float] = (-0.6, -0.6, 1.0)
    roi_camera_max: tuple[float, float, float] = (0.6, 0.45, 1.92)
    roi_camera_max_height: float = 0.5  # [m] above the fitted plane
    plane_fit_iterations: int = 64  # RANSAC hypotheses
    plane_fit_samples: int = 1500  # points scored per hypothesis (subsample)
    # 3. connected components of object pixels; pixels more than depth_jump_threshold behind
    #    a neighbour (occlusion boundaries) are cut first (0 = off)
    depth_jump_threshold: float = 0.08
    connectivity: int = 8  # 4 or 8
    min_object_pixels: int = 40  # components with fewer pixels are dropped
    # 4. boundary erosion (square kernel, pixels)
    erosion_kernel_size: int = 3
    erosion_iterations: int = 1
    # 5. depth filtering inside each object
    median_kernel_size: int = 5  # 3 or 5 (OpenCV's float32 median supports only these)
    gaussian_kernel_size: int = 5  # odd
    gaussian_sigma: float = 1.0  # [px]; 0 = OpenCV's default for the kernel size
    # 6. normals: central differences of back-projected points, +-normal_step pixels
    normal_step: int = 1
    # 7. Algorithm 1: k-means of normals, merging, neighbour pruning
    n_clusters: int = 3
    kmeans_attempts: int = 2
    kmeans_max_iterations: int = 20
    kmeans_epsilon: float = 1e-4
    kmeans_max_samples: int = 1500  # normals clustered per object (strided subsample)
    kmeans_min_cluster_pixels: int = 20  # k = min(n_clusters, normals // this), at least 1
    seed: int = 0  # cv2.setRNGSeed before each k-means: deterministic output
    merge_angle_deg: float = 20.0  # clusters whose mean normals are closer are merged
    min_same_surface_neighbours: int = 3  # of the 8 neighbours, else the pixel is dropped
    min_surface_pixels: int = 8  # smaller surfaces are dropped
    #    not in the paper: a surface of which less than this fraction survives a 3x3 erosion
    #    (a band <= ~3 px thick) and whose normal lies between two others' (the normals
    #    blended across the edge of a box seen on two faces) joins them
    min_surface_core_fraction: float = 0.4  # 0 = off
    # 8. mean normal re-estimated from normals within this angle of it (0 = plain mean); the
    #    std is always over all the surface's normals
    normal_inlier_angle_deg: float = 15.0
    # 8. surface extent: w, h = sqrt(12 var) of the surface's points along their in-plane
    #    principal axes, plus this many pixel footprints (pixels lost at the border: ~1 to low
    #    confidence and 1 to erosion at silhouettes, the table cut at the bottom of sides;
    #    3 makes the sim's box faces come out unbiased)
    extent_padding_px: float = 3.0
    # 9. object centre (see stages.object_centre): "top" = above the points near the top,
    #    middle between top and support; "centroid" = mean of the visible points
    centre_method: str = "top"
    top_band: float = 0.02  # [m] points this close to the highest one make the top
    far_edge_padding_px: float = 3.5  # pixels lost at the far silhouette (confidence, erosion)
    support_margin: float = 0.04  # [m] resting if the lowest point is within
    support_fraction: float = 0.55  # max(margin, fraction x top height) of the table

    def __post_init__(self):
        for name in ("roi_world_min", "roi_world_max", "roi_camera_min", "roi_camera_max"):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))
        for lo, hi in (("roi_world_min", "roi_world_max"), ("roi_camera_min", "roi_camera_max")):
            if not all(a < b for a, b in zip(getattr(self, lo), getattr(self, hi))):
                raise ValueError(f"{lo} must be below {hi} on every axis")
        if not 0.0 <= self.confidence_threshold <= 1.0:
            raise ValueError("confidence_threshold must be in [0, 1]")
        if min(self.table_tolerance, self.support_margin, self.support_fraction,
               self.depth_jump_threshold) < 0:
            raise ValueError("table_tolerance, support_margin, support_fraction and "
                             "depth_jump_threshold must be >= 0")
        if not self.top_band > 0 or not self.table_median_max_change > 0:
            raise ValueError("top_band and table_median_max_change must be > 0")
        if not self.roi_camera_max_height > 0:
            raise ValueError("roi_camera_max_height must be > 0")
        if self.connectivity not in (4, 8):
            raise ValueError("connectivity must be 4 or 8")
        if self.median_kernel_size not in (1, 3, 5) or self.table_median_size not in (1, 3, 5):
            raise ValueError("median_kernel_size and table_median_size must be 1 (off), 3 or 5")
        if self.gaussian_kernel_size < 1 or self.gaussian_kernel_size % 2 == 0:
            raise ValueError("gaussian_kernel_size must be odd and >= 1")
        if self.erosion_kernel_size < 1 or self.erosion_iterations < 0:
            raise ValueError("erosion_kernel_size must be >= 1, erosion_iterations >= 0")
        if not 1 <= self.n_clusters <= 8:
            raise ValueError("n_clusters must be in 1..8")
        for name in ("plane_fit_iterations", "plane_fit_samples", "min_object_pixels",
                     "normal_step", "kmeans_attempts", "kmeans_max_iterations",
                     "kmeans_max_samples", "kmeans_min_cluster_pixels", "min_surface_pixels"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1")
        if self.opencv_threads < 0:
            raise ValueError("opencv_threads must be >= 0 (0 = leave OpenCV's setting)")
        if not 0 <= self.min_same_surface_neighbours <= 8:
            raise ValueError("min_same_surface_neighbours must be in 0..8")
        if not 0.0 <= self.merge_angle_deg <= 180.0:
            raise ValueError("merge_angle_deg must be in [0, 180]")
        if min(self.gaussian_sigma, self.extent_padding_px, self.far_edge_padding_px,
               self.normal_inlier_angle_deg, self.min_surface_core_fraction) < 0 \
                or self.kmeans_epsilon <= 0:
            raise ValueError("gaussian_sigma, extent_padding_px, far_edge_padding_px, "
                             "normal_inlier_angle_deg and min_surface_core_fraction must be "
                             ">= 0, kmeans_epsilon > 0")
        if self.centre_method not in CENTRE_METHODS:
            raise ValueError(f"centre_method must be one of {CENTRE_METHODS}")


    @classmethod
    def from_yaml(cls, path: str | Path, node_name: str = "range_features"
                  ) -> RangeFeaturesConfig:
        """Read a ROS 2 parameter file (`<node_name>: ros__parameters: {...}`). Keys that are
        not fields (the node's own parameters, e.g. topic or QoS settings) are left out."""
        return config_from_yaml(cls, path, node_name, only_fields=True)

    def to_dict(self) -> dict[str, Any]:
        """Flat mapping with lists for the vectors (ROS parameter types)."""
        out = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}
