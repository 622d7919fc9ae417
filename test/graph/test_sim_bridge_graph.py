"""The real sim_bridge process over DDS: streams, commands, services, bad input."""

import math

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

BRIDGE_PARAMS = {"real_time_factor": 4.0, "camera_rate": 2.0, "status_period": 0.0}


def stamp(msg_stamp) -> float:
    return msg_stamp.sec + msg_stamp.nanosec * 1e-9


def test_streams_clock_and_camera(launch, probe, share_dir):
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from affordance_interfaces.msg import TactileContacts
    from affordance_ros.core.cell.hand import JOINT_NAMES, TACTILE_ZONES
    from affordance_ros.nodes.common import latched_qos, stream_qos

    launch("sim_bridge", params_files=[share_dir / "config" / "sim_bridge.yaml"],
           parameters=BRIDGE_PARAMS)
    qos = stream_qos(10000)
    clock = probe.collect(Clock, "/clock", 100)
    joints = probe.collect(JointState, "/joint_states", qos)
    tactile = probe.collect(TactileContacts, "/tactile/contacts", qos)
    depth = probe.collect(Image, "/camera/depth/image", qos)
    conf = probe.collect(Image, "/camera/confidence", qos)
    info = probe.collect(CameraInfo, "/camera/camera_info", qos)
    pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())
    probe.wait_until(lambda: len(depth) >= 4 and len(conf) >= 4 and len(info) >= 4, 30.0,
                     "four camera frames")

    # /clock advances at clock_rate (100 Hz), on physics steps of 1/240 s: every tick is the
    # first step at or after one k / 100 s (the bridge publishes after stepping, so the tick
    # due at 0 goes out at 1/240 s, if the probe is matched that early), no k twice (a loaded
    # subscriber may miss ticks at real_time_factor 4, so their mean spacing would measure the
    # transport, not the rate)
    ticks = np.array([stamp(c.clock) for c in clock])
    steps = np.diff(ticks) * 240
    assert np.all(steps >= 1) and np.allclose(steps, np.round(steps), atol=1e-4)
    k = np.floor(ticks * 100 + 1e-6)
    assert np.all(ticks - k / 100 < 1 / 240 + 1e-6) and np.all(np.diff(k) >= 1)
    assert len(ticks) >= 0.75 * (k[-1] - k[0] + 1)  # a 50 Hz clock would hold half

    js = joints[-1]
    assert list(js.name) == list(JOINT_NAMES) and len(js.position) == 23
    assert list(tactile[-1].zone_names) == list(TACTILE_ZONES)
    assert not any(tactile[-1].contact)  # nothing touches the hand at rest

    # depth, confidence and camera_info of one frame share their stamp; frames at 2 Hz sim time
    by_stamp = {}
    for kind, msgs in (("depth", depth), ("conf", conf), ("info", info)):
        for m in msgs:
            by_stamp.setdefault(stamp(m.header.stamp), {})[kind] = m
    complete = [s for s, d in sorted(by_stamp.items()) if len(d) == 3]
    assert len(complete) >= 3
    # every stream publishes on the first step (t = 1/240 s), then at k / camera_rate
    later = [s for s in complete if s > 0.1]
    assert np.diff(later) == pytest.approx([0.5] * (len(later) - 1), abs=1e-6)
    assert [s % 0.5 for s in later] == pytest.approx([0.0] * len(later), abs=1 / 240 + 1e-6)
    frame = by_stamp[complete[-1]]
    d, c, k = frame["depth"], frame["conf"], frame["info"]
    assert (d.encoding, d.width, d.height, d.step, d.is_bigendian) == ("32FC1", 176, 144, 704, 0)
    assert c.encoding == "32FC1"
    assert d.header.frame_id == k.header.frame_id == "camera_optical_frame"
    z = np.frombuffer(bytes(d.data), dtype="<f4").reshape(144, 176)
    cf = np.frombuffer(bytes(c.data), dtype="<f4").reshape(144, 176)
    assert np.isfinite(z[72, 88]) and 1.0 < z[72, 88] < 3.0  # the table near the image centre
    assert np.all((cf >= 0) & (cf <= 1)) and np.all(cf[np.isnan(z)] == 0)
    fx = k.k[0]
    assert fx == pytest.approx(88 / math.tan(math.radians(176 * 0.23 / 2)), rel=1e-6)
    assert (k.width, k.height) == (176, 144) and k.k[4] == pytest.approx(fx)
    # the camera pose is latched for late subscribers (hardware: the extrinsic calibration)
    probe.wait_until(lambda: len(pose) == 1, 10.0, "latched /camera/pose")
    assert pose[0].pose.position.z > 1.0


