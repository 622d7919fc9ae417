#!/usr/bin/env python3
"""Where Phase II loses the objects it wrapped: replays a dataset's trials whose touch at the
grasp's end shows a wrapping hand (C >= --min-touch; palm + fingers, 5 or more zones) and
reports, per trial, when the hand lost the object on the way home — not at all (carried out of
view), in the retreat off the table (the fingers slide off before it is lifted), in the joint
move home (lifted, then shaken out) or in the hold at home — then the counts.

    python scripts/carry_failures.py output/benchmark_phase2/seed_1/relations.jsonl \\
        --primitives output/phase1/primitives.json [--limit 40] [--max-size 0.4]

Trials are seeded from (run seed, trial index), so with the default sim and motion settings (as
scripts/benchmark_phase2.py runs) a replay is the recorded trial; the script counts replays
whose final object status differs from the record. "Lost" = the first step of the home
plan with no tactile zone touching.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import affordance_ros.core.phase2.trial as trial_module  # noqa: E402
from affordance_ros.core.phase1.discovery import load_primitives  # noqa: E402
from affordance_ros.core.phase2.exploration import (  # noqa: E402
    Phase2Config,
    phase2_trials,
    run_phase2_trial,
    select_primitive,
)

GRASP_SIGNATURE = "open off->on reflex towards_object"


def main(argv=None) -> int:

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", help="a Phase II relations.jsonl")
    ap.add_argument("--primitives", required=True, help="the Phase I primitives.json it used")
    ap.add_argument("--min-touch", type=float, default=0.3, help="C at the grasp's end")
    ap.add_argument("--max-size", type=float, default=0.4,
                    help="only objects whose largest dimension is at most this [m]")
    ap.add_argument("--limit", type=int, default=None)
    args = ap.parse_args(argv)

    with open(args.dataset) as f:
        header, *rows = map(json.loads, f)
    cfg = Phase2Config.from_dict(header["config"]["phase2"])
    trials = {t.index: t for t in phase2_trials(cfg)}
    grasp = select_primitive(load_primitives(args.primitives), GRASP_SIGNATURE)
    pick = [r for r in rows if r["features_after"][0] >= args.min_touch
            and max(r["object"]["dimensions"]) <= args.max_size][:args.limit]
    print(f"{len(pick)} of {len(rows)} trials wrapped the object (C >= {args.min_touch})")

    records = []  # the grasp's and the home plan's ExecutionRecords of the trial in flight
    execute = trial_module.execute_swing_hand

    def recording(*a, **k):
        rec = execute(*a, **k)
        records.append(rec)
        return rec

    trial_module.execute_swing_hand = recording  # what SimTrialCell calls
    counts = collections.Counter()
    mismatches = 0
    print("| trial | shape | size [cm] | C end | palm | lost | at [s] | status |")
    print("|---|---|---|---|---|---|---|---|")
    for r in pick:
        records.clear()
        out = run_phase2_trial(trials[r["trial"]], grasp, cfg)
        mismatches += out.get("status_after") != r["status_after"]
        grasp_rec, home = records[0], records[1]
        lost = np.flatnonzero(home.contacts.sum(1) == 0)
        if len(lost) == 0:
            where, at = "carried", ""
        else:
            where = home.plan.phases[home.phase[lost[0]]].name
            at = f"{home.t[lost[0]]:.2f}"
        counts[where] += 1
        size = " x ".join(f"{100 * d:.0f}" for d in r["object"]["dimensions"])
        print(f"| {r['trial']} | {r['object']['shape']} | {size} | "
              f"{out['features_after'][0]:.3f} | {bool(grasp_rec.palm_contact[-1])} | "
              f"{where} | {at} | {out.get('status_after')} |", flush=True)
    print()
    for where in ("carried", "retreat", "home", "hold"):
        print(f"{where:8s} {counts[where]:4d}")
    print(f"replays whose final status differs from the record: {mismatches}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
