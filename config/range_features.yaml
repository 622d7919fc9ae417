# Range-image perception (paper Sec. II-B-2, Algorithm 1). Mirrors
# affordance_ros.core.perception.RangeFeaturesConfig (test/core/test_perception_stages.py keeps
# the two equal). Units: m, px, deg where a name says _deg. "world" = the frame of the camera
# pose (sim world: z up, table top at z = 0.75); "camera" = the optical frame (REP 103).
range_features:
  ros__parameters:
    opencv_threads: 1               # cv2.setNumThreads, process-wide; 0 = leave OpenCV's setting
    # 1. confidence: drop pixels below it (the sim gives ~0.4 on box sides seen at 60 deg)
    confidence_threshold: 0.15
    # 2. region of interest with a camera pose: the 100 x 70 cm table top, up to 0.5 m above it
    roi_world_min: [0.40, -0.50, 0.73]
    roi_world_max: [1.10, 0.50, 1.25]
    table_height: 0.75              # world z of the table top
    table_tolerance: 0.012          # points up to this far above the table plane are table
    table_median_size: 5            # ROI/table test on a 5x5-median depth (1 = raw depth)
    table_median_max_change: 0.05   # median changed the depth more (edges): use the raw depth
    #    without a camera pose: a camera-frame box (here: the sim mount's view of the table)
    #    and a RANSAC plane fit for the table
    roi_camera_min: [-0.6, -0.6, 1.0]
    roi_camera_max: [0.6, 0.45, 1.92]
    roi_camera_max_height: 0.5      # above the fitted plane
    plane_fit_iterations: 64
    plane_fit_samples: 1500
    # 3. connected components; pixels this far behind a neighbour (occlusion) are cut first
    depth_jump_threshold: 0.08      # 0 = off
    # 3b. split a component whose pixels this far above the table (unfiltered depth) fall
    #     into separate pieces: objects joined by the table strip between them (0 = off)
    split_core_height: 0.03
    connectivity: 8
    min_object_pixels: 40
    # 4. erosion of each object's boundary
    erosion_kernel_size: 3
    erosion_iterations: 1
    # 5. depth filters inside each object (OpenCV's float32 median: ksize 3 or 5)
    median_kernel_size: 5
    gaussian_kernel_size: 5
    gaussian_sigma: 1.0
    # 6. normals from central differences of +-normal_step pixels
    normal_step: 1
    # 7. Algorithm 1: cv2.kmeans of normals (seeded), merging, neighbour pruning
    n_clusters: 3
    kmeans_attempts: 2
    kmeans_max_iterations: 20
    kmeans_epsilon: 0.0001
    kmeans_max_samples: 500
    kmeans_min_cluster_pixels: 20   # small objects: k = min(n_clusters, normals // 20) >= 1
    seed: 0
    merge_angle_deg: 20.0
    min_same_surface_neighbours: 3
    min_surface_pixels: 8
    min_surface_core_fraction: 0.4  # not in the paper: thin bands of blended normals join a face
    # 8. surface statistics: robust mean normal, extent padding [pixel footprints]
    normal_inlier_angle_deg: 15.0
    extent_padding_px: 3.0
    # 9. object centre: "top" (above the top points, between top and support) or "centroid"
    centre_method: top
    top_band: 0.02
    top_band_min_points: 20     # fewer points near the highest: that one was a noise spike
    far_edge_padding_px: 3.5
    support_margin: 0.04
    support_fraction: 0.55
    # another object's pixels this much nearer, within occluder_reach_px, hide the object: if
    # they border its lowest visible part it rests on the table (0 = off)
    occluder_step: 0.03
    occluder_reach_px: 3
    # node (not the core): inputs and outputs
    use_camera_pose: true          # ROI in the world frame from the latched /camera/pose
    publish_debug_image: true      # /perception/debug_image (bgr8), only while subscribed
    warning_throttle_sec: 5.0      # malformed or incomplete frames: one warning per period
    sync_queue_size: 10            # incomplete depth/confidence/camera_info stamps kept
    # robot self-filter (core.perception.robot_self_filter): pixels whose depth lies on one of the robot's
    # links (URDF collision shapes posed by /joint_states, projected with camera_info and
    # /camera/pose) are treated as no return before Algorithm 1
    self_filter: true
    robot_description: ''          # URDF XML or a file path; '' = this package's urdf/cell.urdf
    self_filter_padding: 0.02      # [m] link shapes inflated by this on every side
    self_filter_depth_margin: 0.02 # [m] returns this far in front of an inflated link count too
    joint_state_max_gap: 0.1       # [s] image stamp between two joint states this close: interpolated
    joint_state_tolerance: 0.02    # [s] else the nearest; farther from the image stamp: drop
    joint_state_history: 2.0       # [s] of /joint_states kept for the stamp matching
    drop_unfiltered_frames: false  # no /joint_states at all or no /camera/pose: publish unfiltered
