"""Scene mode (the explorer's `run: scene`; the paper's Figure 7): several objects on the table
at once, a prediction for every one, then the grasp on each in turn.

One scene: `scene_layout` draws `SceneConfig.objects` boxes, cylinders and spheres (seeded from
(seed, scene index)) and places them without overlap (footprint circles at least `min_gap`
apart) in an area around the object spot; the cell puts them on the table (the simulator
spawns them; on hardware an operator places them). `run_scene` then perceives the scene once,
asks for a prediction of the grasp's effect category for every detected object (its entity
vector f0 = (C, its features) and its own approach direction alpha), and grasps the detected
objects one by one, the one nearest the robot base first. Before each grasp it perceives again
and finds the object by its last centre (`track`, objects move when a neighbour is grasped);
f0 of the effect is the object's features in that frame; f_after is observed as in a Phase II
trial (`core.phase2.trial.observe_stable`, the hand still at the object), picking the object
out of the frame as the detection left over once the other objects have claimed theirs
(`grasped_object`). The effect f_after - f0 is categorised with the learned model (the
learner's ~/categorize_effect), and the grasped object leaves the scene (`cell.remove`) before
the next grasp: what the grasp did to it (held in the hand, pushed) does not disturb the next.
Every object gives one record (`scene_record`): predicted vs observed category, the ground
truth where the cell has it.
"""

from __future__ import annotations

import math
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from affordance_ros.core.cell.config import ObjectConfig
from affordance_ros.core.common.config import setting
from affordance_ros.core.phase2.features import entity_vector
from affordance_ros.core.phase2.trial import (
    Frame,
    Outcome,
    SeenObject,
    TrialError,
    half_extent_from_widths,
    object_feature_vector,
    observe_stable,
)
from affordance_ros.core.sim import objects as obj

SCENES_FORMAT = "affordance_ros/scene_predictions"


@dataclass(frozen=True)
class SceneConfig:
    """Scene mode (run: scene): several objects at once, predicted, then grasped in turn."""

    scenes: int = setting(1, "scenes to run", lo=0)
    objects: int = setting(4, "objects placed per scene", lo=1)
    seed: int = setting(3000, "seed of the scenes' objects, places and approach directions")
    size_min: float = setting(0.08, "[m] every dimension uniform in [size_min, size_max] "
                              "(paper's Phase II: 0.08-0.40; smaller here, so that several "
                              "fit the reachable area)", lo=0.0)
    size_max: float = setting(0.14, "[m] every dimension uniform in [size_min, size_max]",
                              lo=0.0)
    # the grasp primitive plans for approach directions alpha in [-alpha_max, alpha_max] and
    # object half extents up to 0.1 m at every centre the area allows (test_scene_mode.py);
    # with alpha -0.5 it does not reach the far corner on the +y side
    alpha_max: float = setting(0.25, "[rad] each object's approach direction alpha ~ "
                               "U[-alpha_max, alpha_max]", lo=0.0, hi=math.pi / 2)
    area_centre: tuple[float, float] = setting((0.56, -0.13), "[m] x, y of the centre of the "
                                               "area the objects stand in (robot base frame)")
    area: tuple[float, float] = setting((0.28, 0.62), "[m] x, y extent of that area: every "
                                        "object's footprint lies inside it")
    min_gap: float = setting(0.04, "[m] between two objects' footprint circles", lo=0.0)
    track_distance: float = setting(0.10, "[m] re-perceiving: a detection this close to an "
                                    "object's last centre is that object", lo=0.0)
    max_displacement: float = setting(0.5, "[m] f_after: the grasped object is the detection "
                                      "left over nearest its centre before the grasp, if "
                                      "within this (else it vanished)", lo=0.0)

    def __post_init__(self):
        object.__setattr__(self, "area", tuple(float(v) for v in self.area))
        object.__setattr__(self, "area_centre", tuple(float(v) for v in self.area_centre))
        if not 0 < self.size_min <= self.size_max:
            raise ValueError("scene: need 0 < size_min <= size_max")
        if len(self.area) != 2 or min(self.area) <= 0 or len(self.area_centre) != 2:
            raise ValueError("scene: area must be two extents > 0 [m], area_centre x, y")
        if self.scenes < 0 or self.objects < 1:
            raise ValueError("scene: scenes >= 0 and objects >= 1 required")


