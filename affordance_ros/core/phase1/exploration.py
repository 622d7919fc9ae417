"""Phase I exploration: many swing-hand executions on the small object, stored for discovery.

The robot swings its hand at the same small object at the fixed reachable spot, with the
hand speed V drawn uniformly from [0, max_speed], the hand open, and in a fraction of the
trials the grasp reflex disabled at a random moment of the swing; then the same with a
clenched hand. Every trial is fully determined by (run seed, hand state, trial index), so a
batch run, a parallel batch run and the node graph's explorer execute the same trials.

Each execution is appended, as the time series primitive discovery needs (hand speed,
direction, raw / convolved / binary touch, touch state, reflex state), to a JSON Lines dataset
(`core.recording.jsonl`): a crash loses at most the trial in flight and a rerun resumes.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.common.config import Settings, setting
from affordance_ros.core.common.parallel import ordered_map
from affordance_ros.core.motion import MotionConfig, run_swing_hand_trial
from affordance_ros.core.phase1.discovery import (
    DiscoveryConfig,
    ExecutionSeries,
    discover_primitives,
)
from affordance_ros.core.recording.jsonl import JsonlWriter, read_jsonl
from affordance_ros.core.sim import SimCell, SimCellConfig

DATASET_FORMAT = "affordance_ros/phase1_executions"
DATASET_VERSION = 1
HAND_CODES = {"open": 0, "clenched": 1}


@dataclass(frozen=True)
class Phase1Config(Settings):
    """One Phase I experiment (`config/explorer.yaml`, section phase1)."""

    # --- the trials
    seed: int = setting(0, "seed of the trials' random speed, reflex disabling and object "
                        "placement")
    open_trials: int = setting(300, "swing-hand executions with the hand open", lo=0)
    clenched_trials: int = setting(100, "swing-hand executions with a clenched fist", lo=0)
    # --- the swing: its speed V, its direction, the reflex
    min_speed: float = setting(0.0, "[m/s] V ~ U[min_speed, max_speed]", lo=0.0)
    max_speed: float = setting(0.70, "[m/s] V ~ U[min_speed, max_speed]", lo=0.0)
    alpha: float = setting(0.0, "[rad] approach azimuth (Phase I swings along one direction)")
    reflex_disable_probability: float = setting(0.3, "share of trials whose reflex is switched "
                                                "off at a random moment", lo=0.0, hi=1.0)
    # --- the object's placement
    position_jitter: float = setting(0.005, "[m] object placement error, x and y", lo=0.0)
    yaw_jitter: float = setting(0.05, "[rad] object orientation error", lo=0.0)
    # --- batch mode
    teleport_prepare: bool = setting(True, "batch mode: the arm is put at the swing's start "
                                     "pose instead of moving there (the prepare phase, ~1.5 s "
                                     "of physics a trial; the graph always moves)")

    def __post_init__(self):
        if self.open_trials < 0 or self.clenched_trials < 0:
            raise ValueError("trial counts must be >= 0")
        if not 0 <= self.min_speed <= self.max_speed:
            raise ValueError("need 0 <= min_speed <= max_speed")
        if not 0 <= self.reflex_disable_probability <= 1:
            raise ValueError("reflex_disable_probability must be in [0, 1]")


@dataclass(frozen=True)
class TrialSpec:
    """What one Phase I trial does; a pure function of (config, hand state, index)."""

    hand_state: str
    index: int
    speed: float  # V [m/s]
    alpha: float  # [rad]
    disable_reflex: bool
    disable_fraction: float  # moment of the swing (reach start .. withdraw end) in [0, 1]
    object_seed: int  # placement jitter of the object

    @property
    def execution_id(self) -> int:
        """Unique over one run: open trials 1.., clenched trials 100001.."""
        return 1 + self.index + 100000 * HAND_CODES[self.hand_state]

    @property
    def key(self) -> tuple[str, int]:
        return (self.hand_state, self.index)


def trial_spec(config: Phase1Config, hand_state: str, index: int) -> TrialSpec:
    rng = np.random.default_rng([int(config.seed), HAND_CODES[hand_state], int(index)])
    speed = float(rng.uniform(config.min_speed, config.max_speed))
    disable = bool(rng.random() < config.reflex_disable_probability)
    fraction = float(rng.uniform(0.0, 1.0))
    object_seed = int(rng.integers(0, 2**31 - 1))
    return TrialSpec(hand_state, int(index), speed, float(config.alpha), disable,
                     fraction if disable else -1.0, object_seed)


def trial_specs(config: Phase1Config) -> list[TrialSpec]:
    """All trials of a run: the open-hand ones, then the clenched ones."""
    return ([trial_spec(config, "open", i) for i in range(config.open_trials)]
            + [trial_spec(config, "clenched", i) for i in range(config.clenched_trials)])


def series_from_record(spec: TrialSpec, record) -> ExecutionSeries:
    """The discovery input of one batch execution (an ExecutionRecord)."""
    return ExecutionSeries(
        spec.execution_id, spec.hand_state, np.asarray(record.t, float),
        np.asarray(record.palm_speed, float), np.asarray(record.direction, int),
        np.asarray(record.binary, bool), np.asarray(record.reflex_enabled, bool),
        {"V": spec.speed, "alpha": spec.alpha})


def execution_record_dict(spec: TrialSpec, series: ExecutionSeries, *, raw=None, convolved=None,
                          touch_state=None, outcome: dict | None = None) -> dict:
    """One dataset line: the trial, the discovery series and the extra touch channels."""
    d = {"hand_state": spec.hand_state, "index": spec.index, "spec": asdict(spec),
         "series": _compact(series.to_dict()), "outcome": outcome or {}}
    for name, arr in (("raw", raw), ("convolved", convolved), ("touch_state", touch_state)):
        if arr is not None:
            a = np.asarray(arr)
            d[name] = a.astype(int).tolist() if name == "touch_state" else _round(a)
    return d


def _round(a) -> list:
    return [round(float(v), 6) for v in np.asarray(a, float)]


def _compact(d: dict) -> dict:
    for k in ("t", "speed"):
        d[k] = _round(d[k])
    d["binary"] = [int(b) for b in d["binary"]]
    d["reflex"] = [int(b) for b in d["reflex"]]
    return d


def dataset_header(config: Phase1Config, source: str) -> dict:
    return {"format": DATASET_FORMAT, "version": DATASET_VERSION, "config": asdict(config),
            "source": source}


@dataclass
class Phase1Dataset:
    config: Phase1Config
    records: list[dict]
    problems: list[str] = field(default_factory=list)

    def executions(self) -> list[ExecutionSeries]:
        out = []
        for r in sorted(self.records, key=lambda r: (HAND_CODES[r["hand_state"]], r["index"])):
            s = dict(r["series"])
            out.append(ExecutionSeries.from_dict(s))
        return out


def load_phase1_dataset(path: str | Path) -> Phase1Dataset:
    contents = read_jsonl(path, DATASET_FORMAT)
    if contents.header.get("version") != DATASET_VERSION:
        raise ValueError(f"{path}: dataset version {contents.header.get('version')} "
                         f"(this code reads {DATASET_VERSION})")
    cfg = Phase1Config.from_dict(contents.header.get("config"))
    # A trial re-run after a crash may appear twice; the last one counts.
    unique = {(r["hand_state"], r["index"]): r for r in contents.records}
    return Phase1Dataset(cfg, list(unique.values()), contents.problems)


# --- in-process batch mode --------------------------------------------------------------------

def run_batch_trial(cell, spec: TrialSpec, motion_config=None, config: Phase1Config | None = None
                    ) -> dict:
    """Execute one trial on an in-process SimCell; return its dataset record."""

    cfg = config or Phase1Config()
    mcfg = motion_config or MotionConfig()
    if cfg.teleport_prepare:  # run_swing_hand_trial teleports a plan without prepare
        mcfg = dataclasses.replace(mcfg, prepare_duration=0.0)
    # The disable moment depends on the plan's phase timing, which V decides.
    rec = run_swing_hand_trial(cell, spec.speed, spec.alpha, spec.hand_state == "clenched",
                               reflex_disable_fraction=(spec.disable_fraction
                                                        if spec.disable_reflex else -1.0),
                               config=mcfg,
                               seed=spec.object_seed, jitter=cfg.position_jitter,
                               yaw_jitter=cfg.yaw_jitter)
    series = series_from_record(spec, rec)
    outcome = {"touch_segments": [s.state.name for s in rec.touch_segments()],
               "reflex_triggered_at": rec.trigger_time, "reflex_disabled_at": rec.disable_time,
               "object_status": rec.final_status(0),
               "object_displacement": _round(rec.object_displacement(0))}
    return execution_record_dict(spec, series, raw=rec.raw, convolved=rec.convolved,
                                 touch_state=rec.touch_state, outcome=outcome)


def run_isolated_trial(spec: TrialSpec, sim_config=None, motion_config=None,
                       config: Phase1Config | None = None) -> dict:
    """One trial in a fresh PyBullet world (~0.1 s to build): solver warm-start and contact
    caches left by earlier trials would otherwise make a record depend on the trial order,
    hence on the worker count."""

    with SimCell(sim_config) as cell:
        return run_batch_trial(cell, spec, motion_config, config)


def _batch_trial(setup, item) -> dict:
    sim_config, motion_config = setup
    spec, cfg = item
    return run_isolated_trial(spec, sim_config, motion_config, cfg)


@dataclass
class BatchResult:
    dataset: Path
    executed: int  # trials run now
    skipped: int  # trials already in the dataset (resumed)
    wall_time: float  # [s]

    @property
    def executions_per_minute(self) -> float:
        return 60.0 * self.executed / self.wall_time if self.wall_time > 0 else float("nan")


def run_phase1_batch(config: Phase1Config, dataset: str | Path, *, workers: int = 1,
                     sim_config=None, motion_config=None,
                     progress: Callable[[Iterable, int], Iterable] | None = None,
                     specs: list[TrialSpec] | None = None, backend: str = "local",
                     address: str | None = None) -> BatchResult:
    """Run (or resume) a Phase I exploration in-process, appending to `dataset`.

    `workers` > 1 runs trials in that many processes, one PyBullet world each, on `backend`
    local or ray (core.common.parallel; `address` a Ray cluster's); the records do not
    depend on the backend or the worker count (every trial is seeded from its spec).
    `progress(iterable, total)` wraps the result stream (e.g. a tqdm bar)."""

    sim_config = sim_config or SimCellConfig()
    motion_config = motion_config or MotionConfig()
    writer = JsonlWriter(dataset, dataset_header(config, "batch"), match_keys=("format",
                                                                                "version",
                                                                                "config"))
    done = {(r["hand_state"], r["index"]) for r in writer.existing}
    todo = [s for s in (specs if specs is not None else trial_specs(config))
            if s.key not in done]
    t0 = time.perf_counter()
    try:
        results = ordered_map(_batch_trial, [(s, config) for s in todo],
                              setup=(sim_config, motion_config), workers=workers,
                              backend=backend, address=address)
        for rec in (progress(results, len(todo)) if progress else results):
            writer.append(rec)
    finally:
        writer.close()
    return BatchResult(Path(dataset), len(todo), len(done), time.perf_counter() - t0)


def discover_from_dataset(path: str | Path, discovery: DiscoveryConfig | None = None):
    ds = load_phase1_dataset(path)
    return discover_primitives(ds.executions(), discovery), ds

