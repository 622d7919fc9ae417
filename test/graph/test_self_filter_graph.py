"""The robot self-filter over DDS: range_features masks the arm it sees, posed by /joint_states.

With the simulator (sim_bridge, range_features, motion_controller): a swing_hand through the
camera's view of the empty table gives no object in any /perception/objects message, and the
same swing beside a box leaves exactly the box where it was perceived with the arm out of view.
With the hardware stand-in (standin_driver, whose camera does not render the arm): the arm held
over a box changes nothing, every frame is filtered with a matched joint state. And bad or
missing input: specific log lines, the node keeps running.
"""

import re

import numpy as np
import pytest

from affordance_ros.core.perception.stages import quaternion_matrix

pytestmark = pytest.mark.graph

SIM_TIME = {"use_sim_time": True}
MAGENTA = (255, 0, 255)  # core.perception.debug.SELF_MASK_COLOR (BGR)


def centres_world(msg, pose):
    p, q = pose.pose.position, pose.pose.orientation
    r = quaternion_matrix([q.x, q.y, q.z, q.w])
    return [r @ [o.position.x, o.position.y, o.position.z] + [p.x, p.y, p.z]
            for o in msg.objects]


def masked_pixels(img) -> int:
    px = np.frombuffer(bytes(img.data), np.uint8).reshape(img.height, img.width, 3)
    return int(np.all(px == MAGENTA, axis=2).sum())


def run_goal(probe, client, goal, timeout=90.0):
    future = client.send_goal_async(goal)
    probe.wait_until(future.done, 20.0, "goal response")
    assert future.result().accepted
    result = future.result().get_result_async()
    probe.wait_until(result.done, timeout, "action result")
    return result.result().result


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.sim
def test_swing_through_the_view_leaves_only_the_table_objects(launch, probe, share_dir):
    from geometry_msgs.msg import PoseStamped
    from rclpy.action import ActionClient
    from sensor_msgs.msg import Image

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.msg import ObjectArray
    from affordance_interfaces.srv import SpawnObject
    from affordance_ros.nodes.common import latched_qos, stream_qos

    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 2.0, "camera_rate": 5.0, "status_period": 0.0})
    features = launch("range_features", params_files=[config / "range_features.yaml"],
                      parameters=SIM_TIME)
    launch("motion_controller", params_files=[config / "motion_controller.yaml"],
           parameters=SIM_TIME)
    objects = probe.collect(ObjectArray, "/perception/objects", stream_qos(1000))
    debug = probe.collect(Image, "/perception/debug_image", stream_qos(1000))
    pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    client = ActionClient(probe.node, ExecuteBehavior, "/motion_controller/execute_behavior")
    probe.wait_until(client.server_is_ready, 30.0, "execute_behavior server")
    probe.wait_until(lambda: len(objects) >= 2 and len(debug) >= 2 and pose, 30.0,
                     "perception of the empty table")

    def swing():
        """swing_hand V 0.1, alpha 0 through the object spot -> (objects, debug images)
        stamped while it ran."""
        n, k = len(objects), len(debug)
        res = run_goal(probe, client, ExecuteBehavior.Goal(behavior="swing_hand",
                                                           parameters=[0.1, 0.0]))
        assert res.success, res.summary
        last = stamp(objects[-1])
        probe.wait_until(lambda: len(debug) > k and stamp(debug[-1]) >= last, 10.0,
                         "the debug image of the last frame")
        return objects[n:], debug[k:]

    # 1. nothing on the table: the swing's hand is masked in every frame, never an object
    during, images = swing()
    assert len(during) >= 10
    assert [len(m.objects) for m in during] == [0] * len(during)
    seen = [masked_pixels(img) for img in images]
    assert sum(v > 300 for v in seen) >= 5, seen  # the hand was in view, and masked

    # 2. a box beside the swing's line: perceived with the arm home (out of view), then
    #    through a second swing
    assert run_goal(probe, client, ExecuteBehavior.Goal(behavior="home")).success
    req = SpawnObject.Request(shape="box", dimensions=[0.1, 0.08, 0.12], use_pose=True,
                              rest_on_table=True)
    req.pose.position.x, req.pose.position.y, req.pose.orientation.w = 0.65, 0.32, 1.0
    assert probe.call(spawn, req, timeout=20.0).success
    probe.wait_until(lambda: objects[-1].objects, 30.0, "the box perceived")
    n = len(objects)
    probe.wait_until(lambda: len(objects) >= n + 5, 30.0, "frames of the box")
    settled = [centres_world(m, pose[0]) for m in objects[n:]]
    assert all(len(c) == 1 for c in settled), [len(c) for c in settled]
    ref = np.median([c[0] for c in settled], axis=0)
    assert abs(ref[1] - 0.32) < 0.02
    during, images = swing()
    assert len(during) >= 10
    counts = [len(m.objects) for m in during]
    assert counts == [1] * len(during), counts
    errors = {stamp(m): float(np.linalg.norm(centres_world(m, pose[0])[0] - ref))
              for m in during}
    # a single frame's centre scatters by up to ~8 mm with the arm out of view too (depth
    # noise): every frame within 1.5 cm, and the frames with the hand in view within 1 cm
    assert max(errors.values()) < 0.015, errors
    in_view = [errors[stamp(img)] for img in images
               if masked_pixels(img) > 300 and stamp(img) in errors]
    assert len(in_view) >= 5, errors
    assert np.median(in_view) < 0.01 and np.mean(in_view) < 0.01, in_view
    features.stop()
    out = features.output()
    filtered = int(re.search(r"self-filter: (\d+) frames filtered", out).group(1))
    print(out)
    assert filtered >= len(objects) - 2  # at most the first frames precede a joint state