@dataclass(frozen=True)
class SceneObjectSpec:
    """One object of a scene's layout: where it stands (x, y world [m], resting on the table)
    and the approach direction alpha of its grasp."""

    index: int
    shape: str
    dimensions: tuple[float, ...]
    orientation: tuple[float, float, float, float]  # xyzw
    position: tuple[float, float]
    alpha: float


def scene_layout(config: SceneConfig, scene_index: int,
                 object_config: ObjectConfig | None = None, max_attempts: int = 200,
                 max_draws: int = 200) -> list[SceneObjectSpec]:
    """`config.objects` objects for scene `scene_index` (seeded from (seed, scene index)):
    shape by the cell's shape weights, every dimension uniform in [size_min, size_max], a
    random yaw (cylinders lying with the cell's probability), the whole footprint circle
    inside `area` about `area_centre` and at least `min_gap` between two circles; the grasp's
    alpha uniform in [-alpha_max, alpha_max]. A draw that leaves no room is drawn again;
    ValueError after `max_draws`."""
    ocfg = object_config or ObjectConfig()
    rng = np.random.default_rng([int(config.seed), 7, int(scene_index)])
    half = np.asarray(config.area, float) / 2
    spot = np.asarray(config.area_centre, float)
    for _draw in range(max_draws):
        drawn = []
        for _i in range(config.objects):
            shape = obj.sample_shape(rng, ocfg)
            dims = tuple(float(v) for v in rng.uniform(config.size_min, config.size_max,
                                                        obj.DIMENSION_COUNTS[shape]))
            orn = tuple(float(v) for v in obj.sample_orientation(rng, shape, ocfg))
            drawn.append((shape, dims, orn, obj.footprint_radius(shape, dims, orn),
                          float(rng.uniform(-config.alpha_max, config.alpha_max))))
        placed: dict[int, np.ndarray] = {}
        # the largest first: the small ones fit in the gaps the large ones leave
        for i in sorted(range(len(drawn)), key=lambda i: -drawn[i][3]):
            radius, room = drawn[i][3], half - drawn[i][3]
            if np.any(room < 0):
                break
            for _attempt in range(max_attempts):
                xy = spot + rng.uniform(-room, room)
                if all(np.hypot(*(xy - placed[j])) >= radius + drawn[j][3] + config.min_gap
                       for j in placed):
                    placed[i] = xy
                    break
            else:
                break
        if len(placed) == config.objects:
            return [SceneObjectSpec(i, shape, dims, orn,
                                    (float(placed[i][0]), float(placed[i][1])), alpha)
                    for i, (shape, dims, orn, _r, alpha) in enumerate(drawn)]
    raise ValueError(f"scene {scene_index}: no room for {config.objects} objects of "
                     f"{config.size_min}-{config.size_max} m in {config.area} m with gaps of "
                     f"{config.min_gap} m")


def nearest_first(centres: Sequence[Sequence[float]], origin=(0.0, 0.0)) -> list[int]:
    """Indices of `centres` (world x, y[, z]) by their horizontal distance from `origin` (the
    robot base), nearest first; ties keep the given order."""
    d = [math.hypot(c[0] - origin[0], c[1] - origin[1]) for c in centres]
    return sorted(range(len(centres)), key=lambda i: (d[i], i))


def track(detections: Sequence[Sequence[float]], known: dict, radius: float) -> dict:
    """Match detections (world centres) to known objects (key -> last world centre): the
    closest pair first, each detection and each object at most once, only pairs closer than
    `radius` (horizontal distance). Returns key -> detection index."""
    pairs = sorted((math.hypot(d[0] - c[0], d[1] - c[1]), k, j)
                   for k, c in known.items() for j, d in enumerate(detections))
    out, used = {}, set()
    for dist, k, j in pairs:
        if dist >= radius:
            break
        if k in out or j in used:
            continue
        out[k] = j
        used.add(j)
    return out


