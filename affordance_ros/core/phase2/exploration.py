"""Phase II exploration: the discovered grasp primitive on boxes, cylinders and spheres.

Every trial places one object of random size (size_min..size_max, `size_sampling`) and
orientation at the fixed reachable spot, perceives it (range image -> Algorithm 1 features),
executes the grasp primitive b(alpha) with a random approach direction alpha (its reach stops
once the touch is ON, as the grasp's Phase I segments ended), notes the touch when the grasp
ends, and perceives again once the scene is still, the hand still at the object (the robot
self-filter keeps it out of the features; `observe_at: home` observes from the home pose
instead). f_after = (the touch at the grasp's end, the object features seen then). The
relation instance <effect, entity, behaviour(alpha)> is f_after - f0 with f = (C, object
features) (core.phase2.features); the simulator's ground truth (shape, dimensions, pose) is
stored beside it as the "perfect object information" baseline. Trials are seeded from (run
seed, trial index) and each runs in a fresh PyBullet world, so the dataset does not depend on
the worker count or the order of trials.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.common.config import Settings, setting
from affordance_ros.core.common.parallel import ordered_map
from affordance_ros.core.motion import MotionConfig
from affordance_ros.core.phase1.exploration import Phase1Config
from affordance_ros.core.phase2.dataset import RelationWriter
from affordance_ros.core.phase2.scene import SceneConfig
from affordance_ros.core.phase2.trial import (
    OBSERVE_AFTER,
    OBSERVE_AT,
    OBSERVE_UNTIL,
    SimTrialCell,
    TrialError,
    phase2_trial,
    run_sync,
)
from affordance_ros.core.sim import objects as obj

SHAPE_ORDER = ("box", "cylinder", "sphere")
GRASP_SIGNATURE = "open off->on reflex towards_object"
EXPLORER_STAGES = ("phase1", "phase2", "check", "scene")
PRESETS = {  # boxes, cylinders, spheres
    "quick": (150, 30, 30),
    "default": (600, 120, 120),
    "paper": (2000, 400, 400),
}


@dataclass(frozen=True)
class Phase2Config(Settings):
    """One Phase II experiment (`config/explorer.yaml`, section phase2). A `preset` entry
    (quick | default | paper: PRESETS) sets boxes, cylinders and spheres at once."""

    # --- the run: its objects and approach directions
    seed: int = setting(0, "seed of the trials' objects (shape size, orientation) and "
                        "approach directions")
    boxes: int = setting(600, "box trials", lo=0)
    cylinders: int = setting(120, "cylinder trials", lo=0)
    spheres: int = setting(120, "sphere trials", lo=0)
    size_min: float = setting(0.08, "[m] smallest object dimension", lo=0.0)
    size_max: float = setting(0.40, "[m] largest object dimension", lo=0.0)
    size_sampling: str = setting("per_dimension", "per_dimension: each dimension uniform "
                                 "in [size_min, size_max] | largest_uniform: the largest one "
                                 "uniform, the others up to it (every scale equally often)")
    alpha_max: float = setting(0.5, "[rad] approach direction alpha ~ U[-alpha_max, "
                               "alpha_max], below pi/2", lo=0.0, hi=math.pi / 2)
    # --- the grasp
    behavior_signature: str = setting(GRASP_SIGNATURE, "the discovered primitive Phase II "
                                      "executes, by its descriptor (select_primitive)")
    reach_object_height: bool = setting(True, "the grasp reaches at the perceived object "
                                        "centre's height (false: the palm's lowest height "
                                        "above the table, as in Phase I)")
    # --- perceiving f0 and f_after
    settle_time: float = setting(0.3, "[s sim] after placing, before perceiving f0", lo=0.0)
    observe_at: str = setting("grasp_end", "where f_after is observed: home (the arm beside the "
                              "table first) or grasp_end (the paper's: the hand still at the "
                              "object; needs the self-filter)")
    observe_hold: float = setting(0.3, "[s] still before the first f_after frame", lo=0.0)
    observe_after: str = setting("hold", "when f_after is taken: hold (the paper's: the frame "
                                 "observe_hold after the grasp ended, the hand still closed "
                                 "at the object, whatever still moves) or settled (once the "
                                 "scene stopped changing, as observe_until decides: a pushed "
                                 "ball is seen where it stops or not at all)")
    stable_tolerance: float = setting(0.01, "[m] observe by frames: f_after = the first frame "
                                      "whose object centre moved less than this (and that "
                                      "sees it as the frame before did)", lo=0.0)
    stable_interval: float = setting(0.5, "[s] between the frames compared (long enough for a "
                                     "rolling object to move beyond the sensor noise)", lo=0.0)
    max_observe_time: float = setting(8.0, "[s] give up waiting for the scene to settle",
                                      lo=0.0)
    # --- batch mode only: how the in-process trial runs
    observe_until: str = setting("rest", "batch mode: how settling and observing end: rest "
                                 "(every object slower than the cell's objects.moving_speed / "
                                 "moving_angular_speed for rest_time, or gone below the table "
                                 "top; camera frames only for f0 and f_after) or frames (two "
                                 "frames stable_interval apart agree, as the node graph does)")
    rest_time: float = setting(0.1, "[s] observe_until rest: how long the objects stay below "
                               "the moving speeds", lo=0.0)
    camera_noise: bool = setting(True, "batch mode: SR-4000 depth noise on the f0 / f_after "
                                 "frames")
    self_filter: bool = setting(True, "batch mode: mask the robot's own links in every "
                                "frame, as range_features does")
    # the free-space prepare move is 2 s of the ~6 s trial
    teleport_prepare: bool = setting(True, "batch mode: put the arm at the swing's start pose "
                                     "rather than simulating the prepare move to it (the "
                                     "graph mode moves the arm there)")
    # the follower interpolates cubically; 20 Hz is within 0.1 mm of the node's 60 Hz and
    # 3x cheaper
    trajectory_point_rate: float = setting(20.0, "[Hz] batch mode: IK point rate of the "
                                           "grasp's palm line", lo=0.0)
    home_duration: float = setting(1.0, "[s] batch mode: joint move to the home pose after "
                                   "the grasp's retreat", lo=0.0)
    home_after_observe: bool = setting(False, "batch mode, observe_at grasp_end: move the arm "
                                       "home after f_after (false: the trial ends at f_after; "
                                       "every batch trial has a fresh cell, so no later step "
                                       "needs the arm at home)")

    def __post_init__(self):
        if min(self.boxes, self.cylinders, self.spheres) < 0:
            raise ValueError("object counts must be >= 0")
        if not 0 < self.size_min <= self.size_max:
            raise ValueError("need 0 < size_min <= size_max")
        if self.size_sampling not in SIZE_SAMPLING:
            raise ValueError(f"size_sampling must be one of {', '.join(SIZE_SAMPLING)}, got "
                             f"{self.size_sampling!r}")
        if not self.trajectory_point_rate > 0:
            raise ValueError("trajectory_point_rate must be > 0")
        if not 0 <= self.alpha_max < math.pi / 2:
            raise ValueError("alpha_max must be in [0, pi/2)")
        if self.observe_until not in OBSERVE_UNTIL:
            raise ValueError(f"observe_until must be one of {', '.join(OBSERVE_UNTIL)}, got "
                             f"{self.observe_until!r}")
        if self.observe_after not in OBSERVE_AFTER:
            raise ValueError(f"observe_after must be one of {', '.join(OBSERVE_AFTER)}, got "
                             f"{self.observe_after!r}")
        if self.observe_at not in OBSERVE_AT:
            raise ValueError(f"observe_at must be one of {', '.join(OBSERVE_AT)}, got "
                             f"{self.observe_at!r}")

    @property
    def trials(self) -> int:
        return self.boxes + self.cylinders + self.spheres

    @classmethod
    @staticmethod
    def _prepare(values: dict) -> dict:
        """`preset` (quick | default | paper) sets the three object counts."""
        preset = values.pop("preset", "")
        if preset:
            if preset not in PRESETS:
                raise ValueError(f"unknown Phase II preset {preset!r} ({', '.join(PRESETS)})")
            values.update(dict(zip(("boxes", "cylinders", "spheres"), PRESETS[preset])))
        return values


@dataclass(frozen=True)
class TrialObjectConfig:
    """The small object of Phase I."""

    shape: str = setting("box", "shape of the Phase I object: box, cylinder or sphere")
    dimensions: tuple[float, ...] = setting((0.05, 0.05, 0.07), "[m] its dimensions (box: x, "
                                            "y, z; cylinder: diameter, height; sphere: "
                                            "diameter)")
    mass: float = setting(0.2, "[kg] its mass", lo=0.0)


@dataclass(frozen=True)
class CheckConfig:
    """Live /predict_effect checks on new objects (run: check / all)."""

    count: int = setting(20, "new objects checked with /predict_effect", lo=0)
    seed: int = setting(1000, "seed of the checked objects")


def check_trials(check: CheckConfig, phase2: Phase2Config) -> list[Phase2Trial]:
    """The live checks' objects: `check.count` boxes of their own seed, sized and approached
    as Phase II's trials are."""
    return phase2_trials(Phase2Config(seed=check.seed, boxes=check.count, cylinders=0,
                                      spheres=0, size_min=phase2.size_min,
                                      size_max=phase2.size_max,
                                      size_sampling=phase2.size_sampling,
                                      alpha_max=phase2.alpha_max))


