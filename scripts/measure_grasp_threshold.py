#!/usr/bin/env python3
"""Grasp / no-grasp speed threshold of swing-hand on the default small object (in-process sim).

Sweeps the swing speed V over [0, 0.7] m/s, several seeds per speed (each seed jitters the
object's start pose: +-jitter in x and y, +-yaw_jitter in yaw), runs swing-hand with the open
hand and the default grasp reflex, and prints per V the grasp rate (object in the hand at the
end), the touch segments seen and the mean object displacement. The threshold V* is where the
grasp rate crosses 0.5, linearly interpolated between the bracketing speeds (the paper: ~0.22
m/s).

    scripts/measure_grasp_threshold.py                       # defaults, 5 seeds, 15 speeds
    scripts/measure_grasp_threshold.py --seeds 3 --speeds 0.1 0.2 0.25 0.3
    scripts/measure_grasp_threshold.py --set closing_speed=1.0 --sim objects.restitution=0.5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from affordance_ros.core.cell.config import SimCellConfig  # noqa: E402
from affordance_ros.core.motion import MotionConfig  # noqa: E402
from affordance_ros.core.motion.execution import (  # noqa: E402
    DEFAULT_TRIAL_OBJECT,
    TrialObject,
    run_swing_hand_trial,
)
from affordance_ros.core.sim.cell import SimCell  # noqa: E402


def _value(text: str):
    import yaml

    return yaml.safe_load(text)


def grasped(record) -> bool:
    return record.final_status() == "in_hand"


def threshold(speeds, rates) -> float | None:
    """First crossing of 0.5 from above, linearly interpolated."""
    for k in range(1, len(speeds)):
        if rates[k - 1] >= 0.5 > rates[k]:
            v0, v1, r0, r1 = speeds[k - 1], speeds[k], rates[k - 1], rates[k]
            return float(v0 + (r0 - 0.5) / (r0 - r1) * (v1 - v0))
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--speeds", type=float, nargs="+",
                    default=[round(v, 3) for v in np.linspace(0.0, 0.7, 15)])
    ap.add_argument("--alpha", type=float, default=0.0)
    ap.add_argument("--jitter", type=float, default=0.005, help="[m] object x/y jitter")
    ap.add_argument("--yaw-jitter", type=float, default=0.05, help="[rad] object yaw jitter")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a MotionConfig field")
    ap.add_argument("--sim", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a SimCellConfig field")
    ap.add_argument("--dims", type=float, nargs=3, default=None, help="box size [m]")
    ap.add_argument("--with-prepare", action="store_true",
                    help="run the prepare move from the rest pose (default: start at the "
                         "swing's start pose)")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)

    overrides = {k: _value(v) for k, v in (s.split("=", 1) for s in args.set)}
    if not args.with_prepare:
        overrides.setdefault("prepare_duration", 0.0)
    config = MotionConfig.from_dict({**MotionConfig().to_dict(), **overrides})
    sim_sections: dict = {}
    for item in args.sim:
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        sim_sections.setdefault(section, {})[name] = _value(value)
    sim_config = SimCellConfig().replace(**sim_sections)
    obj = DEFAULT_TRIAL_OBJECT
    if args.dims:
        obj = TrialObject(obj.shape, tuple(args.dims), obj.mass)

    print(f"object: {obj.shape} {obj.dimensions} m, {obj.mass} kg at "
          f"{sim_config.object_spot}; omega = {config.closing_speed} rad/s, overshoot "
          f"{config.overshoot} m, alpha {args.alpha} rad; {args.seeds} seeds per V")
    if overrides or sim_sections:
        print(f"overrides: motion {overrides} sim {sim_sections}")
    print(f"{'V':>6} {'peak':>6} {'grasp':>6}  {'touch segments (per seed)':<40} "
          f"{'|disp| cm':>9}")
    t_start = time.time()
    rates = []
    with SimCell(sim_config, seed=0) as cell:
        for v in args.speeds:
            hits, segs, disp = 0, [], []
            for seed in range(args.seeds):
                rec = run_swing_hand_trial(cell, v, args.alpha, config=config, seed=seed,
                                           jitter=args.jitter, yaw_jitter=args.yaw_jitter,
                                           obj=obj)
                g = grasped(rec)
                hits += g
                states = [s.state.name for s in rec.touch_segments()]
                segs.append("-".join(x for x in states if x != "OFF") or "none")
                if not g:
                    disp.append(float(np.linalg.norm(rec.object_displacement()[:2])))
                if args.verbose:
                    print("   ", rec.summary().replace("\n", "\n    "))
            rate = hits / args.seeds
            rates.append(rate)
            d = f"{100 * np.mean(disp):9.1f}" if disp else f"{'-':>9}"
            print(f"{v:6.3f} {rec.plan.reach_peak_speed:6.3f} {rate:6.2f}  "
                  f"{' '.join(segs):<40} {d}", flush=True)
    vstar = threshold(args.speeds, rates)
    n = len(args.speeds) * args.seeds
    print(f"{n} executions in {time.time() - t_start:.1f} s wall")
    print("estimated threshold V* = " + (f"{vstar:.3f} m/s" if vstar is not None
                                        else "not bracketed"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