def test_commands_services_and_bad_input(launch, probe):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
    from affordance_ros.core.cell.config import SimCellConfig
    from affordance_ros.core.cell.hand import ARM_JOINT_NAMES, HAND_JOINT_NAMES
    from affordance_ros.nodes.common import stream_qos

    bridge = launch("sim_bridge", parameters=BRIDGE_PARAMS)
    joints = probe.collect(JointState, "/joint_states", stream_qos(10000))
    traj_pub = probe.node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory", 10)
    hand_pub = probe.node.create_publisher(Float64MultiArray, "/hand_controller/commands", 10)
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    truth = probe.node.create_client(GetObjectGroundTruth, "/sim_bridge/object_ground_truth")
    reset = probe.node.create_client(Trigger, "/sim_bridge/reset")
    probe.wait_for_subscribers(traj_pub, timeout=15.0)
    probe.wait_for_subscribers(hand_pub, timeout=15.0)
    probe.wait_matched(joints, timeout=15.0)
    probe.wait_until(lambda: len(joints) > 0, 10.0, "joint states")

    rest = np.array(SimCellConfig().arm.rest_pose)

    def arm_q():
        return np.array(joints[-1].position[:7])

    def send(names, positions, t=1.0):
        msg = JointTrajectory(joint_names=list(names))
        pt = JointTrajectoryPoint(positions=[float(v) for v in positions])
        pt.time_from_start.sec, pt.time_from_start.nanosec = int(t), int((t % 1) * 1e9)
        msg.points = [pt]
        traj_pub.publish(msg)

    # --- bad commands are refused with a log line; the arm stays where it is
    send(["arm_joint_1", "elbow"], [0.0, 0.0])
    send(ARM_JOINT_NAMES, [float("nan")] * 7)
    send(ARM_JOINT_NAMES, rest + [0, 3.0, 0, 0, 0, 0, 0])  # L axis beyond +-110 deg
    hand_pub.publish(Float64MultiArray(data=[0.5] * 15))
    hand_pub.publish(Float64MultiArray(data=[float("inf")] + [0.0] * 15))
    probe.wait_until(lambda: bridge.output().count("refused command") >= 5, 15.0,
                     "five refusals in the log")
    out = bridge.output()
    assert "unknown joint names: ['elbow']" in out
    assert "non-finite" in out and "outside" in out
    assert "expected 16 hand targets, got 15" in out
    assert "non-finite hand target(s) at index [0]" in out
    probe.spin_for(0.3)
    assert np.allclose(arm_q(), rest, atol=0.02)

    # --- a trajectory moves the arm to its target, honouring time_from_start
    target = rest + np.array([0.3, -0.2, 0.1, -0.3, 0.2, 0.25, -0.4])
    send(ARM_JOINT_NAMES, target, t=1.0)
    probe.wait_until(lambda: np.abs(arm_q() - target).max() < 0.01, 30.0, "arm at target")
    # took about the commanded 1 s of sim time. Judged by the slope of the largest joint's
    # progress over the middle of the move: on a loaded machine the keep-last history may drop the
    # messages where the move starts or ends, which would shift a start- or end-time estimate.
    j = int(np.argmax(np.abs(target - rest)))
    t = np.array([stamp(m.header.stamp) for m in joints])
    progress = np.array([(m.position[j] - rest[j]) / (target[j] - rest[j]) for m in joints])
    mid = (progress > 0.2) & (progress < 0.8)
    assert mid.sum() >= 5, f"only {mid.sum()} joint states during the move"
    slope = np.polyfit(t[mid], progress[mid], 1)[0]  # fraction of the move per second
    assert 0.75 < slope < 1.3, slope

    # --- hand commands close the fingers
    fist = [0.0] + [0.8] * 15
    hand_pub.publish(Float64MultiArray(data=fist))
    idx = 7 + HAND_JOINT_NAMES.index("middle_joint_2")
    probe.wait_until(lambda: joints[-1].position[idx] > 0.78, 30.0, "fingers closed")

    # --- spawn / ground truth / reset
    req = SpawnObject.Request(shape="box", dimensions=[0.1, 0.12, 0.08])
    res = probe.call(spawn, req, timeout=15.0)
    assert res.success, res.message
    assert res.object.shape == "box" and list(res.object.dimensions) == pytest.approx(
        [0.1, 0.12, 0.08])
    spot = SimCellConfig().object_spot
    assert (res.object.pose.position.x, res.object.pose.position.y) == pytest.approx(spot,
                                                                                     abs=1e-3)
    probe.spin_for(1.0)  # let it settle (sim runs 4x)
    gt = probe.call(truth, GetObjectGroundTruth.Request(), attempts=3)
    assert gt.success and len(gt.objects) == 1
    assert gt.objects[0].status == "on_table"
    table_top = SimCellConfig().table.height
    assert gt.objects[0].pose.position.z == pytest.approx(table_top + 0.04, abs=0.005)

    bad = probe.call(spawn, SpawnObject.Request(shape="pyramid"))
    assert not bad.success and "unknown shape 'pyramid'" in bad.message
    bad = probe.call(spawn, SpawnObject.Request(shape="sphere", dimensions=[float("nan")]))
    assert not bad.success

    assert probe.call(reset, Trigger.Request(), attempts=3).success
    assert probe.call(truth, GetObjectGroundTruth.Request(), attempts=3).objects == []
    probe.wait_until(lambda: np.allclose(arm_q(), rest, atol=0.01), 10.0, "arm back at rest")
    bridge.assert_alive()
