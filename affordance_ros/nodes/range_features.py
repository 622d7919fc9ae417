"""range_features: depth + confidence + camera_info (matched by stamp) -> /perception/objects
and a colour debug image. Thin adapter around core.perception.RangeFeatureExtractor.

With `use_camera_pose` the latched /camera/pose (camera optical frame in the world) puts the
region of interest on the table in world coordinates; until it arrives (or without it) the
extractor uses its camera-frame box and fits the table plane.

With `self_filter` the robot's own links are masked first (core.perception.robot_self_filter):
the URDF's collision shapes, posed by the /joint_states interpolated at the image stamp (or the
sample nearest to it, within `joint_state_tolerance`) through the motion controller's forward
kinematics, projected with
camera_info and /camera/pose; /joint_states is read when a frame comes (_JointStateReader), and
a frame newer than every joint state waits a little for the next one (WAIT_TICKS). No
joint state ever received: frames go out unfiltered (a camera-only graph, e.g. a replay), with
a throttled warning, or are dropped with `drop_unfiltered_frames`; joint states received
but none within the tolerance of the image stamp: the frame is dropped (throttled warning).
"""

from __future__ import annotations

import functools
import struct
import sys
from collections import deque
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, Image, JointState

from affordance_interfaces.msg import ObjectArray, ObjectFeatures, SurfaceFeatures
from affordance_ros.core.perception import (
    PerceptionInputError,
    RangeFeatureExtractor,
    RangeFeaturesConfig,
    debug_image,
)
from affordance_ros.core.perception.robot_self_filter import RobotSelfFilter
from affordance_ros.core.perception.self_filter import SelfFilterConfig, URDFGeometryError
from affordance_ros.core.perception.sync import JointStateHistory, StampSynchronizer
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    latched_qos,
    non_negative,
    run_node,
    shutdown_logger,
    stamp_to_sec,
    stream_qos,
)
from affordance_ros.nodes.conversions import (
    ConversionError,
    camera_info_intrinsics,
    color_to_image,
    image_to_array,
)

WAIT_PERIOD = 0.01
WAIT_TICKS = 20
"""A frame newer than every joint state read waits up to WAIT_TICKS x WAIT_PERIOD [s] (node
clock) for the joint state of its time: a driver's joint states may come a little after the
image (the stand-in renders for ~10 ms between two 100 Hz samples)."""


