"""Scripted contact streams for demos and tests: what the 16 zones feel in typical executions.

Each scenario is a (stamps, contacts) pair sampled at `rate` Hz, plus the touch-state sequence
the paper's perception should report for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from affordance_ros.core.cell.hand import TACTILE_ZONES

PALM = TACTILE_ZONES.index("palm")


@dataclass(frozen=True)
class ContactScenario:
    name: str
    description: str
    stamps: np.ndarray  # [s], shape (T,)
    contacts: np.ndarray  # bool, shape (T, 16)
    expected_states: tuple[str, ...]  # touch-state transitions, e.g. ("ON", "OFF")


def _zones(*names: str) -> list[int]:
    return [TACTILE_ZONES.index(n) for n in names]


def slow_grasp(rate: float = 240.0, start: float = 0.0) -> ContactScenario:
    """Palm touches, fingers wrap around over 0.25 s, object held 1.5 s, then released."""
    t = start + np.arange(int(2.6 * rate)) / rate
    c = np.zeros((t.size, len(TACTILE_ZONES)), dtype=bool)
    rel = t - start
    c[(rel >= 0.5) & (rel < 2.1), PALM] = True
    wrap = _zones("index_link_1", "middle_link_1", "ring_link_1", "little_link_1",
                  "index_link_2", "middle_link_2", "thumb_link_2", "thumb_link_3")
    for k, zone in enumerate(wrap):
        c[(rel >= 0.55 + 0.03 * k) & (rel < 2.1), zone] = True
    return ContactScenario("slow_grasp", "slow reach, reflex encloses the object, carried back",
                           t, c, ("ON", "OFF"))


def fast_hit(rate: float = 240.0, start: float = 0.0) -> ContactScenario:
    """Palm and one fingertip touch for 5 samples: the object is knocked away."""
    t = start + np.arange(int(1.0 * rate)) / rate
    c = np.zeros((t.size, len(TACTILE_ZONES)), dtype=bool)
    i0 = int(0.5 * rate)
    c[i0:i0 + 5, [PALM, *_zones("middle_link_3")]] = True
    return ContactScenario("fast_hit", "fast swing, the palm only brushes the object",
                           t, c, ("ONF", "OFF"))


def no_contact(rate: float = 240.0, start: float = 0.0) -> ContactScenario:
    t = start + np.arange(int(1.0 * rate)) / rate
    return ContactScenario("no_contact", "swing past the object without touching it",
                           t, np.zeros((t.size, len(TACTILE_ZONES)), dtype=bool), ())


def single_sample_glitch(rate: float = 240.0, start: float = 0.0) -> ContactScenario:
    """One zone active for one sample (sensor noise): filtered out by the convolution."""
    t = start + np.arange(int(0.5 * rate)) / rate
    c = np.zeros((t.size, len(TACTILE_ZONES)), dtype=bool)
    c[int(0.25 * rate), PALM] = True
    return ContactScenario("single_sample_glitch", "one noisy sample on one zone", t, c, ())


ALL_SCENARIOS = (slow_grasp, fast_hit, no_contact, single_sample_glitch)
