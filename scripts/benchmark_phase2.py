#!/usr/bin/env python3
"""Phase II over several seeds in batch mode (paper sizes by default: 2000 boxes, 400
cylinders, 400 spheres per seed), each followed by the full learning stage: trials/min, the
channel structure (Table II) and effect categories (Table III) beside the paper's, and the
balanced held-out accuracy with computed and with perfect object information.

    python scripts/benchmark_phase2.py [--primitives output/phase1/primitives.json]
        [--preset paper] [--seeds 0 1 2] [--workers 2] [--output output/benchmark_phase2]

Without --primitives, Phase I runs first in batch mode (default settings, seed 0). Every seed
writes <output>/seed_<s>/ (relations.jsonl, resumable, and phase2_batch's reports) and the
figures go to <output>/benchmark_phase2.json. A seed whose relations.jsonl is complete is only
learned again, so `--channels visibility tactile position` re-learns the same data without the
shape channel (reports in seed_<s>/channels_.../, figures in benchmark_phase2_channels_....json).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.core.phase2.dataset import grasp_outcome_summary, read_relation_records
from affordance_ros.core.phase2.exploration import (
    PRESETS,
    Phase2Config,
    run_phase2_batch,
    select_primitive,
)
from affordance_ros.core.phase2.features import CHANNEL_ORDER
from affordance_ros.tools.batch_args import DEFAULT_PARAMS
from affordance_ros.tools.phase2_batch import learn, phase2_config_from_yaml
from affordance_ros.tools.provenance import provenance
from affordance_ros.tools.results_doc import PAPER, PAPER_TABLE_II, figures_table

PAPER_TABLE_III = PAPER["table_iii"]


def channel_summary(clustering) -> dict:
    """channel -> "k_first -> k_final" and accepted, from Algorithm 2's attempts."""
    out = {}
    for ch in clustering.channels_:
        ks = [at.k for at in ch.attempts]
        final = ch.attempts[-1]
        text = f"{ks[0]}" if len(ks) == 1 or ks[0] == final.k else f"{ks[0]} -> {final.k}"
        out[ch.name] = {"k": text, "accepted": bool(ch.accepted),
                        "accepted_k": int(final.k) if ch.accepted else None,
                        "final_ovr": [round(float(a), 3) for a in final.ovr_accuracies]}
    return out


def main(argv=None) -> int:

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--primitives", help="Phase I primitives.json (default: run Phase I)")
    ap.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--output", default="output/benchmark_phase2")
    ap.add_argument("--resplits", type=int, default=5,
                    help="further balanced train/test splits to re-evaluate on (each searched)")
    ap.add_argument("--channels", nargs="+", default=list(CHANNEL_ORDER),
                    help="effect channels Algorithm 2 clusters (reports then go to "
                         "seed_<s>/channels_<names>/)")
    args = ap.parse_args(argv)
    channels = tuple(args.channels)
    variant = "" if channels == CHANNEL_ORDER else "channels_" + "_".join(channels)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)

    primitives = Path(args.primitives) if args.primitives else out / "phase1" / "primitives.json"
    if not primitives.exists():
        from affordance_ros.tools import phase1_batch

        print("Phase I (batch, default settings, seed 0) for the grasp primitive", flush=True)
        if phase1_batch.main(["--output", str(primitives.parent), "--workers",
                              str(args.workers), "--no-progress"]) != 0:
            return 1
    base, signature = phase2_config_from_yaml(DEFAULT_PARAMS)
    base = Phase2Config.from_dict({**asdict(base), "preset": args.preset})
    grasp = select_primitive(load_primitives(primitives), signature)
    print(f"grasp primitive {grasp.name}: V median {grasp.parent_speed_median:.3f} m/s",
          flush=True)

    runs = []
    for seed in args.seeds:
        cfg = replace(base, seed=seed)
        folder = out / f"seed_{seed}"
        folder.mkdir(parents=True, exist_ok=True)
        res = run_phase2_batch(cfg, grasp, folder / "relations.jsonl", workers=args.workers)
        t0 = time.perf_counter()
        learned = learn(folder / "relations.jsonl", folder / variant if variant else folder,
                        seed, channels=channels, resplits=args.resplits)
        r = learned["result"]
        resplits = r.resplits
        rows = read_relation_records(folder / "relations.jsonl")
        status = [row.get("status_after", "") for row in rows]
        run = {
            "seed": seed, "trials": len(rows),
            "executed_now": res.executed, "trials_per_minute":
                round(res.trials_per_minute, 1) if res.executed else None,
            "learning_s": round(time.perf_counter() - t0, 1),  # with resplits and reports
            "learning_stage_s": round(r.timings["learning_stage_s"], 1),
            "in_hand_share": round(status.count("in_hand") / max(len(rows), 1), 3),
            "fallen_share": round(status.count("fallen") / max(len(rows), 1), 3),
            "start_pose_touch": int(sum(bool(row.get("start_pose_touch")) for row in rows)),
            "median_sim_time_s": float(np.median([row.get("sim_time", np.nan) for row in rows])),
            "channels": channel_summary(r.clustering),
            "categories": [(c.label, int(c.member_count)) for c in r.model.categories],
            "computed_accuracy": round(r.computed.test_balanced_accuracy, 3),
            "perfect_accuracy": (round(r.perfect.test_balanced_accuracy, 3)
                                 if r.perfect else None),
            "n_train": int(len(r.train_index)), "n_test": int(len(r.test_index)),
            "categorised_share": round(r.model.training["instances_categorised"]
                                       / max(r.model.training["instances"], 1), 3),
            "grasp_still_share": round(grasp_outcome_summary(rows).get("all", {}).get(
                "still_share", float("nan")), 3),
            "resplits": resplits,
        }
        for key in ("computed", "perfect"):
            values = [row[key] for row in resplits if key in row]
            if values:
                run[f"{key}_resplit_mean"] = round(float(np.mean(values)), 3)
                run[f"{key}_resplit_sd"] = round(float(np.std(values)), 3)
        runs.append(run)
        print(json.dumps(run), flush=True)

    print()
    print(figures_table(runs))
    summary = out / f"benchmark_phase2{'_' + variant if variant else ''}.json"
    summary.write_text(json.dumps(
        {"preset": args.preset, "workers": args.workers, "grasp": grasp.name,
         "channels": list(channels),
         "paper": {"table_ii": PAPER_TABLE_II, "table_iii": PAPER_TABLE_III},
         "runs": runs, "provenance": provenance()}, indent=1))
    print(f"\nwrote {summary}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