class RangeFeatures(Node):
    def __init__(self):
        super().__init__("range_features")
        config = declare_config(self, RangeFeaturesConfig)
        described = functools.partial(declare_setting, self)

        self.use_camera_pose = described(
            "use_camera_pose", True, "ROI in the world frame from the latched /camera/pose "
            "(false: the camera-frame ROI and a fitted table plane)")
        self.publish_debug = described(
            "publish_debug_image", True, "publish /perception/debug_image (bgr8), only while "
            "subscribed", read_only=False)
        self.warn_period = float(described(
            "warning_throttle_sec", 5.0, "[s] malformed or incomplete frames: one warning per "
            "period", read_only=False, lo=0.0))
        queue = described("sync_queue_size", 10, "incomplete depth/confidence/camera_info "
                          "stamps kept for matching", lo=1)
        self_filter = described(
            "self_filter", True, "mask the robot's own links (URDF collision shapes posed by "
            "/joint_states, projected with camera_info and /camera/pose) before Algorithm 1")
        description = described(
            "robot_description", "", "URDF XML text or a URDF file path for the self-filter; "
            "'' = this package's urdf/cell.urdf")
        filter_config = declare_config(self, SelfFilterConfig, prefix="self_filter_")
        self.js_tolerance = float(described(
            "joint_state_tolerance", 0.02, "[s] the /joint_states sample used for a frame "
            "must be this close to the image stamp, else the frame is dropped", lo=0.0))
        self.js_max_gap = float(described(
            "joint_state_max_gap", 0.1, "[s] an image stamp between two /joint_states at "
            "most this far apart gets their linear interpolation (else the nearest sample, "
            "within joint_state_tolerance)", lo=0.0))
        history = float(described("joint_state_history", 2.0,
                                  "[s] of /joint_states kept for matching image stamps",
                                  lo=0.0))
        self.drop_unfiltered = bool(described(
            "drop_unfiltered_frames", False, "true: drop the frames the self-filter cannot "
            "run on (no /joint_states at all, or no /camera/pose yet); false: publish them "
            "unfiltered (a camera-only graph)"))
        self.extractor = RangeFeatureExtractor(config)
        self.body = self._load_body(description, filter_config) if self_filter else None
        # Callbacks and parameter changes share one executor thread: a change lands between
        # two frames.
        self.live = LiveParameters(self)
        self.live.config(config, self._set_config)
        self.live.config(filter_config, self._set_filter_config, prefix="self_filter_")
        self.live.parameter("publish_debug_image", self.publish_debug, bool,
                            lambda v: setattr(self, "publish_debug", v))
        self.live.parameter("warning_throttle_sec", self.warn_period, non_negative,
                            lambda v: setattr(self, "warn_period", v))
        self.joint_states = JointStateHistory(history, decode=_decode_joint_state)
        self.js_reader = None
        self.waiting = deque()  # frames newer than every joint state read so far
        self.waited = 0  # timer ticks the oldest waiting frame has waited
        self.wait_timer = self.create_timer(WAIT_PERIOD, self.on_wait_tick)
        self.wait_timer.cancel()
        self.filtered = self.unfiltered = self.dropped_stale = 0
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
        if self.use_camera_pose or self.body is not None:
            self.create_subscription(PoseStamped, "/camera/pose", self.on_camera_pose,
                                     latched_qos())
        if self.body is not None:
            self.js_reader = _JointStateReader(self.context, f"_{self.get_name()}_joint_states",
                                               self.resolve_topic_name("/joint_states"))
        self.get_logger().info(
            f"range features: confidence >= {config.confidence_threshold}, "
            f"min object {config.min_object_pixels} px, camera pose "
            f"{'from /camera/pose' if self.use_camera_pose else 'not used'}, self-filter "
            + (f"on ({len(self.body.filter.shapes)} link shapes, padding "
               f"{filter_config.padding} m)" if self.body is not None else "off"))

    def _set_config(self, config: RangeFeaturesConfig) -> None:
        self.extractor = RangeFeatureExtractor(config)

    def _set_filter_config(self, config: SelfFilterConfig) -> None:
        if self.body is not None:
            self.body.reconfigure(config)

    def _load_body(self, description: str, config: SelfFilterConfig):
        """RobotSelfFilter from the URDF, or None (error logged) when it cannot be used."""
        source = description
        if not description:
            from ament_index_python.packages import get_package_share_directory

            source = Path(get_package_share_directory("affordance_ros")) / "urdf" / "cell.urdf"
        try:
            body = RobotSelfFilter(source, config, _package_mesh_resolver)
        except (URDFGeometryError, ValueError, OSError) as exc:
            self.get_logger().error(f"self-filter off: robot_description unusable: {exc}")
            return None
        for text in body.warnings:
            self.get_logger().warning(f"self-filter: {text}")
        return body

    def _make_callback(self, key):
        def callback(msg):
            stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            frame = self.sync.add(key, stamp, msg)
            if frame is not None:
                self.on_synced_frame(frame)
        return callback

    def on_synced_frame(self, frame) -> None:
        self.waiting.append((frame["depth"], frame["confidence"], frame["info"]))
        self.on_wait_tick()

    def on_wait_tick(self) -> None:
        """Frames in stamp order, each once a joint state at or after its stamp has been
        read, or WAIT_TICKS timer ticks later with the joint states there are (the filter
        off or no joint state at all: at once). The timer runs only while frames wait."""
        if self.js_reader is not None:
            for data in self.js_reader.take():
                try:
                    self.joint_states.add_raw(_cdr_stamp(data), data)
                except (struct.error, IndexError, ValueError) as exc:
                    self.get_logger().error(f"ignored /joint_states: unreadable stamp ({exc})",
                                            throttle_duration_sec=self.warn_period)
        while self.waiting:
            newest = self.joint_states.newest
            if self.body is not None and newest is not None and self.waited < WAIT_TICKS \
                    and newest < stamp_to_sec(self.waiting[0][0].header.stamp):
                self.waited += 1
                if self.wait_timer.is_canceled():
                    self.wait_timer.reset()
                return
            self.waited = 0
            self.on_frame(*self.waiting.popleft())
        self.wait_timer.cancel()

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
        shutdown_logger(self).info(
            f"published objects for {self.frames} camera frames; dropped "
            f"{self.sync.dropped} incomplete frames"
            + (f"; self-filter: {self.filtered} frames filtered, {self.unfiltered} without "
               f"joint states, {self.dropped_stale} dropped (no joint state near the stamp)"
               if self.body is not None else ""))
        if self.body is not None:
            self.body.close()
            self.js_reader.close()

    def _self_mask(self, depth, intrinsics, stamp: float):
        """(go on, mask or None) for one frame; warnings say why a frame is unfiltered."""
        if self.body is None:
            return True, None
        if self.camera_pose is None:
            self.unfiltered += 1
            if self.drop_unfiltered:
                self._warn_filter("dropped camera frame: no /camera/pose yet, the robot's "
                                  "links cannot be masked")
                return False, None
            self._warn_filter("self-filter: no /camera/pose yet, frame not filtered")
            return True, None
        between = self.joint_states.interpolate(stamp, self.js_max_gap)
        match = (0.0, between) if between is not None else self.joint_states.nearest(stamp)
        for text in self.joint_states.errors:
            self.get_logger().error(f"ignored /joint_states: {text}",
                                    throttle_duration_sec=self.warn_period)
        self.joint_states.errors.clear()
        if match is None and self.js_reader.received:
            self.dropped_stale += 1
            self._warn_filter(f"dropped camera frame at t={stamp:.3f} s: no usable "
                              f"/joint_states")
            return False, None
        if match is None:
            self.unfiltered += 1
            if self.drop_unfiltered:
                self._warn_filter("dropped camera frame: no /joint_states received yet, the "
                                  "robot's links cannot be masked")
                return False, None
            self._warn_filter("self-filter: no /joint_states received yet, frames go out "
                              "unfiltered")
            return True, None
        offset, positions = match
        if abs(offset) > self.js_tolerance:
            self.dropped_stale += 1
            self._warn_filter(f"dropped camera frame at t={stamp:.3f} s: the nearest "
                              f"/joint_states is {offset:+.3f} s away (joint_state_tolerance "
                              f"{self.js_tolerance} s)")
            return False, None
        cfg = self.extractor.config
        region = (cfg.roi_world_min, cfg.roi_world_max) if self.use_camera_pose else None
        try:
            m = self.body.mask(depth, intrinsics, self.camera_pose, positions, region)
        except (ValueError, PerceptionInputError) as exc:
            self._warn_filter(f"dropped camera frame: self-filter: {exc}")
            return False, None
        self.filtered += 1
        return True, m.mask

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text, throttle_duration_sec=self.warn_period)

    def _warn_filter(self, text: str) -> None:
        """The self-filter's warnings, throttled apart from the frame warnings (rclpy
        throttles per call site)."""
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
            if self.body is not None:  # its warnings only for frames perception accepts
                self.extractor.validate(depth, confidence)
            go_on, self_mask = self._self_mask(depth, intrinsics[:4],
                                               stamp_to_sec(depth_msg.header.stamp))
            if not go_on:
                return
            result = self.extractor.process(depth, confidence, intrinsics[:4],
                                            self.camera_pose if self.use_camera_pose else None,
                                            self_mask)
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