def grasped_object(objects: Sequence[SeenObject], target_xy, others: dict, radius: float,
                   max_displacement: float) -> SeenObject | None:
    """The grasped object in a frame after its grasp: the other objects (key -> centre
    before the grasp) claim their detections first (`track`), the grasped one is the
    detection left over nearest `target_xy`, within `max_displacement`; None = not seen."""
    located = [o for o in objects if o.position_world is not None]
    centres = [o.position_world for o in located]
    claimed = set(track(centres, others, radius).values())
    left = [(math.hypot(c[0] - target_xy[0], c[1] - target_xy[1]), j)
            for j, c in enumerate(centres) if j not in claimed]
    left = [(d, j) for d, j in left if d <= max_displacement]
    return located[min(left)[1]] if left else None


class SceneCell(Protocol):
    """What run_scene needs of a cell; the trial cell's perceive / grasp / home /
    reset_touch (core.phase2.trial.TrialCell) plus:"""

    object_spot: Sequence[float]

    async def place_scene(self, specs: Sequence[SceneObjectSpec]) -> list[dict] | None:
        """Put the scene's objects on the table (or wait for an operator); their ground truth
        (id, shape, dimensions, position, status) where the cell knows it."""

    async def remove(self, target: dict | None, centre) -> None:
        """Take the grasped object out of the scene: `target` its ground truth (None
        without), `centre` where it was perceived before its grasp."""

    async def scene_truth(self) -> list[dict] | None:
        """Ground truth of every object in the scene, where the cell knows it."""

    async def scene_image(self) -> tuple[np.ndarray, list] | None:
        """The depth image [m] of the last recorded frame and every detected object's pixel
        (u, v) in it, in the frame's object order; None when the cell has no image."""

    async def reset_touch(self) -> None: ...

    async def perceive(self, settle: float, record: bool) -> Frame: ...

    async def grasp(self, trial, behavior, target, half_extent: float) -> Outcome: ...

    async def home(self) -> Outcome: ...


@dataclass(frozen=True)
class _Approach:
    """The grasp's parameter for one object (what cell.grasp reads of a trial)."""

    alpha: float


def nearest_truth(truth: Sequence[dict] | None, centre) -> dict | None:
    """The ground-truth object whose centre is nearest `centre` (horizontally)."""
    if not truth or centre is None:
        return None
    return min(truth, key=lambda t: math.hypot(t["position"][0] - centre[0],
                                               t["position"][1] - centre[1]))


def _r(values, nd=4) -> list[float]:
    return [round(float(v), nd) for v in values]


def scene_record(scene: int, k: int, detected: int, order: int, seen: SeenObject, alpha,
                 truth: dict | None, pixel, predicted: dict) -> dict:
    """One object's record before its grasp (observed fields filled in by run_scene)."""
    return {"scene": scene, "object": k, "detected": detected, "order": order,
            "truth": None if truth is None else {
                "id": truth["id"], "shape": truth["shape"],
                "dimensions": _r(truth["dimensions"]), "position": _r(truth["position"])},
            "centre": _r(seen.position_world) if seen.position_world is not None else None,
            "pixel": None if pixel is None else _r(pixel, 1), "alpha": round(float(alpha), 4),
            "predicted": predicted, "observed": None, "match": None, "grasped": False}


