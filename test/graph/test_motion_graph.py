"""swing-hand over DDS: real sim_bridge, tactile_preprocessor and motion_controller processes."""

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]


def send_goal(probe, client, goal, timeout=60.0):
    feedback = []
    future = client.send_goal_async(goal, feedback_callback=lambda m: feedback.append(m.feedback))
    probe.wait_until(future.done, 20.0, "goal response")
    handle = future.result()
    assert handle.accepted
    result = handle.get_result_async()
    probe.wait_until(result.done, timeout, "action result")
    return result.result().result, feedback, handle


def rejected(probe, client, goal) -> bool:
    future = client.send_goal_async(goal)
    probe.wait_until(future.done, 20.0, "goal response")
    return not future.result().accepted


def test_swing_hand_goal_grasps_and_carries_the_object(swing_loop, probe):
    from rclpy.action import ActionClient

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.msg import BehaviorEvent, HandState
    from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
    from affordance_ros.core.motion import DEFAULT_TRIAL_OBJECT
    from affordance_ros.nodes.common import stream_qos

    # Half real time: the reflex loop (sim_bridge -> tactile_preprocessor -> motion_controller
    # -> sim_bridge) must close within a few physics steps of sim time; at 1x a loaded machine
    # delayed it enough to miss the slow grasp.
    controller = swing_loop(real_time_factor=0.5)
    hand_states = probe.collect(HandState, "/hand/state", stream_qos(10000))
    events = probe.collect(BehaviorEvent, "/behaviors/events", stream_qos(100))
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    truth = probe.node.create_client(GetObjectGroundTruth, "/sim_bridge/object_ground_truth")
    client = ActionClient(probe.node, ExecuteBehavior, "/motion_controller/execute_behavior")

    obj = DEFAULT_TRIAL_OBJECT
    spawned = probe.call(spawn, SpawnObject.Request(shape=obj.shape, dimensions=obj.dimensions,
                                                    mass=obj.mass), timeout=20.0)
    assert spawned.success, spawned.message
    x0 = spawned.object.pose.position.x
    probe.wait_until(client.server_is_ready, 20.0, "execute_behavior server")
    probe.wait_matched(events, timeout=20.0)

    # --- bad goals: rejected in the goal callback (never accepted, then aborted), each with
    # its reason in the controller's log; the node keeps serving
    bad = [(ExecuteBehavior.Goal(behavior="juggle"), "unknown behaviour 'juggle'"),
           (ExecuteBehavior.Goal(behavior="swing_hand", parameters=[1.5, 0.0]),
            "speed V must be in [0, 0.7]"),
           (ExecuteBehavior.Goal(behavior="swing_hand", parameters=[float("nan"), 0.0]),
            "parameters must be finite"),
           (ExecuteBehavior.Goal(behavior="swing_hand"), "takes parameters [V (m/s), alpha"),
           (ExecuteBehavior.Goal(behavior="home", parameters=[0.1]), "home takes no parameters")]
    for goal, reason in bad:
        assert rejected(probe, client, goal), reason
    probe.wait_until(lambda: all(r in controller.output() for _, r in bad), 10.0,
                     "the rejection reasons in the controller's log")

    # --- slow open-hand swing: the reflex encloses the object, the pull-back carries it;
    # a second goal while it runs is rejected
    feedback = []
    future = client.send_goal_async(ExecuteBehavior.Goal(behavior="swing_hand",
                                                         parameters=[0.1, 0.0], execution_id=7),
                                    feedback_callback=lambda m: feedback.append(m.feedback))
    probe.wait_until(future.done, 20.0, "goal response")
    assert future.result().accepted
    assert rejected(probe, client, ExecuteBehavior.Goal(behavior="swing_hand",
                                                        parameters=[0.1, 0.0]))
    result = future.result().get_result_async()
    probe.wait_until(result.done, 90.0, "action result")
    res = result.result().result
    assert res.execution_id == 7
    assert res.success, res.summary
    (state,) = probe.call(truth, GetObjectGroundTruth.Request(), attempts=3).objects
    assert state.status == "in_hand", (res.summary, state)
    assert res.final_touch_state == 1  # ON
    # the convolved touch C of the last sample: a held box touches several of the 16 zones
    assert 2 / 16 <= res.final_touch <= 1.0, res.final_touch
    assert "reflex triggered" in res.summary
    phases = [f.phase for f in feedback]
    assert {"prepare", "reach", "withdraw"} <= set(phases)
    assert phases.index("reach") < phases.index("withdraw")
    assert max(f.hand_speed for f in feedback) > 0.05
    assert any(f.reflex_triggered for f in feedback)
    assert state.pose.position.x < x0 - 0.08  # carried back towards the robot
    assert state.pose.position.z > 0.75 + 0.1  # and lifted off the table

    # hand state and life-cycle events went out over DDS
    assert any(h.reflex_triggered and h.direction == 2 for h in hand_states)  # carrying back
    reach = [h.speed for h in hand_states if h.direction == 1]
    assert max(reach) == pytest.approx(0.1, abs=0.03)  # V = the palm's peak speed on the reach
    kinds = [e.event for e in events if e.execution_id == res.execution_id]
    assert kinds[0] == BehaviorEvent.STARTED and kinds[-1] == BehaviorEvent.SUCCEEDED
    assert BehaviorEvent.PHASE_CHANGED in kinds

    # --- an execution id is used once; ids the controller assigns are its own
    assert rejected(probe, client, ExecuteBehavior.Goal(behavior="home", execution_id=7))
    assert "execution id 7 was already used" in controller.output()
    res, _, _ = send_goal(probe, client, ExecuteBehavior.Goal(behavior="home"), timeout=60.0)
    assert res.success and res.execution_id >= 1_000_000_000, res

    # --- cancel: the arm stops, the result says so
    future = client.send_goal_async(ExecuteBehavior.Goal(behavior="swing_hand",
                                                         parameters=[0.05, 0.5]))
    probe.wait_until(future.done, 20.0, "goal response")
    handle = future.result()
    probe.spin_for(1.0)
    cancel = handle.cancel_goal_async()
    probe.wait_until(cancel.done, 20.0, "cancel response")
    result = handle.get_result_async()
    probe.wait_until(result.done, 30.0, "canceled result")
    assert not result.result().result.success
    assert "canceled" in result.result().result.summary
    controller.assert_alive()
