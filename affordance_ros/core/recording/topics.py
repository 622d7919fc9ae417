"""Which topics to record or play (ROS-free)."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable


@dataclasses.dataclass(frozen=True)
class TopicFilter:
    """topics: exact names to take (empty = every topic); regex: a pattern a name must contain
    to be taken ('' = no pattern; with topics, either one suffices); exclude: patterns that drop a
    topic. Patterns use re.search (anchor with ^ and $), as `ros2 bag record -e / -x` do."""

    topics: tuple[str, ...] = ()
    regex: str = ""
    exclude: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "topics", tuple(t for t in self.topics if t))
        object.__setattr__(self, "exclude", tuple(p for p in self.exclude if p))
        try:
            object.__setattr__(self, "_compiled", re.compile(self.regex) if self.regex else None)
            object.__setattr__(self, "_excluded", [re.compile(p) for p in self.exclude])
        except re.error as exc:
            raise ValueError(f"invalid topic pattern '{exc.pattern}': {exc}") from None

    @classmethod
    def create(cls, topics: Iterable[str] = (), regex: str = "",
               exclude: Iterable[str] = ()) -> TopicFilter:
        return cls(tuple(topics), regex, tuple(exclude))

    @property
    def takes_all(self) -> bool:
        return not self.topics and not self.regex

    def accepts(self, name: str) -> bool:
        if any(p.search(name) for p in self._excluded):
            return False
        if self.takes_all:
            return True
        return name in self.topics or bool(self._compiled and self._compiled.search(name))


def is_hidden_topic(name: str) -> bool:
    """ROS hidden names (a token starting with '_', e.g. action internals `/x/_action/status`)."""
    return any(token.startswith("_") for token in name.split("/"))
