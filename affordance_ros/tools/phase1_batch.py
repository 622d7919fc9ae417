"""Phase I in batch mode: the explorer's swing-hand trials run in-process on PyBullet (no DDS),
then primitive discovery and its reports.

    python -m affordance_ros.tools.phase1_batch --output output/phase1 [--seed 0]
        [--open-trials 300] [--clenched-trials 100] [--workers 2]
        [--backend local|ray [--address auto|HOST:PORT]] [--params config/explorer.yaml]
    python -m affordance_ros.tools.phase1_batch --output output/phase1 --discover-only

Writes <output>/executions.jsonl (append-only; rerunning the same command resumes it),
primitives.json (what motion_controller and primitive_discovery load), table_i.md/.csv and
figure5_open.png / figure5_clenched.png. Settings default to the explorer's YAML (section
`phase1.*` of config/explorer.yaml), command-line values override them.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict, replace
from pathlib import Path

import yaml

from affordance_ros.core.common.parallel import BackendError
from affordance_ros.core.phase1.discovery import (
    DiscoveryConfig,
    discover_primitives,
    save_primitives,
    table_report,
)
from affordance_ros.core.phase1.exploration import (
    Phase1Config,
    load_phase1_dataset,
    run_phase1_batch,
)
from affordance_ros.core.phase1.report import write_phase1_report
from affordance_ros.core.recording.jsonl import DatasetError
from affordance_ros.tools.batch_args import add_batch_arguments


def phase1_config_from_yaml(path: str | Path, node_name: str = "explorer") -> Phase1Config:
    """The `phase1.*` parameters of the explorer's YAML as a Phase1Config."""
    doc = yaml.safe_load(Path(path).read_text()) or {}
    params = (doc.get(node_name) or doc.get("/**") or {}).get("ros__parameters", {})
    section = params.get("phase1", {})
    if not isinstance(section, dict):  # flat "phase1.seed: 0" keys
        section = {}
    section.update({k.split(".", 1)[1]: v for k, v in params.items()
                    if k.startswith("phase1.")})
    return Phase1Config.from_dict(section)


def _progress(iterable, total):
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc="Phase I swing-hand", unit="exec",
                mininterval=2.0, file=sys.stderr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_batch_arguments(ap, output="output/phase1")
    ap.add_argument("--open-trials", type=int)
    ap.add_argument("--clenched-trials", type=int)
    ap.add_argument("--reflex-disable-probability", type=float)
    ap.add_argument("--discover-only", action="store_true",
                    help="skip exploration: discover from the existing executions.jsonl")
    args = ap.parse_args(argv)

    out = Path(args.output)
    dataset = out / "executions.jsonl"
    try:
        cfg = phase1_config_from_yaml(args.params) if Path(args.params).exists() \
            else Phase1Config()
        overrides = {k: v for k, v in (("seed", args.seed), ("open_trials", args.open_trials),
                                       ("clenched_trials", args.clenched_trials),
                                       ("reflex_disable_probability",
                                        args.reflex_disable_probability)) if v is not None}
        cfg = replace(cfg, **overrides)
        if not args.discover_only:
            print(f"Phase I batch: {cfg.open_trials} open + {cfg.clenched_trials} clenched "
                  f"swing-hand executions, seed {cfg.seed}, {args.workers} worker(s) "
                  f"({args.backend}) -> "
                  f"{dataset}", flush=True)
            res = run_phase1_batch(cfg, dataset, workers=args.workers,
                                   backend=args.backend, address=args.address,
                                   progress=None if args.no_progress else _progress)
            print(f"executed {res.executed} (resumed past {res.skipped}) in "
                  f"{res.wall_time:.1f} s: {res.executions_per_minute:.0f} executions/min",
                  flush=True)
        ds = load_phase1_dataset(dataset)
    except (DatasetError, ValueError, OSError, BackendError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for problem in ds.problems:
        print(f"warning: {problem}", file=sys.stderr)
    executions = ds.executions()
    dcfg = DiscoveryConfig()
    primitives = discover_primitives(executions, dcfg)
    save_primitives(primitives, out / "primitives.json",
                    {"source": str(dataset), "phase1": asdict(ds.config),
                     "discovery": asdict(dcfg), "executions": len(executions)})
    paths = write_phase1_report(primitives, executions, out, dcfg)
    print(table_report(primitives))
    print("wrote " + ", ".join(str(p) for p in [out / "primitives.json", *paths.values()]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