class _JointStateReader:
    """/joint_states read on demand: the subscription of a hidden node that is never spun, so
    the 240 Hz stream wakes no executor (as a callback it cost range_features ~15 % of a core
    at real time); every camera frame takes what has queued since the last one, as CDR bytes
    (only the samples a lookup needs are deserialized). Keep-last QUEUE_DEPTH: about 1 s of
    the sim's stream at 2x real time."""

    QUEUE_DEPTH = 500

    def __init__(self, context, name: str, topic: str):
        import rclpy

        # no global arguments: the main node's name remapping must not rename this one; the
        # topic comes resolved through the main node's remappings
        self.node = rclpy.create_node(name, context=context,
                                      use_global_arguments=False, enable_rosout=False,
                                      start_parameter_services=False)
        self.sub = self.node.create_subscription(JointState, topic, lambda _: None,
                                                 stream_qos(self.QUEUE_DEPTH), raw=True)
        self.received = 0

    def take(self) -> list[bytes]:
        out = []
        with self.sub.handle:
            while (got := self.sub.handle.take_message(JointState, True)) is not None:
                out.append(got[0])
        self.received += len(out)
        return out

    def close(self) -> None:
        self.node.destroy_node()


def _cdr_stamp(data: bytes) -> float:
    """header.stamp [s] of a serialized std_msgs/Header-first message (CDR: a 4-byte
    encapsulation header, byte 1 = 1 for little endian, then sec int32, nanosec uint32)."""
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec + nanosec * 1e-9


def _decode_joint_state(data: bytes):
    msg = deserialize_message(data, JointState)
    return msg.name, msg.position


def _package_mesh_resolver(uri: str) -> Path:
    """package://<pkg>/<path> -> the file in that package's share directory (ament index)."""
    from ament_index_python.packages import get_package_share_directory

    pkg, _, rest = uri[len("package://"):].partition("/")
    return Path(get_package_share_directory(pkg)) / rest


def main(args=None) -> int:
    return run_node(RangeFeatures, args)


if __name__ == "__main__":
    sys.exit(main())
