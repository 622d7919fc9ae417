"""tactile_preprocessor: /tactile/contacts -> /tactile/signal (every sample),
/tactile/signal_throttle (the newest sample at most `throttle_rate` times a second of sample
time, for nodes that need only the current touch) and /tactile/touch_state (each change).
Thin adapter around core.perception.tactile.TouchPerception."""

from __future__ import annotations

import sys

from rclpy.node import Node
from std_srvs.srv import Trigger

from affordance_interfaces.msg import TactileContacts, TouchSignal, TouchState
from affordance_ros.core.perception.tactile import TactileConfig, TactileInputError, TouchPerception
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    run_node,
    sec_to_stamp,
    stamp_to_sec,
    stream_qos,
)


class TactilePreprocessor(Node):
    def __init__(self):
        super().__init__("tactile_preprocessor")
        config = declare_config(self, TactileConfig)
        depth = declare_setting(self, "qos_depth", 1000, "keep-last depth of the reliable "
                                "/tactile/signal and /tactile/touch_state writers (and the "
                                "/tactile/contacts reader)", lo=1, hi=100000)
        # readers of the current touch only (affordance_learner, explorer): every 240 Hz
        # sample would cost each a fifth of a core in rclpy's executor
        self.throttle_rate = declare_setting(
            self, "throttle_rate", 20.0, "[Hz of sample time] /tactile/signal_throttle: the "
            "newest sample at most this often, and the first after a reset (0 = not published)",
            lo=0.0, hi=10000.0)
        self.perception = TouchPerception(config)
        self.live = LiveParameters(self)
        self.live.config(config, self.perception.reconfigure)
        self.rejected = 0
        qos = stream_qos(depth)
        self.signal_pub = self.create_publisher(TouchSignal, "/tactile/signal", qos)
        self.state_pub = self.create_publisher(TouchState, "/tactile/touch_state", qos)
        self.throttle_pub = self.create_publisher(TouchSignal, "/tactile/signal_throttle",
                                                  stream_qos(10))
        self.throttled_at = None  # sample time of the last /tactile/signal_throttle message
        self.create_subscription(TactileContacts, "/tactile/contacts", self.on_contacts,
                                 stream_qos(depth))
        self.create_service(Trigger, "~/reset", self.on_reset)
        self.get_logger().info(
            f"touch perception: N={config.window_size} sigma={config.sigma} "
            f"threshold={config.threshold} onf_duration={config.onf_duration}s")

    def on_contacts(self, msg: TactileContacts) -> None:
        try:
            sample = self.perception.process(stamp_to_sec(msg.header.stamp), msg.contact,
                                             msg.force, msg.zone_names)
        except TactileInputError as exc:
            self.rejected += 1
            self.get_logger().error(f"rejected /tactile/contacts sample #{self.rejected}: {exc}")
            return
        out = TouchSignal(header=msg.header, raw=sample.raw, convolved=sample.convolved,
                          binary=sample.binary, touch_state=int(sample.touch_state),
                          segment_duration=sample.segment_duration,
                          palm_contact=sample.palm_contact)
        self.signal_pub.publish(out)
        if self.throttle_rate > 0:
            t = stamp_to_sec(msg.header.stamp)
            last = self.throttled_at
            if last is None or t >= last + 1.0 / self.throttle_rate or t < last:
                self.throttle_pub.publish(out)
                self.throttled_at = t
        for tr in sample.transitions:
            state = TouchState(state=int(tr.state), previous_state=int(tr.previous_state),
                               segment_start=sec_to_stamp(tr.segment_start))
            state.header.stamp = sec_to_stamp(tr.decided_at)
            state.header.frame_id = msg.header.frame_id
            self.state_pub.publish(state)
            self.get_logger().debug(f"touch state {tr.previous_state.name} -> {tr.state.name}")

    def on_reset(self, request, response):
        self.perception.reset()
        self.throttled_at = None  # the next sample goes out at once
        response.success = True
        response.message = "touch perception reset"
        return response


def main(args=None) -> int:
    return run_node(TactilePreprocessor, args)


if __name__ == "__main__":
    sys.exit(main())
