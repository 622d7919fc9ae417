"""session_player: republishes a recorded session on its original topics with the original
timing (scaled by `rate`), optionally looping, filtered by topic, publishing /clock from the
recorded times when asked. Thin adapter around core.recording (reader + playback schedule).

Publishers take the recorded QoS: latched topics (every recorded publisher offered
transient-local) are republished transient-local, so late subscribers still get them; the raw
CDR bytes are published as they were recorded (no deserialization).

    session_player recordings/run1 --rate 2 --exclude '^/perception/objects$'
    scripts/ros2run affordance_ros session_player --ros-args -p bag:=recordings/run1 -p loop:=true
"""

from __future__ import annotations

import argparse
import sys

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter

from affordance_ros.core.common.pacing import Pacer
from affordance_ros.core.recording import BagError, TopicFilter, adapt_to_offers, open_bag
from affordance_ros.core.recording.config import PlayerConfig
from affordance_ros.core.recording.playback import playback_events
from affordance_ros.nodes.bag_io import MessageTypeError, message_class, qos_request
from affordance_ros.nodes.common import (
    ACK_TIMEOUT,
    SetupError,
    declare_config,
    run_node,
    wait_for_acks,
)


class SessionPlayer(Node):
    def __init__(self, overrides: list[Parameter] | None = None):
        super().__init__("session_player", parameter_overrides=overrides or [])
        self.config = cfg = declare_config(self, PlayerConfig)
        log = self.get_logger()
        self.failed = False
        if not cfg.bag:
            log.fatal("no bag given: session_player <bag> or -p bag:=<dir or .mcap>")
            raise SetupError("no bag")
        if cfg.rate <= 0:
            log.fatal(f"rate must be positive, not {cfg.rate}")
            raise SetupError("bad rate")
        if cfg.delay < 0:
            log.fatal(f"delay must be >= 0 s, not {cfg.delay}")
            raise SetupError("bad delay")
        try:
            self.selection = TopicFilter.create(cfg.topics, cfg.regex, cfg.exclude)
            self.bag = open_bag(cfg.bag)
            topics = self.bag.topics
        except (BagError, ValueError) as exc:
            log.fatal(f"cannot play {cfg.bag}: {exc}")
            raise SetupError(str(exc)) from None
        self.publishers_by_topic = {}
        for name, info in sorted(topics.items()):
            if not self.selection.accepts(name):
                continue
            if name == "/clock" and cfg.clock_rate > 0:
                log.warning("not replaying the recorded /clock: publishing /clock from the "
                            "recorded times instead (clock_rate > 0)")
                continue
            try:
                msg_class = message_class(info.type)
            except MessageTypeError as exc:
                log.error(f"cannot play {name}: {exc}")
                continue
            reliability, durability = adapt_to_offers(info.offered_qos_profiles)
            depth = 1 if durability == "transient_local" else cfg.queue_depth
            self.publishers_by_topic[name] = self.create_publisher(
                msg_class, name, qos_request(reliability, durability, depth))
            log.info(f"playing {name} ({info.type}, {reliability}, {durability})")
        if not self.publishers_by_topic:
            log.fatal(f"nothing to play: no recorded topic of {cfg.bag} is selected and "
                      f"installed (recorded: {', '.join(sorted(topics)) or 'none'})")
            raise SetupError("no topics")
        self.clock_pub = None
        if cfg.clock_rate > 0:
            from rosgraph_msgs.msg import Clock

            self.clock_pub = self.create_publisher(Clock, "/clock", qos_request(
                "reliable", "volatile", 10))

    def _wait_for_subscribers(self) -> None:
        timeout = self.config.wait_for_subscribers
        if timeout <= 0:
            return
        counts = self.bag.metadata.message_counts if self.bag.metadata else {}
        pubs = [p for name, p in self.publishers_by_topic.items() if counts.get(name, 1) > 0]
        end = self.get_clock().now() + Duration(seconds=timeout)
        while self.context.ok() and any(p.get_subscription_count() == 0 for p in pubs):
            if self.get_clock().now() > end:
                lonely = [p.topic_name for p in pubs if p.get_subscription_count() == 0]
                self.get_logger().warning(f"starting without subscribers on "
                                          f"{', '.join(lonely)}")
                return
            rclpy.spin_once(self, timeout_sec=0.05)

    def _sleep(self, seconds: float) -> None:
        end = self.get_clock().now() + Duration(seconds=max(0.0, seconds))
        while self.context.ok() and self.get_clock().now() < end:
            rclpy.spin_once(self, timeout_sec=0.05)

    def play(self) -> None:
        cfg = self.config
        log = self.get_logger()
        self._wait_for_subscribers()
        self._sleep(cfg.delay)
        pacer = Pacer(should_stop=lambda: not self.context.ok())
        clock_period = int(1e9 / cfg.clock_rate) if cfg.clock_rate > 0 else 0
        if self.clock_pub is not None:
            from rosgraph_msgs.msg import Clock
        published, passes, offset = 0, 0, 0.0
        try:
            while True:
                last = offset
                for event in playback_events(
                        self.bag.messages(list(self.publishers_by_topic)), rate=cfg.rate,
                        clock_period_ns=clock_period, start_offset_ns=int(cfg.start_offset * 1e9),
                        wall_offset=offset):
                    if not pacer.wait(event.offset):
                        return
                    last = event.offset
                    if event.message is None:
                        sec, nsec = divmod(event.bag_time_ns, 1_000_000_000)
                        clock = Clock()
                        clock.clock.sec, clock.clock.nanosec = sec, nsec
                        self.clock_pub.publish(clock)
                    else:
                        self.publishers_by_topic[event.message.topic].publish(event.message.data)
                        published += 1
                passes += 1
                for cut in self.bag.truncated:
                    log.warning(f"{cut.path.name} ends early (a crash?): played its first "
                                f"{cut.readable_bytes} of {cut.size} bytes")
                if not cfg.loop or published == 0:
                    break
                offset = last + 1e-3
        except BagError as exc:
            log.error(f"playback stopped: {exc}")
            self.failed = True
        finally:
            log.info(f"played {published} messages in {pacer.elapsed():.1f} s ({passes} "
                     f"pass(es), rate {cfg.rate:g}, max lag {pacer.max_lag * 1e3:.1f} ms)")
        # reliable subscribers get the last messages before the publishers go away
        missing = wait_for_acks(self, self.publishers_by_topic.values())
        if missing:
            log.warning(f"not every subscriber acknowledged the last messages of "
                        f"{', '.join(missing)} within {ACK_TIMEOUT:g} s")


