"""Parameters of the session_recorder and session_player nodes (same names in the YAML)."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class RecorderConfig:
    output_dir: str = "recordings"     # parent folder of the bag directory
    bag_name: str = ""                 # bag directory and file stem; "" = session_<local time>
    overwrite: bool = False            # replace a recording of the same name
    topics: tuple[str, ...] = ()       # exact names; empty (and no regex) = all topics
    regex: str = ""                    # also record topics matching this (re.search)
    exclude: tuple[str, ...] = ()      # drop topics matching any of these (re.search)
    include_hidden_topics: bool = False  # names with a '_' token (action internals)
    max_file_size: int = 0             # [bytes] split into a new .mcap file; 0 = never
    max_file_duration: float = 0.0     # [s] split into a new .mcap file; 0 = never
    chunk_size: int = 524288           # [bytes] MCAP chunk (crash loses at most the open one)
    chunk_interval: float = 1.0        # [s] finish a chunk at least this often
    compression: str = "zstd"          # per chunk: zstd, lz4, none
    queue_depth: int = 1000            # keep-last depth of every subscription (1 s at 1 kHz)
    discovery_period: float = 0.5      # [s] graph poll for topics that appear later
    status_period: float = 10.0        # [s] progress log line; 0 = silent


@dataclasses.dataclass
class PlayerConfig:
    bag: str = ""                      # bag directory or .mcap file
    rate: float = 1.0                  # playback speed factor (2 = twice as fast)
    loop: bool = False                 # start again at the end
    topics: tuple[str, ...] = ()       # exact names; empty (and no regex) = all recorded
    regex: str = ""
    exclude: tuple[str, ...] = ()      # e.g. ["^/perception/objects$"] to re-run perception
    clock_rate: float = 0.0            # [Hz] publish /clock from the recorded times; 0 = off
    start_offset: float = 0.0          # [s] skip this much of the recording
    wait_for_subscribers: float = 0.0  # [s] wait (at most) until every topic has a reader
    # [s] then sleep before playing: a reader's side of a match can lag the writer's, and a
    # volatile reader misses what was published before it matched (ros2 bag play --delay)
    delay: float = 0.0
    queue_depth: int = 100             # publisher depth of stream (non-latched) topics
