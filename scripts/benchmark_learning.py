#!/usr/bin/env python3
"""Learning-stage benchmark at paper size (2800 relation instances: 2200 train / 600 test).

Prints: the time of Algorithm 2 and of the effect-predictor search (target: together <= 60 s),
the held-out balanced accuracy for computed and perfect features; the smart searches
(coarse-to-fine, successive halving) against the full 110-point grid on the same split
(accuracy and time); and the in-process predict latency of the model (median, p99; target
median <= 0.5 ms).

    flock /tmp/affordance_cpu.lock python scripts/benchmark_learning.py            # toy world
    python scripts/benchmark_learning.py --dataset relations.jsonl --out reports/  # real data
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sklearn.metrics import balanced_accuracy_score  # noqa: E402

from affordance_ros.core.phase2.dataset import read_relations  # noqa: E402
from affordance_ros.core.phase2.learning import (  # noqa: E402
    LearningConfig,
    learn_affordances,
    predictor_inputs,
    write_reports,
)
from affordance_ros.core.phase2.predictor import EffectPredictor  # noqa: E402
from affordance_ros.core.phase2.synthetic import generate_dataset  # noqa: E402
from affordance_ros.tools.benchmark import write_figures  # noqa: E402


def percentile_ms(samples, q):
    return float(np.percentile(np.asarray(samples) * 1e3, q))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dataset", help="relation-instance JSON Lines (default: toy world)")
    ap.add_argument("--n", type=int, default=2800, help="toy-world instances")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-jobs", type=int, default=2)
    ap.add_argument("--skip-grid", action="store_true", help="no full-grid reference (~1-2 min)")
    ap.add_argument("--out", help="write the reports and model here")
    ap.add_argument("--calls", type=int, default=2000, help="predict calls for the latency")
    ap.add_argument("--balance", default="class_weight", choices=("class_weight", "subsample"),
                    help="class_weight (default here): the paper-size 2200-row training set "
                         "with balanced class weights; subsample: every category cut to the "
                         "smallest (the node's default; far fewer rows on skewed data)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time the learning stage this many times (the extra runs skip the "
                         "perfect-feature baseline and the learning curve); median reported")
    ap.add_argument("--json", help="write the figures here (machine-readable)")
    args = ap.parse_args()

    if args.dataset:
        data = read_relations(args.dataset)
        for problem in data.problems:
            print("warning:", problem)
        source = args.dataset
    else:
        data = generate_dataset(args.n, seed=args.seed)
        source = f"toy world n={args.n} seed={args.seed}"
    cfg = LearningConfig(seed=args.seed, n_jobs=args.n_jobs, balance=args.balance)
    print(f"data: {source}: {len(data)} relation instances; balance {args.balance}")

    t0 = time.perf_counter()
    result = learn_affordances(data, cfg, source=source)
    total = time.perf_counter() - t0
    tm = result.timings
    stage_times = [tm["learning_stage_s"]]
    for _ in range(args.repeat - 1):
        again = learn_affordances(data, replace(cfg, learning_curve=(), perfect_baseline=False,
                                                    resplits=0))
        stage_times.append(again.timings["learning_stage_s"])
    if args.repeat > 1:
        print(f"learning stage over {args.repeat} runs: median "
              f"{float(np.median(stage_times)):.1f} s (runs: "
              f"{', '.join(f'{t:.1f}' for t in stage_times)})")
    print("\n== learning stage (Algorithm 2 + predictor search)")
    print(f"Algorithm 2: {tm['algorithm2_s']:.1f} s; predictor {cfg.search} search "
          f"{tm['predictor_search_s']:.1f} s (+ final fit and calibration: "
          f"{tm['predictor_total_s']:.1f} s total); learning stage {tm['learning_stage_s']:.1f} s "
          f"(target <= 60 s)")
    print(f"reporting extras: perfect-feature predictor {tm.get('perfect_predictor_s', 0):.1f} s, "
          f"learning curve {tm['learning_curve_s']:.1f} s, {cfg.resplits} further splits "
          f"{tm.get('resplits_s', 0):.1f} s; everything {total:.1f} s")
    print("channels: " + "; ".join(
        f"{ch.name} " + " -> ".join(str(a.k) for a in ch.attempts) +
        (" accepted" if ch.accepted else " none") for ch in result.clustering.channels_))
    print("categories: " + ", ".join(f"{c.id} {c.label} ({c.member_count})"
                                     for c in result.clustering.categories_))
    print(f"train {len(result.train_index)} / test {len(result.test_index)} (balanced); "
          f"balanced test accuracy: computed {result.computed.test_balanced_accuracy:.3f}" +
          (f", perfect {result.perfect.test_balanced_accuracy:.3f}" if result.perfect else ""))

    print("\n== hyperparameter search on the same split (C 2^-5..2^15, gamma 2^-15..2^3)")
    x = predictor_inputs(data)
    y = result.clustering.labels_
    tr, te = result.train_index, result.test_index
    methods = ["coarse_to_fine", "halving"] + ([] if args.skip_grid else ["grid"])
    print("| search | points | time [s] | log2 C | log2 gamma | cv bal. acc. | test bal. acc. |")
    print("|---|---|---|---|---|---|---|")
    searches = {}
    for m in methods:
        p = EffectPredictor(search=m, n_jobs=args.n_jobs, random_state=args.seed,
                            class_weight="balanced" if args.balance == "class_weight" else None,
                            calibrate=False).fit(x[tr], y[tr])
        s = p.search_
        acc = balanced_accuracy_score(y[te], p.predict(x[te]))
        searches[m] = {"points": s.evaluated, "seconds": s.seconds, "cv": s.score,
                       "test_balanced_accuracy": acc}
        print(f"| {m} | {s.evaluated} | {s.seconds:.1f} | {np.log2(s.C):.1f} | "
              f"{np.log2(s.gamma):.1f} | {s.score:.3f} | {acc:.3f} |", flush=True)

    print("\n== predict latency in-process (one sample, EffectModel.predict)")
    model = result.model
    rows = x[te]
    lat = []
    for i in range(args.calls):
        r = rows[i % len(rows)]
        t = time.perf_counter()
        model.predict(r[:32], r[32:])
        lat.append(time.perf_counter() - t)
    svc = result.computed.predictor.svc_
    xs = result.computed.predictor.scaler_.transform(rows)
    ref = []
    for i in range(min(args.calls, 500)):
        t = time.perf_counter()
        svc.predict(xs[i % len(xs)][None])
        ref.append(time.perf_counter() - t)
    print(f"EffectModel.predict: median {percentile_ms(lat, 50):.3f} ms, p99 "
          f"{percentile_ms(lat, 99):.3f} ms ({len(model.decision.support_vectors)} support "
          f"vectors; target median <= 0.5 ms); sklearn SVC.predict alone: median "
          f"{percentile_ms(ref, 50):.3f} ms")

    write_figures(args.json, {
        "instances": len(data), "learning_stage_s": stage_times, "timings": tm,
        "total_s": total, "categories": len(result.clustering.categories_),
        "test_balanced_accuracy": result.computed.test_balanced_accuracy,
        "perfect_test_balanced_accuracy":
            result.perfect.test_balanced_accuracy if result.perfect else None,
        "searches": searches, "predict_median_ms": percentile_ms(lat, 50),
        "predict_p99_ms": percentile_ms(lat, 99), "predict_calls": args.calls})
    if args.out:
        out = Path(args.out)
        paths = write_reports(result, out)
        model.save(out / "model.npz")
        print(f"\nreports: {', '.join(str(p) for p in paths.values())}; model {out / 'model.npz'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
