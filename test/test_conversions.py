"""Message conversions: round trips and the specific errors nodes log for malformed input."""

import numpy as np
import pytest

from affordance_ros.nodes.common import sec_to_stamp
from affordance_ros.nodes.conversions import (
    ConversionError,
    array_to_image,
    camera_info_intrinsics,
    image_to_array,
)


def test_float_image_round_trip_keeps_nan():
    values = np.arange(12, dtype=np.float32).reshape(3, 4) / 7
    values[1, 2] = np.nan
    msg = array_to_image(values, sec_to_stamp(1.5), "cam")
    back = image_to_array(msg)
    assert back.shape == (3, 4) and np.isnan(back[1, 2])
    np.testing.assert_array_equal(np.nan_to_num(back), np.nan_to_num(values))


def test_padded_rows_and_big_endian():
    from sensor_msgs.msg import Image

    values = np.array([[1.0, 2.0], [3.0, 4.0]], dtype=">f4")
    padded = np.zeros((2, 12), np.uint8)
    padded[:, :8] = values.view(np.uint8).reshape(2, 8)
    msg = Image(height=2, width=2, encoding="32FC1", is_bigendian=1, step=12,
                data=padded.tobytes())
    np.testing.assert_array_equal(image_to_array(msg), values.astype(np.float32))


@pytest.mark.parametrize("field, value, message", [
    ("encoding", "rgb8", "unsupported encoding 'rgb8'"),
    ("step", 4, "step 4 too small"),
    ("height", 5, "expected height x step"),
    ("width", 0, "empty image"),
])
def test_malformed_images_raise_specific_errors(field, value, message):
    msg = array_to_image(np.zeros((3, 4), np.float32), sec_to_stamp(0.0), "cam")
    setattr(msg, field, value)
    with pytest.raises(ConversionError, match=message):
        image_to_array(msg)


def test_camera_info_checks():
    from sensor_msgs.msg import CameraInfo

    info = CameraInfo(width=176, height=144)
    with pytest.raises(ConversionError, match="no intrinsics"):
        camera_info_intrinsics(info)
    info.k = [238.7, 0.0, 88.0, 0.0, 238.7, 71.0, 0.0, 0.0, 1.0]
    assert camera_info_intrinsics(info) == (238.7, 238.7, 88.0, 71.0, 176, 144)


def test_camera_info_round_trip():
    from affordance_ros.core.sim.camera import CameraIntrinsics
    from affordance_ros.nodes.conversions import intrinsics_to_camera_info

    intr = CameraIntrinsics(176, 144, 238.7, 238.7, 88.0, 71.0)
    msg = intrinsics_to_camera_info(intr, sec_to_stamp(2.0), "cam")
    assert camera_info_intrinsics(msg) == (238.7, 238.7, 88.0, 71.0, 176, 144)
    assert msg.header.frame_id == "cam" and list(msg.p)[:3] == [238.7, 0.0, 88.0]
