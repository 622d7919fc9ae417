"""Read rosbag2 MCAP bags (ROS-free): a bag directory, or a single .mcap file.

    for m in open_bag("sessions/run1"):          # RecordedMessage, in recording order
        m.topic, m.type, m.log_time_ns, m.publish_time_ns, m.data   # data: CDR bytes

Files are read sequentially, chunk by chunk, with chunk CRCs checked, so a file that lost its end
(the recorder was killed) still yields every message up to its last complete chunk;
`Bag.truncated` then names it, and recover_bag() rewrites such files with a proper index and
metadata.yaml so other readers (rosbags, mcap's indexed readers, rosbag2) accept them too.
Corrupt data raises BagError naming the file and byte offset. Deserializing needs the message
classes: see affordance_ros.tools.bag (rclpy) or any CDR reader.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path

from mcap.exceptions import EndOfFile
from mcap.records import Channel, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from affordance_ros.core.recording.metadata import (
    METADATA_FILE,
    BagError,
    BagMetadata,
    FileInfo,
    TopicInfo,
)
from affordance_ros.core.recording.qos import parse_qos_profiles
from affordance_ros.core.recording.topics import TopicFilter
from affordance_ros.core.recording.writer import LIBRARY, PROFILE

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclasses.dataclass(frozen=True, slots=True)
class RecordedMessage:
    topic: str
    type: str             # pkg/msg/Type ('' if the file has no schema for it)
    log_time_ns: int      # when the recorder received it
    publish_time_ns: int  # when the publisher sent it (DDS source timestamp)
    data: bytes           # the CDR bytes as published


@dataclasses.dataclass
class TruncatedFile:
    path: Path
    readable_bytes: int   # the complete records end here
    size: int


def is_finished_mcap(path: Path) -> bool:
    """Ends with the footer magic: the writer finished it (an index and summary exist)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() < 2 * len(MCAP_MAGIC):
                return False
            f.seek(-len(MCAP_MAGIC), os.SEEK_END)
            return f.read() == MCAP_MAGIC
    except OSError:
        return False


def _numbered(path: Path) -> tuple[str, int]:
    m = re.fullmatch(r"(.*)_(\d+)\.mcap", path.name)
    return (m.group(1), int(m.group(2))) if m else (path.stem, -1)


class Bag:
    """A recorded session: metadata (if any) and its files, iterable as RecordedMessage."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.metadata: BagMetadata | None = None
        self.truncated: list[TruncatedFile] = []
        if not self.path.exists():
            raise BagError(f"no bag at {self.path}")
        if self.path.is_dir():
            self.files = self._directory_files()
        else:
            self.files = [self.path]
        for f in self.files:
            _check_magic(f)
        self._topics: dict[str, TopicInfo] | None = None

    def _directory_files(self) -> list[Path]:
        on_disk = sorted(self.path.glob("*.mcap"), key=_numbered)
        if (self.path / METADATA_FILE).exists():
            self.metadata = BagMetadata.load(self.path)
            listed = [self.path / Path(f.path).name for f in self.metadata.files]
            missing = [p.name for p in listed if not p.exists()]
            if missing:
                raise BagError(f"bag {self.path}: {METADATA_FILE} lists files that are "
                               f"missing: {', '.join(missing)}")
            # files the metadata does not list yet: written after the last split before a crash
            last = max((_numbered(p)[1] for p in listed), default=-1)
            stems = {_numbered(p)[0] for p in listed}
            extra = [p for p in on_disk if p not in listed and _numbered(p)[0] in stems
                     and _numbered(p)[1] > last]
            return listed + extra
        if not on_disk:
            raise BagError(f"bag directory {self.path} holds no {METADATA_FILE} and no .mcap "
                           f"file")
        return on_disk

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo (type, offered QoS), from metadata.yaml and the files."""
        if self._topics is None:
            topics = dict(self.metadata.topics) if self.metadata else {}
            if self.metadata is None or len(self.files) > len(self.metadata.files):
                for path in self.files:
                    for info in _scan_channels(path):
                        topics.setdefault(info.name, info)
            self._topics = topics
        return self._topics

    def messages(self, topics: Iterable[str] | None = None,
                 exclude: Iterable[str] = ()) -> Iterator[RecordedMessage]:
        """Messages of the given topics (None = all) minus those matching an exclude regex."""
        selection = TopicFilter.create(topics or (), "", exclude)
        if topics is not None and not selection.topics:
            return
        self.truncated = []
        for path in self.files:
            yield from self._file_messages(path, selection)

    __iter__ = messages

    def _file_messages(self, path: Path, selection: TopicFilter) -> Iterator[RecordedMessage]:
        known = self.metadata.topics if self.metadata else {}
        for record, schemas, channels in _records(path, self.truncated):
            if not isinstance(record, Message):
                continue
            channel = channels.get(record.channel_id)
            if channel is None:
                raise BagError(f"{path}: message on unknown channel {record.channel_id}")
            if not selection.accepts(channel.topic):
                continue
            schema = schemas.get(channel.schema_id)
            type_name = schema.name if schema else getattr(known.get(channel.topic), "type", "")
            yield RecordedMessage(channel.topic, type_name, record.log_time,
                                  record.publish_time, record.data)


