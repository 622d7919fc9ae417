"""The real tactile_preprocessor process, fed scripted contact sequences over DDS."""

import numpy as np
import pytest

from affordance_ros.core.perception import tactile_scenarios as sc
from affordance_ros.core.perception.tactile import TactileConfig, process_series

pytestmark = pytest.mark.graph


def test_touch_state_sequences_over_dds(launch, probe, share_dir):
    from affordance_ros.nodes.common import stamp_to_sec
    from affordance_ros.tools.tactile_demo import stream_scenarios

    # ~1 kHz and every sample must come back: deep queues on the node's side too, so a probe
    # (or node) that stalls for more than 100 ms under load does not lose samples
    node = launch("tactile_preprocessor",
                  params_files=[share_dir / "config" / "tactile_preprocessor.yaml"],
                  parameters={"qos_depth": 10000})
    from affordance_interfaces.msg import TouchSignal
    from affordance_ros.nodes.common import stream_qos

    throttled = probe.collect(TouchSignal, "/tactile/signal_throttle", stream_qos(10000))
    probe.wait_matched(throttled)
    scenarios = [sc.slow_grasp(), sc.fast_hit(), sc.no_contact(), sc.slow_grasp()]
    results, signals, sent = stream_scenarios(probe, scenarios, pace=4.0)

    assert [r.state_sequence for r in results] == [
        ("ON", "OFF"), ("ONF", "OFF"), (), ("ON", "OFF")]
    # ON is decided onf_duration after the touch began, ONF when the brief touch ended
    on_state, on_start, on_decided = results[0].states[0]
    assert on_decided - on_start == pytest.approx(TactileConfig().onf_duration, abs=1 / 240 + 1e-9)
    onf_start, off_start = results[1].states[0][1], results[1].states[1][1]
    assert 0 < off_start - onf_start < TactileConfig().onf_duration

    # every sample produced one signal, in order, equal to the core's batch computation
    assert len(signals) == sent
    stamps = np.array([stamp_to_sec(m.header.stamp) for m in signals])
    assert np.all(np.diff(stamps) > 0)
    first = results[0]
    inside = [m for m, t in zip(signals, stamps) if first.window[0] <= t < first.window[1]]
    batch = process_series(first.scenario.stamps, first.scenario.contacts)
    assert np.allclose([m.convolved for m in inside], batch["convolved"], rtol=0, atol=1e-12)
    assert [m.binary for m in inside] == batch["binary"].tolist()
    assert [m.palm_contact for m in inside] == first.scenario.contacts[:, sc.PALM].tolist()

    # the throttled stream: the first sample after the reset, then the newest at most 20 times
    # a second of sample time, each one of the signals unchanged
    probe.wait_until(lambda: throttled and stamp_to_sec(throttled[-1].header.stamp)
                     >= stamps[-1] - 0.05, 10.0, "the throttled stream's last samples")
    t_thr = np.array([stamp_to_sec(m.header.stamp) for m in throttled])
    keep = t_thr >= stamps[0]
    t_thr, thr = t_thr[keep], [m for m, k in zip(throttled, keep) if k]
    assert t_thr[0] == stamps[0]
    gaps = np.diff(t_thr)
    assert gaps.min() >= 0.05 - 1e-9 and gaps.max() <= 0.05 + np.diff(stamps).max() + 1e-9
    by_stamp = {round(t, 9): m for t, m in zip(stamps, signals)}
    assert all(by_stamp[round(t, 9)].convolved == m.convolved for t, m in zip(t_thr, thr))
    node.assert_alive()


def test_bad_contact_messages_are_rejected_and_node_keeps_running(launch, probe):
    from affordance_interfaces.msg import TactileContacts, TouchSignal
    from affordance_ros.core.cell.hand import TACTILE_ZONES
    from affordance_ros.nodes.common import sec_to_stamp, stream_qos

    node = launch("tactile_preprocessor")
    pub = probe.node.create_publisher(TactileContacts, "/tactile/contacts", stream_qos())
    signals = probe.collect(TouchSignal, "/tactile/signal", stream_qos())
    probe.wait_for_subscribers(pub)
    probe.wait_matched(signals)

    def contacts(stamp, n=16, force=0.0, names=TACTILE_ZONES):
        msg = TactileContacts(zone_names=list(names), contact=[False] * n, force=[force] * n)
        msg.header.stamp = sec_to_stamp(stamp)
        return msg

    for _ in range(100):  # prime until the loop is matched end to end (equal stamps are fine)
        pub.publish(contacts(10.0))
        probe.spin_for(0.05)
        if signals:
            break
    probe.spin_for(0.2)
    signals.clear()
    pub.publish(contacts(10.1, n=15, names=TACTILE_ZONES[:15]))  # wrong zone count
    pub.publish(contacts(10.2, force=float("nan")))  # NaN forces
    pub.publish(contacts(9.0))  # stamp going backwards
    pub.publish(contacts(10.3))  # good again
    probe.wait_until(lambda: len(signals) == 1, 10.0, "signal after the bad samples")
    probe.spin_for(0.3)
    assert len(signals) == 1  # the three bad samples produced nothing
    assert stamp_sec(signals[0]) == pytest.approx(10.3)
    probe.wait_until(lambda: "stamp went backwards" in node.output(), 5.0, "log line")
    out = node.output()
    assert "expected 16 zone names, got 15" in out or "expected 16 contact zones" in out
    assert "non-finite force in zone(s)" in out
    assert "rejected /tactile/contacts sample #3" in out
    node.assert_alive()


def stamp_sec(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
