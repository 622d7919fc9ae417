"""wait_for_acks (explorer and session_player before they exit): a live reliable subscriber
acknowledges within ACK_TIMEOUT, a frozen one is reported, and the deadline is shared."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph

pytest.importorskip("rclpy")


def test_acks_from_a_live_subscriber_and_a_frozen_one(launch, probe):
    from std_msgs.msg import String

    from affordance_ros.nodes.common import ACK_TIMEOUT, stream_qos, wait_for_acks

    sink = launch("string_sink", command=[sys.executable,
                                          str(Path(__file__).with_name("string_sink.py"))])
    pubs = [probe.node.create_publisher(String, "/ack_probe", stream_qos(100))
            for _ in range(2)]
    for pub in pubs:
        probe.wait_for_subscribers(pub, timeout=15.0)
    probe.spin_for(0.5)
    for round_ in range(3):  # at different phases of the writers' heartbeat
        for pub in pubs:
            pub.publish(String(data=f"round {round_}"))
        start = time.monotonic()
        assert wait_for_acks(probe.node, pubs) == []
        assert time.monotonic() - start < ACK_TIMEOUT
        probe.spin_for(0.4)

    sink.proc.send_signal(signal.SIGSTOP)  # matched but no longer acknowledging
    try:
        for pub in pubs:
            pub.publish(String(data="unanswered"))
        start = time.monotonic()
        assert wait_for_acks(probe.node, pubs, timeout=1.5) == ["/ack_probe", "/ack_probe"]
        assert time.monotonic() - start < 2.5  # one deadline for both, not 1.5 s each
    finally:
        sink.proc.send_signal(signal.SIGCONT)
    # resumed, it acknowledges what it missed: the sink is live again before it is stopped
    assert wait_for_acks(probe.node, pubs) == []
