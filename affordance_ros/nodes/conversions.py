"""ROS message <-> numpy conversions with specific errors for malformed input (no cv_bridge on
PyPI). Nodes catch ConversionError, log it (throttled) and keep running."""

from __future__ import annotations

import array

import numpy as np

from affordance_ros.core.phase1.discovery import Primitive

_FLOAT_ENCODINGS = {"32FC1": np.float32, "64FC1": np.float64}


class ConversionError(ValueError):
    pass


def image_to_array(msg, encodings=("32FC1",)) -> np.ndarray:
    """sensor_msgs/Image of a single-channel float encoding -> (height, width) float32 array."""
    if msg.encoding not in encodings or msg.encoding not in _FLOAT_ENCODINGS:
        raise ConversionError(f"unsupported encoding '{msg.encoding}' (expected one of "
                              f"{list(encodings)})")
    dtype = np.dtype(_FLOAT_ENCODINGS[msg.encoding]).newbyteorder(">" if msg.is_bigendian else "<")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ConversionError(f"empty image {w}x{h}")
    if step < w * dtype.itemsize:
        raise ConversionError(f"step {step} too small for width {w} of {msg.encoding}")
    if len(msg.data) != h * step:
        raise ConversionError(f"data has {len(msg.data)} bytes, expected height x step = "
                              f"{h} x {step} = {h * step}")
    data = msg.data if isinstance(msg.data, (bytes, array.array)) else bytes(msg.data)
    buf = np.frombuffer(data, dtype=np.uint8).reshape(h, step)
    return buf[:, : w * dtype.itemsize].copy().view(dtype).reshape(h, w).astype(np.float32)


def array_to_image(values: np.ndarray, stamp, frame_id: str, encoding: str = "32FC1"):
    """(h, w) float array -> little-endian 32FC1 sensor_msgs/Image."""
    from sensor_msgs.msg import Image

    if encoding != "32FC1":
        raise ConversionError(f"only 32FC1 is written, got {encoding}")
    values = np.ascontiguousarray(values, dtype="<f4")
    h, w = values.shape
    msg = Image(height=h, width=w, encoding="32FC1", is_bigendian=0, step=w * 4)
    msg.data = array.array("B", values.tobytes())
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def color_to_image(pixels: np.ndarray, stamp, frame_id: str, encoding: str = "bgr8"):
    """(h, w, 3) uint8 -> sensor_msgs/Image bgr8 / rgb8 (shown as-is by RViz and Foxglove)."""
    from sensor_msgs.msg import Image

    if encoding not in ("bgr8", "rgb8"):
        raise ConversionError(f"unsupported colour encoding {encoding}")
    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ConversionError(f"expected an (h, w, 3) image, got shape {pixels.shape}")
    h, w, _ = pixels.shape
    msg = Image(height=h, width=w, encoding=encoding, is_bigendian=0, step=w * 3)
    msg.data = array.array("B", pixels.tobytes())
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def intrinsics_to_camera_info(intr, stamp, frame_id: str):
    """Pinhole intrinsics (fx, fy, cx, cy, width, height attributes) -> sensor_msgs/CameraInfo
    without distortion (the inverse of camera_info_intrinsics)."""
    from sensor_msgs.msg import CameraInfo

    msg = CameraInfo(width=int(intr.width), height=int(intr.height),
                     distortion_model="plumb_bob", d=[0.0] * 5)
    msg.k = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def set_pose(pose, position, orientation) -> None:
    """Fill a geometry_msgs/Pose from a position (3,) and a quaternion xyzw (4,)."""
    pose.position.x, pose.position.y, pose.position.z = map(float, position)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = map(float, orientation)


def camera_info_intrinsics(msg) -> tuple[float, float, float, float, int, int]:
    """sensor_msgs/CameraInfo -> (fx, fy, cx, cy, width, height), checked."""
    k = list(msg.k)
    if len(k) != 9 or not all(np.isfinite(k)):
        raise ConversionError("camera_info K is not 9 finite numbers")
    fx, fy, cx, cy = k[0], k[4], k[2], k[5]
    if fx <= 0 or fy <= 0:
        raise ConversionError(f"camera_info has no intrinsics (fx={fx}, fy={fy})")
    if msg.width <= 0 or msg.height <= 0:
        raise ConversionError(f"camera_info has no image size ({msg.width}x{msg.height})")
    return float(fx), float(fy), float(cx), float(cy), int(msg.width), int(msg.height)


# --- behaviour primitives (core.phase1.discovery.Primitive <-> BehaviorPrimitive) -----------

_TOUCH_CODES = {"off": 0, "on": 1, "onf": 2}
_DIRECTION_CODES = {"towards_object": 1, "towards_self": 2}


def primitive_to_msg(p):
    from affordance_interfaces.msg import BehaviorPrimitive, VelocityRange

    return BehaviorPrimitive(
        name=p.name, label=p.label, parent_behavior=p.parent_behavior,
        hand_state=BehaviorPrimitive.HAND_CLENCHED if p.hand_state == "clenched"
        else BehaviorPrimitive.HAND_OPEN,
        initial_touch=_TOUCH_CODES[p.initial_touch], final_touch=_TOUCH_CODES[p.final_touch],
        reflex=bool(p.reflex), direction=_DIRECTION_CODES[p.direction],
        initial_velocity=VelocityRange(low=float(p.initial_velocity[0]),
                                       high=float(p.initial_velocity[1])),
        final_velocity=VelocityRange(low=float(p.final_velocity[0]),
                                     high=float(p.final_velocity[1])),
        parent_speed=VelocityRange(low=float(p.parent_speed[0]), high=float(p.parent_speed[1])),
        parent_speed_median=float(p.parent_speed_median),
        segment_count=int(p.segment_count), execution_count=int(p.execution_count))


def primitives_from_array(msg, on_error) -> list:
    """core Primitives of a BehaviorPrimitiveArray; malformed entries go to on_error(str)."""
    out = []
    for m in msg.primitives:
        try:
            out.append(primitive_from_msg(m))
        except ValueError as exc:
            on_error(f"/behaviors/primitives: {exc}")
    return out


def primitive_from_msg(m):
    """A core Primitive from a BehaviorPrimitive; ValueError on unknown codes."""

    touch = {v: k for k, v in _TOUCH_CODES.items()}
    direction = {v: k for k, v in _DIRECTION_CODES.items()}
    if m.initial_touch not in touch or m.final_touch not in touch:
        raise ValueError(f"primitive {m.name!r}: unknown touch state code")
    if m.direction not in direction:
        raise ValueError(f"primitive {m.name!r}: unknown direction code {m.direction}")
    return Primitive(
        m.name, "clenched" if m.hand_state == m.HAND_CLENCHED else "open",
        touch[m.initial_touch], touch[m.final_touch], bool(m.reflex), direction[m.direction],
        (m.initial_velocity.low, m.initial_velocity.high),
        (m.final_velocity.low, m.final_velocity.high), int(m.segment_count),
        int(m.execution_count), m.label, (m.parent_speed.low, m.parent_speed.high),
        float(m.parent_speed_median), m.parent_behavior or "swing_hand")