def test_standin_arm_over_the_table_is_filtered_and_keeps_the_box(launch, probe, share_dir):
    """The stand-in's camera sees no arm: the filter, posed from its wall-clock /joint_states,
    must then mask nothing of the box under the hand (depth consistency) and drop no frame."""
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from affordance_interfaces.msg import ObjectArray
    from affordance_interfaces.srv import SpawnObject
    from affordance_ros.core.cell.hand import ARM_JOINT_NAMES
    from affordance_ros.core.cell.kinematics import ArmKinematics
    from affordance_ros.nodes.common import latched_qos, stream_qos

    config = share_dir / "config"
    launch("standin_driver", params_files=[config / "standin_driver.yaml"],
           parameters={"camera_rate": 5.0})
    features = launch("range_features", params_files=[config / "range_features.yaml"])
    objects = probe.collect(ObjectArray, "/perception/objects", stream_qos(100))
    pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())
    states = probe.collect(JointState, "/joint_states", stream_qos(100))
    place = probe.node.create_client(SpawnObject, "/standin_driver/place_object")
    traj_pub = probe.node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory",
                                           stream_qos(10))
    probe.wait_for_subscribers(traj_pub)
    req = SpawnObject.Request(shape="box", dimensions=[0.12, 0.1, 0.15], use_pose=True,
                              rest_on_table=True)
    req.pose.position.x, req.pose.orientation.w = 0.65, 1.0
    assert probe.call(place, req, timeout=10.0).success
    n = len(objects)
    probe.wait_until(lambda: len(objects) >= n + 3 and pose and states, 30.0,
                     "frames of the box")
    ref = centres_world(objects[-1], pose[0])
    assert len(ref) == 1

    # the palm 8 cm above the box's top (0.825 + 0.075 m), pointing down at it
    with ArmKinematics(share_dir / "urdf" / "cell.urdf") as kin:
        start = np.array(states[-1].position[:7])
        down = np.array([1.0, 0.0, 0.0, 0.0])  # palm +z along world -z
        sol = kin.solve([0.65, 0.0, 0.98], down, seed_configuration=start)
        assert sol.ok(0.005, 0.05), sol
        goal = sol.positions
    msg = JointTrajectory(joint_names=list(ARM_JOINT_NAMES))
    msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in goal],
                                           time_from_start=Duration(sec=1)))
    traj_pub.publish(msg)
    probe.wait_until(lambda: np.allclose(states[-1].position[:7], goal, atol=1e-6), 10.0,
                     "the arm over the box")
    held = stamp(states[-1])
    probe.wait_until(lambda: len([m for m in objects if stamp(m) > held]) >= 4, 20.0,
                     "frames with the arm over the box")
    over = [m for m in objects if stamp(m) > held]
    assert [len(m.objects) for m in over] == [1] * len(over)
    errors = [float(np.linalg.norm(centres_world(m, pose[0])[0] - ref[0])) for m in over]
    assert max(errors) < 0.01, errors
    features.stop()
    out = features.output()
    filtered, dropped = (int(v) for v in re.search(
        r"self-filter: (\d+) frames filtered, \d+ without joint states, (\d+) dropped",
        out).groups())
    # every published frame with the arm over the box was filtered; a frame whose joint
    # states the loaded driver sent late is dropped (the documented behaviour), not many
    assert filtered >= len(over) and dropped <= filtered // 4, out