def open_bag(path: str | os.PathLike) -> Bag:
    """A bag directory (metadata.yaml + .mcap files) or one .mcap file; BagError if it is not
    one. Iterating it yields RecordedMessage in recording order."""
    return Bag(path)


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None,
                  exclude: Iterable[str] = ()) -> Iterator[RecordedMessage]:
    return open_bag(path).messages(topics, exclude)


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc.strerror or exc}") from None
    if head != MCAP_MAGIC:
        raise BagError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")


def _records(path: Path, truncated: list[TruncatedFile]):
    """(record, schemas, channels) for every record of a file, chunks opened; stops at a cut."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        reader = StreamReader(f, validate_crcs=True, record_size_limit=size)
        last_good = 0
        try:
            for record in reader.records:
                if isinstance(record, Header) and record.profile != PROFILE:
                    raise BagError(f"{path}: MCAP profile '{record.profile}' is not "
                                   f"'{PROFILE}' (not a rosbag2 recording)")
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                yield record, schemas, channels
                last_good = f.tell()
        except EndOfFile:
            truncated.append(TruncatedFile(path, last_good, size))
        except BagError:
            raise
        except Exception as exc:  # CRC, decompression, record decoding: untrusted bytes
            # mcap's stream returns short reads at the end of the file: a record cut there
            # fails in whatever parses it next, so "reached the end" is what tells a cut
            if f.tell() >= size or "exceeds limit" in str(exc):
                truncated.append(TruncatedFile(path, last_good, size))
                return
            raise BagError(f"{path}: corrupt MCAP data after byte {last_good}: "
                           f"{type(exc).__name__}: {exc}") from None


def _scan_channels(path: Path) -> list[TopicInfo]:
    found = {}
    for record, schemas, _ in _records(path, []):
        if isinstance(record, Channel) and record.topic not in found:
            schema = schemas.get(record.schema_id)
            found[record.topic] = TopicInfo(
                name=record.topic, type=schema.name if schema else "",
                serialization_format=record.message_encoding,
                offered_qos_profiles=tuple(parse_qos_profiles(
                    record.metadata.get("offered_qos_profiles", ""))),
                type_description_hash=record.metadata.get("topic_type_hash", ""))
    return list(found.values())


def recover_bag(path: str | os.PathLike) -> tuple[BagMetadata, list[TruncatedFile]]:
    """Make a bag left by a crash whole again (like `ros2 bag reindex`): rewrite every file
    that lost its end with what it still holds (complete chunks), then write metadata.yaml
    from the files. Returns the new metadata and the files that were cut."""
    bag_dir = Path(path)
    if not bag_dir.is_dir():
        raise BagError(f"recover needs a bag directory, not {bag_dir}")
    bag = Bag(bag_dir)
    cut: list[TruncatedFile] = []
    for file in bag.files:
        if not is_finished_mcap(file):
            cut.extend(_rewrite(file))
    metadata = BagMetadata(custom_data=bag.metadata.custom_data if bag.metadata else None)
    end = 0
    for file in bag.files:
        info = FileInfo(path=file.name)
        for record, schemas, channels in _records(file, []):
            if isinstance(record, Channel) and record.topic not in metadata.topics:
                schema = schemas.get(record.schema_id)
                metadata.topics[record.topic] = TopicInfo(
                    name=record.topic, type=schema.name if schema else "",
                    offered_qos_profiles=tuple(parse_qos_profiles(
                        record.metadata.get("offered_qos_profiles", ""))),
                    type_description_hash=record.metadata.get("topic_type_hash", ""))
                metadata.message_counts[record.topic] = 0
            elif isinstance(record, Message):
                topic = channels[record.channel_id].topic
                metadata.message_counts[topic] += 1
                t = record.log_time
                if info.message_count == 0:
                    info.starting_time_ns, info_end = t, t
                info.starting_time_ns = min(info.starting_time_ns, t)
                info_end = max(info_end, t)
                info.duration_ns = info_end - info.starting_time_ns
                info.message_count += 1
                if metadata.message_count == 1:
                    metadata.starting_time_ns = t
                metadata.starting_time_ns = min(metadata.starting_time_ns, t)
                end = max(end, t)
        metadata.files.append(info)
    metadata.duration_ns = end - metadata.starting_time_ns if metadata.message_count else 0
    metadata.save(bag_dir)
    return metadata, cut


def _rewrite(path: Path) -> list[TruncatedFile]:
    cut: list[TruncatedFile] = []
    tmp = path.with_name(path.name + ".recovering")
    with open(tmp, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library=LIBRARY + " (recovered)")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for record, _, _ in _records(path, cut):
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    record.metadata)
            elif isinstance(record, Message):
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   record.data, record.publish_time, record.sequence)
        writer.finish()
    os.replace(tmp, path)
    return cut
