#!/usr/bin/env python3
"""Record, or compare against a record, the perception of single Phase II objects.

The Phase II categories are learned from these 31-entry feature vectors, so a perception
change must leave them as they were (or explain the change as a smaller ground-truth error).
Each frame: the object of one `phase2_trials(Phase2Config(seed=...))` trial spawned by
SimCell.spawn_object at the object spot as the batch trial places it, settled for the trial's
settle time, rendered with noise seeded by the trial's seed, processed with the camera pose.

    scripts/single_object_features.py --out /tmp/before.npz             # record
    scripts/single_object_features.py --out /tmp/after.npz --compare /tmp/before.npz

The comparison prints, per feature group, the max and median absolute difference over the
frames, the number of frames whose detected object count changed, and the centre error
against the ground truth (before / after).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from affordance_ros.core.perception import FEATURE_LENGTH, RangeFeatureExtractor  # noqa: E402
from affordance_ros.core.phase2.exploration import Phase2Config, phase2_trials  # noqa: E402
from affordance_ros.core.sim import SimCell  # noqa: E402

GROUPS = {"visibility": [0], "position": [1, 2, 3]}
for _k in range(3):
    _o = 4 + 9 * _k
    GROUPS[f"s{_k} area"] = [_o]
    GROUPS[f"s{_k} w, h"] = [_o + 1, _o + 2]
    GROUPS[f"s{_k} normal mean"] = [_o + 3, _o + 4, _o + 5]
    GROUPS[f"s{_k} normal std"] = [_o + 6, _o + 7, _o + 8]


def record(frames: int, seed: int) -> dict[str, np.ndarray]:
    cfg = Phase2Config(seed=seed, boxes=frames * 5 // 7, cylinders=frames // 7,
                       spheres=frames - frames * 5 // 7 - frames // 7)
    trials = phase2_trials(cfg)
    extractor = RangeFeatureExtractor()
    feats = np.zeros((len(trials), FEATURE_LENGTH))
    counts = np.zeros(len(trials), int)
    err = np.full(len(trials), np.nan)
    cell = SimCell(seed=seed)
    try:
        for i, trial in enumerate(trials):
            cell.reset()
            cell.spawn_object(trial.shape, trial.dimensions, orientation=trial.orientation)
            cell.step(int(round(cfg.settle_time / cell.timestep)))
            cell.camera.rng = np.random.default_rng(trial.seed)
            img = cell.render_camera(noise=True)
            res = extractor.process(img.depth, img.confidence, img.intrinsics,
                                    (img.position, img.orientation))
            counts[i] = len(res.objects)
            feats[i] = res.primary_features()
            if res.objects:
                gt = cell.object_ground_truth()[0].position
                err[i] = float(np.linalg.norm(res.objects[0].position_world - gt))
    finally:
        cell.close()
    return {"features": feats, "counts": counts, "centre_error": err,
            "shapes": np.array([t.shape for t in trials])}


def compare(before: dict, after: dict) -> None:
    fb, fa = before["features"], after["features"]
    if fb.shape != fa.shape:
        raise SystemExit(f"records differ in size: {fb.shape} vs {fa.shape}")
    changed_count = int((before["counts"] != after["counts"]).sum())
    print(f"{len(fb)} frames; detected object count changed in {changed_count}")
    print(f"{'feature group':<20}{'max |diff|':>12}{'median |diff|':>15}{'frames changed':>16}")
    for name, idx in GROUPS.items():
        d = np.abs(fa[:, idx] - fb[:, idx])
        print(f"{name:<20}{d.max():>12.3g}{np.median(d):>15.3g}"
              f"{int((d.max(axis=1) > 0).sum()):>16}")
    for label, rec in (("before", before), ("after", after)):
        e = rec["centre_error"][np.isfinite(rec["centre_error"])] * 100
        print(f"centre error {label}: median {np.median(e):.2f} cm, p90 "
              f"{np.percentile(e, 90):.2f} cm, max {e.max():.2f} cm")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=210)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, help="write the record here (.npz)")
    ap.add_argument("--compare", help="a record to compare the new one with")
    args = ap.parse_args()
    rec = record(args.frames, args.seed)
    np.savez(args.out, **rec)
    print(f"recorded {len(rec['counts'])} frames to {args.out}")
    if args.compare:
        with np.load(args.compare) as f:
            compare(dict(f), rec)
    return 0


if __name__ == "__main__":
    sys.exit(main())
