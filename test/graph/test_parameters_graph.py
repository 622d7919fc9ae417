"""Parameters as a ROS 2 user checks them (`ros2 param list / describe / set`), against each
real node process: every parameter has a description, read-only ones refuse a change, live
ones refuse a bad value with the reason and apply a good one."""

import pytest

pytestmark = pytest.mark.graph

BUILT_IN = {"use_sim_time", "start_type_description_service"}  # rclpy's own


def _described(probe, node):
    from affordance_ros.tools.graph import ParameterClient

    client = ParameterClient(probe, f"/{node}")
    probe.wait_until(lambda: client._list.service_is_ready(), 20.0, f"{node} parameters")
    names = [n for n in client.names() if n not in BUILT_IN]
    descriptors = client.describe(names)
    missing = sorted(n for n in names if not descriptors[n].description.strip())
    assert not missing, f"{node}: parameters without a description: {missing}"
    return client, descriptors


def test_tactile_parameters_described_refused_and_live(launch, probe):
    from affordance_interfaces.msg import TactileContacts, TouchSignal
    from affordance_ros.core.cell.hand import TACTILE_ZONES
    from affordance_ros.nodes.common import sec_to_stamp, stream_qos

    node = launch("tactile_preprocessor")
    client, descriptors = _described(probe, "tactile_preprocessor")
    assert descriptors["num_zones"].read_only and not descriptors["threshold"].read_only
    assert descriptors["threshold"].floating_point_range[0].to_value == 1.0

    res = client.set("num_zones", 8)  # read-only
    assert not res.successful and "read-only" in res.reason, res.reason
    res = client.set("threshold", 1.5)  # outside its range
    assert not res.successful, res.reason
    res = client.set("window_size", 1)  # the dataclass's own rule
    assert not res.successful and "window_size" in res.reason, res.reason

    pub = probe.node.create_publisher(TactileContacts, "/tactile/contacts", stream_qos())
    signals = probe.collect(TouchSignal, "/tactile/signal", stream_qos(1000))
    probe.wait_for_subscribers(pub)
    probe.wait_matched(signals)
    t = [10.0]

    def touch_palm(n):  # one zone of 16 in contact: raw 1/16 = 0.0625
        for _ in range(n):
            t[0] += 1 / 240
            msg = TactileContacts(zone_names=list(TACTILE_ZONES), contact=[False] * 15 + [True],
                                  force=[0.0] * 15 + [1.0])
            msg.header.stamp = sec_to_stamp(t[0])
            pub.publish(msg)
            probe.spin_for(0.002)

    touch_palm(60)
    probe.wait_until(lambda: len(signals) >= 60, 10.0, "signals")
    assert signals[-1].binary  # convolved ~0.06 > 0.02
    res = client.set("threshold", 0.5)
    assert res.successful, res.reason
    signals.clear()
    touch_palm(20)
    probe.wait_until(lambda: len(signals) >= 20, 10.0, "signals after the change")
    assert not any(s.binary for s in signals)  # the same touch is below the new threshold
    probe.wait_until(lambda: "parameters changed: threshold=0.5" in node.output(), 5.0,
                     "the change logged")


def _refused(client, name, value, *words):
    res = client.set(name, value)
    assert not res.successful, f"{name}={value!r} was accepted"
    for word in words:
        assert word in res.reason, res.reason
    return res


def _applied(client, node, name, value):
    res = client.set(name, value)
    assert res.successful, res.reason
    return res


def _logged(probe, node, text, timeout=5.0):
    probe.wait_until(lambda: text in node.output(), timeout, repr(text))


def test_sim_bridge_parameters(launch, probe):
    from rosgraph_msgs.msg import Clock

    from affordance_ros.nodes.common import stamp_to_sec, stream_qos

    node = launch("sim_bridge", parameters={"camera_rate": 0.0, "status_period": 0.0,
                                            "real_time_factor": 1.0})
    client, d = _described(probe, "sim_bridge")
    assert d["seed"].read_only and not d["real_time_factor"].read_only
    assert not d["camera_noise"].read_only and not d["status_period"].read_only
    _refused(client, "seed", 3, "read-only")
    _refused(client, "real_time_factor", -1.0, "real_time_factor", ">= 0")
    _refused(client, "qos_depth", 0)  # outside its integer range

    clocks = probe.collect(Clock, "/clock", stream_qos(1000))
    probe.wait_until(lambda: len(clocks) > 5, 20.0, "/clock")
    _applied(client, node, "real_time_factor", 0.2)
    _logged(probe, node, "parameters changed: real_time_factor=0.2")
    probe.spin_for(0.3)
    start = stamp_to_sec(clocks[-1].clock)
    probe.spin_for(2.0)
    advanced = stamp_to_sec(clocks[-1].clock) - start
    assert 0.1 < advanced < 1.0, f"{advanced:.2f} s of sim time in 2 s at factor 0.2"
    _applied(client, node, "status_period", 0.5)
    _logged(probe, node, "real-time factor")  # the progress line, silent before
    _applied(client, node, "camera_noise", False)
    _logged(probe, node, "parameters changed: camera_noise=False")


