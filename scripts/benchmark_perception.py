#!/usr/bin/env python3
"""Benchmark the range-image perception core (no ROS): per-frame latency of
RangeFeatureExtractor.process on pre-rendered 176 x 144 SimCell frames (noise on, seeded).

Scenes: one box (three faces seen) at the object spot, and five objects (boxes, a sphere,
cylinders) spread over the table. Frames are rendered first (several noise draws, cycled);
only process() is timed, with the garbage collector left on, as in the node. Prints median,
p90, p99 and max [ms] of the wall-clock latency per scene, with and without the camera pose
(fitted table plane), and the median / p99 of the process CPU time (less sensitive to other
load on the machine; OpenCV may use a second thread, so CPU can exceed wall time).
Targets on the 2-core dev machine: median <= 5 ms (1 object), <= 8 ms (5 objects), p99 < 3x
the median.
Usage: scripts/benchmark_perception.py [--frames 300] [--renders 20] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from affordance_ros.core.perception import RangeFeatureExtractor  # noqa: E402
from affordance_ros.core.sim.cell import SimCell  # noqa: E402
from affordance_ros.core.sim.geometry import matrix_to_quaternion, rot_x, rot_z  # noqa: E402

SCENE_OBJECTS = [  # (shape, dims [m], (x, y), rotation)
    ("box", (0.20, 0.16, 0.14), (0.65, 0.0), rot_z(math.radians(35))),
    ("sphere", (0.14,), (0.85, 0.30), np.eye(3)),
    ("cylinder", (0.10, 0.20), (0.90, -0.15), np.eye(3)),
    ("box", (0.12, 0.10, 0.10), (0.50, -0.30), rot_z(0.3)),
    ("cylinder", (0.10, 0.25), (0.50, 0.30), rot_z(0.5) @ rot_x(math.pi / 2)),
]


def render(cell: SimCell, n_objects: int, renders: int):
    cell.remove_objects()
    for shape, dims, xy, rot in SCENE_OBJECTS[:n_objects]:
        cell.spawn_object(shape, dims, position=xy, orientation=matrix_to_quaternion(rot))
    return [cell.render_camera(noise=True) for _ in range(renders)]


def time_core(extractor: RangeFeatureExtractor, frames, pose, n_frames: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and process CPU time [ms] of each process() call."""
    for img in frames[:5]:  # warm-up (ray grid / pose caches, OpenCV's first calls)
        extractor.process(img.depth, img.confidence, img.intrinsics, pose)
    wall, cpu = np.empty(n_frames), np.empty(n_frames)
    for k in range(n_frames):
        img = frames[k % len(frames)]
        c0, t0 = time.process_time(), time.perf_counter()
        extractor.process(img.depth, img.confidence, img.intrinsics, pose)
        wall[k], cpu[k] = time.perf_counter() - t0, time.process_time() - c0
    return wall * 1e3, cpu * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=300, help="timed frames per scene (>= 200)")
    ap.add_argument("--renders", type=int, default=20, help="pre-rendered noise draws")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write the figures here (machine-readable)")
    args = ap.parse_args()
    if args.frames < 200:
        ap.error("--frames must be >= 200 (p99 needs them)")

    cell = SimCell(seed=args.seed)
    extractor = RangeFeatureExtractor()
    pose = cell.camera_pose()
    print(f"perception core, {cell.camera.intrinsics.width}x{cell.camera.intrinsics.height} "
          f"frames, {args.frames} timed frames per scene ({args.renders} noise draws)")
    print(f"{'scene':<34}{'found':>6}{'median':>9}{'p90':>8}{'p99':>8}{'max':>8}"
          f"{'p99/med':>9}{'cpu med':>9}{'cpu p99':>9}   [ms, wall clock; cpu = process time]")
    ok = True
    figures = {}
    try:
        for n in (1, 5):
            frames = render(cell, n, args.renders)
            for label, p in (("pose", pose), ("no pose (plane fit)", None)):
                found = len(extractor.process(frames[0].depth, frames[0].confidence,
                                              frames[0].intrinsics, p).objects)
                ms, cpu = time_core(extractor, frames, p, args.frames)
                med, p90, p99 = np.percentile(ms, [50, 90, 99])
                cmed, cp99 = np.percentile(cpu, [50, 99])
                print(f"{f'{n} object(s), {label}':<34}{found:>6}{med:>9.2f}{p90:>8.2f}"
                      f"{p99:>8.2f}{ms.max():>8.2f}{p99 / med:>9.2f}{cmed:>9.2f}{cp99:>9.2f}")
                figures[f"{n}_objects_{'pose' if p is not None else 'plane_fit'}"] = {
                    "found": found, "median_ms": med, "p90_ms": p90, "p99_ms": p99,
                    "max_ms": float(ms.max()), "cpu_median_ms": cmed, "frames": args.frames}
                if p is not None:
                    target = 5.0 if n == 1 else 8.0
                    ok &= bool(med <= target and p99 < 3 * med and found == n)
    finally:
        cell.close()
    print("targets (pose; median <= 5 / 8 ms, p99 < 3 x median):", "met" if ok else "MISSED")
    if args.json:
        import json

        Path(args.json).write_text(json.dumps({"scenes": figures, "targets_met": ok}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
