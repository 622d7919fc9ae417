"""Phase II exploration: the discovered grasp primitive on boxes, cylinders and spheres.

Every trial places one object of random size (size_min..size_max per dimension) and
orientation at the fixed reachable spot, perceives it (range image -> Algorithm 1 features),
executes the grasp primitive b(alpha) with a random approach direction alpha (its reach stops
once the touch is ON, as the grasp's Phase I segments ended), notes the touch when the grasp
ends, brings the arm to its home pose (beside the table, out of the camera's table view; a
grasped object comes along), and perceives again once the features stop changing. f_after =
(the touch at the grasp's end, the object features seen from home): the camera cannot see the object
through the hand, and the hand no longer feels it at home unless it carried it. The
relation instance <effect, entity, behaviour(alpha)> is f_after - f0 with f = (C, object
features) (core.phase2.features); the simulator's ground truth (shape, dimensions, pose) is
stored beside it as the "perfect object information" baseline. Trials are seeded from (run
seed, trial index) and each runs in a fresh PyBullet world, so the dataset does not depend on
the worker count or the order of trials.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.motion import GraspReflex, MotionConfig, execute_swing_hand
from affordance_ros.core.motion.grasp_reflex import hand_closure
from affordance_ros.core.motion.primitives import plan_home, plan_primitive
from affordance_ros.core.motion.swing_hand import PlanningError
from affordance_ros.core.perception import RangeFeatureExtractor
from affordance_ros.core.perception.features import FEATURE_LENGTH
from affordance_ros.core.perception.tactile import TouchPerception
from affordance_ros.core.phase2.dataset import RelationRecord, RelationWriter
from affordance_ros.core.phase2.features import entity_vector
from affordance_ros.core.sim import SimCell
from affordance_ros.core.sim import objects as obj

SHAPE_ORDER = ("box", "cylinder", "sphere")
PRESETS = {  # boxes, cylinders, spheres
    "quick": (150, 30, 30),
    "default": (600, 120, 120),
    "paper": (2000, 400, 400),
}


@dataclass(frozen=True)
class Phase2Config:
    """One Phase II experiment (`config/explorer.yaml`, section phase2)."""

    seed: int = 0
    boxes: int = 600
    cylinders: int = 120
    spheres: int = 120
    size_min: float = 0.08  # [m] every dimension uniform in [size_min, size_max]
    size_max: float = 0.40
    alpha_max: float = 0.5  # [rad] approach direction alpha ~ U[-alpha_max, alpha_max]
    settle_time: float = 0.3  # [s sim] after placing, before perceiving f0
    home_duration: float = 1.0  # [s] joint move to the home pose after the grasp's retreat
    observe_hold: float = 0.3  # [s] still before the first f_after frame
    stable_tolerance: float = 0.01  # f_after = first frame whose features moved less
    stable_interval: float = 0.2  # [s] between the frames compared
    max_observe_time: float = 2.0  # [s] give up waiting for the scene to settle
    camera_noise: bool = True
    # Batch mode: put the arm at the swing's start pose rather than simulating the free-space
    # prepare move to it (2 s of the ~6 s trial; the graph mode moves the arm there).
    teleport_prepare: bool = True
    # Batch mode: plan the grasp's palm line with IK at this point rate [Hz] (the follower
    # interpolates cubically; 20 Hz is within 0.1 mm of the node's 60 Hz and 3x cheaper).
    trajectory_point_rate: float = 20.0

    def __post_init__(self):
        if min(self.boxes, self.cylinders, self.spheres) < 0:
            raise ValueError("object counts must be >= 0")
        if not 0 < self.size_min <= self.size_max:
            raise ValueError("need 0 < size_min <= size_max")
        if not self.trajectory_point_rate > 0:
            raise ValueError("trajectory_point_rate must be > 0")
        if not 0 <= self.alpha_max < math.pi / 2:
            raise ValueError("alpha_max must be in [0, pi/2)")

    @property
    def trials(self) -> int:
        return self.boxes + self.cylinders + self.spheres

    @classmethod
    def from_dict(cls, values: dict | None) -> Phase2Config:
        values = dict(values or {})
        preset = values.pop("preset", "")
        if preset:
            if preset not in PRESETS:
                raise ValueError(f"unknown Phase II preset {preset!r} ({', '.join(PRESETS)})")
            values.update(dict(zip(("boxes", "cylinders", "spheres"), PRESETS[preset])))
        unknown = set(values) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown Phase II settings: {sorted(unknown)}")
        return cls(**values)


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


def phase2_trials(config: Phase2Config, object_config=None) -> list[Phase2Trial]:
    ocfg = object_config or SimCellConfig().objects
    out = []
    for i, shape in enumerate(shape_schedule(config)):
        rng = np.random.default_rng([int(config.seed), 2, i])
        dims = tuple(float(v) for v in rng.uniform(config.size_min, config.size_max,
                                                    obj._N_DIMS[shape]))
        orn = tuple(float(v) for v in obj.sample_orientation(rng, shape, ocfg))
        alpha = float(rng.uniform(-config.alpha_max, config.alpha_max))
        out.append(Phase2Trial(i, shape, dims, orn, alpha, int(rng.integers(0, 2**31 - 1))))
    return out


# --- perception of the trial object -----------------------------------------------------------

def select_object(objects, near_world_xy) -> object | None:
    """The perceived object whose world centre is nearest `near_world_xy` (x, y)."""
    best, best_d = None, float("inf")
    for o in objects:
        if o.position_world is None:
            continue
        d = float(np.hypot(*(np.asarray(o.position_world[:2]) - np.asarray(near_world_xy))))
        if d < best_d:
            best, best_d = o, d
    return best


def object_feature_vector(obj) -> np.ndarray:
    """The 31 object features, all 0 (visibility 0) when the object is not seen."""
    return np.zeros(FEATURE_LENGTH) if obj is None else np.asarray(obj.features, float)


def half_extent_from_widths(widths, lo: float = 0.03, hi: float = 0.3) -> float:
    """Half the object's largest horizontal surface extent [m] (surface widths w): how far
    the swing's start pose must stay from the object centre."""
    widths = [float(w) for w in widths]
    return float(np.clip(max(widths) / 2, lo, hi)) if widths else lo


