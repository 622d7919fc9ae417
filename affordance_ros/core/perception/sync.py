"""Stamp matching: exact-stamp sets of several streams (depth + confidence + camera_info of one
frame), and the joint-state sample nearest to a camera frame's stamp.

ROS-free stand-in for message_filters' exact-time policy (message_filters is not on PyPI).
"""

from __future__ import annotations

import bisect
import math
from collections import OrderedDict
from collections.abc import Hashable, Sequence
from dataclasses import dataclass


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


class JointStateHistory:
    """The last `duration` seconds of joint-state samples, looked up by the stamp nearest to
    another stream's stamp (a camera frame's), within a tolerance.

    Stamps are seconds (float) on the joint states' clock; a sample is a {name: position}
    mapping. Samples come decoded (`add`: checked at once) or as payloads (`add_raw`), which
    `decode(payload) -> (names, positions)` turns into samples only when a lookup needs them
    (a 240 Hz stream looked up at a camera's few frames a second). A sample that names only
    some joints (arm and hand drivers publishing apart) takes the others from the samples
    before it. Samples may arrive out of order; one with the same stamp as a stored one
    replaces it. Unusable payloads are dropped at lookup, their reasons kept in `errors`."""

    def __init__(self, duration: float = 2.0, decode=None):
        if not duration > 0:
            raise ValueError("duration must be > 0")
        self.duration = float(duration)
        self.decode = decode
        self._stamps: list[float] = []
        self._samples: list = []  # dict (decoded) or _Raw (payload)
        self.errors: list[str] = []  # reasons unusable payloads were dropped (caller clears)

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def newest(self) -> float | None:
        """Stamp of the newest sample, None when empty."""
        return self._stamps[-1] if self._stamps else None

    @staticmethod
    def check(names: Sequence[str], positions: Sequence[float]) -> dict[str, float]:
        """{name: position}, or ValueError for names and positions of different lengths,
        repeated names or non-finite positions."""
        names, positions = list(names), [float(v) for v in positions]
        if len(names) != len(positions):
            raise ValueError(f"joint state has {len(names)} names but {len(positions)} "
                             f"positions")
        if len(set(names)) != len(names):
            raise ValueError(f"joint state names repeat: {names}")
        bad = [n for n, v in zip(names, positions) if not math.isfinite(v)]
        if bad:
            raise ValueError(f"joint state has non-finite positions for {bad}")
        return dict(zip(names, positions))

    def add(self, stamp: float, names: Sequence[str], positions: Sequence[float]) -> None:
        """Store one decoded sample. Raises ValueError (nothing stored) for bad names or
        positions (see `check`) or a non-finite stamp."""
        sample = self.check(names, positions)
        self._insert(stamp, sample)

    def add_raw(self, stamp: float, payload) -> None:
        """Store one payload, decoded when a lookup needs it (needs `decode`)."""
        if self.decode is None:
            raise ValueError("add_raw needs a decode function")
        self._insert(stamp, _Raw(payload))

    def _insert(self, stamp: float, sample) -> None:
        if not math.isfinite(stamp):
            raise ValueError(f"joint state stamp {stamp} is not finite")
        k = bisect.bisect_left(self._stamps, stamp)
        if k < len(self._stamps) and self._stamps[k] == stamp:
            self._samples[k] = sample
        else:
            self._stamps.insert(k, stamp)
            self._samples.insert(k, sample)
        cut = bisect.bisect_left(self._stamps, self._stamps[-1] - self.duration)
        if cut:
            del self._stamps[:cut], self._samples[:cut]

    def _decoded(self, i: int) -> dict[str, float] | None:
        """Sample i as a mapping (decoding it), None if its payload is unusable."""
        sample = self._samples[i]
        if isinstance(sample, _Raw):
            try:
                sample = self.check(*self.decode(sample.payload))
            except Exception as exc:  # anything a decoder raises makes the payload unusable
                self.errors.append(f"{exc}")
                return None
            self._samples[i] = sample
        return sample

    def nearest(self, stamp: float) -> tuple[float, dict[str, float]] | None:
        """(stamp offset sample - stamp [s], sample) of the usable sample nearest to `stamp`,
        or None when there is none. A sample naming fewer joints than the one before it is
        completed from the samples before it."""
        while self._stamps:
            k = bisect.bisect_left(self._stamps, stamp)
            best = min((i for i in (k - 1, k) if 0 <= i < len(self._stamps)),
                       key=lambda i: abs(self._stamps[i] - stamp))
            sample = self._decoded(best)
            if sample is None:  # unusable: forget it, look again
                del self._stamps[best], self._samples[best]
                continue
            merged, i = dict(sample), best - 1
            while i >= 0:  # complete a partial sample from the ones before it
                before = self._decoded(i)
                if before is None:
                    del self._stamps[i], self._samples[i]
                    best -= 1
                elif before.keys() <= merged.keys():
                    break
                else:
                    merged = {**before, **merged}
                i -= 1
            return self._stamps[best] - stamp, merged
        return None


    def interpolate(self, stamp: float, max_gap: float) -> dict[str, float] | None:
        """Linear interpolation of the two samples around `stamp` (one at or before it, one
        after), if they are at most `max_gap` [s] apart and name the same joints; else None
        (then use `nearest`)."""
        k = bisect.bisect_right(self._stamps, stamp)
        if k == 0 or k == len(self._stamps):
            return None
        t0, t1 = self._stamps[k - 1], self._stamps[k]
        if t1 - t0 > max_gap:
            return None
        a, b = self._decoded(k - 1), self._decoded(k)
        if a is None or b is None or a.keys() != b.keys():
            return None
        w = (stamp - t0) / (t1 - t0)
        return {n: a[n] + w * (b[n] - a[n]) for n in a}


@dataclass(frozen=True)
class _Raw:
    payload: object
