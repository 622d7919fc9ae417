#!/usr/bin/env python3
"""Phase I over several seeds in batch mode (default settings: 300 open + 100 clenched
swing-hand executions per seed): does discovery find the paper's Table I signatures, does
the grasp's final-speed range lie below the hit's, how often does the discovered grasp
primitive (then carry) lift the box, and how many executions per minute.

    python scripts/benchmark_phase1.py [--seeds 0 1 2 3 4] [--open 300] [--clenched 100]
        [--workers 2] [--grasp-trials 20] [--output output/benchmark_phase1]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from affordance_ros.tools.provenance import provenance

CLENCHED = {"tap": ("off", "onf", "towards_object"), "drag": ("off", "on", "towards_object"),
            "move-hand": ("off", "off", "towards_self")}


def grasp_success(grasp, carry, trials: int, seed: int) -> float:
    """Share of trials in which grasp then carry leave the box in the hand, lifted."""
    from affordance_ros.core.motion import run_primitive_trial
    from affordance_ros.core.sim import SimCell

    ok = 0
    for k in range(trials):
        with SimCell() as cell:
            recs = run_primitive_trial(cell, [grasp, carry], seed=1000 * seed + k)
            end = recs[-1].objects_end[0]
            ok += int(end.status == "in_hand" and end.position[2] > 0.85)
    return ok / trials


def main(argv=None) -> int:
    from affordance_ros.core.phase1.discovery import (
        TABLE_I_OPEN,
        discover_primitives,
        table_report,
    )
    from affordance_ros.core.phase1.exploration import (
        Phase1Config,
        load_phase1_dataset,
        run_phase1_batch,
    )

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--open", type=int, default=300)
    ap.add_argument("--clenched", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--grasp-trials", type=int, default=20)
    ap.add_argument("--output", default="output/benchmark_phase1")
    args = ap.parse_args(argv)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:
        cfg = Phase1Config(seed=seed, open_trials=args.open, clenched_trials=args.clenched)
        path = out / f"seed{seed}" / "executions.jsonl"
        res = run_phase1_batch(cfg, path, workers=args.workers)
        prims = discover_primitives(load_phase1_dataset(path).executions())
        (out / f"seed{seed}" / "table_i.md").write_text(table_report(prims))
        found = {(p.initial_touch, p.final_touch, p.reflex, p.direction): p
                 for p in prims if p.hand_state == "open"}
        missing = [k for k, v in TABLE_I_OPEN.items() if v not in found]
        clenched = {(p.initial_touch, p.final_touch, p.direction)
                    for p in prims if p.hand_state == "clenched"}
        missing += [f"clenched {k}" for k, v in CLENCHED.items() if v not in clenched]
        g, h = found.get(TABLE_I_OPEN["grasp"]), found.get(TABLE_I_OPEN["hit"])
        below = bool(g and h and g.final_velocity[1] < h.final_velocity[0])
        carry = found.get(TABLE_I_OPEN["carry"])
        t0 = time.perf_counter()
        rate = (grasp_success(g, carry, args.grasp_trials, seed)
                if g and carry and args.grasp_trials else float("nan"))
        row = {"seed": seed, "executions": res.executed + res.skipped,
               "executions_per_min": round(res.executions_per_minute, 1)
               if res.executed else None,
               "primitives": len(prims), "extra_open_groups": len(found) - (
                   len(TABLE_I_OPEN) - sum(1 for m in missing if not m.startswith("cl"))),
               "missing": missing, "grasp_final_below_hit": below,
               "grasp_final_q": g.final_velocity if g else None,
               "hit_final_q": h.final_velocity if h else None,
               "grasp_carry_success": rate, "grasp_trials_s": round(time.perf_counter() - t0, 1)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    ok = sum(1 for r in rows if not r["missing"] and r["grasp_final_below_hit"])
    rates = [r["grasp_carry_success"] for r in rows if np.isfinite(r["grasp_carry_success"])]
    epm = [r["executions_per_min"] for r in rows if r["executions_per_min"]]
    summary = {"seeds": len(rows), "all_table_i_signatures_and_grasp_below_hit": ok,
               "grasp_carry_success_mean": float(np.mean(rates)) if rates else None,
               "batch_executions_per_min_median": float(np.median(epm)) if epm else None,
               "workers": args.workers, "rows": rows, "provenance": provenance()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(f"\n{ok}/{len(rows)} seeds: every Table I signature (open) + tap/drag/move-hand "
          f"(clenched), grasp final speed Q1-Q3 below hit's")
    if rates:
        print(f"discovered grasp then carry lifts the box in {100 * np.mean(rates):.0f} % of "
              f"{args.grasp_trials} trials per seed (min {100 * min(rates):.0f} %)")
    if epm:
        print(f"batch throughput: median {np.median(epm):.0f} executions/min "
              f"({args.workers} workers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