def perceived_half_extent(obj, lo: float = 0.03, hi: float = 0.3) -> float:
    return half_extent_from_widths([] if obj is None else [s.w for s in obj.surfaces], lo, hi)


def feature_change(a, b) -> float:
    """Largest absolute difference of two object feature vectors (stability test)."""
    return float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))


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

def _perceive(cell, extractor, noise: bool):
    img = cell.render_camera(noise=noise)
    return extractor.process(img.depth, img.confidence, img.intrinsics,
                             (img.position, img.orientation)).objects


def run_phase2_trial(trial: Phase2Trial, grasp, config: Phase2Config | None = None,
                     sim_config=None, motion_config=None, perception_config=None) -> dict:
    """Execute one Phase II trial in a fresh cell; returns the relation-instance record
    (core.phase2.dataset) as a dict, with `extra` outcome details."""

    cfg = config or Phase2Config()
    mcfg = motion_config or MotionConfig()
    extractor = RangeFeatureExtractor(perception_config)
    with SimCell(sim_config, seed=trial.seed) as cell:
        spot = np.asarray(cell.config.object_spot, float)
        cell.spawn_object(trial.shape, trial.dimensions, orientation=trial.orientation)
        cell.step(int(round(cfg.settle_time / cell.timestep)))
        truth0 = cell.object_ground_truth()[0]
        o0 = select_object(_perceive(cell, extractor, cfg.camera_noise), spot)
        f0 = entity_vector(0.0, object_feature_vector(o0))
        extra = {"status_before": truth0.status}
        target = (np.array([spot[0], spot[1], mcfg.default_object_position[2]])
                  if o0 is None else np.asarray(o0.position_world, float))
        plan_cfg = dataclasses.replace(
            mcfg, trajectory_point_rate=cfg.trajectory_point_rate,
            prepare_duration=0.0 if cfg.teleport_prepare else mcfg.prepare_duration)
        try:
            plan = plan_primitive(cell.kinematics, grasp, trial.alpha, None, plan_cfg,
                                  start_configuration=cell.joint_state().positions[:7],
                                  object_position=[target[0], target[1],
                                                   mcfg.default_object_position[2]],
                                  object_half_extent=perceived_half_extent(o0))
        except PlanningError as exc:
            return {"trial": trial.index, "planning_error": str(exc)}
        touch = TouchPerception()
        if cfg.teleport_prepare:
            cell.set_arm_configuration(plan.start_configuration)
            cell.step()
            extra["start_pose_touch"] = bool(np.any(cell.tactile().contact))
        rec = execute_swing_hand(cell, plan, GraspReflex(mcfg), touch)
        q = cell.joint_state().positions
        holding = hand_closure(q[7:]) > 0.2
        home = plan_home(cell.kinematics, q[:7], mcfg, cfg.home_duration, cfg.observe_hold)
        rec_home = execute_swing_hand(cell, home, GraspReflex(mcfg), touch, holding=holding,
                                      reset_perception=False)
        # f_after: once two frames stable_interval apart agree (the scene stopped changing)
        steps = max(1, int(round(cfg.stable_interval / cell.timestep)))
        prev = object_feature_vector(select_object(_perceive(cell, extractor, False), spot))
        waited = 0.0
        while True:
            cell.step(steps)
            waited += steps * cell.timestep
            cur_obj = select_object(_perceive(cell, extractor, False), spot)
            cur = object_feature_vector(cur_obj)
            if feature_change(cur, prev) < cfg.stable_tolerance or \
                    waited >= cfg.max_observe_time:
                break
            prev = cur
        if cfg.camera_noise:  # the stored frame has the sensor's noise, like f0
            cur_obj = select_object(_perceive(cell, extractor, True), spot)
        # C after = the touch when the grasp ends (hand still on the object); the object
        # features after = the scene once the arm is home (the hand no longer hides it).
        f_after = entity_vector(float(rec.convolved[-1]), object_feature_vector(cur_obj))
        truth = cell.object_ground_truth()[0]
        extra.update({
            "status_after": truth.status, "reflex_triggered": rec.trigger_time is not None,
            "touch_at_home": round(float(rec_home.convolved[-1]), 4),
            "stopped_on_touch": rec.plan is not plan,  # the reach ended on touch ON
            "touch_segments": [s.state.name for s in rec.touch_segments()],
            "observe_wait": round(waited, 3), "settled": waited < cfg.max_observe_time,
            "object_displacement": [round(float(v), 4) for v in
                                    truth.position - truth0.position],
            "sim_time": round(rec.t[-1] + rec_home.t[-1] + waited, 3)})
        pose0 = [*truth0.position.tolist(), *truth0.orientation.tolist()]
        return RelationRecord(trial.index, grasp.name, [trial.alpha], f0.tolist(),
                              f_after.tolist(), seed=trial.seed, shape=trial.shape,
                              dimensions=list(trial.dimensions), pose=pose0,
                              extra=extra).to_dict()


