"""range_features over DDS: on the sim camera, and fed malformed frames."""

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]


def test_perceived_object_centre_matches_ground_truth(launch, probe, perception, share_dir):
    from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
    from affordance_ros.core.perception import FEATURE_LENGTH

    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 2.0, "camera_rate": 5.0, "status_period": 0.0})
    node = launch("range_features", params_files=[config / "range_features.yaml"])
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    truth = probe.node.create_client(GetObjectGroundTruth, "/sim_bridge/object_ground_truth")

    # empty table: frames arrive with no objects (visibility 0 is the learner's business)
    perception.next_frames(False, 30.0, "/perception/objects on an empty table")
    assert all(len(m.objects) == 0 for m in perception.objects)

    res = probe.call(spawn, SpawnObject.Request(shape="box", dimensions=[0.12, 0.1, 0.15]),
                     timeout=20.0)
    assert res.success, res.message
    probe.spin_for(1.0)  # settle
    (gt,) = probe.call(truth, GetObjectGroundTruth.Request(), attempts=3).objects
    msg = perception.next_frames(True, 30.0, "an object on /perception/objects")
    assert msg.header.frame_id == "camera_optical_frame" and len(msg.objects) == 1
    obj = msg.objects[0]
    assert obj.visibility == 1.0 and len(obj.features) == FEATURE_LENGTH
    assert 1 <= len(obj.surfaces) <= 3 and obj.surfaces[0].pixel_count > 50

    truth_world = [gt.pose.position.x, gt.pose.position.y, gt.pose.position.z]
    assert np.linalg.norm(perception.in_world(obj) - truth_world) < 0.02
    node.assert_alive()


def test_malformed_frames_get_specific_warnings(launch, probe):
    from sensor_msgs.msg import CameraInfo, Image

    from affordance_ros.nodes.common import sec_to_stamp, stream_qos
    from affordance_ros.nodes.conversions import array_to_image

    node = launch("range_features", parameters={"use_camera_pose": False,
                                                "warning_throttle_sec": 0.0})
    qos = stream_qos(10)
    depth_pub = probe.node.create_publisher(Image, "/camera/depth/image", qos)
    conf_pub = probe.node.create_publisher(Image, "/camera/confidence", qos)
    info_pub = probe.node.create_publisher(CameraInfo, "/camera/camera_info", qos)
    for pub in (depth_pub, conf_pub, info_pub):
        probe.wait_for_subscribers(pub)

    def info(stamp, w=176, h=144):
        k = [238.7, 0.0, 88.0, 0.0, 238.7, 71.0, 0.0, 0.0, 1.0]
        msg = CameraInfo(width=w, height=h, k=k)
        msg.header.stamp = stamp
        return msg

    def frame(t, depth, conf=None, encoding=None, info_size=(176, 144), send_info=True):
        stamp = sec_to_stamp(t)
        d = array_to_image(depth, stamp, "camera_optical_frame")
        if encoding:
            d.encoding = encoding
        c = array_to_image(np.ones_like(depth) if conf is None else conf, stamp,
                           "camera_optical_frame")
        depth_pub.publish(d)
        conf_pub.publish(c)
        if send_info:
            info_pub.publish(info(stamp, *info_size))

    good = np.full((144, 176), 1.5, np.float32)
    expected = [
        (lambda t: frame(t, good, encoding="16UC1"), "unsupported encoding '16UC1'"),
        (lambda t: frame(t, good, conf=np.ones((72, 88), np.float32)), "and confidence 88x72"),
        (lambda t: frame(t, good, info_size=(320, 240)), "camera_info is 320x240"),
        (lambda t: frame(t, np.full((144, 176), np.nan, np.float32)),
         "depth frame has no finite pixel"),
    ]
    t = 1.0
    for send, text in expected:
        # repeat until the log shows it: the first frames may precede discovery matching
        for _ in range(40):
            send(t)
            t += 0.1
            probe.spin_for(0.1)
            if text in node.output():
                break
        assert text in node.output(), node.output()
    # camera_info never comes for this stamp: reported once a later frame completes
    frame(t, good, send_info=False)
    frame(t + 0.1, good)
    probe.wait_until(lambda: "no /camera/camera_info with the same stamp" in node.output(),
                     10.0, "incomplete-frame warning")
    node.assert_alive()
