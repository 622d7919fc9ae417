"""ROS-free range-image perception (paper Sec. II-B-2, Algorithm 1): objects, surfaces and the
31-entry object feature vector from a depth + confidence image. numpy + OpenCV only.

    extractor = RangeFeatureExtractor(RangeFeaturesConfig.from_yaml("config/range_features.yaml"))
    result = extractor.process(depth, confidence, intrinsics, camera_pose)  # PerceptionResult
    result.objects[0].features      # (31,) see features.py for the layout; feature_names()
    result.primary_features()       # largest object's vector, zeros on an empty table
    debug_image(result)             # uint8 BGR (H, W, 3)

The robot self-filter (`self_filter.py`: URDF collision shapes -> mask of the pixels that see
the robot) gives `process(..., self_mask=...)`; `robot_self_filter` poses it from joint
positions.

Stages (pure functions on arrays) live in `affordance_ros.core.perception.stages`.
"""

from affordance_ros.core.perception.config import RangeFeaturesConfig
from affordance_ros.core.perception.debug import debug_image
from affordance_ros.core.perception.extractor import RangeFeatureExtractor
from affordance_ros.core.perception.features import (
    FEATURE_LENGTH,
    MAX_SURFACES,
    ObjectFeatures,
    PerceptionInputError,
    PerceptionResult,
    Surface,
    count_surfaces,
    empty_features,
    feature_names,
    feature_vector,
    order_surfaces,
    surface_permutations,
)
from affordance_ros.core.perception.self_filter import (
    SelfFilter,
    SelfFilterConfig,
    SelfMask,
    URDFGeometryError,
    parse_collision_shapes,
)

__all__ = [
    "FEATURE_LENGTH",
    "MAX_SURFACES",
    "ObjectFeatures",
    "PerceptionInputError",
    "PerceptionResult",
    "RangeFeatureExtractor",
    "RangeFeaturesConfig",
    "SelfFilter",
    "SelfFilterConfig",
    "SelfMask",
    "Surface",
    "count_surfaces",
    "debug_image",
    "empty_features",
    "feature_names",
    "feature_vector",
    "order_surfaces",
    "URDFGeometryError",
    "parse_collision_shapes",
    "surface_permutations",
]
