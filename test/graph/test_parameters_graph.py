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
