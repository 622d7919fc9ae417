"""Phase II in batch mode: the discovered grasp on random objects, in-process on PyBullet
(no DDS), then the effect-category learning and its reports.

    python -m affordance_ros.tools.phase2_batch --primitives output/phase1/primitives.json \\
        --output output/phase2 [--preset quick|default|paper] [--seed 0] [--workers 2]
        [--backend local|ray [--address auto|HOST:PORT]]
        [--no-learn]

Writes <output>/relations.jsonl (append-only; rerunning resumes it), then learns: model.npz,
Table II / III, confusion matrix, Figure 6 (core.phase2.learning). Settings default to the
explorer's YAML (section phase2.*); command-line values override them.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

from affordance_ros.core.common.config import node_parameters
from affordance_ros.core.common.parallel import BackendError
from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.core.phase2.dataset import read_relations
from affordance_ros.core.phase2.exploration import (
    GRASP_SIGNATURE,
    PRESETS,
    Phase2Config,
    run_phase2_batch,
    select_primitive,
)
from affordance_ros.core.phase2.learning import (
    LearningConfig,
    LearningError,
    learn_affordances,
    resplit_summary,
    write_clustering_tables,
    write_reports,
)
from affordance_ros.tools.batch_args import add_batch_arguments

SIGNATURE = GRASP_SIGNATURE


def phase2_config_from_yaml(path, node_name: str = "explorer") -> tuple[Phase2Config, str]:
    """The explorer's phase2 section (its `preset` expanded) and the grasp's signature."""
    section = dict(node_parameters(path, node_name).get("phase2", {}) or {})
    cfg = Phase2Config.from_dict(section)
    return cfg, cfg.behavior_signature


def _progress(iterable, total):
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc="Phase II grasp trials", unit="trial",
                mininterval=2.0, file=sys.stderr)


def learn(dataset: Path, out: Path, seed: int = 0, n_jobs: int = 2, **config) -> dict:
    """Algorithm 2 + the effect predictor on `dataset`; model and reports into `out`.
    `config`: further LearningConfig fields (e.g. channels)."""

    data = read_relations(dataset)
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    cfg = LearningConfig(seed=seed, n_jobs=n_jobs, **config)
    try:
        result = learn_affordances(data, cfg)
    except LearningError as exc:
        if exc.clustering is not None:  # Table II / III say why
            write_clustering_tables(exc.clustering, cfg, out, str(exc))
            raise LearningError(f"{exc} (Table II / III in {out})", exc.clustering) from exc
        raise
    elapsed = time.perf_counter() - t0
    result.model.save(out / "model.npz")
    paths = write_reports(result, out)
    return {"result": result, "learning_time": elapsed, "paths": paths}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--primitives", required=True, help="Phase I primitives.json")
    add_batch_arguments(ap, output="output/phase2")
    ap.add_argument("--preset", choices=sorted(PRESETS))
    ap.add_argument("--limit", type=int, help="run only the first N trials")
    ap.add_argument("--no-learn", action="store_true")
    args = ap.parse_args(argv)

    out = Path(args.output)
    try:
        cfg, signature = (phase2_config_from_yaml(args.params) if Path(args.params).exists()
                          else (Phase2Config(), SIGNATURE))
        if args.preset:
            cfg = Phase2Config.from_dict({**asdict(cfg), "preset": args.preset})
        if args.seed is not None:
            cfg = replace(cfg, seed=args.seed)
        grasp = select_primitive(load_primitives(args.primitives), signature)
        dataset = out / "relations.jsonl"
        n = cfg.trials if args.limit is None else min(args.limit, cfg.trials)
        print(f"Phase II batch: {n} trials ({cfg.boxes} boxes, {cfg.cylinders} cylinders, "
              f"{cfg.spheres} spheres in the run), behaviour {grasp.name}, seed {cfg.seed}, "
              f"{args.workers} worker(s) ({args.backend}) -> {dataset}", flush=True)
        res = run_phase2_batch(cfg, grasp, dataset, workers=args.workers, limit=args.limit,
                               backend=args.backend, address=args.address,
                               progress=None if args.no_progress else _progress)
        print(f"executed {res.executed} (resumed past {res.skipped}, {res.planning_failures} "
              f"unplannable) in {res.wall_time:.1f} s: {res.trials_per_minute:.0f} trials/min",
              flush=True)
        for problem in res.problems[:10]:
            print(f"warning: {problem}", file=sys.stderr)
        if not args.no_learn:
            out_learn = learn(dataset, out, cfg.seed)
            r = out_learn["result"]
            print(f"learning took {out_learn['learning_time']:.1f} s")
            print((out / "table2_channels.md").read_text())
            print((out / "table3_categories.md").read_text())
            for ev in (r.computed, r.perfect):
                if ev is not None:
                    print(f"effect predictor ({ev.name} features): balanced test accuracy "
                          f"{ev.test_balanced_accuracy:.3f}")
            if r.resplits:
                print(resplit_summary(r.resplits, len(r.test_index)).replace("**", ""))
    except (ValueError, OSError, BackendError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
