"""rosbag2-compatible MCAP bag writer (ROS-free: takes CDR bytes, writes a bag directory).

    with BagWriter("sessions/run1", max_file_size=500_000_000) as bag:
        bag.add_topic("/tactile/signal", "affordance_interfaces/msg/TouchSignal", [qos])
        bag.write("/tactile/signal", cdr_bytes, log_time_ns, publish_time_ns)

Layout, as `ros2 bag record -s mcap` makes it: `<dir>/<name>_0.mcap`, `<name>_1.mcap`, ... and
`<dir>/metadata.yaml`. Each file: profile `ros2`, one `ros2msg` schema per type (definition with
its dependencies), one `cdr` channel per topic with `offered_qos_profiles` metadata, messages
with log and publish times, and a `rosbag2` metadata record. Every file is self-contained (a
split re-registers all schemas and channels).

Crash safety: messages are grouped into chunks that the writer finishes (compresses, writes and
hands to the OS) when `chunk_size` bytes or `chunk_interval` seconds of log time have
accumulated, or on flush(). After a SIGKILL every finished chunk stays readable (reader.py reads
the prefix; recover_bag() rewrites it with an index). Default 512 KiB / 1 s: a crash loses at
most ~1 s of data, while chunks stay large enough for compression and a small index (rosbag2's
own default chunk is 768 KiB). The metadata.yaml is rewritten at every split and at close.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterable
from pathlib import Path

from mcap.writer import CompressionType, Writer

from affordance_ros.core.recording.metadata import (
    METADATA_FILE,
    BagError,
    BagMetadata,
    FileInfo,
    TopicInfo,
)
from affordance_ros.core.recording.msgdefs import message_definition
from affordance_ros.core.recording.qos import QosProfile, dump_qos_profiles

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
LIBRARY = "affordance_ros session_recorder (mcap-python)"
_MESSAGE_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, seq, two times
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE, "": CompressionType.NONE}


class TopicTypeError(BagError):
    """A topic was added again with a different type."""


def bag_file_name(bag_name: str, index: int) -> str:
    return f"{bag_name}_{index}.mcap"


class BagWriter:
    def __init__(self, path: str | os.PathLike, *, max_file_size: int = 0,
                 max_file_duration: float = 0.0, chunk_size: int = 512 * 1024,
                 chunk_interval: float = 1.0, compression: str = "zstd",
                 overwrite: bool = False,
                 definition_source: Callable[[str], str] = message_definition,
                 custom_data: dict[str, str] | None = None):
        """path: the bag directory (created; must not hold a bag unless overwrite).
        max_file_size [bytes] / max_file_duration [s of log time]: split into a new file when
        reached (0 = never). chunk_size [bytes, uncompressed] / chunk_interval [s]: finish a chunk
        when either is reached. compression: 'zstd', 'lz4' or 'none' (per MCAP chunk)."""
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of zstd, lz4, none, not '{compression}'")
        if chunk_size <= 0 or chunk_interval <= 0:
            raise ValueError("chunk_size and chunk_interval must be positive")
        self.path = Path(path)
        self.name = self.path.name
        self.max_file_size = int(max_file_size)
        self.max_file_duration_ns = int(max_file_duration * 1e9)
        self.chunk_size = int(chunk_size)
        self.chunk_interval_ns = int(chunk_interval * 1e9)
        self._compression = _COMPRESSION[compression]
        self._definitions = definition_source
        self._prepare_directory(overwrite)
        self.metadata = BagMetadata(custom_data=custom_data)
        self._definition_text: dict[str, str] = {}  # type -> ros2msg text ('' = unknown)
        self._writer: Writer | None = None
        self._stream = None
        self._file: FileInfo | None = None
        self._file_start_ns: int | None = None
        self._file_end_ns = 0
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._pending = 0          # bytes in the chunk being built
        self._chunk_start_ns: int | None = None
        self._end_ns = 0
        self._closed = False
        self.bytes_written = 0     # data bytes (CDR payloads) written
        self._open_file()

    # -- setup ------------------------------------------------------------------------------
    def _prepare_directory(self, overwrite: bool) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise BagError(f"cannot create bag directory {self.path}: a file of that name "
                           f"exists")
        if self.path.is_dir():
            ours = [p for p in self.path.iterdir()
                    if p.name == METADATA_FILE
                    or re.fullmatch(re.escape(self.name) + r"_\d+\.mcap", p.name)]
            others = [p for p in self.path.iterdir() if p not in ours]
            if ours and not overwrite:
                raise BagError(f"bag directory {self.path} already holds a recording "
                               f"({', '.join(sorted(p.name for p in ours))}); choose another "
                               f"name or set overwrite")
            if others and not ours:
                raise BagError(f"bag directory {self.path} exists and is not empty")
            for p in ours:
                p.unlink()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = self.path / ".write_test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise BagError(f"cannot create bag directory {self.path}: "
                           f"{exc.strerror or exc}") from None

    def _open_file(self) -> None:
        index = len(self.metadata.files)
        name = bag_file_name(self.name, index)
        try:
            self._stream = open(self.path / name, "wb")
        except OSError as exc:
            raise BagError(f"cannot write {self.path / name}: {exc.strerror or exc}") from None
        # chunk_size is ours to enforce (see flush()), so the mcap writer never cuts a chunk
        # without also flushing the stream to the OS
        self._writer = Writer(self._stream, chunk_size=2**62, compression=self._compression)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._file = FileInfo(path=name)
        self.metadata.files.append(self._file)
        self._file_start_ns = None
        self._file_end_ns = 0
        self._channels.clear()
        self._schemas.clear()
        for topic in self.metadata.topics.values():  # each file is self-contained
            self._register(topic)

    def _register(self, topic: TopicInfo) -> None:
        schema_id = self._schemas.get(topic.type)
        if schema_id is None:
            text = self._definition_text[topic.type]
            # no definition: schema 0 (= none), as MCAP allows; readers then cannot decode it
            schema_id = (self._writer.register_schema(topic.type, SCHEMA_ENCODING,
                                                      text.encode()) if text else 0)
            self._schemas[topic.type] = schema_id
        metadata = {"offered_qos_profiles": dump_qos_profiles(topic.offered_qos_profiles)}
        if topic.type_description_hash:
            metadata["topic_type_hash"] = topic.type_description_hash
        self._channels[topic.name] = self._writer.register_channel(
            topic.name, MESSAGE_ENCODING, schema_id, metadata)

    # -- public API -------------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, TopicInfo]:
        return self.metadata.topics

    @property
    def message_counts(self) -> dict[str, int]:
        return self.metadata.message_counts

    @property
    def message_count(self) -> int:
        return self.metadata.message_count

    @property
    def file_paths(self) -> list[Path]:
        return [self.path / f.path for f in self.metadata.files]

    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Iterable[QosProfile] = (),
                  type_description_hash: str = "", definition: str | None = None) -> TopicInfo:
        """Declare a topic before writing to it. definition: the ros2msg text; None = look it
        up (MessageDefinitionError if not installed; pass '' to record without a schema)."""
        self._check_open()
        known = self.metadata.topics.get(name)
        if known is not None:
            if known.type != type_name:
                raise TopicTypeError(f"topic {name} is recorded as {known.type}, not "
                                     f"{type_name}")
            return known
        if definition is None and type_name not in self._definition_text:
            definition = self._definitions(type_name)  # may raise MessageDefinitionError
        if type_name not in self._definition_text:
            self._definition_text[type_name] = definition or ""
        topic = TopicInfo(name=name, type=type_name,
                          offered_qos_profiles=tuple(offered_qos_profiles),
                          type_description_hash=type_description_hash)
        self.metadata.topics[name] = topic
        self.metadata.message_counts.setdefault(name, 0)
        self._register(topic)
        return topic

    def update_offered_qos(self, name: str, offered_qos_profiles: Iterable[QosProfile]) -> None:
        """Publishers that appeared later: metadata.yaml lists them (channels keep the first)."""
        topic = self.metadata.topics[name]
        topic.offered_qos_profiles = tuple(offered_qos_profiles)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        self._check_open()
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(f"topic {topic} was not added to the bag (add_topic first)")
        log_time_ns = int(log_time_ns)
        if self._file_start_ns is not None and self._file.message_count and (
                (self.max_file_duration_ns
                 and log_time_ns - self._file_start_ns >= self.max_file_duration_ns)
                or (self.max_file_size and self._file_size() >= self.max_file_size)):
            self.split()
            channel = self._channels[topic]
        seq = self._sequence.get(topic, 0) + 1
        self._sequence[topic] = seq
        self._writer.add_message(channel, log_time_ns, data,
                                 log_time_ns if publish_time_ns is None else int(publish_time_ns),
                                 sequence=seq & 0xFFFFFFFF)
        self._pending += len(data) + _MESSAGE_RECORD_OVERHEAD
        self.bytes_written += len(data)
        self._file_start_ns = (log_time_ns if self._file_start_ns is None
                               else min(self._file_start_ns, log_time_ns))
        self._file.starting_time_ns = self._file_start_ns
        self._file_end_ns = max(self._file_end_ns, log_time_ns)
        self._file.duration_ns = self._file_end_ns - self._file_start_ns
        self._file.message_count += 1
        self.metadata.message_counts[topic] += 1
        if self.metadata.message_count == 1:
            self.metadata.starting_time_ns = log_time_ns
        self.metadata.starting_time_ns = min(self.metadata.starting_time_ns, log_time_ns)
        self._end_ns = max(self._end_ns, log_time_ns)
        self.metadata.duration_ns = self._end_ns - self.metadata.starting_time_ns
        if self._chunk_start_ns is None:
            self._chunk_start_ns = log_time_ns
        if (self._pending >= self.chunk_size
                or log_time_ns - self._chunk_start_ns >= self.chunk_interval_ns):
            self.flush()

    def flush(self) -> None:
        """Finish the chunk in progress and hand it to the OS: from now on it survives a crash
        of this process. Call it periodically when messages may stop arriving."""
        if self._closed or self._writer is None:
            return
        if self._pending:
            self._writer.flush()
            self._pending = 0
            self._chunk_start_ns = None

    def split(self) -> None:
        """Finish the current file and continue in the next one (<name>_<i+1>.mcap)."""
        self._check_open()
        self._finish_file()
        self.metadata.save(self.path)
        self._open_file()

    def close(self) -> BagMetadata:
        """Finish the last file and write metadata.yaml; safe to call twice."""
        if not self._closed:
            self._finish_file()
            self._closed = True
            self.metadata.save(self.path)
        return self.metadata

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is closed")

    def _file_size(self) -> int:
        return self._stream.tell() + self._pending

    def _finish_file(self) -> None:
        self.flush()
        # rosbag2 puts the bag's metadata into each file as well
        self._writer.add_metadata("rosbag2", {"serialized_metadata": self.metadata.to_yaml()})
        self._writer.finish()
        self._stream.close()
        self._writer = None
