"""standin_driver over DDS: the hardware swap's stand-in driver in place of sim_bridge.

Perception sees an operator-placed box where it is; a JointTrajectory brings /joint_states to
its goal; the driver publishes no /clock and offers none of the sim-only services."""

import numpy as np
import pytest

pytestmark = pytest.mark.graph


def test_range_features_sees_a_placed_box(launch, probe, perception, share_dir):
    from std_srvs.srv import Trigger

    from affordance_interfaces.srv import SpawnObject

    config = share_dir / "config"
    driver = launch("standin_driver", params_files=[config / "standin_driver.yaml"],
                    parameters={"camera_rate": 5.0})
    node = launch("range_features", params_files=[config / "range_features.yaml"])
    place = probe.node.create_client(SpawnObject, "/standin_driver/place_object")
    clear = probe.node.create_client(Trigger, "/standin_driver/clear_objects")

    perception.next_frames(False, 30.0, "/perception/objects on an empty table")
    assert all(len(m.objects) == 0 for m in perception.objects)
    # what the driver offers: the operator services, not the simulator's
    services = {name for name, _ in probe.node.get_service_names_and_types()}
    assert {"/standin_driver/place_object", "/standin_driver/clear_objects"} <= services
    assert not any(s.endswith(("/spawn_object", "/object_ground_truth", "/reset"))
                   for s in services if s.startswith("/standin_driver/")), services
    assert probe.node.count_publishers("/clock") == 0

    # as the explorer's sim requests look: a pose, set down on the table (z ignored)
    req = SpawnObject.Request(shape="box", dimensions=[0.12, 0.1, 0.15], use_pose=True,
                              rest_on_table=True)
    req.pose.position.x, req.pose.position.z, req.pose.orientation.w = 0.65, 3.0, 1.0
    res = probe.call(place, req, timeout=10.0)
    assert res.success, res.message
    placed = res.object.pose.position
    assert (placed.x, placed.y) == (0.65, 0.0) and abs(placed.z - 0.825) < 1e-9
    msg = perception.next_frames(True, 20.0, "the placed box on /perception/objects")
    assert msg.header.frame_id == "camera_optical_frame" and len(msg.objects) == 1
    obj = msg.objects[0]
    assert obj.visibility == 1.0 and len(obj.surfaces) == 2

    assert perception.camera_pose().header.frame_id == "world"
    centre = perception.in_world(obj)
    assert np.linalg.norm(centre - [placed.x, placed.y, placed.z]) < 0.015  # noise on

    assert probe.call(clear, Trigger.Request(), attempts=3).success
    perception.next_frames(False, 20.0, "an empty table again")
    bad = probe.call(place, SpawnObject.Request(shape="cone", dimensions=[0.1]))
    assert not bad.success and "unknown shape" in bad.message
    driver.assert_alive()
    node.assert_alive()


def test_joint_trajectory_reaches_its_goal(launch, probe, share_dir):
    from builtin_interfaces.msg import Duration
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from affordance_interfaces.msg import TactileContacts
    from affordance_ros.core.cell.hand import ARM_JOINT_NAMES, JOINT_NAMES, TACTILE_ZONES
    from affordance_ros.nodes.common import stream_qos

    driver = launch("standin_driver", params_files=[share_dir / "config/standin_driver.yaml"])
    states = probe.collect(JointState, "/joint_states", stream_qos(100))
    tactile = probe.collect(TactileContacts, "/tactile/contacts", stream_qos(100))
    traj_pub = probe.node.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory",
                                           stream_qos(10))
    hand_pub = probe.node.create_publisher(Float64MultiArray, "/hand_controller/commands",
                                           stream_qos(10))
    probe.wait_for_subscribers(traj_pub)
    probe.wait_for_subscribers(hand_pub)
    probe.wait_until(lambda: len(states) > 5 and len(tactile) > 5, 10.0, "driver streams")
    assert tuple(states[-1].name) == JOINT_NAMES
    assert tuple(tactile[-1].zone_names) == TACTILE_ZONES and not any(tactile[-1].contact)
    start = np.array(states[-1].position[:7])

    goal = start + np.array([0.3, -0.2, 0.1, -0.3, 0.2, 0.1, -0.1])
    msg = JointTrajectory(joint_names=list(ARM_JOINT_NAMES))  # zero stamp: start now
    for frac, t in ((0.5, 0.5), (1.0, 1.0)):
        msg.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in start + frac * (goal - start)],
            time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9))))
    traj_pub.publish(msg)
    hand_pub.publish(Float64MultiArray(data=[0.5] * 16))
    n = len(states)
    probe.wait_until(lambda: len(states) > n and np.allclose(states[-1].position[:7], goal,
                                                             atol=1e-6), 10.0,
                     "/joint_states at the trajectory goal")
    moving = [m for m in states[n:] if np.any(np.abs(m.velocity[:7]) > 1e-6)]
    assert moving, "no intermediate samples with arm velocity"  # interpolated, not a jump
    # the hand (0.5 rad at 6 rad/s: ~0.1 s) reached its targets too
    probe.wait_until(lambda: np.allclose(states[-1].position[7:], 0.5, atol=1e-6), 5.0,
                     "hand at its targets")

    # a bad command is refused with a specific error; the driver keeps going
    traj_pub.publish(JointTrajectory(joint_names=["arm_joint_1", "wrist"],
                                     points=[JointTrajectoryPoint(positions=[0.0, 0.0])]))
    probe.wait_until(lambda: "unknown joint names: ['wrist']" in driver.output(), 10.0,
                     "refusal log line")
    n = len(states)
    probe.wait_until(lambda: len(states) > n + 3, 5.0, "joint states after the refusal")
    assert np.allclose(states[-1].position[:7], goal, atol=1e-6)
    driver.assert_alive()


def test_swing_hand_runs_unchanged_on_the_standin(launch, probe, share_dir):
    """motion_controller on wall-clock time against the stand-in: the swing is executed, the
    palm reaches V (measured from /joint_states velocities), no touch without physics."""
    from rclpy.action import ActionClient

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.msg import HandState
    from affordance_ros.nodes.common import stream_qos

    config = share_dir / "config"
    launch("standin_driver", params_files=[config / "standin_driver.yaml"],
           parameters={"camera_rate": 0.0})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"])
    controller = launch("motion_controller", params_files=[config / "motion_controller.yaml"])
    hand_states = probe.collect(HandState, "/hand/state", stream_qos(10000))
    client = ActionClient(probe.node, ExecuteBehavior, "/motion_controller/execute_behavior")
    probe.wait_until(client.server_is_ready, 20.0, "execute_behavior server")
    probe.wait_matched(hand_states, timeout=20.0)

    future = client.send_goal_async(ExecuteBehavior.Goal(behavior="swing_hand",
                                                         parameters=[0.3, 0.0]))
    probe.wait_until(future.done, 20.0, "goal response")
    result = future.result().get_result_async()
    probe.wait_until(result.done, 60.0, "action result")
    res = result.result().result
    assert res.success, res.summary
    assert res.final_touch_state == 0 and "reflex not triggered" in res.summary  # OFF
    reach = [h.speed for h in hand_states if h.direction == 1]
    assert max(reach) == pytest.approx(0.3, abs=0.05)
    controller.assert_alive()
