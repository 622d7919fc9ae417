"""Offered QoS profiles as rosbag2 stores them (ROS-free).

rosbag2 keeps, per topic, the QoS of every publisher it saw: in MCAP channel metadata under
`offered_qos_profiles` as a YAML string, and in metadata.yaml (version 9) as a YAML list. Enum
values are written as the lower-case names Jazzy's rosbag2 uses ("reliable", "transient_local");
the integer codes of older bags are read too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import yaml

INFINITE_SEC, INFINITE_NSEC = 9223372036, 854775807  # rmw's "infinite" duration, split

# rmw enum codes (rmw/types.h), as in version <= 8 bags
HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
               4: "best_available"}
DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
              4: "best_available"}
LIVELINESS = {0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic",
              4: "unknown", 5: "best_available"}


@dataclasses.dataclass(frozen=True)
class QosProfile:
    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    lifespan: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = (INFINITE_SEC, INFINITE_NSEC)
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict:
        def duration(value):
            return {"sec": int(value[0]), "nsec": int(value[1])}
        return {
            "history": self.history, "depth": int(self.depth),
            "reliability": self.reliability, "durability": self.durability,
            "deadline": duration(self.deadline), "lifespan": duration(self.lifespan),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": duration(self.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, d: dict) -> QosProfile:
        def enum(value, names):
            if isinstance(value, int):
                return names.get(value, "unknown")
            return str(value).lower()

        def duration(value):
            return (int(value["sec"]), int(value["nsec"])) if value else (INFINITE_SEC,
                                                                          INFINITE_NSEC)
        return cls(
            history=enum(d.get("history", 3), HISTORY), depth=int(d.get("depth", 0)),
            reliability=enum(d.get("reliability", 3), RELIABILITY),
            durability=enum(d.get("durability", 3), DURABILITY),
            deadline=duration(d.get("deadline")), lifespan=duration(d.get("lifespan")),
            liveliness=enum(d.get("liveliness", 4), LIVELINESS),
            liveliness_lease_duration=duration(d.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(d.get("avoid_ros_namespace_conventions")))


def dump_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """YAML string for MCAP channel metadata ('' for no profiles, as rosbag2 writes)."""
    items = [p.to_dict() for p in profiles]
    if not items:
        return ""
    return yaml.safe_dump(items, sort_keys=False, default_flow_style=False).strip()


def parse_qos_profiles(value) -> list[QosProfile]:
    """From a YAML string (channel metadata, version <= 8 metadata.yaml) or a list (version 9)."""
    if not value:
        return []
    items = yaml.safe_load(value) if isinstance(value, str) else value
    if not isinstance(items, list):
        raise ValueError(f"offered_qos_profiles is not a list: {items!r}")
    return [QosProfile.from_dict(item) for item in items]


def adapt_to_offers(offers: Iterable[QosProfile]) -> tuple[str, str]:
    """(reliability, durability) a recorder should request so it matches every publisher and
    gets the strongest delivery all of them offer, as `ros2 bag record` does: reliable only if
    every publisher is reliable, transient_local only if every publisher is (latched topics)."""
    offers = list(offers)
    if not offers:
        return "reliable", "volatile"
    reliability = ("reliable" if all(o.reliability == "reliable" for o in offers)
                   else "best_effort")
    durability = ("transient_local" if all(o.durability == "transient_local" for o in offers)
                  else "volatile")
    return reliability, durability
