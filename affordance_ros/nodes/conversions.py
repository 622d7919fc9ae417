"""ROS message <-> numpy conversions with specific errors for malformed input (no cv_bridge on
PyPI). Nodes catch ConversionError, log it (throttled) and keep running."""

from __future__ import annotations

import array

import numpy as np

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