def parse_cli(argv: list[str]) -> list[Parameter]:
    """Command-line options (the non-ROS arguments) as parameter overrides."""
    parser = argparse.ArgumentParser(
        prog="session_player", description="Republish a recorded session (rosbag2 MCAP).")
    parser.add_argument("bag", nargs="?", help="bag directory or .mcap file")
    parser.add_argument("-r", "--rate", type=float, help="speed factor (default 1)")
    parser.add_argument("-l", "--loop", action="store_true", default=None)
    parser.add_argument("--topics", nargs="+", help="exact topic names to play")
    parser.add_argument("--regex", help="also play topics matching this")
    parser.add_argument("-x", "--exclude", nargs="+", help="regexes of topics not to play")
    parser.add_argument("--clock", type=float, metavar="HZ",
                        help="publish /clock from the recorded times at HZ")
    parser.add_argument("--start-offset", type=float, metavar="SEC")
    parser.add_argument("--wait-for-subscribers", type=float, metavar="SEC")
    parser.add_argument("-d", "--delay", type=float, metavar="SEC",
                        help="sleep before playing (after --wait-for-subscribers)")
    args = parser.parse_args(argv)
    mapping = {"bag": args.bag, "rate": args.rate, "loop": args.loop, "topics": args.topics,
               "regex": args.regex, "exclude": args.exclude, "clock_rate": args.clock,
               "start_offset": args.start_offset,
               "wait_for_subscribers": args.wait_for_subscribers, "delay": args.delay}
    return [Parameter(k, value=v) for k, v in mapping.items() if v is not None]


def main(args=None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = sys.argv if args is None else args
    overrides = parse_cli(remove_ros_args(argv)[1:])
    nodes: list[SessionPlayer] = []

    def factory():
        nodes.append(SessionPlayer(overrides))
        return nodes[-1]

    if run_node(factory, argv, spin=lambda node: node.play()):
        return 1  # the setup failed (logged)
    return 1 if nodes and nodes[-1].failed else 0


if __name__ == "__main__":
    sys.exit(main())
