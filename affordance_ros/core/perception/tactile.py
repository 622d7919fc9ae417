"""Touch perception of the paper (Sec. II-B-1): 16 binary contacts -> raw -> convolved -> binary
-> touch state per segment (off / on / onf).

raw        normalised number of active zones, in [0, 1]
convolved  raw filtered causally with the first half of a Gaussian window G(N, sigma):
           w_i = exp(-(i - M)^2 / (2 sigma N)), M = (N - 1) / 2, i = 0 .. ceil(N/2) - 1.
           The half window rises towards its centre; its peak (i nearest M) weights the newest
           sample and its tail weights older ones, so the filter smooths without a delay.
           With `normalize_window` the weights sum to 1, so convolved stays in raw's units.
binary     convolved > threshold
state      a maximal run of equal binary values is a segment: an inactive run is OFF, an active
           run is ON, or ONF when it ended before `onf_duration` seconds. An active segment is
           PENDING until it either reaches `onf_duration` (ON) or ends (ONF).

Pure numpy; the batch functions and the streaming `TouchPerception` give identical results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from affordance_ros.core.cell.hand import NUM_TACTILE_ZONES, PALM_ZONE
from affordance_ros.core.common.config import Settings, setting


class TouchState(IntEnum):
    """Values match affordance_interfaces/TouchSignal and TouchState constants."""

    OFF = 0
    ON = 1
    ONF = 2
    PENDING = 3


class TactileInputError(ValueError):
    """A contact sample that cannot be processed (the sample is dropped, state is unchanged)."""


@dataclass(frozen=True)
class TactileConfig(Settings):
    window_size: int = setting(50, "N of the Gaussian window G(N, sigma) [samples]; its first "
                               "half weights the newest samples", lo=2, hi=10000, live=True)
    sigma: float = setting(0.5, "sigma of the Gaussian window (in units of N)", lo=0.0,
                           live=True)
    normalize_window: bool = setting(True, "window weights sum to 1 (convolved stays in raw's "
                                     "units, [0, 1])", live=True)
    threshold: float = setting(0.02, "binary touch = convolved > threshold", lo=0.0, hi=1.0,
                               live=True)
    onf_duration: float = setting(0.15, "[s] an active segment shorter than this is ONF "
                                  "(touched briefly)", lo=0.0, live=True)
    num_zones: int = setting(NUM_TACTILE_ZONES, "tactile zones per contact sample", lo=1)
    palm_zone: str = setting(PALM_ZONE, "zone whose contact drives the palmar grasp reflex")

    def __post_init__(self):
        if self.window_size < 2:
            raise ValueError(f"window_size must be >= 2, got {self.window_size}")
        if not self.sigma > 0:
            raise ValueError(f"sigma must be > 0, got {self.sigma}")
        if not 0 <= self.threshold < 1:
            raise ValueError(f"threshold must be in [0, 1), got {self.threshold}")
        if not self.onf_duration > 0:
            raise ValueError(f"onf_duration must be > 0, got {self.onf_duration}")
        if self.num_zones < 1:
            raise ValueError(f"num_zones must be >= 1, got {self.num_zones}")


def half_gaussian_window(window_size: int = 50, sigma: float = 0.5,
                         normalize: bool = True) -> np.ndarray:
    """Causal kernel: element k weights the sample k steps in the past (k = 0 is the newest).

    It is the first half of w_i = exp(-(i - M)^2 / (2 sigma N)), i = 0..ceil(N/2)-1, reversed so
    that the element nearest the window centre comes first.
    """
    n = int(window_size)
    m = (n - 1) / 2.0
    i = np.arange(math.ceil(n / 2))
    first_half = np.exp(-((i - m) ** 2) / (2.0 * sigma * n))
    kernel = first_half[::-1].copy()
    if normalize:
        kernel /= kernel.sum()
    return kernel


def raw_touch(contacts: np.ndarray) -> np.ndarray:
    """Normalised active-zone count of each sample; contacts has shape (..., zones)."""
    contacts = np.asarray(contacts, dtype=bool)
    return contacts.sum(axis=-1) / contacts.shape[-1]


def convolve_causal(raw: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """c_t = sum_k kernel_k raw_{t-k}, with raw = 0 before the first sample."""
    raw = np.asarray(raw, dtype=float)
    return np.convolve(raw, kernel)[: raw.shape[0]]


def binarize(convolved: np.ndarray, threshold: float) -> np.ndarray:
    return np.asarray(convolved) > threshold


@dataclass(frozen=True)
class TouchSegment:
    state: TouchState  # OFF, ON or ONF (PENDING only for a segment still open at the end)
    start: float  # [s] stamp of the first sample of the segment
    end: float | None  # [s] stamp of the first sample after it; None while open
    start_index: int
    end_index: int | None


def touch_segments(binary: np.ndarray, stamps: np.ndarray,
                   onf_duration: float) -> list[TouchSegment]:
    """Segment a binary touch series at its changes and classify each segment (batch mode)."""
    binary = np.asarray(binary, dtype=bool)
    stamps = np.asarray(stamps, dtype=float)
    if binary.shape != stamps.shape:
        raise ValueError(f"binary {binary.shape} and stamps {stamps.shape} differ in shape")
    if binary.size == 0:
        return []
    changes = np.flatnonzero(binary[1:] != binary[:-1]) + 1
    starts = np.concatenate(([0], changes))
    ends = np.concatenate((changes, [binary.size]))
    segments = []
    for s, e in zip(starts, ends):
        closed = e < binary.size
        t_start, t_end = stamps[s], (stamps[e] if closed else None)
        if not binary[s]:
            state = TouchState.OFF
        elif stamps[e - 1] - t_start >= onf_duration:
            state = TouchState.ON
        else:
            state = TouchState.ONF if closed else TouchState.PENDING
        segments.append(TouchSegment(state, float(t_start), None if t_end is None else float(t_end),
                                     int(s), int(e) if closed else None))
    return segments


@dataclass(frozen=True)
class TouchTransition:
    """A new touch-state segment, as published on /tactile/touch_state."""

    state: TouchState  # OFF, ON or ONF
    previous_state: TouchState
    segment_start: float  # [s]
    decided_at: float  # [s] stamp of the sample that decided it


@dataclass(frozen=True)
class TouchSample:
    """Everything /tactile/signal carries for one contact sample."""

    stamp: float
    raw: float
    convolved: float
    binary: bool
    touch_state: TouchState  # OFF, ON or PENDING
    segment_duration: float
    palm_contact: bool
    transitions: tuple[TouchTransition, ...] = field(default_factory=tuple)


class TouchPerception:
    """Streaming raw -> convolved -> binary -> touch-state pipeline for one contact stream."""

    def __init__(self, config: TactileConfig | None = None):
        self.config = config or TactileConfig()
        self.kernel = half_gaussian_window(self.config.window_size, self.config.sigma,
                                           self.config.normalize_window)
        self._checked_names: tuple | None = None  # zone names validated last (see validate)
        self._checked_palm_index = self.config.num_zones - 1
        self.reset()

    def reconfigure(self, config: TactileConfig) -> None:
        """Use `config` from the next sample on. A new window (size, sigma, normalisation)
        restarts the filter; a new threshold or ONF duration keeps the touch history."""
        window = (config.window_size, config.sigma, config.normalize_window)
        old = (self.config.window_size, self.config.sigma, self.config.normalize_window)
        if config.num_zones != self.config.num_zones or config.palm_zone != self.config.palm_zone:
            raise ValueError("num_zones and palm_zone are fixed while running")
        self.config = config
        if window != old:
            self.kernel = half_gaussian_window(*window)
            self.reset()

    def reset(self) -> None:
        self._history = np.zeros(self.kernel.size)  # newest raw first
        self._last_stamp: float | None = None
        self._binary = False
        self._segment_start: float | None = None
        self._state = TouchState.OFF  # state of the open segment
        self._last_closed = TouchState.OFF  # previous_state for the next transition

    @property
    def state(self) -> TouchState:
        return self._state

    def validate(self, stamp: float, contacts, forces=None, zone_names=None) -> tuple:
        """Check one sample; return (stamp, contacts bool array, palm_contact) or raise."""
        n = self.config.num_zones
        if not math.isfinite(stamp):
            raise TactileInputError(f"non-finite stamp {stamp}")
        if self._last_stamp is not None and stamp < self._last_stamp:
            raise TactileInputError(
                f"stamp went backwards: {stamp:.6f} s < previous {self._last_stamp:.6f} s")
        contacts = np.asarray(contacts)
        if contacts.shape != (n,):
            raise TactileInputError(f"expected {n} contact zones, got {contacts.size}")
        if forces is not None:
            forces = np.asarray(forces, dtype=float)
            if forces.shape != (n,):
                raise TactileInputError(f"expected {n} zone forces, got {forces.size}")
            if not np.all(np.isfinite(forces)):
                bad = np.flatnonzero(~np.isfinite(forces)).tolist()
                raise TactileInputError(f"non-finite force in zone(s) {bad}")
            if np.any(forces < 0):
                bad = np.flatnonzero(forces < 0).tolist()
                raise TactileInputError(f"negative force in zone(s) {bad}")
        palm_index = n - 1
        if zone_names is not None and zone_names is self._checked_names:
            palm_index = self._checked_palm_index  # the same names object as last time
        elif zone_names is not None and len(zone_names) > 0:
            if len(zone_names) != n:
                raise TactileInputError(f"expected {n} zone names, got {len(zone_names)}")
            try:
                palm_index = list(zone_names).index(self.config.palm_zone)
            except ValueError:
                raise TactileInputError(
                    f"zone names lack the palm zone '{self.config.palm_zone}'") from None
            if isinstance(zone_names, tuple):  # immutable: the check holds while it is reused
                self._checked_names, self._checked_palm_index = zone_names, palm_index
        contacts = contacts.astype(bool)
        return float(stamp), contacts, bool(contacts[palm_index])

    def process(self, stamp: float, contacts, forces=None, zone_names=None) -> TouchSample:
        """Consume one contact sample (stamp in seconds); raises TactileInputError on bad input."""
        stamp, contacts, palm_contact = self.validate(stamp, contacts, forces, zone_names)
        cfg = self.config
        raw = float(contacts.sum()) / cfg.num_zones
        self._history[1:] = self._history[:-1]  # shift by one (numpy copies the overlap)
        self._history[0] = raw
        convolved = float(self.kernel @ self._history)
        binary = convolved > cfg.threshold
        self._last_stamp = stamp

        transitions: list[TouchTransition] = []
        if self._segment_start is None:  # first sample opens the first segment
            self._segment_start = stamp
            self._binary = binary
            self._state = TouchState.PENDING if binary else TouchState.OFF
        elif binary != self._binary:  # the open segment closes at this sample
            if self._binary:
                if self._state == TouchState.PENDING:
                    # A short touch: ONF, then the OFF segment that follows it.
                    self._emit(transitions, TouchState.ONF, self._segment_start, stamp)
                self._emit(transitions, TouchState.OFF, stamp, stamp)
                self._state = TouchState.OFF
            else:
                self._state = TouchState.PENDING
            self._binary = binary
            self._segment_start = stamp
        if self._state == TouchState.PENDING and stamp - self._segment_start >= cfg.onf_duration:
            self._emit(transitions, TouchState.ON, self._segment_start, stamp)
            self._state = TouchState.ON
        return TouchSample(stamp, raw, convolved, bool(binary), self._state,
                           stamp - self._segment_start, palm_contact, tuple(transitions))

    def _emit(self, out: list, state: TouchState, start: float, decided: float) -> None:
        out.append(TouchTransition(state, self._last_closed, start, decided))
        self._last_closed = state


def process_series(stamps, contacts, config: TactileConfig | None = None) -> dict:
    """Batch mode over a whole execution: arrays of raw, convolved, binary and the segments."""
    config = config or TactileConfig()
    contacts = np.asarray(contacts, dtype=bool)
    kernel = half_gaussian_window(config.window_size, config.sigma, config.normalize_window)
    raw = raw_touch(contacts)
    convolved = convolve_causal(raw, kernel)
    binary = binarize(convolved, config.threshold)
    return {"raw": raw, "convolved": convolved, "binary": binary,
            "segments": touch_segments(binary, np.asarray(stamps, float), config.onf_duration)}
