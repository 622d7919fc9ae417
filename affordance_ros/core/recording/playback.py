"""When to republish what (ROS-free): recorded log times -> wall-clock offsets.

A message recorded at log time t plays at (t - t_start) / rate seconds after playback start;
with `clock_period_ns`, /clock ticks carrying the recorded time are interleaved at that period
of recorded time (as `ros2 bag play --clock` does). Looping replays the recording back to back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator

from affordance_ros.core.recording.reader import RecordedMessage


@dataclasses.dataclass(frozen=True, slots=True)
class PlaybackEvent:
    offset: float                       # [s wall] after playback start
    bag_time_ns: int                    # recorded time this event stands for
    message: RecordedMessage | None     # None: a /clock tick


def playback_events(messages: Iterable[RecordedMessage], *, rate: float = 1.0,
                    clock_period_ns: int = 0, start_offset_ns: int = 0,
                    wall_offset: float = 0.0) -> Iterator[PlaybackEvent]:
    """Events of one pass over `messages` (in recording order). The first message (after
    start_offset_ns of recording is skipped) plays at wall_offset."""
    if rate <= 0:
        raise ValueError(f"rate must be positive, not {rate}")
    start = None
    next_clock = None
    for m in messages:
        if start is None:
            first = m.log_time_ns
            start = first + start_offset_ns
            next_clock = start
        if m.log_time_ns < start:
            continue
        if clock_period_ns:
            while next_clock <= m.log_time_ns:
                yield PlaybackEvent(wall_offset + (next_clock - start) * 1e-9 / rate,
                                    next_clock, None)
                next_clock += clock_period_ns
        yield PlaybackEvent(wall_offset + (m.log_time_ns - start) * 1e-9 / rate,
                            m.log_time_ns, m)
