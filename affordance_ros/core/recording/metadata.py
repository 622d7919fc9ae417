"""rosbag2 bag metadata (`metadata.yaml`, version 9 as Jazzy writes it), ROS-free."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import yaml

from affordance_ros.core.recording.qos import QosProfile, parse_qos_profiles

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
STORAGE_ID = "mcap"


class BagError(RuntimeError):
    """A bag that cannot be written or read (missing, corrupt, unsupported)."""


@dataclasses.dataclass
class TopicInfo:
    name: str
    type: str                     # pkg/msg/Type
    serialization_format: str = "cdr"
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""

    @property
    def latched(self) -> bool:
        """Every publisher offered transient-local durability (a latched topic)."""
        return bool(self.offered_qos_profiles) and all(
            q.durability == "transient_local" for q in self.offered_qos_profiles)


@dataclasses.dataclass
class FileInfo:
    path: str                     # relative to the bag directory
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclasses.dataclass
class BagMetadata:
    topics: dict[str, TopicInfo] = dataclasses.field(default_factory=dict)
    message_counts: dict[str, int] = dataclasses.field(default_factory=dict)
    files: list[FileInfo] = dataclasses.field(default_factory=list)
    starting_time_ns: int = 0
    duration_ns: int = 0
    custom_data: dict[str, str] | None = None
    ros_distro: str = dataclasses.field(default_factory=lambda: os.environ.get("ROS_DISTRO",
                                                                               "jazzy"))

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())

    def to_dict(self) -> dict:
        return {"rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": self.message_count,
            "topics_with_message_count": [
                {"topic_metadata": {
                    "name": t.name, "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": [q.to_dict() for q in t.offered_qos_profiles],
                    "type_description_hash": t.type_description_hash},
                 "message_count": int(self.message_counts.get(t.name, 0))}
                for t in self.topics.values()],
            "compression_format": "",  # rosbag2 file/message compression: none (MCAP chunks
            "compression_mode": "",    # carry their own compression)
            "relative_file_paths": [f.path for f in self.files],
            "files": [{"path": f.path,
                       "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                       "duration": {"nanoseconds": int(f.duration_ns)},
                       "message_count": int(f.message_count)} for f in self.files],
            "custom_data": self.custom_data,
            "ros_distro": self.ros_distro,
        }}

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    @classmethod
    def from_yaml(cls, text: str, source: str = "metadata.yaml") -> BagMetadata:
        try:
            info = yaml.safe_load(text)["rosbag2_bagfile_information"]
            if info.get("storage_identifier") != STORAGE_ID:
                raise BagError(f"{source}: storage '{info.get('storage_identifier')}' is not "
                               f"supported (only {STORAGE_ID})")
            topics, counts = {}, {}
            for entry in info.get("topics_with_message_count") or []:
                tm = entry["topic_metadata"]
                topics[tm["name"]] = TopicInfo(
                    name=tm["name"], type=tm["type"],
                    serialization_format=tm.get("serialization_format", "cdr"),
                    offered_qos_profiles=tuple(parse_qos_profiles(
                        tm.get("offered_qos_profiles"))),
                    type_description_hash=tm.get("type_description_hash", "") or "")
                counts[tm["name"]] = int(entry.get("message_count", 0))
            files = [FileInfo(path=f["path"],
                              starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                              duration_ns=int(f["duration"]["nanoseconds"]),
                              message_count=int(f["message_count"]))
                     for f in info.get("files") or []]
            if not files:  # version < 5 bags list only the paths
                files = [FileInfo(path=p) for p in info.get("relative_file_paths") or []]
            return cls(topics=topics, message_counts=counts, files=files,
                       starting_time_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
                       duration_ns=int(info["duration"]["nanoseconds"]),
                       custom_data=info.get("custom_data"),
                       ros_distro=info.get("ros_distro") or "")
        except BagError:
            raise
        except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
            raise BagError(f"{source} is not a valid rosbag2 metadata file: "
                           f"{type(exc).__name__}: {exc}") from None

    @classmethod
    def load(cls, bag_dir: str | os.PathLike) -> BagMetadata:
        path = Path(bag_dir) / METADATA_FILE
        try:
            text = path.read_text()
        except OSError as exc:
            raise BagError(f"cannot read {path}: {exc.strerror or exc}") from None
        return cls.from_yaml(text, str(path))

    def save(self, bag_dir: str | os.PathLike) -> Path:
        """Write metadata.yaml atomically (a crash never leaves half a file)."""
        path = Path(bag_dir) / METADATA_FILE
        tmp = path.with_name(METADATA_FILE + ".tmp")
        tmp.write_text(self.to_yaml())
        os.replace(tmp, path)
        return path