def test_bad_joint_states_and_descriptions_get_specific_errors(launch, probe):
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from affordance_ros.core.cell.hand import JOINT_NAMES
    from affordance_ros.nodes.common import latched_qos, sec_to_stamp, stream_qos
    from affordance_ros.nodes.conversions import array_to_image

    node = launch("range_features", parameters={"warning_throttle_sec": 0.0})
    bare = launch("range_features", name="range_features_bare", parameters={
        "robot_description": "<robot name='r'><link name='a'/></robot>"})
    strict = launch("range_features", name="range_features_strict", parameters={
        "drop_unfiltered_frames": True, "warning_throttle_sec": 0.0})
    qos = stream_qos(10)
    pubs = {t: probe.node.create_publisher(m, t, qos) for t, m in (
        ("/camera/depth/image", Image), ("/camera/confidence", Image),
        ("/camera/camera_info", CameraInfo), ("/joint_states", JointState))}
    pose_pub = probe.node.create_publisher(PoseStamped, "/camera/pose", latched_qos())
    for pub in pubs.values():
        probe.wait_for_subscribers(pub, count=3 if pub is not pubs["/joint_states"] else 2)
    pose = PoseStamped()
    pose.header.frame_id = "world"
    pose.pose.position.x, pose.pose.position.z = 1.85, 2.0
    pose.pose.orientation.w = 1.0
    pose_pub.publish(pose)
    probe.wait_until(lambda: all("camera pose from /camera/pose" in n.output()
                                 for n in (node, strict)), 20.0, "the latched camera pose")

    def frame(t):
        stamp = sec_to_stamp(t)
        depth = np.full((144, 176), 1.5, np.float32)
        pubs["/camera/depth/image"].publish(array_to_image(depth, stamp, "camera_optical_frame"))
        pubs["/camera/confidence"].publish(array_to_image(np.ones_like(depth), stamp,
                                                          "camera_optical_frame"))
        info = CameraInfo(width=176, height=144,
                          k=[238.7, 0.0, 88.0, 0.0, 238.7, 71.0, 0.0, 0.0, 1.0])
        info.header.stamp = stamp
        pubs["/camera/camera_info"].publish(info)

    def until_logged(send, text, start, strict_text=None):
        """send(t) every 0.1 s until `node` logs text (and strict logs strict_text)."""
        t = start
        for _ in range(40):
            send(t)
            t += 0.1
            probe.spin_for(0.1)
            if text in node.output() and (strict_text is None
                                          or strict_text in strict.output()):
                return t
        pytest.fail(f"{text!r} / {strict_text!r} not logged:\n{node.output()}\n"
                    f"{strict.output()}")

    t = until_logged(frame, "no /joint_states received yet, frames go out unfiltered", 1.0,
                     "dropped camera frame: no /joint_states received yet")

    def bad_state(t):  # read (and found unusable) when a frame needs it
        msg = JointState(name=["arm_joint_1", "arm_joint_2"], position=[0.1])
        msg.header.stamp = sec_to_stamp(t)
        pubs["/joint_states"].publish(msg)
        frame(t)
    t = until_logged(bad_state, "ignored /joint_states: joint state has 2 names but 1 "
                                "positions", t)
    assert "no usable /joint_states" in node.output()

    def stale(t):  # joint states 50 s ahead of the camera frames
        msg = JointState(name=list(JOINT_NAMES), position=[0.0] * len(JOINT_NAMES))
        msg.header.stamp = sec_to_stamp(t + 50.0)
        pubs["/joint_states"].publish(msg)
        frame(t)
    until_logged(stale, "s away (joint_state_tolerance 0.02 s)", t)
    assert "self-filter off: robot_description unusable: URDF has no usable collision " \
           "geometry" in bare.output(), bare.output()
    bare.assert_alive()
    for proc in (node, strict):
        proc.stop()
    published = int(node.output().split("published objects for ")[1].split()[0])
    assert published > 0  # the unfiltered frames before the first joint state
    assert "published objects for 0 camera frames" in strict.output(), strict.output()