def test_motion_controller_parameters(launch, probe):
    from rclpy.action import ActionClient

    from affordance_interfaces.action import ExecuteBehavior

    node = launch("motion_controller")
    client, d = _described(probe, "motion_controller")
    assert d["control_rate"].read_only and d["rest_pose"].read_only
    assert d["urdf_file"].read_only
    for name in ("closing_speed", "opening_speed", "max_speed", "hold_duration",
                 "touch_stop_hold"):
        assert not d[name].read_only, name
    _refused(client, "control_rate", 100.0, "read-only")
    _refused(client, "closing_speed", -0.5, "closing_speed", "> 0")
    _refused(client, "min_swing_duration", 5.0, "min_swing_duration > max_swing_duration")
    _applied(client, node, "closing_speed", 1.2)
    _logged(probe, node, "parameters changed: closing_speed=1.2")

    # max_speed is read when a goal arrives: V = 0.5 is refused after lowering it to 0.3
    _applied(client, node, "max_speed", 0.3)
    action = ActionClient(probe.node, ExecuteBehavior, "/motion_controller/execute_behavior")
    probe.wait_until(action.server_is_ready, 20.0, "execute_behavior server")
    future = action.send_goal_async(ExecuteBehavior.Goal(behavior="swing_hand",
                                                         parameters=[0.5, 0.0]))
    probe.wait_until(future.done, 20.0, "goal response")
    assert not future.result().accepted
    _logged(probe, node, "speed V must be in [0, 0.3]")


def test_range_features_parameters(launch, probe):
    node = launch("range_features")
    client, d = _described(probe, "range_features")
    assert d["connectivity"].read_only and d["robot_description"].read_only
    assert not d["confidence_threshold"].read_only and not d["self_filter_padding"].read_only
    assert d["confidence_threshold"].floating_point_range[0].to_value == 1.0
    _refused(client, "connectivity", 4, "read-only")
    _refused(client, "confidence_threshold", 1.5)  # outside its range
    _refused(client, "min_object_pixels", 0, "min_object_pixels must be >= 1")
    _refused(client, "self_filter_padding", -0.01, "padding must be >= 0")
    _applied(client, node, "confidence_threshold", 0.3)
    _logged(probe, node, "parameters changed: confidence_threshold=0.3")
    _applied(client, node, "self_filter_padding", 0.03)
    _logged(probe, node, "parameters changed: self_filter_padding=0.03")
    _applied(client, node, "publish_debug_image", False)


def test_primitive_discovery_parameters(launch, probe, tmp_path):
    node = launch("primitive_discovery", parameters={"output_dir": str(tmp_path / "phase1")})
    client, d = _described(probe, "primitive_discovery")
    assert d["output_dir"].read_only and not d["onf_duration"].read_only
    _refused(client, "output_dir", str(tmp_path / "other"), "read-only")
    _refused(client, "onf_duration", 0.0, "onf_duration must be > 0")
    _refused(client, "min_group_fraction", 2.0)  # outside [0, 1]
    _refused(client, "discover_every", -1, "discover_every", ">= 0")
    _applied(client, node, "min_group_count", 5)
    _logged(probe, node, "parameters changed: min_group_count=5")
    _applied(client, node, "discover_every", 10)
    _logged(probe, node, "parameters changed: discover_every=10")


def test_affordance_learner_parameters(launch, probe):
    node = launch("affordance_learner")
    client, d = _described(probe, "affordance_learner")
    assert d["learning.k_max"].read_only and not d["perception_timeout"].read_only
    _refused(client, "learning.k_max", 3, "read-only")
    _refused(client, "perception_timeout", -2.0, "perception_timeout", ">= 0")
    _applied(client, node, "perception_timeout", 5.0)
    _logged(probe, node, "parameters changed: perception_timeout=5.0")


def test_explorer_idle_parameters(launch, probe, tmp_path):
    launch("explorer", parameters={"run": "idle", "output_dir": str(tmp_path / "explorer")})
    client, d = _described(probe, "explorer")
    assert all(x.read_only for x in d.values())
    assert "phase2.preset" in d and "phase1.open_trials" in d and "trial_object.mass" in d
    _refused(client, "phase1.open_trials", 5, "read-only")


def test_session_recorder_parameters(launch, probe, tmp_path):
    node = launch("session_recorder", parameters={
        "output_dir": str(tmp_path / "rec"), "bag_name": "b", "status_period": 0.0})
    client, d = _described(probe, "session_recorder")
    assert d["compression"].read_only and not d["status_period"].read_only
    _refused(client, "compression", "lz4", "read-only")
    _refused(client, "status_period", -1.0, "status_period must be >= 0")
    _applied(client, node, "status_period", 0.3)
    _logged(probe, node, "messages on")  # the progress line, silent before


def test_session_player_parameters(launch, probe, tmp_path):
    from rclpy.serialization import serialize_message

    from affordance_interfaces.msg import TouchState
    from affordance_ros.core.recording import BagWriter

    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/tactile/touch_state", "affordance_interfaces/msg/TouchState",
                         definition="")  # no schema needed to replay it
        writer.write("/tactile/touch_state", serialize_message(TouchState(state=1)),
                     1_000_000_000)
    launch("session_player", extra_args=[str(tmp_path / "bag"), "--delay", "60"])
    client, d = _described(probe, "session_player")
    assert all(x.read_only for x in d.values())
    _refused(client, "rate", 2.0, "read-only")


def test_standin_driver_parameters(launch, probe):
    node = launch("standin_driver", parameters={"camera_rate": 0.0})
    client, d = _described(probe, "standin_driver")
    assert d["seed"].read_only and not d["camera_noise"].read_only
    _refused(client, "seed", 4, "read-only")
    _refused(client, "camera_noise", 1)  # a bool parameter: rclpy refuses the type
    _applied(client, node, "camera_noise", False)
    _logged(probe, node, "parameters changed: camera_noise=False")


def test_an_unknown_parameter_stops_the_node_with_its_name(launch):
    """A typo in a parameter file or a -p override is not ignored silently."""
    node = launch("tactile_preprocessor", parameters={"treshold": 0.1})
    code = node.wait(timeout=30.0, check=False)
    assert code == 1
    out = node.output()
    assert "unknown parameter(s) ['treshold']" in out and "Traceback" not in out, out
