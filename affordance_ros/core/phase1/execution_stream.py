"""Assembling executions from the node graph's streams (what primitive_discovery listens to).

Three streams arrive independently over DDS: the touch signal (/tactile/signal, one sample per
tactile reading, no execution id), the hand state (/hand/state: speed, direction, reflex, and
the id of the execution in flight) and behaviour events (/behaviors/events: started / ended,
with the behaviour's parameters). An execution is the time span of the hand-state samples that
carry its id; its series is sampled at the touch samples inside that span, each paired with
the latest hand-state sample at or before it (zero-order hold). Because the end event can
overtake the last samples of both streams, an ended execution is finalised once the hand-state
stream has moved on to another id (the controller publishes it continuously: id 0 when idle)
and the touch stream has passed the execution's last hand-state stamp, or after
`finalize_timeout` of stream time past the end event.
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from affordance_ros.core.phase1.discovery import ExecutionSeries


@dataclass
class _Pending:
    execution_id: int
    behavior: str = ""
    parameters: list[float] = field(default_factory=list)
    hand_clenched: bool = False
    started: bool = False
    ended_at: float | None = None  # stamp of the end event
    hand_done: bool = False  # a hand-state sample with another id came after this one's
    outcome: str = ""
    hand_t: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    direction: list[int] = field(default_factory=list)
    reflex: list[bool] = field(default_factory=list)


@dataclass(frozen=True)
class AssembledExecution:
    series: ExecutionSeries
    behavior: str
    parameters: list[float]
    outcome: str  # "succeeded" / "canceled" / "failed"
    raw: np.ndarray
    convolved: np.ndarray
    touch_state: np.ndarray


class ExecutionAssembler:
    """Feed it the three streams; `poll()` returns the executions that are complete."""

    def __init__(self, behaviors: tuple[str, ...] = ("swing_hand",), buffer_seconds: float = 120.0,
                 finalize_timeout: float = 1.0, min_samples: int = 10):
        self.behaviors = tuple(behaviors)
        self.buffer_seconds = float(buffer_seconds)
        self.finalize_timeout = float(finalize_timeout)
        self.min_samples = int(min_samples)
        self._touch: deque = deque()  # (t, raw, convolved, binary, touch_state)
        self._pending: dict[int, _Pending] = {}
        self.latest_stamp = float("-inf")
        self._hand_id: int | None = None  # execution id of the latest hand-state sample
        self.dropped: list[str] = []  # executions that could not be assembled, with reasons

    # ---------------------------------------------------------------- inputs
    def on_touch(self, t: float, raw: float, convolved: float, binary: bool,
                 touch_state: int) -> None:
        if self._touch and t <= self._touch[-1][0]:
            return  # duplicate or reordered sample: keep the series strictly increasing
        self._touch.append((float(t), float(raw), float(convolved), bool(binary),
                            int(touch_state)))
        self.latest_stamp = max(self.latest_stamp, float(t))
        horizon = float(t) - self.buffer_seconds
        while self._touch and self._touch[0][0] < horizon:
            self._touch.popleft()

    def on_hand_state(self, t: float, execution_id: int, speed: float, direction: int,
                      reflex_enabled: bool) -> None:
        execution_id = int(execution_id)
        if self._hand_id is not None and self._hand_id != execution_id \
                and self._hand_id in self._pending:
            self._pending[self._hand_id].hand_done = True
        self._hand_id = execution_id
        if execution_id == 0:
            return
        p = self._pending.setdefault(execution_id, _Pending(execution_id))
        if p.hand_t and t <= p.hand_t[-1]:
            return
        p.hand_t.append(float(t))
        p.speed.append(float(speed))
        p.direction.append(int(direction))
        p.reflex.append(bool(reflex_enabled))

    def on_started(self, execution_id: int, behavior: str, parameters, hand_clenched: bool
                   ) -> None:
        p = self._pending.setdefault(int(execution_id), _Pending(int(execution_id)))
        p.behavior, p.parameters = behavior, [float(v) for v in parameters]
        p.hand_clenched, p.started = bool(hand_clenched), True

    def on_ended(self, execution_id: int, t: float, outcome: str) -> None:
        p = self._pending.setdefault(int(execution_id), _Pending(int(execution_id)))
        p.ended_at, p.outcome = float(t), outcome

    # ---------------------------------------------------------------- output
    def pending_ids(self) -> list[int]:
        return sorted(self._pending)

    def poll(self, now: float | None = None, force: bool = False) -> list[AssembledExecution]:
        """Complete executions, oldest first. `now` = stream time (default: latest touch
        stamp); `force` finalises every ended execution regardless of the stream."""
        now = self.latest_stamp if now is None else float(now)
        out = []
        for eid in sorted(self._pending):
            p = self._pending[eid]
            if p.ended_at is None:
                continue
            last = p.hand_t[-1] if p.hand_t else p.ended_at
            streams_passed = p.hand_done and self.latest_stamp >= last
            if not force and not (streams_passed or now >= p.ended_at + self.finalize_timeout):
                continue
            del self._pending[eid]
            ex = self._assemble(p)
            if ex is not None:
                out.append(ex)
        return out

    def _assemble(self, p: _Pending) -> AssembledExecution | None:
        if not p.started:
            self.dropped.append(f"execution {p.execution_id}: no start event seen")
            return None
        if p.behavior not in self.behaviors:
            return None  # not a parent behaviour (e.g. a primitive being executed)
        if len(p.hand_t) < 2:
            self.dropped.append(f"execution {p.execution_id}: {len(p.hand_t)} hand-state samples")
            return None
        t0, t1 = p.hand_t[0], p.hand_t[-1]
        times = [s[0] for s in self._touch]
        lo, hi = bisect.bisect_left(times, t0), bisect.bisect_right(times, t1)
        samples = list(self._touch)[lo:hi]
        if len(samples) < self.min_samples:
            self.dropped.append(f"execution {p.execution_id}: {len(samples)} touch samples in "
                                f"[{t0:.3f}, {t1:.3f}] s")
            return None
        ts = np.array([s[0] for s in samples])
        k = np.searchsorted(np.asarray(p.hand_t), ts, side="right") - 1
        k = np.clip(k, 0, len(p.hand_t) - 1)
        speed, direction = np.asarray(p.speed)[k], np.asarray(p.direction)[k]
        reflex = np.asarray(p.reflex)[k]
        params = {"V": p.parameters[0]} if p.parameters else {}
        if len(p.parameters) > 1:
            params["alpha"] = p.parameters[1]
        series = ExecutionSeries(p.execution_id, "clenched" if p.hand_clenched else "open",
                                 ts - ts[0], speed, direction,
                                 np.array([s[3] for s in samples]), reflex, params)
        return AssembledExecution(series, p.behavior, p.parameters, p.outcome,
                                  np.array([s[1] for s in samples]),
                                  np.array([s[2] for s in samples]),
                                  np.array([s[4] for s in samples]))
