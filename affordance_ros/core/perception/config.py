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

from affordance_ros.core.common.config import Settings, config_from_yaml, setting

CENTRE_METHODS = ("top", "centroid")


def _vec3(name: str, value) -> tuple[float, float, float]:
    v = tuple(float(x) for x in value)
    if len(v) != 3:
        raise ValueError(f"{name} needs 3 values, got {len(v)}")
    return v  # type: ignore[return-value]


@dataclass(frozen=True)
class RangeFeaturesConfig(Settings):
    # OpenCV's thread pool costs more than it gains on 176 x 144 frames: on the loaded 2-core
    # machine 1 thread gave a ~20 % lower median and a p99 of ~1.1x the median (OpenCV's
    # default 2 threads: ~1.3-1.5x).
    opencv_threads: int = setting(1, "OpenCV worker threads, set process-wide "
                                  "(cv2.setNumThreads) when an extractor is made; 0 = leave "
                                  "OpenCV's setting", lo=0)
    # 1. The sim's confidence is ~0.4 on box sides seen at 60 deg incidence: keep it low.
    confidence_threshold: float = setting(0.15, "1. pixels with confidence below this (or "
                                          "non-finite depth) are dropped", lo=0.0, hi=1.0,
                                          live=True)
    # 2. region of interest: the 100 x 70 cm table top of config/sim_cell.yaml, up to 0.5 m
    #    above it
    roi_world_min: tuple[float, float, float] = setting(
        (0.40, -0.50, 0.73), "[m] 2. region of interest, lower corner (x, y, z) in the "
        "world/table frame (used when the camera pose is given)")
    roi_world_max: tuple[float, float, float] = setting(
        (1.10, 0.50, 1.25), "[m] 2. region of interest, upper corner (x, y, z) in the "
        "world/table frame")
    table_height: float = setting(0.75, "[m] world z of the table top")
    table_tolerance: float = setting(0.012, "[m] points up to this far above the table are "
                                     "table", lo=0.0, live=True)
    table_median_size: int = setting(5, "ROI/table test on a median-filtered depth of this "
                                     "kernel size: 1 (raw depth), 3 or 5", lo=1, hi=5)
    table_median_max_change: float = setting(0.05, "[m] where the median changed the depth "
                                             "more (edges) the raw depth is used", lo=0.0,
                                             live=True)
    roi_camera_min: tuple[float, float, float] = setting(
        (-0.6, -0.6, 1.0), "[m] without a camera pose: region of interest, lower corner "
        "(x, y, z) in the camera frame (the table plane is fitted by RANSAC)")
    roi_camera_max: tuple[float, float, float] = setting(
        (0.6, 0.45, 1.92), "[m] without a camera pose: region of interest, upper corner "
        "(x, y, z) in the camera frame")
    roi_camera_max_height: float = setting(0.5, "[m] without a camera pose: ROI up to this "
                                           "far above the fitted plane", lo=0.0, live=True)
    plane_fit_iterations: int = setting(64, "RANSAC hypotheses of the table plane fit", lo=1)
    plane_fit_samples: int = setting(1500, "points scored per RANSAC hypothesis (subsample)",
                                     lo=1)
    depth_jump_threshold: float = setting(0.08, "[m] 3. pixels more than this behind a "
                                          "neighbour (occlusion boundaries) are cut before "
                                          "the connected components (0 = off)", lo=0.0,
                                          live=True)
    split_core_height: float = setting(
        0.03, "[m] 3b. a component whose pixels more than this above the table (unfiltered "
        "depth) fall into several pieces of min_object_pixels is split between them: "
        "objects joined by the table strip between them (0 = off; not in the paper)",
        lo=0.0, live=True)
    connectivity: int = setting(8, "3. connected components of object pixels: 4 or 8 "
                                "neighbours", lo=4, hi=8)
    min_object_pixels: int = setting(40, "3. components with fewer pixels are dropped", lo=1,
                                     live=True)
    erosion_kernel_size: int = setting(3, "[px] 4. boundary erosion, square kernel size",
                                       lo=1)
    erosion_iterations: int = setting(1, "4. boundary erosion iterations", lo=0)
    median_kernel_size: int = setting(5, "5. median filter of the depth inside each object: "
                                      "1 (off), 3 or 5 (OpenCV's float32 median supports only "
                                      "these)", lo=1, hi=5)
    gaussian_kernel_size: int = setting(5, "5. Gaussian filter kernel size (odd)", lo=1)
    gaussian_sigma: float = setting(1.0, "[px] 5. Gaussian filter sigma; 0 = OpenCV's default "
                                    "for the kernel size", lo=0.0)
    normal_step: int = setting(1, "[px] 6. normals: central differences of back-projected "
                               "points, +-normal_step pixels", lo=1)
    # 7. Algorithm 1: k-means of normals, merging, neighbour pruning
    n_clusters: int = setting(3, "7. k-means clusters of the normals (Algorithm 1)", lo=1,
                              hi=8)
    kmeans_attempts: int = setting(2, "7. k-means attempts (best kept)", lo=1)
    kmeans_max_iterations: int = setting(20, "7. k-means iteration limit", lo=1)
    kmeans_epsilon: float = setting(1e-4, "7. k-means convergence epsilon (> 0)", lo=0.0)
    kmeans_max_samples: int = setting(500, "7. normals clustered per object (strided "
                                      "subsample)", lo=1)
    kmeans_min_cluster_pixels: int = setting(20, "7. k = min(n_clusters, normals // this), at "
                                             "least 1", lo=1, live=True)
    seed: int = setting(0, "7. cv2.setRNGSeed before each k-means: deterministic output")
    merge_angle_deg: float = setting(20.0, "[deg] 7. clusters whose mean normals are closer "
                                     "are merged", lo=0.0, hi=180.0, live=True)
    min_same_surface_neighbours: int = setting(3, "7. a pixel with fewer of its 8 neighbours "
                                               "on its surface is dropped", lo=0, hi=8,
                                               live=True)
    min_surface_pixels: int = setting(8, "7. smaller surfaces are dropped", lo=1, live=True)
    # not in the paper: the normals blended across the edge of a box seen on two faces
    min_surface_core_fraction: float = setting(
        0.4, "7. a surface of which less than this fraction survives a 3x3 erosion (a band <= "
        "~3 px thick) and whose normal lies between two others' joins them (0 = off; not in "
        "the paper)", lo=0.0, live=True)
    normal_inlier_angle_deg: float = setting(
        15.0, "[deg] 8. mean normal re-estimated from the normals within this angle of it "
        "(0 = plain mean); the std is always over all the surface's normals", lo=0.0,
        live=True)
    # pixels lost at the border: ~1 to low confidence and 1 to erosion at silhouettes, the
    # table cut at the bottom of sides; 3 makes the sim's box faces come out unbiased
    extent_padding_px: float = setting(
        3.0, "[px] 8. surface extent w, h = sqrt(12 var) of the surface's points along their "
        "in-plane principal axes, plus this many pixel footprints", lo=0.0, live=True)
    centre_method: str = setting("top", "9. object centre: 'top' = above the points near the "
                                 "top, middle between top and support; 'centroid' = mean of "
                                 "the visible points")
    top_band: float = setting(0.02, "[m] 9. points this close to the highest one make the top",
                              lo=0.0, live=True)
    top_band_min_points: int = setting(20, "9. fewer top points than this: the top is the "
                                       "this-many-th highest point (the highest was a noise "
                                       "spike)", lo=1, live=True)
    far_edge_padding_px: float = setting(3.5, "[px] 9. pixels lost at the far silhouette "
                                         "(confidence, erosion)", lo=0.0, live=True)
    support_margin: float = setting(0.04, "[m] 9. resting if the lowest point is within "
                                    "max(support_margin, support_fraction x top height) of "
                                    "the table", lo=0.0, live=True)
    support_fraction: float = setting(0.55, "9. see support_margin", lo=0.0, live=True)
    # not in the paper: on a cluttered table a nearer object hides the lower part of one
    # behind it, which the support test would otherwise take for a lifted object
    occluder_step: float = setting(0.03, "[m] 9. another object's pixels this much nearer "
                                   "than an object's, within occluder_reach_px of it, hide "
                                   "it: if they border its lowest visible part it rests on "
                                   "the table (0 = off)", lo=0.0, live=True)
    occluder_reach_px: int = setting(3, "[px] 9. see occluder_step", lo=1, hi=5)

    def __post_init__(self):
        for name in ("roi_world_min", "roi_world_max", "roi_camera_min", "roi_camera_max"):
            object.__setattr__(self, name, _vec3(name, getattr(self, name)))
        for lo, hi in (("roi_world_min", "roi_world_max"), ("roi_camera_min", "roi_camera_max")):
            if not all(a < b for a, b in zip(getattr(self, lo), getattr(self, hi))):
                raise ValueError(f"{lo} must be below {hi} on every axis")
        if not 0.0 <= self.confidence_threshold <= 1.0:
            raise ValueError("confidence_threshold must be in [0, 1]")
        if min(self.table_tolerance, self.support_margin, self.support_fraction,
               self.depth_jump_threshold, self.split_core_height, self.occluder_step) < 0:
            raise ValueError("table_tolerance, support_margin, support_fraction and "
                             "depth_jump_threshold, split_core_height and occluder_step "
                             "must be >= 0")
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
