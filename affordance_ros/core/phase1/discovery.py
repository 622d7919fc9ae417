"""Phase I: self-discovery of behaviour primitives (paper Sec. III, Table I).

Every swing-hand execution is cut into segments wherever its touch state changes, its movement
direction reverses, or the grasp reflex is switched. Each segment is described by its initial
and final touch state (off / on / onf), the reflex status, the movement direction and the hand
speed at its two ends. Segments with the same (hand state, initial touch, final touch, reflex,
direction) form one behaviour primitive, described by the first-to-third quartile ranges of the
initial and final speeds (the paper's choice for overlapping speed ranges).

Nothing is named by hand: a primitive's `name` is built from its signature; the paper's words
("grasp", "carry", ...) are only attached as report labels by `paper_label`.

Pure numpy; `ExecutionSeries` is the only input, whether it comes from the in-process batch
mode, from the node graph or from a recording.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.common.config import setting
from affordance_ros.core.perception.tactile import TouchState, touch_segments

TOWARDS_OBJECT = 1  # HandState / BehaviorPrimitive DIRECTION_* values
TOWARDS_SELF = 2
DIRECTION_NAMES = {TOWARDS_OBJECT: "towards_object", TOWARDS_SELF: "towards_self"}
HAND_STATES = ("open", "clenched")
TOUCH_NAMES = {TouchState.OFF: "off", TouchState.ON: "on", TouchState.ONF: "onf"}


@dataclass(frozen=True)
class ExecutionSeries:
    """One execution sampled at the touch rate. Arrays share their length."""

    execution_id: int
    hand_state: str  # "open" | "clenched"
    t: np.ndarray  # [s]
    speed: np.ndarray  # palm speed [m/s]
    direction: np.ndarray  # TOWARDS_OBJECT / TOWARDS_SELF (0 = at rest)
    binary: np.ndarray  # binary touch signal
    reflex: np.ndarray  # grasp reflex enabled
    parameters: dict = field(default_factory=dict)  # e.g. {"V": 0.2, "alpha": 0.0}

    def __post_init__(self):
        if self.hand_state not in HAND_STATES:
            raise ValueError(f"hand_state must be one of {HAND_STATES}, got {self.hand_state!r}")
        n = len(self.t)
        for name in ("speed", "direction", "binary", "reflex"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} samples, t has {n}")
        if n and np.any(np.diff(np.asarray(self.t, float)) <= 0):
            raise ValueError(f"execution {self.execution_id}: time stamps are not increasing")

    def to_dict(self) -> dict:
        return {"execution_id": int(self.execution_id), "hand_state": self.hand_state,
                "t": np.asarray(self.t, float).tolist(),
                "speed": np.asarray(self.speed, float).tolist(),
                "direction": np.asarray(self.direction, int).tolist(),
                "binary": np.asarray(self.binary, bool).tolist(),
                "reflex": np.asarray(self.reflex, bool).tolist(),
                "parameters": dict(self.parameters)}

    @classmethod
    def from_dict(cls, d: dict) -> ExecutionSeries:
        return cls(int(d["execution_id"]), d["hand_state"], np.asarray(d["t"], float),
                   np.asarray(d["speed"], float), np.asarray(d["direction"], int),
                   np.asarray(d["binary"], bool), np.asarray(d["reflex"], bool),
                   dict(d.get("parameters", {})))


@dataclass(frozen=True)
class Segment:
    execution_id: int
    hand_state: str
    start: int  # first sample
    end: int  # one past the last sample
    t_start: float
    t_end: float
    initial_touch: TouchState
    final_touch: TouchState  # touch state the segment leads into
    reflex: bool
    direction: int
    initial_speed: float
    final_speed: float

    @property
    def signature(self) -> tuple:
        return (self.hand_state, int(self.initial_touch), int(self.final_touch), self.reflex,
                self.direction)


@dataclass(frozen=True)
class DiscoveryConfig:
    onf_duration: float = setting(0.15, "[s] an active touch segment shorter than this is "
                                  "ONF (as in touch perception)", lo=0.0, live=True)
    min_segment_samples: int = setting(3, "shorter direction/reflex-only cuts are merged away",
                                       lo=1, live=True)
    min_group_fraction: float = setting(0.03, "groups below this share of their hand state's "
                                        "executions are noise, not primitives", lo=0.0, hi=1.0,
                                        live=True)
    min_group_count: int = setting(3, "groups of fewer executions are noise, not primitives",
                                   lo=0, live=True)

    def __post_init__(self):
        if not self.onf_duration > 0:
            raise ValueError(f"onf_duration must be > 0, got {self.onf_duration}")
        if self.min_segment_samples < 1 or self.min_group_count < 0:
            raise ValueError("min_segment_samples must be >= 1 and min_group_count >= 0")
        if not 0 <= self.min_group_fraction <= 1:
            raise ValueError(f"min_group_fraction must be in [0, 1], got "
                             f"{self.min_group_fraction}")


def touch_states(binary: np.ndarray, t: np.ndarray, onf_duration: float) -> np.ndarray:
    """Per-sample touch state (OFF / ON / ONF), ONF assigned retroactively to short touches.
    A touch still open at the end of the series counts as ON (it has not ended)."""
    states = np.full(len(binary), int(TouchState.OFF))
    for seg in touch_segments(binary, t, onf_duration):
        end = len(binary) if seg.end_index is None else seg.end_index
        state = TouchState.ON if seg.state == TouchState.PENDING else seg.state
        states[seg.start_index:end] = int(state)
    return states


def _dominant_direction(direction: np.ndarray) -> int:
    moving = direction[direction > 0]
    if moving.size == 0:
        return 0
    values, counts = np.unique(moving, return_counts=True)
    return int(values[np.argmax(counts)])


def segment_execution(series: ExecutionSeries,
                      config: DiscoveryConfig | None = None) -> list[Segment]:
    """Cut one execution at touch-state changes, direction reversals and reflex switches."""
    cfg = config or DiscoveryConfig()
    n = len(series.t)
    if n < 2:
        return []
    t = np.asarray(series.t, float)
    touch = touch_states(np.asarray(series.binary, bool), t, cfg.onf_duration)
    direction = np.asarray(series.direction, int)
    reflex = np.asarray(series.reflex, bool)

    touch_cuts = set((np.flatnonzero(np.diff(touch) != 0) + 1).tolist())
    # Direction cuts only between moving samples: rest (0) at the ends is not a reversal.
    moving = np.flatnonzero(direction > 0)
    dir_cuts = set()
    if moving.size > 1:
        d = direction[moving]
        dir_cuts = set(moving[1:][np.diff(d) != 0].tolist())
    reflex_cuts = set((np.flatnonzero(np.diff(reflex.astype(int)) != 0) + 1).tolist())
    # Drop direction/reflex cuts within min_segment_samples of another cut (jitter at
    # reversals); touch cuts always stay (an ONF segment is short by definition).
    cuts = sorted(touch_cuts)
    for c in sorted(dir_cuts | reflex_cuts):
        if all(abs(c - k) >= cfg.min_segment_samples for k in cuts) and \
                cfg.min_segment_samples <= c <= n - cfg.min_segment_samples:
            cuts.append(c)
    cuts = sorted(set(cuts))
    bounds = [0, *cuts, n]

    segments = []
    for s, e in zip(bounds[:-1], bounds[1:]):
        if e <= s:
            continue
        final = touch[e] if e < n else touch[e - 1]
        segments.append(Segment(
            series.execution_id, series.hand_state, int(s), int(e), float(t[s]),
            float(t[e - 1]), TouchState(int(touch[s])), TouchState(int(final)),
            bool(reflex[s:e].mean() >= 0.5), _dominant_direction(direction[s:e]),
            float(series.speed[s]), float(series.speed[e - 1])))
    return segments


@dataclass(frozen=True)
class Primitive:
    """A discovered behaviour primitive (BehaviorPrimitive.msg in ROS)."""

    name: str
    hand_state: str
    initial_touch: str  # "off" | "on" | "onf"
    final_touch: str
    reflex: bool
    direction: str  # "towards_object" | "towards_self"
    initial_velocity: tuple[float, float]  # [m/s] Q1, Q3 of the speed at segment start
    final_velocity: tuple[float, float]  # [m/s] Q1, Q3 at segment end
    segment_count: int
    execution_count: int
    label: str = ""  # report label from paper_label(); never used by the algorithm
    # The parent behaviour's speed parameter V over the contributing executions: Q1, Q3 and
    # the median, which is how the primitive is executed (core.motion.primitives).
    parent_speed: tuple[float, float] = (0.0, 0.0)
    parent_speed_median: float = 0.0
    parent_behavior: str = "swing_hand"

    @property
    def signature(self) -> str:
        return f"{self.initial_touch}->{self.final_touch}"


# The open-hand rows of the paper's Table I as discovery should find them: label ->
# (initial touch, final touch, reflex, direction). What the tests and benchmarks check.
TABLE_I_OPEN = {
    "grasp": ("off", "on", True, "towards_object"),
    "carry": ("on", "on", True, "towards_self"),
    "drop": ("on", "off", True, "towards_self"),
    "release": ("on", "off", False, "towards_self"),
    "hit": ("off", "onf", True, "towards_object"),
    "move-hand-1": ("onf", "off", True, "towards_object"),
    "move-hand-2": ("off", "off", True, "towards_self"),
}

# The paper's Table I (open hand) and its closed-hand counterparts, for reports only.
_PAPER_LABELS = {
    ("open", "off", "on", True, "towards_object"): "grasp",
    ("open", "on", "on", True, "towards_self"): "carry",
    ("open", "on", "off", True, "towards_self"): "drop",
    ("open", "on", "off", False, "towards_self"): "release",
    ("open", "off", "onf", True, "towards_object"): "hit",
    ("open", "onf", "off", True, "towards_object"): "move-hand-1",
    ("open", "onf", "off", True, "towards_self"): "move-hand-1",
    ("open", "off", "off", True, "towards_self"): "move-hand-2",
    ("clenched", "off", "onf", True, "towards_object"): "tap",
    ("clenched", "off", "on", True, "towards_object"): "drag-1",
    ("clenched", "on", "off", True, "towards_object"): "drag-1",
    ("clenched", "on", "on", True, "towards_self"): "drag-2",
    ("clenched", "on", "off", True, "towards_self"): "drag-2",
    ("clenched", "onf", "off", True, "towards_object"): "move-hand-1",
    ("clenched", "onf", "off", True, "towards_self"): "move-hand-1",
    ("clenched", "off", "off", True, "towards_self"): "move-hand-2",
}


def paper_label(hand_state, initial_touch, final_touch, reflex, direction) -> str:
    """The paper's name for a signature, or '' (closed-hand runs ignore the reflex)."""
    key = (hand_state, initial_touch, final_touch, True if hand_state == "clenched" else reflex,
           direction)
    return _PAPER_LABELS.get(key, "")


