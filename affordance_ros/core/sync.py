"""Exact-stamp matching of several streams (depth + confidence + camera_info of one frame).

ROS-free stand-in for message_filters' exact-time policy (message_filters is not on PyPI).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable, Sequence


class StampSynchronizer:
    """Collect items per stamp; when every key has arrived for a stamp, return them.

    Stamps older than the newest complete set are dropped (a late frame part never completes),
    and at most `queue_size` incomplete stamps are kept.
    """

    def __init__(self, keys: Sequence[Hashable], queue_size: int = 10, on_drop=None):
        """on_drop(stamp, missing_keys) is called for every incomplete set discarded."""
        if not keys:
            raise ValueError("need at least one key")
        if queue_size < 1:
            raise ValueError("queue_size must be >= 1")
        self.keys = tuple(keys)
        self.queue_size = int(queue_size)
        self._pending: OrderedDict = OrderedDict()  # stamp -> {key: item}
        self.dropped = 0  # incomplete stamps discarded
        self._on_drop = on_drop

    def _drop(self, stamp, parts) -> None:
        self.dropped += 1
        if self._on_drop is not None:
            self._on_drop(stamp, tuple(k for k in self.keys if k not in parts))

    def add(self, key: Hashable, stamp, item) -> dict | None:
        """Add one item; return {key: item} for its stamp if that set is now complete."""
        if key not in self.keys:
            raise KeyError(f"unknown key {key!r}; expected one of {self.keys}")
        parts = self._pending.get(stamp)
        if parts is None:
            parts = self._pending[stamp] = {}
            while len(self._pending) > self.queue_size:
                self._drop(*self._pending.popitem(last=False))
        parts[key] = item
        if len(parts) < len(self.keys):
            return None
        # complete: discard it and everything that arrived before it
        while True:
            old_stamp, old_parts = self._pending.popitem(last=False)
            if old_stamp == stamp:
                return old_parts
            self._drop(old_stamp, old_parts)