@dataclass(frozen=True)
class ExplorerConfig(Settings):
    """The explorer node's parameters (`config/explorer.yaml`): which stages run, both
    phases' experiments, and where in the graph the services it calls live."""

    # --- what runs
    run: str = setting("phase1", "stages to run: phase1 | phase2 | check | scene, "
                       "comma-separated; all | idle (serve nothing, wait)")
    operator_mode: bool = setting(False, "hardware: no sim services, an operator places every "
                                  "object and calls ~/object_placed before each trial")
    exit_when_done: bool = setting(True, "shut the node down when the run is done")
    output_dir: str = setting("affordance_output/explorer", "folder of the run's outputs "
                              "(phase1_trials.jsonl, append-only, resumable)")
    trial_limit: int = setting(0, "only the first N trials (0 = all)", lo=0)
    train_after_phase2: bool = setting(True, "call the learner's ~/train when Phase II is "
                                       "done")
    home_after_trial: bool = setting(False, "bring the arm home after each Phase II trial, "
                                     "check and scene grasp; in simulation the cell's ~/reset "
                                     "before the next one puts it at rest anyway (operator "
                                     "mode always goes home)")
    # --- the experiments
    phase1: Phase1Config = field(default_factory=Phase1Config)
    phase2: Phase2Config = field(default_factory=Phase2Config)
    check: CheckConfig = field(default_factory=CheckConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    trial_object: TrialObjectConfig = field(default_factory=TrialObjectConfig)
    object_spot: tuple[float, float] = setting((0.65, 0.0), "[m] x, y of the fixed reachable "
                                               "trial spot (robot base frame)")
    settle_time: float = setting(0.3, "[s wall] after spawning the Phase I object, before the "
                                 "swing", lo=0.0)
    # --- what it calls in the graph, and how long it waits (wall clock)
    perception_timeout: float = setting(10.0, "[s wall] wait for a /perception/objects frame",
                                        lo=0.0)
    behavior_action: str = setting("/motion_controller/execute_behavior", "ExecuteBehavior "
                                   "action server")
    action_timeout: float = setting(60.0, "[s wall] per execution", lo=0.0)
    discovery_service: str = setting("/primitive_discovery/run_discovery", "Phase I discovery "
                                     "service")
    discovery_timeout: float = setting(300.0, "[s wall] discovery + report, learning", lo=0.0)
    sim_bridge: str = setting("/sim_bridge", "prefix of the sim-only services (~/reset, "
                              "~/spawn_object)")
    tactile_reset_service: str = setting("/tactile_preprocessor/reset", "touch perception's "
                                         "reset service (std_srvs/Trigger)")
    learner_train_service: str = setting("/affordance_learner/train", "the learner's train "
                                         "service")
    categorize_service: str = setting("/affordance_learner/categorize_effect", "the learner's "
                                      "categorize_effect service")
    service_timeout: float = setting(10.0, "[s wall] per service call", lo=0.0)

    def __post_init__(self):
        unknown = [m for m in self.stages if m not in EXPLORER_STAGES]
        if unknown:
            raise ValueError(f"unknown run stage(s) {unknown} ({', '.join(EXPLORER_STAGES)}, "
                             f"all, idle; comma-separated)")
        if self.trial_limit < 0 or self.check.count < 0:
            raise ValueError("trial_limit and check.count must be >= 0")
        if min(self.perception_timeout, self.action_timeout, self.service_timeout,
               self.discovery_timeout) <= 0 or self.settle_time < 0:
            raise ValueError("timeouts must be > 0 and settle_time >= 0")

    @property
    def stages(self) -> list[str]:
        if self.run == "all":
            return list(EXPLORER_STAGES)
        if self.run == "idle":
            return []
        return [m.strip() for m in self.run.split(",") if m.strip()]



@dataclass(frozen=True)
class Phase2Trial:
    index: int
    shape: str
    dimensions: tuple[float, ...]
    orientation: tuple[float, float, float, float]  # xyzw
    alpha: float
    seed: int


def shape_schedule(config: Phase2Config) -> list[str]:
    """Exactly `boxes` boxes etc., in an order shuffled by the run seed (a prefix of the
    run is a mixed sample too)."""
    shapes = (["box"] * config.boxes + ["cylinder"] * config.cylinders
              + ["sphere"] * config.spheres)
    order = np.random.default_rng([int(config.seed), 20]).permutation(len(shapes))
    return [shapes[i] for i in order]


SIZE_SAMPLING = ("largest_uniform", "per_dimension")


def sample_dimensions(rng: np.random.Generator, shape: str, config: Phase2Config) -> tuple:
    """An object's dimensions (core.cell.shapes convention) by config.size_sampling.

    largest_uniform draws the object's scale first, so an object small in every dimension (one
    the hand can close around) is as common as a large one; which dimension is the largest is
    random."""
    if config.size_sampling == "per_dimension":
        return obj.sample_dimensions(rng, shape, config)
    largest = rng.uniform(config.size_min, config.size_max)
    dims = np.concatenate([[largest], rng.uniform(config.size_min, largest,
                                                  obj._N_DIMS[shape] - 1)])
    return tuple(float(v) for v in rng.permutation(dims))


def phase2_trials(config: Phase2Config, object_config=None) -> list[Phase2Trial]:
    ocfg = object_config or SimCellConfig().objects
    out = []
    for i, shape in enumerate(shape_schedule(config)):
        rng = np.random.default_rng([int(config.seed), 2, i])
        dims = sample_dimensions(rng, shape, config)
        orn = tuple(float(v) for v in obj.sample_orientation(rng, shape, ocfg))
        alpha = float(rng.uniform(-config.alpha_max, config.alpha_max))
        out.append(Phase2Trial(i, shape, dims, orn, alpha, int(rng.integers(0, 2**31 - 1))))
    return out


# --- the behaviour ----------------------------------------------------------------------------

def select_primitive(primitives, signature: str):
    """The primitive matching "hand initial->final reflex|noreflex direction", e.g. the grasp
    "open off->on reflex towards_object" (how the explorer picks the behaviour of Phase II
    from the discovered ones); ValueError naming what was available."""
    try:
        hand, touch, reflex, direction = signature.split()
        initial, final = touch.split("->")
    except ValueError:
        raise ValueError(f"behaviour signature {signature!r} is not 'hand initial->final "
                         f"reflex|noreflex direction'") from None
    for p in primitives:
        if (p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction) == \
                (hand, initial, final, reflex == "reflex", direction):
            return p
    names = ", ".join(p.name for p in primitives) or "none"
    raise ValueError(f"no discovered primitive has the signature {signature!r} "
                     f"(discovered: {names})")


# --- one trial in-process ---------------------------------------------------------------------

def run_phase2_trial(trial: Phase2Trial, grasp, config: Phase2Config | None = None,
                     sim_config=None, motion_config=None, perception_config=None) -> dict:
    """Execute one Phase II trial (core.phase2.trial) in a fresh in-process cell; returns the
    relation-instance record (core.phase2.dataset) as a dict, with `extra` outcome details, or
    {"trial": i, "planning_error": ...}."""
    cfg = config or Phase2Config()
    with SimTrialCell(trial, cfg, sim_config, motion_config, perception_config) as cell:
        try:
            rec = run_sync(phase2_trial(cell, trial, grasp, cfg))
        except TrialError as exc:
            return {"trial": trial.index, "planning_error": str(exc)}
        rec.extra["sim_time"] = round(cell.cell.time, 3)
    return rec.to_dict()


# --- batch ------------------------------------------------------------------------------------

def _batch_trial(setup, trial) -> dict:
    grasp, cfg, sim_config, motion_config = setup
    return run_phase2_trial(trial, grasp, cfg, sim_config, motion_config)


@dataclass
class Phase2BatchResult:
    dataset: Path
    executed: int
    skipped: int
    planning_failures: int
    wall_time: float
    problems: list[str] = field(default_factory=list)

    @property
    def trials_per_minute(self) -> float:
        return 60.0 * self.executed / self.wall_time if self.wall_time > 0 else float("nan")


def run_phase2_batch(config: Phase2Config, grasp, dataset: str | Path, *, workers: int = 1,
                     sim_config=None, motion_config=None,
                     progress: Callable[[Iterable, int], Iterable] | None = None,
                     limit: int | None = None, backend: str = "local",
                     address: str | None = None) -> Phase2BatchResult:
    """Run (or resume) Phase II in-process, appending relation instances to `dataset`;
    `workers` processes on `backend` local or ray (core.common.parallel, `address` a Ray
    cluster's). The records do not depend on the backend or the worker count."""
    # The cell's physics and the motion settings shape every record too: a dataset written
    # under others is not resumed (JSON round trip: the header is read back with lists).
    cell = json.loads(json.dumps({"sim": asdict(sim_config or SimCellConfig()),
                                  "motion": asdict(motion_config or MotionConfig())}))
    writer = RelationWriter(dataset, source="batch",
                            config={"phase2": asdict(config), "behavior": grasp.name},
                            cell=cell)
    trials = phase2_trials(config)
    if limit is not None:
        trials = trials[:limit]
    todo = [t for t in trials if t.index not in writer.completed_trials]
    skipped = len(trials) - len(todo)
    failures, problems = 0, list(writer.problems)
    t0 = time.perf_counter()
    try:
        results = ordered_map(_batch_trial, todo,
                              setup=(grasp, config, sim_config, motion_config),
                              workers=workers, backend=backend, address=address)
        for rec in (progress(results, len(todo)) if progress else results):
            if "planning_error" in rec:
                failures += 1
                problems.append(f"trial {rec['trial']}: {rec['planning_error']}")
                continue
            writer.append(rec)
    finally:
        writer.close()
    return Phase2BatchResult(Path(dataset), len(todo) - failures, skipped, failures,
                             time.perf_counter() - t0, problems)


def trial_summary(trial: Phase2Trial) -> dict:
    return asdict(trial)