# --- batch ------------------------------------------------------------------------------------

_SETUP = None


def _init(setup):
    global _SETUP
    _SETUP = setup


def _run(trial):
    grasp, cfg, sim_config, motion_config = _SETUP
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
                     limit: int | None = None) -> Phase2BatchResult:
    """Run (or resume) Phase II in-process, appending relation instances to `dataset`."""
    writer = RelationWriter(dataset, source="batch",
                            config={"phase2": asdict(config), "behavior": grasp.name})
    trials = phase2_trials(config)
    if limit is not None:
        trials = trials[:limit]
    todo = [t for t in trials if t.index not in writer.completed_trials]
    skipped = len(trials) - len(todo)
    failures, problems = 0, list(writer.problems)
    t0 = time.perf_counter()
    try:
        if workers <= 1:
            results = (run_phase2_trial(t, grasp, config, sim_config, motion_config)
                       for t in todo)
            pool = None
        else:
            pool = mp.get_context("spawn").Pool(  # see core.phase1.exploration: no fork under rclpy
                workers, initializer=_init, initargs=((grasp, config, sim_config,
                                                       motion_config),))
            results = pool.imap(_run, todo, chunksize=1)
        for rec in (progress(results, len(todo)) if progress else results):
            if "planning_error" in rec:
                failures += 1
                problems.append(f"trial {rec['trial']}: {rec['planning_error']}")
                continue
            writer.append(rec)
        if pool is not None:
            pool.close()
            pool.join()
    finally:
        writer.close()
    return Phase2BatchResult(Path(dataset), len(todo) - failures, skipped, failures,
                             time.perf_counter() - t0, problems)


def trial_summary(trial: Phase2Trial) -> dict:
    return asdict(trial)
