#!/usr/bin/env python3
"""How firmly each effect category of a Phase II dataset stands: Algorithm 2 (the learning
stage's clustering and predictability checks, LearningConfig defaults) run
with --check-seeds random states on the same data, and per suggested category name: in how
many runs a combination of that name passed the one-vs-rest check, and, for the combination of
that name the check found most predictable, its instances and balanced accuracy over the runs.

    python scripts/category_stability.py output/benchmark_phase2/seed_*/relations.jsonl \\
        [--check-seeds 10] [--channels visibility tactile position] [--discard all]

A category kept in few runs, with accuracies around the threshold, is one the data holds but
cannot predict reliably from (f0, alpha): whether a run shows it is the luck of the check's
cross-validation split. Run k uses random state (dataset seed + 100 k); k = 0 is the one the
learning stage itself uses.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402


def main(argv=None) -> int:
    from affordance_ros.core.phase2.dataset import read_relations
    from affordance_ros.core.phase2.effects import DISCARD_RULES
    from affordance_ros.core.phase2.features import CHANNEL_ORDER
    from affordance_ros.core.phase2.learning import (
        LearningConfig,
        make_clustering,
        predictor_inputs,
    )

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("datasets", nargs="+", help="Phase II relations.jsonl files")
    ap.add_argument("--check-seeds", type=int, default=10, help="Algorithm 2 runs per dataset")
    ap.add_argument("--channels", nargs="+", default=list(CHANNEL_ORDER))
    ap.add_argument("--discard", choices=DISCARD_RULES, default=LearningConfig().discard,
                    help="the upper level's rule (learning.discard)")
    args = ap.parse_args(argv)
    if args.check_seeds < 1:
        ap.error("--check-seeds must be >= 1")
    base = LearningConfig()
    print(f"accuracy threshold {base.accuracy_threshold}, {args.check_seeds} runs per dataset, "
          f"channels {' '.join(args.channels)}, discard {args.discard}\n")
    print("| dataset | suggested name | kept in runs | members (median) | "
          "check bal. acc. min / median / max |")
    print("|---|---|---|---|---|")
    for path in args.datasets:
        ds = read_relations(path)
        seed = int(ds.header.get("config", {}).get("phase2", {}).get("seed", 0))
        cfg = dataclasses.replace(base, seed=seed, channels=tuple(args.channels),
                                  discard=args.discard)
        x = predictor_inputs(ds)
        kept = collections.Counter()
        members = collections.defaultdict(list)
        accuracy = collections.defaultdict(list)
        counts = []
        for k in range(args.check_seeds):
            cl = make_clustering(cfg, random_state=seed + 100 * k).fit(x, ds.effect)
            counts.append(len(cl.categories_))
            best = {}  # per name, the combination the check found most predictable
            for cmb in cl.combinations_:
                score = cmb.accuracy if np.isfinite(cmb.accuracy) else -1.0
                if cmb.label not in best or score > best[cmb.label][0]:
                    best[cmb.label] = (score, cmb)
            kept.update({cmb.label for cmb in cl.combinations_ if cmb.kept})
            for label, (_, cmb) in best.items():
                members[label].append(cmb.member_count)
                if np.isfinite(cmb.accuracy):
                    accuracy[label].append(cmb.accuracy)
        for label in sorted(members, key=lambda s: -np.median(members[s])):
            acc = accuracy[label]
            acc_text = (f"{min(acc):.2f} / {np.median(acc):.2f} / {max(acc):.2f}" if acc
                        else "too small to check")
            print(f"| {path} | {label} | {kept[label]} / {args.check_seeds} | "
                  f"{np.median(members[label]):.0f} | {acc_text} |", flush=True)
        print(f"| {path} | (categories per run) | {' '.join(map(str, counts))} | | |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
