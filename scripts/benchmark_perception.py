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

Cluttered tables: `--clutter-scenes` seeded scenes of 5 objects of 8-25 cm spread over the
table, at least 3 cm apart, many a few centimetres from a neighbour (core.sim.scenes), each
timed `--clutter-repeats` times in rotation; prints the median and p99 per frame [ms, wall
clock and CPU] and how many of the objects with >= 150 visible pixels were found unmerged.
Target: median <= 6 ms, p99 <= 3x the median.

Robot self-filter: three scenes with one box and the arm posed (at rest, out of the table
region; the hand beside the box; the hand over the table), each frame processed without the
filter and with it as range_features runs it (link frames from the joint positions through
ArmKinematics, the mask with the region-of-interest culling, then process(..., self_mask));
the two alternate frame by frame, `--filter-runs` times. Prints per scene the median over the
runs of each run's median [ms, wall clock] and CPU time: without, with, the difference, and the
filter's own cost (FK + mask). Target: the filter's own cost <= 2 ms a frame.
Usage: scripts/benchmark_perception.py [--frames 300] [--renders 20] [--seed 0]
           [--filter-runs 3] [--clutter-scenes 60] [--clutter-repeats 5]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from affordance_ros.core.cell.geometry import matrix_to_quaternion, rot_x, rot_z  # noqa: E402
from affordance_ros.core.perception import RangeFeatureExtractor  # noqa: E402
from affordance_ros.core.sim.cell import SimCell  # noqa: E402
from affordance_ros.core.sim.scenes import cluttered_scene, score_scene  # noqa: E402
from affordance_ros.tools.benchmark import write_figures  # noqa: E402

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


def time_clutter(cell: SimCell, extractor: RangeFeatureExtractor, n_scenes: int,
                 repeats: int, seed: int) -> dict:
    """Cluttered 5-object frames: per-frame wall/CPU time [ms] and the detection count."""
    scenes = [cluttered_scene(cell, np.random.default_rng([seed, 24, k]), n_objects=5)
              for k in range(n_scenes)]
    found = big = 0
    for sc in scenes:
        img = sc.image
        res = extractor.process(img.depth, img.confidence, img.intrinsics,
                                (img.position, img.orientation))
        score = score_scene(sc, res)
        merged = {i for grp in score.merged for i in grp}
        for i, o in enumerate(sc.objects):
            if o.visible_pixels >= 150:
                big += 1
                found += score.matched[i] is not None and i not in merged
    frames = [sc.image for sc in scenes]
    poses = [(img.position, img.orientation) for img in frames]
    for img, pose in zip(frames[:5], poses[:5]):  # warm-up
        extractor.process(img.depth, img.confidence, img.intrinsics, pose)
    n = n_scenes * repeats
    wall, cpu = np.empty(n), np.empty(n)
    for k in range(n):
        img, pose = frames[k % n_scenes], poses[k % n_scenes]
        c0, t0 = time.process_time(), time.perf_counter()
        extractor.process(img.depth, img.confidence, img.intrinsics, pose)
        wall[k], cpu[k] = time.perf_counter() - t0, time.process_time() - c0
    wall, cpu = wall * 1e3, cpu * 1e3
    med, p99 = np.percentile(wall, [50, 99])
    cmed, cp99 = np.percentile(cpu, [50, 99])
    return {"scenes": n_scenes, "frames": n, "objects_150px": big, "found_150px": found,
            "median_ms": float(med), "p99_ms": float(p99), "cpu_median_ms": float(cmed),
            "cpu_p99_ms": float(cp99)}


FILTER_SCENES = {  # name: palm position (None = rest pose), palm approach axis, fingers axis
    "arm at rest (out of the ROI)": (None, None, None),
    "hand beside the box": ((0.65, 0.17, 0.95), (0, -1, 0), (0, 0, -1)),
    "hand over the table": ((0.85, -0.15, 0.95), (0, 0, -1), (1, 0, 0)),
}


