"""Parameters of the session_recorder and session_player nodes (same names in the YAML)."""

from __future__ import annotations

import dataclasses

from affordance_ros.core.common.config import setting


@dataclasses.dataclass
class RecorderConfig:
    output_dir: str = setting("recordings", "parent folder of the bag directory")
    bag_name: str = setting("", "bag directory and file stem; '' = session_<local time>")
    overwrite: bool = setting(False, "replace a recording of the same name")
    topics: tuple[str, ...] = setting((), "exact topic names; empty (and no regex) = all "
                                      "topics")
    regex: str = setting("", "also record topics matching this (re.search)")
    exclude: tuple[str, ...] = setting((), "drop topics matching any of these (re.search)")
    include_hidden_topics: bool = setting(False, "also record names with a '_' token (action "
                                          "internals)")
    max_file_size: int = setting(0, "[bytes] split into a new .mcap file; 0 = never", lo=0)
    max_file_duration: float = setting(0.0, "[s] split into a new .mcap file; 0 = never",
                                       lo=0.0)
    chunk_size: int = setting(524288, "[bytes] MCAP chunk (a crash loses at most the open "
                              "one)", lo=1)
    chunk_interval: float = setting(1.0, "[s] finish a chunk at least this often", lo=0.0)
    compression: str = setting("zstd", "per chunk: zstd, lz4, none")
    queue_depth: int = setting(1000, "keep-last depth of every subscription (1 s at 1 kHz)",
                               lo=1)
    discovery_period: float = setting(0.5, "[s] graph poll for topics that appear later",
                                      lo=0.0)
    status_period: float = setting(10.0, "[s] progress log line; 0 = silent", lo=0.0,
                                   live=True)

    def __post_init__(self):
        if not self.status_period >= 0:
            raise ValueError(f"status_period must be >= 0 (0 = silent), got "
                             f"{self.status_period}")


@dataclasses.dataclass
class PlayerConfig:
    bag: str = setting("", "bag directory or .mcap file")
    rate: float = setting(1.0, "playback speed factor (2 = twice as fast), > 0", lo=0.0)
    loop: bool = setting(False, "start again at the end")
    topics: tuple[str, ...] = setting((), "exact topic names; empty (and no regex) = all "
                                      "recorded")
    regex: str = setting("", "also play topics matching this (re.search)")
    exclude: tuple[str, ...] = setting((), "drop topics matching any of these (re.search), "
                                       "e.g. ['^/perception/objects$'] to re-run perception")
    clock_rate: float = setting(0.0, "[Hz] publish /clock from the recorded times; 0 = off",
                                lo=0.0)
    start_offset: float = setting(0.0, "[s] skip this much of the recording", lo=0.0)
    wait_for_subscribers: float = setting(0.0, "[s] wait (at most) until every topic has a "
                                          "reader", lo=0.0)
    # a reader's side of a match can lag the writer's, and a volatile reader misses what was
    # published before it matched (ros2 bag play --delay)
    delay: float = setting(0.0, "[s] then sleep before playing", lo=0.0)
    queue_depth: int = setting(100, "publisher depth of stream (non-latched) topics", lo=1)
