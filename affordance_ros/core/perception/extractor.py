"""RangeFeatureExtractor: the whole per-frame pipeline (paper Sec. II-B-2, Algorithm 1).

    depth + confidence (+ intrinsics, optional camera pose)
      1 confidence mask -> 2 ROI box + table-plane removal -> 3 connected components
      -> per object (on its bounding-box crop): 4 erosion -> 5 median + Gaussian filter
      -> 6 points + normals -> 7 k-means of normals, cluster merging, neighbour pruning
      -> 8 surface statistics (every object's surfaces in one pass)
      -> 9 per object: centre and feature vector

The per-frame path uses numpy and OpenCV only (cv2.kmeans with a fixed seed; no
scikit-learn). Camera pose given: ROI and table height in the world frame; otherwise a
camera-frame ROI box and a RANSAC-fitted table plane.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from affordance_ros.core.perception import stages as st
from affordance_ros.core.perception.config import RangeFeaturesConfig
from affordance_ros.core.perception.features import (
    ObjectFeatures,
    PerceptionInputError,
    PerceptionResult,
    feature_vector,
    order_surfaces,
)

# surface labels of one object stay below this (n_clusters <= 8, labels 1..n_clusters)
MAX_LABELS_PER_OBJECT = 16

class RangeFeatureExtractor:
    """Stateless apart from caches of ray grids and pose maps (safe to reuse across frames;
    not thread-safe). Constructing one sets OpenCV's thread count process-wide unless
    config.opencv_threads == 0; each k-means call re-seeds OpenCV's RNG (cv2.setRNGSeed)."""

    def __init__(self, config: RangeFeaturesConfig | None = None):
        self.config = config or RangeFeaturesConfig()
        if self.config.opencv_threads > 0:  # process-wide (see RangeFeaturesConfig)
            cv2.setNumThreads(self.config.opencv_threads)
        self._ray_key = None
        self._rays: tuple[np.ndarray, np.ndarray] | None = None
        self._pose_key = None
        self._maps = None

    # ------------------------------------------------------------------ caches
    def _ray_grid(self, shape, pinhole: st.Pinhole):
        key = (shape, pinhole)
        if key != self._ray_key:
            self._rays = st.ray_grid(shape, pinhole)
            self._ray_key = key
            self._pose_key = None
        return self._rays

    def _transform_maps(self, rotation: np.ndarray):
        key = rotation.tobytes()
        if key != self._pose_key:
            xn, yn = self._rays
            self._maps = st.transform_maps(xn, yn, rotation)
            self._pose_key = key
        return self._maps

    # ------------------------------------------------------------------ pipeline
    @staticmethod
    def validate(depth, confidence) -> None:
        """The input checks of `process` alone (raises PerceptionInputError), for callers
        that do more work per frame before processing it (e.g. the self-filter)."""
        st.validate_frame(depth, confidence)

    def process(self, depth, confidence, intrinsics, camera_pose=None,
                self_mask=None) -> PerceptionResult:
        """One frame -> PerceptionResult (objects largest first).

        depth: (H, W) z-depth [m], NaN = invalid; confidence: (H, W) in [0, 1]; intrinsics:
        fx, fy, cx, cy [px] (object attributes, a 4-sequence or 3x3 K); camera_pose: optional
        pose of the optical frame in the world/table frame, (position, quaternion xyzw) or
        4x4 world <- optical; self_mask: optional (H, W) bool, pixels that see the robot
        (perception.self_filter), treated as no return. Raises PerceptionInputError on
        unusable input."""
        cfg = self.config
        depth, conf = st.validate_frame(depth, confidence)
        raw_depth = depth
        if self_mask is not None:
            self_mask = np.asarray(self_mask, bool)
            if self_mask.shape != depth.shape:
                raise PerceptionInputError(f"self mask shape {self_mask.shape} does not match "
                                           f"depth shape {depth.shape}")
            depth = cv2.copyTo(np.full(depth.shape, np.nan, np.float32),
                               st.mask_u8(self_mask), depth.copy())
        pinhole = st.as_pinhole(intrinsics)
        size = (getattr(intrinsics, "height", None), getattr(intrinsics, "width", None))
        if None not in size and tuple(int(v) for v in size) != depth.shape:
            raise PerceptionInputError(
                f"image is {depth.shape[1]}x{depth.shape[0]} but the intrinsics are for "
                f"{size[1]}x{size[0]}")
        xn, yn = self._ray_grid(depth.shape, pinhole)
        valid = st.confidence_mask(depth, conf, cfg.confidence_threshold)
        if not valid.any():
            raise PerceptionInputError(
                f"no pixel has finite depth and confidence >= {cfg.confidence_threshold}"
                + (" outside the robot's own pixels" if self_mask is not None else ""))

        # ROI and table classification on a median-filtered copy (the table's noise drops
        # ~4x, so a tight tolerance removes it without eating the objects' lower parts).
        zc = st.classification_depth(depth, valid, cfg.table_median_size,
                                     cfg.table_median_max_change)
        if camera_pose is not None:
            rot, trans = st.as_pose(camera_pose)
            in_box, z_world = st.roi_mask_transformed(zc, self._transform_maps(rot), trans,
                                                      cfg.roi_world_min, cfg.roi_world_max)
            in_roi = valid & in_box
            table_h = cfg.table_height
            above = st.above_table_mask(z_world, table_h, cfg.table_tolerance)
            # height above the table = coef * depth + offset (for the unfiltered depth)
            h_coef, h_off = self._transform_maps(rot)[2], np.float32(trans[2] - table_h)
        else:
            pts_c = st.back_project(zc, xn, yn)
            in_roi = valid & st.roi_mask(pts_c, cfg.roi_camera_min, cfg.roi_camera_max)
            if in_roi.sum() < 3:
                return self._empty(raw_depth, valid, in_roi, self_mask)
            n, d, _ = st.fit_plane_ransac(pts_c[in_roi], cfg.table_tolerance,
                                          cfg.plane_fit_iterations, cfg.plane_fit_samples,
                                          cfg.seed)
            rot, trans = st.plane_frame(n, d)
            table_h = 0.0
            with np.errstate(invalid="ignore"):
                height = pts_c @ n.astype(np.float32) + np.float32(d)
                above = st.above_table_mask(height, 0.0, cfg.table_tolerance)
                in_roi &= height <= cfg.roi_camera_max_height
            h_coef, h_off = (xn * np.float32(n[0]) + yn * np.float32(n[1])
                             + np.float32(n[2])), np.float32(d)
        obj_mask = in_roi & above
        if cfg.depth_jump_threshold > 0:
            obj_mask &= ~st.depth_jump_mask(zc, cfg.depth_jump_threshold)
        table_mask = in_roi & ~above

        labels, stats = st.label_components(obj_mask, cfg.min_object_pixels, cfg.connectivity)
        if cfg.split_core_height > 0 and len(stats):
            with np.errstate(invalid="ignore"):
                core = h_coef * depth + h_off > cfg.split_core_height
            labels, stats = st.split_bridged_components(labels, stats, core,
                                                        cfg.min_object_pixels, cfg.connectivity)
        # stages 4-7 per object, stage 8 for all of them in one pass, then 9 per object
        parts = [self._object_surfaces(i + 1, labels, row, depth, xn, yn)
                 for i, row in enumerate(stats)]
        stats_of = self._surface_statistics(parts, pinhole)
        found = []
        for i, part in enumerate(parts):
            obj = self._finish_object(i + 1, labels, part, stats_of.get(i + 1, []), depth,
                                      pinhole, rot, trans, table_h, camera_pose is not None)
            if obj is not None:
                found.append(obj)
        # largest first by the reported pixel count (after erosion; stable on ties)
        found.sort(key=lambda item: -item[0].pixel_count)
        out_labels = np.zeros(depth.shape, np.int32)
        surf_labels = np.zeros(depth.shape, np.int32)
        objects: list[ObjectFeatures] = []
        for k, (obj, ys, xs, m0, s_img) in enumerate(found, start=1):
            # components are disjoint: adding paints each object's pixels only
            out_labels[ys, xs] += m0 * np.int32(k)
            surf_labels[ys, xs] += s_img
            objects.append(dataclasses.replace(obj, id=k))
        return PerceptionResult(objects, out_labels, surf_labels, raw_depth, in_roi, table_mask,
                                self_mask)

    def _empty(self, depth, valid, in_roi, self_mask) -> PerceptionResult:
        z = np.zeros(depth.shape, np.int32)
        return PerceptionResult([], z, z.copy(), depth, in_roi, np.zeros(depth.shape, bool),
                                self_mask)

    def _object_surfaces(self, label, labels, row, depth, xn, yn):
        """Stages 4-7 on one component's bounding-box crop -> dict: crop rows and columns,
        component mask m0, eroded pixel count, points and normals of the crop, surface label
        crop (0 = none)."""
        cfg = self.config
        x0, y0, bw, bh = (int(v) for v in row[:4])
        # the occluder ring lies within occluder_reach_px of the component (a different crop
        # size changes OpenCV's float rounding of the filters, hence no larger pad than needed)
        pad = max(cfg.median_kernel_size // 2 + cfg.gaussian_kernel_size // 2 + cfg.normal_step,
                  cfg.occluder_reach_px)
        hh, ww = depth.shape
        ys = slice(max(0, y0 - pad), min(hh, y0 + bh + pad))
        xs = slice(max(0, x0 - pad), min(ww, x0 + bw + pad))
        m0 = labels[ys, xs] == label
        me = st.erode_mask(m0, cfg.erosion_kernel_size, cfg.erosion_iterations).astype(bool)
        n_px = int(np.count_nonzero(me))
        z = st.smooth_depth(depth[ys, xs], m0, cfg.median_kernel_size,
                            cfg.gaussian_kernel_size, cfg.gaussian_sigma)
        pts = st.back_project(z, xn[ys, xs], yn[ys, xs])
        nrm = st.point_normals(pts, cfg.normal_step)
        me &= np.isfinite(nrm[..., 0])
        # flat indices + take: boolean row selection of (..., 3) arrays costs ~4x more here
        on_object = np.flatnonzero(me)
        nv = st.rows(nrm, on_object)
        # fewer clusters for small objects, so that k-means does not cut them into pieces
        # that the neighbour rule and the size threshold then remove
        k = max(1, min(cfg.n_clusters, len(nv) // cfg.kmeans_min_cluster_pixels))
        lab = st.cluster_normals(nv, k, cfg.kmeans_attempts, cfg.kmeans_max_iterations,
                                 cfg.kmeans_epsilon, cfg.seed, cfg.kmeans_max_samples)
        lab = st.merge_clusters(nv, lab, cfg.merge_angle_deg)
        simg = np.zeros(me.shape, np.int32)
        simg.ravel()[on_object] = lab + 1
        simg = st.prune_surface_pixels(simg, cfg.min_same_surface_neighbours)
        simg = st.absorb_thin_surfaces(simg, nrm, cfg.min_surface_core_fraction)
        return {"bbox": (x0, y0, bw, bh), "ys": ys, "xs": xs, "m0": m0, "n_px": n_px,
                "pts": pts, "nrm": nrm, "simg": simg}

    def _surface_statistics(self, parts, pinhole) -> dict[int, list]:
        """Stage 8 for the surfaces of every object in one labelled pass (per-surface array
        calls cost more than the arithmetic on frames with several objects) -> {object
        label: [(Surface, surface label)]} with the surfaces of >= min_surface_pixels."""
        cfg = self.config
        stride = MAX_LABELS_PER_OBJECT
        pts, nrm, lab = [], [], []
        for i, part in enumerate(parts):
            simg = part["simg"]
            sel = np.flatnonzero(simg)
            pts.append(st.rows(part["pts"], sel))
            nrm.append(st.rows(part["nrm"], sel))
            lab.append(simg.ravel().take(sel) + i * stride)
        if not parts or not sum(len(v) for v in lab):
            return {}
        out: dict[int, list] = {}
        for key, sf in st.labelled_surface_statistics(
                np.concatenate(pts), np.concatenate(nrm), np.concatenate(lab),
                cfg.min_surface_pixels, pinhole, cfg.extent_padding_px,
                cfg.normal_inlier_angle_deg):
            out.setdefault(key // stride + 1, []).append((sf, key % stride))
        return out

    def _finish_object(self, label, labels, part, surfaces, depth, pinhole, rot, trans,
                       table_h, world_frame):
        """Stage 9 for one object -> (ObjectFeatures with id 0, crop rows, crop columns,
        component mask, surface label crop), or None when no surface is left after erosion
        and pruning (slivers along depth edges, noise)."""
        cfg = self.config
        if not surfaces:  # nothing left after erosion and pruning: a sliver or noise
            return None
        ys, xs, m0, simg, pts = part["ys"], part["xs"], part["m0"], part["simg"], part["pts"]
        ordered = order_surfaces([sf for sf, _ in surfaces])
        rank = {id(sf): r + 1 for r, sf in enumerate(ordered)}
        remap = np.zeros(int(simg.max()) + 1, np.int32)
        for sf, s in surfaces:
            remap[s] = rank.get(id(sf), 0)

        in_object = np.flatnonzero(m0)
        occluded = None
        if cfg.occluder_step > 0:
            lab = labels[ys, xs]
            occluded = st.occluded_border(m0, depth[ys, xs], (lab > 0) & (lab != label),
                                          cfg.occluder_reach_px, cfg.occluder_step
                                          ).ravel().take(in_object)
        centre, centre_t, limited = st.object_centre(
            st.rows(pts, in_object), rot, trans, table_h, cfg.centre_method, cfg.top_band,
            cfg.far_edge_padding_px, pinhole.fy, cfg.support_margin, cfg.support_fraction,
            occluded, cfg.top_band_min_points)
        world = centre_t if world_frame else None

        obj = ObjectFeatures(
            id=0, visibility=1.0, position=centre, pixel_count=part["n_px"], surfaces=ordered,
            features=feature_vector(centre, ordered), position_world=world,
            bbox=part["bbox"], occlusion_limited=limited)
        return obj, ys, xs, m0, remap[simg]
