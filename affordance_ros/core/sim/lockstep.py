"""Lock-step simulation time: which streams are due after a physics step, and how long to wait
so that sim time runs at `real_time_factor` x wall-clock (ROS-free; the sim_bridge node drives it).
"""

from __future__ import annotations

import math


class StreamSchedule:
    """Publish times per stream on the sim clock: a stream with rate r [Hz] is due at sim times
    start + k / r, k = 0, 1, ... (so every stream publishes on the first step). Rates <= 0
    disable a stream. Due times never drift (they are counted, not summed)."""

    def __init__(self, rates: dict[str, float], start_time: float = 0.0):
        for name, rate in rates.items():
            if not math.isfinite(rate):
                raise ValueError(f"rate of {name} must be finite, got {rate}")
        self.rates = {name: float(r) for name, r in rates.items() if r > 0}
        self._count = {name: 0 for name in self.rates}
        self._start = float(start_time)

    def due(self, sim_time: float) -> list[str]:
        """Streams whose next publish time has been reached at `sim_time` (each at most once:
        a stream faster than the physics step publishes once per step)."""
        out = []
        for name, rate in self.rates.items():
            if sim_time + 1e-9 >= self._start + self._count[name] / rate:
                out.append(name)
                # skip publish times that fell inside this step
                self._count[name] = math.floor((sim_time - self._start) * rate + 1e-6) + 1
        return out