def time_self_filter(cell: SimCell, extractor: RangeFeatureExtractor, frames: int, runs: int,
                     renders: int) -> dict:
    """Per scene: {without, with, filter} x {wall, cpu} medians [ms] over `runs` runs."""
    from affordance_ros.core.cell.geometry import frame_from_axes
    from affordance_ros.core.cell.urdf import cell_urdf
    from affordance_ros.core.perception.robot_self_filter import RobotSelfFilter

    body = RobotSelfFilter(cell_urdf(cell.config))
    pose = cell.camera_pose()
    cfg = extractor.config
    region = (cfg.roi_world_min, cfg.roi_world_max)
    out = {}
    try:
        for name, (palm, approach, fingers) in FILTER_SCENES.items():
            cell.reset()
            cell.spawn_object("box", (0.10, 0.08, 0.12), position=(0.65, 0.0))
            cell.step(120)
            if palm is not None:
                orn = matrix_to_quaternion(frame_from_axes(approach, fingers))
                cell.set_arm_configuration(cell.inverse_kinematics(palm, orn))
            js = cell.joint_state()
            positions = dict(zip(js.names, js.positions))
            imgs = [cell.render_camera(noise=True) for _ in range(renders)]

            def plain(img, positions=positions):
                return extractor.process(img.depth, img.confidence, img.intrinsics, pose)

            def masked(img, positions=positions):
                m = body.mask(img.depth, img.intrinsics, pose, positions, region)
                return extractor.process(img.depth, img.confidence, img.intrinsics, pose,
                                         m.mask)

            def mask_only(img, positions=positions):
                return body.mask(img.depth, img.intrinsics, pose, positions, region)

            found = (len(plain(imgs[0]).objects), len(masked(imgs[0]).objects))
            per_run = {k: [] for k in ("without", "with", "filter")}
            for _ in range(runs):
                t = {k: ([], []) for k in per_run}
                for k in range(frames):
                    img = imgs[k % len(imgs)]
                    for key, fn in (("without", plain), ("with", masked),
                                    ("filter", mask_only)):
                        c0, t0 = time.process_time(), time.perf_counter()
                        fn(img)
                        t[key][0].append(time.perf_counter() - t0)
                        t[key][1].append(time.process_time() - c0)
                for key, (wall, cpu) in t.items():
                    per_run[key].append((1e3 * float(np.median(wall)),
                                         1e3 * float(np.median(cpu))))
            out[name] = {"found_without": found[0], "found_with": found[1],
                         "frames": frames, "runs": runs}
            for key, vals in per_run.items():
                out[name][f"{key}_ms"] = float(np.median([w for w, _ in vals]))
                out[name][f"{key}_cpu_ms"] = float(np.median([c for _, c in vals]))
                out[name][f"{key}_ms_runs"] = [w for w, _ in vals]
    finally:
        body.close()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=300, help="timed frames per scene (>= 200)")
    ap.add_argument("--renders", type=int, default=20, help="pre-rendered noise draws")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--filter-runs", type=int, default=3,
                    help="runs of the self-filter comparison (each frames / 3 frames)")
    ap.add_argument("--clutter-scenes", type=int, default=60,
                    help="cluttered 5-object scenes (rendered once each)")
    ap.add_argument("--clutter-repeats", type=int, default=5,
                    help="timed passes over the cluttered scenes")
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
        clutter = time_clutter(cell, extractor, args.clutter_scenes, args.clutter_repeats,
                               args.seed)
        c = clutter
        clutter_ok = c["median_ms"] <= 6.0 and c["p99_ms"] <= 3 * c["median_ms"]
        print(f"\ncluttered tables, 5 objects of 8-25 cm: {c['scenes']} scenes x "
              f"{args.clutter_repeats} = {c['frames']} frames; found "
              f"{c['found_150px']}/{c['objects_150px']} objects with >= 150 visible px")
        print(f"  median {c['median_ms']:.2f}  p99 {c['p99_ms']:.2f}  p99/med "
              f"{c['p99_ms'] / c['median_ms']:.2f}  cpu median {c['cpu_median_ms']:.2f}  "
              f"cpu p99 {c['cpu_p99_ms']:.2f}   [ms]")
        n_filter = max(50, args.frames // 3)
        print(f"\nrobot self-filter, one box, {args.filter_runs} runs x {n_filter} frames "
              f"(median of the run medians; wall clock, cpu = process time)")
        print(f"{'scene':<34}{'found':>8}{'without':>9}{'with':>8}{'extra':>8}{'filter':>8}"
              f"{'cpu w/o':>9}{'cpu with':>9}{'cpu filt':>9}   [ms]")
        filt = time_self_filter(cell, extractor, n_filter, args.filter_runs, args.renders)
        for name, f in filt.items():
            found = f"{f['found_without']}->{f['found_with']}"
            print(f"{name:<34}{found:>8}"
                  f"{f['without_ms']:>9.2f}{f['with_ms']:>8.2f}"
                  f"{f['with_ms'] - f['without_ms']:>8.2f}{f['filter_ms']:>8.2f}"
                  f"{f['without_cpu_ms']:>9.2f}{f['with_cpu_ms']:>9.2f}"
                  f"{f['filter_cpu_ms']:>9.2f}")
        filter_ok = all(f["filter_ms"] <= 2.0 for f in filt.values())
    finally:
        cell.close()
    print("targets (pose; median <= 5 / 8 ms, p99 < 3 x median):", "met" if ok else "MISSED")
    print("self-filter target (its own cost <= 2 ms a frame):",
          "met" if filter_ok else "MISSED")
    print("cluttered target (median <= 6 ms, p99 <= 3 x median):",
          "met" if clutter_ok else "MISSED")
    write_figures(args.json, {"scenes": figures, "targets_met": ok,
                              "self_filter": filt,
                              "self_filter_target_met": filter_ok,
                              "clutter": clutter, "clutter_target_met": clutter_ok})
    return 0


if __name__ == "__main__":
    sys.exit(main())