async def run_scene(cell: SceneCell, scene: int, specs: Sequence[SceneObjectSpec], grasp,
                    phase2, config: SceneConfig,
                    predict: Callable[[np.ndarray, float], Awaitable[dict]],
                    categorize: Callable[[np.ndarray], Awaitable[dict]],
                    on_record: Callable[[dict], None] | None = None,
                    on_predicted: Callable[[list[dict], tuple | None], None] | None = None,
                    origin=(0.0, 0.0)) -> list[dict]:
    """One scene on `cell` (see the module docstring). `predict(f0, alpha)` -> {id, label,
    probabilities}; `categorize(effect)` -> {id, label, message}; `on_record(record)` gets
    each object's finished record (grasp order), `on_predicted(records, scene_image)` the
    records once every detected object has its prediction. Returns the records."""
    truth0 = await cell.place_scene(specs)
    await cell.reset_touch()
    frame0 = await cell.perceive(phase2.settle_time, record=True)
    image = await cell.scene_image()
    truth = await cell.scene_truth() or truth0
    seen = list(frame0.objects)
    # approach directions by detection: the nearest spec's alpha (the layout's), else seeded
    alphas = []
    for o in seen:
        near = min(specs, key=lambda s: math.hypot(s.position[0] - o.position_world[0],
                                                   s.position[1] - o.position_world[1])) \
            if specs and o.position_world is not None else None
        alphas.append(near.alpha if near is not None else 0.0)
    centres = [o.position_world if o.position_world is not None else (math.inf, math.inf)
               for o in seen]
    order = nearest_first(centres, origin)
    records = []
    for k, o in enumerate(seen):
        f0 = entity_vector(frame0.touch, object_feature_vector(o))
        predicted = await predict(f0, alphas[k])
        pixel = image[1][k] if image is not None and k < len(image[1]) else None
        rec = scene_record(scene, k, len(seen), order.index(k), o, alphas[k],
                           nearest_truth(truth, o.position_world), pixel, predicted)
        rec["features_predicted"] = _r(f0, 6)
        records.append(rec)
    if on_predicted is not None:
        on_predicted(records, image)
    last = {k: np.asarray(o.position_world, float) for k, o in enumerate(seen)
            if o.position_world is not None}
    for step, k in enumerate(order):
        rec = records[k]
        await cell.reset_touch()
        frame = await cell.perceive(phase2.settle_time, record=True)
        located = [o for o in frame.objects if o.position_world is not None]
        found = track([o.position_world for o in located], last, config.track_distance)
        for key, j in found.items():
            last[key] = np.asarray(located[j].position_world, float)
        if k not in found:
            rec["skipped"] = "not detected before its grasp"
            last.pop(k, None)
            if on_record is not None:
                on_record(rec)
            continue
        o0 = located[found[k]]
        f0 = entity_vector(frame.touch, object_feature_vector(o0))
        target_xy = np.asarray(o0.position_world, float)
        others = {key: c for key, c in last.items() if key != k}
        target = target_xy[:3 if phase2.reach_object_height else 2]
        before = nearest_truth(await cell.scene_truth(), target_xy)
        try:
            outcome = await cell.grasp(_Approach(rec["alpha"]), grasp, target,
                                       half_extent_from_widths(o0.widths))
        except TrialError as exc:  # e.g. not plannable here: the object stays in the scene
            rec["skipped"] = f"grasp not executed: {exc}"
            if on_record is not None:
                on_record(rec)
            continue

        def select(objects, target_xy=target_xy, others=others):
            return grasped_object(objects, target_xy, others, config.track_distance,
                                  config.max_displacement)

        obj1, waited, settled = await observe_stable(cell, phase2, phase2.observe_hold,
                                                     select)
        f_after = entity_vector(outcome.touch, object_feature_vector(obj1))
        # where f_after saw it (the hand still at the object)
        truth1 = None if before is None else next(
            (t for t in await cell.scene_truth() or () if t["id"] == before["id"]), None)
        home = await cell.home()
        effect = f_after - f0
        observed = await categorize(effect)
        rec.update({
            "grasped": True, "step": step, "grasp_centre": _r(target_xy),
            "observed": observed,
            "match": bool(observed["id"] >= 0 and observed["id"] == rec["predicted"]["id"]),
            "grasp": outcome.summary, "home": home.summary, "observe_wait": round(waited, 3),
            "settled": settled, "features_before": _r(f0, 6), "effect": _r(effect, 6)})
        if truth1 is not None:
            rec["status_after"] = truth1["status"]
            rec["displacement"] = _r(np.asarray(truth1["position"], float)
                                     - np.asarray(before["position"], float))
        last.pop(k, None)
        if on_record is not None:  # before the removal, which may wait for an operator
            on_record(rec)
        await cell.remove(before, target_xy)
    return records


def match_summary(records: Sequence[dict]) -> dict:
    """Predicted vs observed over scene records: grasped objects, categorised outcomes (the
    observed effect falls in a learned category), matches among them."""
    grasped = [r for r in records if r.get("grasped")]
    categorised = [r for r in grasped if r["observed"] and r["observed"]["id"] >= 0]
    matched = sum(1 for r in categorised if r["match"])
    return {"objects": len(records), "grasped": len(grasped),
            "categorised": len(categorised), "matched": matched,
            "match_fraction": matched / len(categorised) if categorised else float("nan")}
