"""session_recorder: records topics as the raw CDR their publishers sent into a rosbag2-
compatible MCAP bag directory. Thin adapter around core.recording.BagWriter.

Topics: a list, a regex, or all (minus exclusion regexes); the graph is polled every
`discovery_period`, so topics that appear later are picked up. Each subscription requests what
every publisher offers (reliable / transient-local if they all do; otherwise best effort /
volatile), keep-last `queue_depth` deep, and the offered profiles go into the bag's metadata.
SIGINT / SIGTERM finish the open file and write metadata.yaml; after a SIGKILL the complete
chunks stay readable (`python -m affordance_ros.tools.bag recover <dir>` rewrites the rest).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from rclpy.node import Node

from affordance_ros.core.recording import (
    BagError,
    BagWriter,
    MessageDefinitionError,
    TopicFilter,
    adapt_to_offers,
    is_hidden_topic,
)
from affordance_ros.core.recording.config import RecorderConfig
from affordance_ros.nodes.bag_io import MessageTypeError, message_class, qos_from_rclpy, qos_request
from affordance_ros.nodes.common import (
    LiveParameters,
    SetupError,
    declare_config,
    run_node,
    shutdown_logger,
)


class SessionRecorder(Node):
    def __init__(self):
        super().__init__("session_recorder")
        self.config = cfg = declare_config(self, RecorderConfig)
        log = self.get_logger()
        try:
            self.selection = TopicFilter.create(cfg.topics, cfg.regex, cfg.exclude)
        except ValueError as exc:
            log.fatal(f"bad topic selection: {exc}")
            raise SetupError(str(exc)) from None
        name = cfg.bag_name or time.strftime("session_%Y%m%d-%H%M%S")
        try:
            self.writer = BagWriter(
                Path(cfg.output_dir) / name, max_file_size=cfg.max_file_size,
                max_file_duration=cfg.max_file_duration, chunk_size=cfg.chunk_size,
                chunk_interval=cfg.chunk_interval, compression=cfg.compression,
                overwrite=cfg.overwrite)
        except (BagError, ValueError) as exc:
            log.fatal(f"cannot record: {exc}")
            raise SetupError(str(exc)) from None
        self.subscriptions_by_topic = {}
        self._offers: dict[str, list] = {}   # topic -> offered QoS of its publishers
        self.rejected: dict[str, str] = {}   # topic -> reason, logged once
        self.write_errors = 0
        self.start_time = time.monotonic()
        log.info(f"recording to {self.writer.path} ("
                 f"{'all topics' if self.selection.takes_all else 'selected topics'}"
                 f"{', excluding ' + ', '.join(cfg.exclude) if cfg.exclude else ''}; "
                 f"chunks {cfg.chunk_size // 1024} KiB / {cfg.chunk_interval:g} s, "
                 f"{cfg.compression})")
        self.discover()
        self.create_timer(cfg.discovery_period, self.discover)
        # finish chunks while messages stop coming, so a crash loses at most chunk_interval
        self.create_timer(cfg.chunk_interval, self.writer.flush)
        self.status_timer = None
        self._set_status(cfg)
        self.live = LiveParameters(self)
        self.live.config(cfg, self._set_status)

    def _set_status(self, config: RecorderConfig) -> None:
        """The progress line every status_period seconds (0 = silent), from now on."""
        if self.status_timer is not None:
            self.destroy_timer(self.status_timer)
            self.status_timer = None
        self.config = config
        if config.status_period > 0:
            self.status_timer = self.create_timer(config.status_period, self.log_status)

    # -- discovery --------------------------------------------------------------------------
    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.rejected or not self.selection.accepts(topic):
                continue
            if is_hidden_topic(topic) and not self.config.include_hidden_topics:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: nothing to record (yet)
            offers = [qos_from_rclpy(p.qos_profile) for p in publishers]
            if topic in self.subscriptions_by_topic:
                self._check_new_publishers(topic, offers)
                continue
            if len(types) != 1:
                self._reject(topic, f"published with more than one type ({', '.join(types)})")
                continue
            self._subscribe(topic, types[0], offers, str(publishers[0].topic_type_hash))

    def _subscribe(self, topic: str, type_name: str, offers, type_hash: str) -> None:
        log = self.get_logger()
        try:
            msg_class = message_class(type_name)
        except MessageTypeError as exc:
            self._reject(topic, str(exc))
            return
        try:
            self.writer.add_topic(topic, type_name, offers, type_hash)
        except MessageDefinitionError as exc:
            # still recorded (and playable), but readers without the type cannot decode it
            log.warning(f"{topic}: recording without a message definition: {exc}")
            self.writer.add_topic(topic, type_name, offers, type_hash, definition="")
        except BagError as exc:
            self._reject(topic, str(exc))
            return
        reliability, durability = adapt_to_offers(offers)
        qos = qos_request(reliability, durability, self.config.queue_depth)
        write = self.writer.write

        def on_message(data: bytes, info: dict) -> None:
            try:
                write(topic, data, time.time_ns(), info.get("source_timestamp") or None)
            except (OSError, BagError) as exc:
                self.write_errors += 1
                log.error(f"cannot write {topic}: {exc}", throttle_duration_sec=5.0)

        self.subscriptions_by_topic[topic] = self.create_subscription(
            msg_class, topic, on_message, qos, raw=True)
        self._offers[topic] = offers
        log.info(f"recording {topic} ({type_name}, {reliability}, {durability}, "
                 f"{len(offers)} publisher(s))")

    def _check_new_publishers(self, topic: str, offers) -> None:
        if len(offers) == len(self._offers[topic]):
            return
        self._offers[topic] = offers
        self.writer.update_offered_qos(topic, offers)
        reliability, durability = adapt_to_offers(offers)
        sub_qos = self.subscriptions_by_topic[topic].qos_profile
        if reliability != "reliable" and int(sub_qos.reliability) == 1:
            self.get_logger().warning(
                f"{topic}: a best-effort publisher appeared after the subscription was made "
                f"reliable: its messages are not received (they do not match)")

    def _reject(self, topic: str, reason: str) -> None:
        self.rejected[topic] = reason
        self.get_logger().error(f"cannot record {topic}: {reason}")

    # -- status and shutdown ----------------------------------------------------------------
    def log_status(self) -> None:
        w = self.writer
        self.get_logger().info(
            f"{w.message_count} messages on {len(self.subscriptions_by_topic)} topics, "
            f"{w.bytes_written / 1e6:.1f} MB in {len(w.file_paths)} file(s)")

    def close(self) -> None:
        w = self.writer
        try:
            metadata = w.close()
        except (OSError, BagError) as exc:
            shutdown_logger(self).error(f"cannot finish {w.path}: {exc}")
            return
        elapsed = time.monotonic() - self.start_time
        lines = [f"recorded {metadata.message_count} messages ({w.bytes_written / 1e6:.1f} MB) "
                 f"in {elapsed:.1f} s to {w.path}: {', '.join(f.path for f in metadata.files)}"]
        for name in sorted(metadata.topics):
            lines.append(f"  {name}: {metadata.message_counts[name]} "
                         f"({metadata.topics[name].type})")
        missing = [t for t in self.selection.topics if t not in metadata.topics]
        if missing:
            lines.append(f"  never published: {', '.join(missing)}")
        if self.write_errors:
            lines.append(f"  {self.write_errors} messages could not be written")
        shutdown_logger(self).info("\n".join(lines))


def main(args=None) -> int:
    return run_node(SessionRecorder, args)


if __name__ == "__main__":
    sys.exit(main())
