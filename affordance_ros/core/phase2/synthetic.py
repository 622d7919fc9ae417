"""A toy Phase II world for tests and benchmarks: relation instances without the simulator.

The grasp primitive b(alpha) approaches an object from direction alpha [rad]. Outcomes follow
simple physics-flavoured rules, so the categories are predictable from (f0, alpha), as the
paper's are from the real cell:

* the hand encloses the object if its extent across the approach direction is below
  `hand_span` (a box's extent depends on its yaw relative to alpha) -> **grasped**: the touch
  signal rises and stays up; a small object (lower and narrower than `hidden_size`) is then
  hidden by the hand -> **grasped and disappeared** (visibility 1 -> 0);
* otherwise the hand pushes it: a sphere rolls off the table and a tall slim cylinder topples
  off -> **disappeared**; anything else slides along alpha -> **pushed** (position change,
  touch back to 0);
* `label_noise` of the trials get a random outcome (sensor / physics noise).

Perceived features imitate Algorithm 1 (camera optical frame: x right, y down, z forward): up to
3 surfaces with pixel counts from the face areas, metric extents, mean normals and normal
spreads, with noise. A trial is seeded from (seed, trial index), so datasets are reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from affordance_ros.core.phase2.dataset import RelationDataset, RelationRecord
from affordance_ros.core.phase2.features import ENTITY_LENGTH

OUTCOMES = ("grasped", "grasped_disappeared", "pushed", "disappeared")
PIXELS_PER_M2 = 60000.0  # SR-4000-like: ~4 mm pixels at ~1 m


@dataclass(frozen=True)
class ToyWorld:
    size_range: tuple[float, float] = (0.08, 0.40)  # [m] object dimensions (paper: 8-40 cm)
    shape_weights: tuple[float, float, float] = (2000, 400, 400)  # box, cylinder, sphere
    alpha_range: tuple[float, float] = (-0.8, 0.8)  # [rad] approach direction
    hand_span: float = 0.22  # [m] widest extent the hand encloses
    hidden_size: float = 0.2  # [m] a grasped object lower and narrower than this is hidden
    topple_ratio: float = 1.3  # cylinder height / diameter above which a push topples it
    label_noise: float = 0.03
    feature_noise: float = 1.0  # scale of the perception noise
    behavior: str = "grasp"


def _surface(area, w, h, normal, spread, rng, noise):
    a = max(area * PIXELS_PER_M2 * (1 + 0.05 * noise * rng.standard_normal()), 1.0)
    n = np.asarray(normal, float) + 0.02 * noise * rng.standard_normal(3)
    n /= np.linalg.norm(n)
    s = np.abs(np.asarray(spread, float) + 0.01 * noise * rng.standard_normal(3))
    return np.concatenate([[round(a), w + 0.005 * noise * rng.standard_normal(),
                            h + 0.005 * noise * rng.standard_normal()], n, s])


def perceive(shape: str, dims, yaw: float, position, rng, noise=1.0, occlusion=0.0):
    """Synthetic 31-entry object features (visibility, position, 3 surfaces)."""
    up = np.array([0.0, -0.6, -0.8])  # table normal seen from the camera (tilted down)
    surfaces = []
    if shape == "box":
        x, y, z = dims
        surfaces.append(_surface(x * y * 0.8, x, y, up, [0.02] * 3, rng, noise))
        for side, (length, angle) in enumerate(((x, yaw), (y, yaw + np.pi / 2))):
            facing = abs(np.cos(angle))  # how squarely the face looks at the camera
            if facing < 0.2:
                continue
            normal = [np.sin(angle) * (1 if side else -1), 0.3, -facing]
            surfaces.append(_surface(length * z * 0.6 * facing, length, z, normal, [0.03] * 3,
                                     rng, noise))
    elif shape == "cylinder":
        d, h = dims
        surfaces.append(_surface(np.pi * d * d / 4 * 0.8, d, d, up, [0.02] * 3, rng, noise))
        surfaces.append(_surface(d * h * 0.5, d, h, [0.0, 0.3, -0.95], [0.45, 0.05, 0.2], rng,
                                 noise))
    else:
        d = dims[0]
        surfaces.append(_surface(np.pi * d * d / 4, d, d, [0.0, -0.2, -0.98], [0.4, 0.4, 0.15],
                                 rng, noise))
    surfaces.sort(key=lambda s: -s[0])
    f = np.zeros(ENTITY_LENGTH - 1)
    f[0] = 1.0
    f[1:4] = np.asarray(position) + 0.003 * noise * rng.standard_normal(3)
    for k, s in enumerate(surfaces[:3]):
        s = s.copy()
        s[0] = max(round(s[0] * (1 - occlusion)), 1.0)
        f[4 + 9 * k:13 + 9 * k] = s
    return f


def generate_trial(world: ToyWorld, seed: int, trial: int) -> tuple[RelationRecord, str]:
    """One relation instance and its true outcome name."""
    rng = np.random.default_rng([seed, trial])
    w = np.asarray(world.shape_weights, float)
    shape = ("box", "cylinder", "sphere")[rng.choice(3, p=w / w.sum())]
    lo, hi = world.size_range
    if shape == "box":
        dims = list(rng.uniform(lo, hi, 3))
    elif shape == "cylinder":
        dims = list(rng.uniform(lo, hi, 2))
    else:
        dims = [rng.uniform(lo, hi)]
    yaw = rng.uniform(-np.pi / 2, np.pi / 2) if shape == "box" else 0.0
    alpha = rng.uniform(*world.alpha_range)
    height = dims[2] if shape == "box" else dims[-1]

    if shape == "box":  # extent across the approach direction
        across = abs(dims[0] * np.sin(yaw - alpha)) + abs(dims[1] * np.cos(yaw - alpha))
    else:
        across = dims[0]
    if across <= world.hand_span:
        outcome = ("grasped_disappeared" if max(across, height) < world.hidden_size
                   else "grasped")
    elif shape == "sphere" or (shape == "cylinder" and height > world.topple_ratio * dims[0]):
        outcome = "disappeared"
    else:
        outcome = "pushed"
    if rng.uniform() < world.label_noise:
        outcome = OUTCOMES[rng.integers(len(OUTCOMES))]

    centre_world = np.array([0.0, 0.0, height / 2])
    cam = np.array([0.0, 0.1, 0.9]) - np.array([0.0, 0.6, 0.8]) * height / 2  # camera frame
    noise = world.feature_noise
    obj0 = perceive(shape, dims, yaw, cam, rng, noise)
    before = np.concatenate([[0.0], obj0])
    after = np.zeros(ENTITY_LENGTH)
    if outcome in ("grasped", "grasped_disappeared"):
        after[0] = rng.uniform(0.3, 0.6)  # several hand zones keep touching
    if outcome == "grasped":
        shift = 0.01 * rng.standard_normal(3)
        after[1:] = perceive(shape, dims, yaw, cam + shift, rng, noise,
                             occlusion=rng.uniform(0.3, 0.6))
    elif outcome == "pushed":
        dist = rng.uniform(0.06, 0.15)
        move = dist * np.array([0.3 * np.sin(alpha), 0.0, np.cos(alpha)])  # mostly away
        after[0] = max(0.0, 0.01 * rng.standard_normal())
        after[1:] = perceive(shape, dims, yaw + 0.2 * rng.standard_normal(), cam + move, rng,
                             noise)
        centre_world[:2] += [dist * np.cos(alpha), dist * np.sin(alpha)]
    pose = [*centre_world, 0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))]
    rec = RelationRecord(trial=trial, behavior=world.behavior, alpha=[float(alpha)],
                         features_before=before.tolist(), features_after=after.tolist(),
                         seed=int(seed), shape=shape, dimensions=[float(v) for v in dims],
                         pose=[float(v) for v in pose], extra={"outcome": outcome})
    return rec, outcome


def generate_dataset(n: int, seed: int = 0, world: ToyWorld | None = None) -> RelationDataset:
    world = world or ToyWorld()
    records = [generate_trial(world, seed, t)[0].to_dict() for t in range(n)]
    ds = RelationDataset.from_records(records, header={"source": "synthetic toy world"})
    return ds


def true_outcomes(n: int, seed: int = 0, world: ToyWorld | None = None) -> list[str]:
    world = world or ToyWorld()
    return [generate_trial(world, seed, t)[1] for t in range(n)]
