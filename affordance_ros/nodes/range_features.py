"""range_features: depth + confidence + camera_info (matched by stamp) -> /perception/objects
and a colour debug image. Thin adapter around core.perception.RangeFeatureExtractor.

With `use_camera_pose` the latched /camera/pose (camera optical frame in the world) puts the
region of interest on the table in world coordinates; until it arrives (or without it) the
extractor uses its camera-frame box and fits the table plane.
"""

from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from affordance_interfaces.msg import ObjectArray, ObjectFeatures, SurfaceFeatures
from affordance_ros.core.perception import (
    PerceptionInputError,
    RangeFeatureExtractor,
    RangeFeaturesConfig,
    debug_image,
)
from affordance_ros.core.sync import StampSynchronizer
from affordance_ros.nodes.common import declare_config, latched_qos, run_node, stream_qos
from affordance_ros.nodes.conversions import (
    ConversionError,
    camera_info_intrinsics,
    color_to_image,
    image_to_array,
)


class RangeFeatures(Node):
    def __init__(self):
        super().__init__("range_features")
        config = declare_config(self, RangeFeaturesConfig)
        p = self.declare_parameter
        self.use_camera_pose = p("use_camera_pose", True).value
        self.publish_debug = p("publish_debug_image", True).value
        self.warn_period = float(p("warning_throttle_sec", 5.0).value)
        queue = p("sync_queue_size", 10).value
        self.extractor = RangeFeatureExtractor(config)
        self.sync = StampSynchronizer(("depth", "confidence", "info"), queue,
                                      on_drop=self.on_incomplete_frame)
        self.camera_pose = None
        self.frames = 0

        qos = stream_qos(10)
        self.objects_pub = self.create_publisher(ObjectArray, "/perception/objects", qos)
        self.debug_pub = self.create_publisher(Image, "/perception/debug_image", qos)
        for key, topic, msg_type in (("depth", "/camera/depth/image", Image),
                                     ("confidence", "/camera/confidence", Image),
                                     ("info", "/camera/camera_info", CameraInfo)):
            self.create_subscription(msg_type, topic, self._make_callback(key), qos)
        if self.use_camera_pose:
            self.create_subscription(PoseStamped, "/camera/pose", self.on_camera_pose,
                                     latched_qos())
        self.get_logger().info(
            f"range features: confidence >= {config.confidence_threshold}, "
            f"min object {config.min_object_pixels} px, camera pose "
            f"{'from /camera/pose' if self.use_camera_pose else 'not used'}")

    def _make_callback(self, key):
        def callback(msg):
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            frame = self.sync.add(key, stamp, msg)
            if frame is not None:
                self.on_frame(frame["depth"], frame["confidence"], frame["info"])
        return callback

    def on_incomplete_frame(self, stamp, missing) -> None:
        names = {"depth": "/camera/depth/image", "confidence": "/camera/confidence",
                 "info": "/camera/camera_info"}
        self._warn(f"dropped camera frame at t={stamp[0] + stamp[1] * 1e-9:.3f} s: no "
                   f"{', '.join(names[k] for k in missing)} with the same stamp")

    def on_camera_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        self.camera_pose = (np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w]))
        self.get_logger().info(f"camera pose from /camera/pose (frame {msg.header.frame_id})")

    def close(self) -> None:
        self.get_logger().info(f"published objects for {self.frames} camera frames; dropped "
                               f"{self.sync.dropped} incomplete frames")

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=self.warn_period)

    def on_frame(self, depth_msg: Image, conf_msg: Image, info: CameraInfo) -> None:
        try:
            depth = image_to_array(depth_msg)
            confidence = image_to_array(conf_msg)
            intrinsics = camera_info_intrinsics(info)
            if depth.shape != confidence.shape:
                raise ConversionError(f"depth {depth.shape[1]}x{depth.shape[0]} and confidence "
                                      f"{confidence.shape[1]}x{confidence.shape[0]} differ")
            if (intrinsics[4], intrinsics[5]) != (depth.shape[1], depth.shape[0]):
                raise ConversionError(f"camera_info is {intrinsics[4]}x{intrinsics[5]}, the "
                                      f"image {depth.shape[1]}x{depth.shape[0]}")
        except ConversionError as exc:
            self._warn(f"dropped camera frame: {exc}")
            return
        if self.use_camera_pose and self.camera_pose is None:
            self._warn("no /camera/pose yet: using the camera-frame region of interest")
        try:
            result = self.extractor.process(depth, confidence, intrinsics[:4],
                                            self.camera_pose if self.use_camera_pose else None)
        except PerceptionInputError as exc:
            self._warn(f"dropped camera frame: {exc}")
            return
        self.frames += 1
        out = ObjectArray(header=depth_msg.header)
        out.objects = [object_msg(o) for o in result.objects]
        self.objects_pub.publish(out)
        if self.publish_debug and self.debug_pub.get_subscription_count() > 0:
            self.debug_pub.publish(color_to_image(debug_image(result), depth_msg.header.stamp,
                                                  depth_msg.header.frame_id, "bgr8"))


def object_msg(obj) -> ObjectFeatures:
    msg = ObjectFeatures(id=int(obj.id), visibility=float(obj.visibility),
                         pixel_count=int(obj.pixel_count),
                         features=[float(v) for v in obj.features])
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in obj.position)
    for s in obj.surfaces:
        sm = SurfaceFeatures(pixel_count=int(s.a), width=float(s.w), height=float(s.h))
        sm.normal_mean.x, sm.normal_mean.y, sm.normal_mean.z = (float(v) for v in s.normal_mean)
        sm.normal_std.x, sm.normal_std.y, sm.normal_std.z = (float(v) for v in s.normal_std)
        msg.surfaces.append(sm)
    return msg


def main(args=None) -> int:
    return run_node(RangeFeatures, args)


if __name__ == "__main__":
    sys.exit(main())