def discover_primitives(executions: list[ExecutionSeries],
                        config: DiscoveryConfig | None = None) -> list[Primitive]:
    """Segment every execution and group the segments into primitives."""
    cfg = config or DiscoveryConfig()
    groups: dict[tuple, list[Segment]] = defaultdict(list)
    runs = defaultdict(int)
    speeds = {}  # execution id -> the parent's V
    for ex in executions:
        runs[ex.hand_state] += 1
        if "V" in ex.parameters:
            speeds[ex.execution_id] = float(ex.parameters["V"])
        for seg in segment_execution(ex, cfg):
            if seg.direction == 0:
                continue  # hand at rest throughout: not a movement primitive
            groups[seg.signature].append(seg)
    primitives = []
    for (hand, ini, fin, reflex, direction), segs in sorted(groups.items()):
        n_exec = len({s.execution_id for s in segs})
        if n_exec < cfg.min_group_count or n_exec < cfg.min_group_fraction * runs[hand]:
            continue
        ini_name, fin_name = TOUCH_NAMES[TouchState(ini)], TOUCH_NAMES[TouchState(fin)]
        dir_name = DIRECTION_NAMES[direction]
        q_ini = np.percentile([s.initial_speed for s in segs], [25, 75])
        q_fin = np.percentile([s.final_speed for s in segs], [25, 75])
        name = f"{hand}_{ini_name}_{fin_name}_{'reflex' if reflex else 'noreflex'}_{dir_name}"
        v_parent = [speeds[s.execution_id] for s in segs if s.execution_id in speeds]
        q_v = np.percentile(v_parent, [25, 50, 75]) if v_parent else np.zeros(3)
        primitives.append(Primitive(
            name, hand, ini_name, fin_name, bool(reflex), dir_name,
            (float(q_ini[0]), float(q_ini[1])), (float(q_fin[0]), float(q_fin[1])),
            len(segs), n_exec, paper_label(hand, ini_name, fin_name, bool(reflex), dir_name),
            (float(q_v[0]), float(q_v[2])), float(q_v[1])))
    return primitives


