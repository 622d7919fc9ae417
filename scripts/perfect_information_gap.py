#!/usr/bin/env python3
"""Why "perfect object information" predicts our effect categories worse than the computed
features: the categories of a Phase II dataset, predicted from several input sets on the same
balanced splits (each with its own C, gamma search).

    python scripts/perfect_information_gap.py output/benchmark_phase2/seed_0/relations.jsonl \\
        [more relations.jsonl] [--repeats 5]

Inputs (each + alpha): computed f0 (32 entries); perfect (type one-hot, dimensions, half
extents along / across the approach and vertically, the orientation moments in the approach
frame: core.phase2.predictor.approach_moments); perfect + the object's world rotation
matrix; perfect + f0's shape channel (27: visible surfaces' pixel counts, sizes, normals);
computed without f0's shape channel. Categories are learned with the run's seed, as
benchmark_phase2 does. If perfect + f0 shape closes the gap and the rotation
does not, the categories hinge on what the camera sees of the object, not on its geometry.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from affordance_ros.core.phase2.dataset import read_relations
from affordance_ros.core.phase2.features import CHANNELS
from affordance_ros.core.phase2.learning import (
    LearningConfig,
    learn_affordances,
    perfect_inputs,
    predictor_inputs,
    split_accuracies,
)


def main(argv=None) -> int:
    from scipy.spatial.transform import Rotation


    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("datasets", nargs="+")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    print("| dataset | categories | " + " | ".join(
        ["computed", "perfect", "perfect + rotation", "perfect + f0 shape",
         "computed - f0 shape"]) + " |")
    print("|---|---|" + "---|" * 5)
    for path in args.datasets:
        ds = read_relations(path)
        # the run's seed, as phase2_batch and benchmark_phase2 learn with it
        seed = int(ds.header.get("config", {}).get("phase2", {}).get("seed", 0))
        cfg = LearningConfig(seed=seed, perfect_baseline=False, learning_curve=())
        y = learn_affordances(ds, cfg).clustering.labels_
        x = predictor_inputs(ds)
        xp = perfect_inputs(ds)
        rotation = Rotation.from_quat(np.asarray(ds.pose)[:, 3:]).as_matrix().reshape(-1, 9)
        shape = CHANNELS["shape"]
        no_shape = np.delete(x, np.arange(x.shape[1])[shape], axis=1)
        inputs = {"computed": x, "perfect": xp, "rotation": np.hstack([xp, rotation]),
                  "f0 shape": np.hstack([xp, x[:, shape]]), "no shape": no_shape}
        rows = split_accuracies(y, inputs, cfg, args.repeats)
        cells = [f"{np.mean([r[k] for r in rows]):.3f} +- {np.std([r[k] for r in rows]):.3f}"
                 for k in inputs]
        counts = np.bincount(y[y >= 0])
        print(f"| {path} | {' / '.join(map(str, counts))} | " + " | ".join(cells) + " |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
