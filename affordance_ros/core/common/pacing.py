"""Pacing a stream of timestamps against the wall clock: the simulator's steps (sim time) and
a recording's playback (log time) both wait with one Pacer."""

from __future__ import annotations

import math
import time
from collections.abc import Callable


class Pacer:
    """Stream time t is due at wall time wall0 + (t - t0) / rate, where (wall0, t0) is the
    last `restart`. rate (real-time factor) 1 = wall-clock pace, k = k x faster, 0 = as fast
    as possible. `wait` sleeps in steps of at most `step` seconds so a stop request
    (`should_stop`, e.g. a shut-down ROS context) is seen promptly."""

    def __init__(self, rate: float = 1.0, start: float = 0.0,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 should_stop: Callable[[], bool] = lambda: False, step: float = 0.05):
        if not (math.isfinite(rate) and rate >= 0):
            raise ValueError(f"real_time_factor must be >= 0, got {rate}")
        self.rate = float(rate)
        self.clock, self.sleep, self.should_stop, self.step = clock, sleep, should_stop, step
        self.max_lag = 0.0  # [s wall] the latest a `wait` returned after its due time
        self.restart(start)

    def restart(self, t: float) -> None:
        """Pace from now on as if `t` were due now (e.g. after a pause: no catching up)."""
        self._wall0, self._t0 = self.clock(), float(t)

    def wait_time(self, t: float) -> float:
        """Wall seconds until `t` is due (0 when it is overdue or the rate is 0)."""
        if self.rate == 0:
            return 0.0
        return max(0.0, self._wall0 + (t - self._t0) / self.rate - self.clock())

    def wait(self, t: float) -> bool:
        """Sleep until `t` is due; False if asked to stop first."""
        while True:
            if self.should_stop():
                return False
            remaining = self.wait_time(t)
            if remaining <= 0:
                if self.rate > 0:
                    late = self.clock() - (self._wall0 + (t - self._t0) / self.rate)
                    self.max_lag = max(self.max_lag, late)
                return True
            self.sleep(min(remaining, self.step))

    def achieved(self, t: float) -> float:
        """Real-time factor achieved since the last restart."""
        wall = self.clock() - self._wall0
        return (t - self._t0) / wall if wall > 0 else 0.0

    def elapsed(self) -> float:
        """Wall seconds since the last restart."""
        return self.clock() - self._wall0
