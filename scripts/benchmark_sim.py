#!/usr/bin/env python3
"""Benchmark the in-process simulated cell (no ROS).

Prints: physics step rate (steps/s, median of runs) with the arm idle and with the hand
pressing an object; cost of one range-camera frame (ms, median); real-time factor of a loop
that steps at 240 Hz, reads joints + tactile every step and renders the camera at 2 and 10 Hz
while the arm follows a back-and-forth trajectory.
Usage: scripts/benchmark_sim.py [--runs 5] [--seconds 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from affordance_ros.core.cell.geometry import frame_from_axes, matrix_to_quaternion  # noqa: E402
from affordance_ros.core.cell.hand import FIST, hand_vector  # noqa: E402
from affordance_ros.core.sim.cell import SimCell  # noqa: E402
from affordance_ros.tools.benchmark import write_figures  # noqa: E402

PALM_DOWN = matrix_to_quaternion(frame_from_axes([0, 0, -1], [1, 0, 0]))


def press_setup(cell: SimCell) -> None:
    """Palm pressed onto an 8 cm box at the object spot, fingers closing on it."""
    cell.reset()
    cell.spawn_object("box", (0.08, 0.08, 0.08), orientation=[0, 0, 0, 1], mass=0.2)
    target = np.asarray(cell.config.object_spot_xyz) + [0, 0, 0.075]  # 5 mm into the box
    cell.set_arm_configuration(cell.inverse_kinematics(target + [0, 0, 0.03], PALM_DOWN))
    cell.set_joint_targets(cell.arm_joint_names, cell.inverse_kinematics(target, PALM_DOWN))
    cell.set_hand_targets(hand_vector(FIST))
    cell.step(120)


def step_rate(cell: SimCell, steps: int) -> float:
    t0 = time.perf_counter()
    cell.step(steps)
    return steps / (time.perf_counter() - t0)


def swing(cell: SimCell, seconds: float) -> None:
    q0 = np.asarray(cell.config.arm.rest_pose)
    q1 = q0 + [0.5, 0.3, 0.0, -0.5, 0.0, 0.3, 0.0]
    points, t = [], 0.0
    while t < seconds:
        t += 1.0
        points.append((q1, t))
        t += 1.0
        points.append((q0, t))
    cell.follow_trajectory(cell.arm_joint_names, points)


def control_loop_rtf(cell: SimCell, seconds: float, camera_hz: float) -> float:
    cell.reset()
    cell.spawn_object("box", (0.1, 0.1, 0.1))
    swing(cell, seconds)
    n = int(round(seconds / cell.timestep))
    every = int(round(1.0 / (camera_hz * cell.timestep)))
    t0 = time.perf_counter()
    for k in range(n):
        cell.step()
        cell.joint_state()
        cell.tactile()
        if k % every == 0:
            cell.render_camera()
    return seconds / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds per RTF run")
    parser.add_argument("--json", help="write the figures here (machine-readable)")
    args = parser.parse_args()
    cell = SimCell(seed=0)

    idle = []
    for _ in range(args.runs):
        cell.reset()
        idle.append(step_rate(cell, 2400))
    press = []
    for _ in range(args.runs):
        press_setup(cell)
        contacts = int(cell.tactile().contact.sum())
        press.append(step_rate(cell, 2400))
    print(f"physics step rate, arm idle:             {statistics.median(idle):8.0f} steps/s")
    print(f"physics step rate, hand pressing object: {statistics.median(press):8.0f} steps/s"
          f"  ({contacts} tactile zones in contact)")

    frames = []
    for _ in range(max(30, 10 * args.runs)):
        t0 = time.perf_counter()
        cell.render_camera()
        frames.append((time.perf_counter() - t0) * 1e3)
    print(f"camera frame (render + depth + confidence + noise): "
          f"{statistics.median(frames):6.2f} ms median")

    figures = {"step_rate_idle": idle, "step_rate_press": press, "camera_frame_ms": frames,
               "rtf": {}}
    for hz in (2.0, 10.0):
        rtf = [control_loop_rtf(cell, args.seconds, hz) for _ in range(max(1, args.runs // 2))]
        print(f"real-time factor, 240 Hz steps + joints/tactile each step + camera {hz:4.0f} Hz: "
              f"{statistics.median(rtf):6.1f}x")
        figures["rtf"][str(hz)] = rtf
    cell.close()
    write_figures(args.json, figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