def save_primitives(primitives: list[Primitive], path: str | Path, metadata: dict | None = None
                    ) -> None:
    """JSON primitives file (the motion_controller loads it; never pickle)."""
    doc = {"format": "affordance_ros/primitives", "version": 1, "metadata": metadata or {},
           "primitives": [asdict(p) for p in primitives]}
    Path(path).write_text(json.dumps(doc, indent=2))


def load_primitives(path: str | Path) -> list[Primitive]:
    """Read a primitives file; raises ValueError with the reason if it is not one."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read primitives file {path}: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != "affordance_ros/primitives":
        raise ValueError(f"{path} is not an affordance_ros primitives file")
    out = []
    for i, p in enumerate(doc.get("primitives", [])):
        try:
            p = dict(p)
            p["initial_velocity"] = tuple(float(v) for v in p["initial_velocity"])
            p["final_velocity"] = tuple(float(v) for v in p["final_velocity"])
            if "parent_speed" in p:
                p["parent_speed"] = tuple(float(v) for v in p["parent_speed"])
            out.append(Primitive(**p))
        except (TypeError, KeyError, ValueError) as exc:
            raise ValueError(f"{path}: primitive #{i} is malformed: {exc}") from exc
    return out


def table_report(primitives: list[Primitive]) -> str:
    """Table-I-style Markdown table."""
    lines = ["| label | hand | touch | reflex | direction | initial speed Q1-Q3 [m/s] | "
             "final speed Q1-Q3 [m/s] | segments | executions | name |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in primitives:
        lines.append(
            f"| {p.label or '-'} | {p.hand_state} | {p.signature} | {'on' if p.reflex else 'off'}"
            f" | {p.direction.replace('_', ' ')} | {p.initial_velocity[0]:.2f}-"
            f"{p.initial_velocity[1]:.2f} | {p.final_velocity[0]:.2f}-{p.final_velocity[1]:.2f}"
            f" | {p.segment_count} | {p.execution_count} | `{p.name}` |")
    return "\n".join(lines) + "\n"
