"""The palmar grasp reflex (paper Sec. III-A): fingers close when the palm feels contact.

Trigger rule. While the reflex is enabled and has not fired yet, it fires at the first
`TouchSample` with `palm_contact and binary` (the palm zone is active in that sample and the
filtered touch signal is on: a one-sample glitch on the palm does not fire it, a palm touch
fires it after ~3 samples = 12 ms at 240 Hz); with `trigger_requires_binary = False`,
`palm_contact` alone fires it. Finger contacts alone never fire it.

Latching. Once fired, the fingers close towards the fist (cell.hand.FIST) at the closing
speed omega [rad/s] per joint and keep closing after the palm loses contact (a latching
reflex: the grasp/hit threshold is the race between omega and how long the object stays in
reach). Disabling the reflex (at `disable_time`, or `disable()`) opens the hand at
`opening_speed`, also with an object inside (the paper's "release"); a disabled reflex never
fires again in this execution.

Clenched hand. An execution that starts with a clenched fist has the reflex off: the targets
stay at the fist all along, `enabled` and `triggered` are False, disabling changes nothing.

Output. `update(t, sample)` returns the 16 hand joint targets [rad] (HAND_JOINT_NAMES order,
the /hand_controller/commands array) every control tick, ramped at omega (closing) or
opening_speed (opening) like a controller streaming setpoints to a real hand. If the measured
hand positions are passed, closing setpoints lead them by at most `max_lead` (anti-windup: a
finger blocked by the object keeps pressing, and opens at once when disabled). No simulator
or ROS reference: the motion_controller node and the batch executor drive the same object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.hand import FIST, OPEN_HAND, hand_vector
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.perception.tactile import TouchSample

FIST_POSITIONS = np.asarray(hand_vector(FIST))
OPEN_POSITIONS = np.asarray(hand_vector(OPEN_HAND))
_CLOSABLE = FIST_POSITIONS > OPEN_POSITIONS


def hand_closure(positions: Sequence[float]) -> float:
    """0 = open hand .. 1 = fist: mean over the 16 joints of (q - open) / (fist - open)."""
    q = np.asarray(positions, float)
    span = (FIST_POSITIONS - OPEN_POSITIONS)[_CLOSABLE]
    frac = (q[_CLOSABLE] - OPEN_POSITIONS[_CLOSABLE]) / span
    return float(np.clip(frac, 0.0, 1.0).mean())


@dataclass(frozen=True)
class ReflexStatus:
    enabled: bool
    triggered: bool
    trigger_time: float | None  # [s] execution time the reflex fired
    disable_time: float | None  # [s] execution time it was disabled
    closure: float  # of the commanded targets, 0 .. 1


class GraspReflex:
    """Streaming palmar grasp reflex of one execution.

    Times passed to `update` / `disable` are absolute [s] (sim or wall clock, the stamps of
    the touch samples); `reset(start_time=...)` sets the execution's t = 0, and trigger /
    disable times are reported relative to it (the SwingHandPlan clock)."""

    def __init__(self, config: MotionConfig | None = None):
        self.config = config or MotionConfig()
        self.reset()

    def reset(self, hand_clenched: bool = False, disable_time: float = -1.0,
              start_time: float = 0.0, holding: Sequence[float] | None = None) -> None:
        """Start a new execution at absolute time `start_time` [s]; `disable_time` [s after
        start_time] schedules the disabling, < 0 = never. `holding` = the measured hand
        positions of a hand that already closed on something (a primitive continuing after a
        grasp): the reflex starts fired, from there, so it keeps the grip while enabled."""
        if not math.isfinite(disable_time) or not math.isfinite(start_time):
            raise ValueError("disable_time and start_time must be finite")
        self.hand_clenched = bool(hand_clenched)
        self.start_time = float(start_time)
        self.scheduled_disable = float(disable_time)
        self._enabled = not self.hand_clenched
        self._triggered = False
        self._trigger_time: float | None = None
        self._disable_time: float | None = None
        self._last_t: float | None = None
        self._cmd = (FIST_POSITIONS if self.hand_clenched else OPEN_POSITIONS).copy()
        if holding is not None and not self.hand_clenched:
            self._cmd = np.clip(np.asarray(holding, float), OPEN_POSITIONS, FIST_POSITIONS)
            self._triggered, self._trigger_time = True, 0.0

    # ------------------------------------------------------------------ state
    @property
    def enabled(self) -> bool:
        return self._enabled

    @property
    def triggered(self) -> bool:
        return self._triggered

    @property
    def trigger_time(self) -> float | None:
        return self._trigger_time

    @property
    def targets(self) -> np.ndarray:
        return self._cmd.copy()

    @property
    def closure(self) -> float:
        return hand_closure(self._cmd)

    def status(self) -> ReflexStatus:
        return ReflexStatus(self._enabled, self._triggered, self._trigger_time,
                            self._disable_time, self.closure)

    @property
    def closing(self) -> bool:
        """True while the targets ramp towards the fist (clenched, or fired and enabled)."""
        return self.hand_clenched or (self._triggered and self._enabled)

    @property
    def goal(self) -> np.ndarray:
        """Posture the targets ramp towards: the fist while `closing`, else the open hand."""
        return (FIST_POSITIONS if self.closing else OPEN_POSITIONS).copy()

    def disable(self, t: float) -> None:
        """Disable the reflex at absolute time t (opens the hand; no effect when clenched)."""
        if self._enabled:
            self._enabled = False
            self._disable_time = float(t) - self.start_time

    def fires(self, sample: TouchSample) -> bool:
        """The trigger rule (see module docstring)."""
        return bool(sample.palm_contact
                    and (sample.binary or not self.config.trigger_requires_binary))

    # ------------------------------------------------------------------ tick
    def update(self, t: float, sample: TouchSample | None = None,
               measured: Sequence[float] | None = None) -> np.ndarray:
        """Advance to absolute time t [s] with the newest touch sample (None: no new sample)
        and optionally the measured 16 hand joint positions; returns the 16 hand targets."""
        t = float(t)
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        rel = t - self.start_time
        if self._enabled and 0 <= self.scheduled_disable <= rel + 1e-9:
            self.disable(t)
        if self._enabled and not self._triggered and sample is not None and self.fires(sample):
            self._triggered = True
            self._trigger_time = rel
        closing = self.closing
        goal = FIST_POSITIONS if closing else OPEN_POSITIONS
        rate = self.config.closing_speed if closing else self.config.opening_speed
        m = None
        if measured is not None and not self.hand_clenched:
            m = np.maximum(np.asarray(measured, float), OPEN_POSITIONS)
            if not closing:  # opening starts from where the fingers are
                self._cmd = np.minimum(self._cmd, m)
        step = np.clip(goal - self._cmd, -rate * dt, rate * dt)
        self._cmd = self._cmd + step
        if m is not None and closing:  # anti-windup: stay near fingers blocked by the object
            self._cmd = np.minimum(self._cmd, m + self.config.max_lead)
        return self._cmd.copy()
