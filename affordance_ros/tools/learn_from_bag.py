"""Learn offline from a recorded session (no simulator, no running nodes):

    python -m affordance_ros.tools.learn_from_bag BAG --output DIR [--phase1] [--phase2]

--phase1 rebuilds the Phase I executions dataset from /tactile/signal, /hand/state and
/behaviors/events and runs primitive discovery (DIR/phase1: executions.jsonl, primitives.json,
table_i.md/.csv, figure5_*.png); if the bag also holds the live /behaviors/primitives, the
offline primitives are compared with them. --phase2 rebuilds the relation-instance dataset from
/relation_instances and runs the learning stage (DIR/phase2: relations.jsonl, model.npz,
reports/). Neither flag: every phase whose topics the bag holds. Settings come from the nodes'
YAML files (config/primitive_discovery.yaml, config/affordance_learner.yaml "learning"), so
the result is what the live nodes compute. DIR/summary.json holds the counts and comparisons.
Core: affordance_ros.core.offline.sessions.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import yaml

from affordance_ros.core.offline.sessions import (
    PHASE1_TOPICS,
    PHASE2_TOPICS,
    PRIMITIVES_TOPIC,
    OfflineError,
    OrderStats,
    Phase1Settings,
    compare_primitives,
    config_from_parameters,
    learn_relations,
    log_time_order,
    node_parameters,
    rebuild_phase1,
    rebuild_relations,
)
from affordance_ros.core.phase1.discovery import table_report
from affordance_ros.core.phase2.learning import LearningConfig, resplit_note
from affordance_ros.core.recording import BagError, open_bag
from affordance_ros.nodes.bag_io import MessageTypeError, deserialize
from affordance_ros.nodes.conversions import primitive_from_msg
from affordance_ros.tools.ros2run import package_prefix

EXPECTED_TYPES = {
    "/tactile/signal": "affordance_interfaces/msg/TouchSignal",
    "/hand/state": "affordance_interfaces/msg/HandState",
    "/behaviors/events": "affordance_interfaces/msg/BehaviorEvent",
    "/relation_instances": "affordance_interfaces/msg/RelationInstance",
    PRIMITIVES_TOPIC: "affordance_interfaces/msg/BehaviorPrimitiveArray",
}
PROGRESS_PERIOD = 5.0  # [s wall] between progress lines


def log(text: str) -> None:
    print(f"[learn_from_bag] {text}", flush=True)


def default_config(name: str) -> Path:
    """config/<name> of the installed package, else of this source tree."""
    try:
        path = package_prefix("affordance_ros") / "share" / "affordance_ros" / "config" / name
        if path.exists():
            return path
    except Exception:  # not installed / no ament environment: the source tree's copy
        pass
    return Path(__file__).resolve().parents[2] / "config" / name


def check_topics(bag, topics: Iterable[str]) -> None:
    for t in topics:
        info = bag.topics.get(t)
        if info is not None and info.type != EXPECTED_TYPES[t]:
            raise OfflineError(f"{t} was recorded as {info.type}, expected {EXPECTED_TYPES[t]}")


def read(bag, topics: tuple[str, ...], what: str, stats: OrderStats) -> Iterator:
    """(topic, log_time_ns, message) in log-time order, with progress lines and bad messages
    skipped (logged)."""

    counts = bag.metadata.message_counts if bag.metadata else {}
    total = sum(counts.get(t, 0) for t in topics) or None
    bad = 0
    last = t0 = time.monotonic()

    def raw():
        nonlocal bad, last
        for n, m in enumerate(bag.messages(list(topics)), start=1):
            try:
                msg = deserialize(m)
            except Exception as exc:  # CDR from the file: report and go on
                bad += 1
                if bad <= 5:
                    log(f"warning: cannot decode a {m.topic} message at log time "
                        f"{m.log_time_ns}: {type(exc).__name__}: {exc}")
                continue
            now = time.monotonic()
            if now - last >= PROGRESS_PERIOD:
                last = now
                share = f" of {total} ({100.0 * n / total:.0f} %)" if total else ""
                log(f"{what}: read {n}{share} messages, {now - t0:.0f} s")
            yield m.topic, m.log_time_ns, msg

    yield from log_time_order(raw(), stats=stats)
    if bad:
        log(f"warning: {bad} {what} messages could not be decoded and were skipped")
    for cut in bag.truncated:
        log(f"warning: {cut.path.name} ends early (readable up to byte {cut.readable_bytes} of "
            f"{cut.size}): the recording was cut")


def recorded_primitives(bag):
    """The latest /behaviors/primitives message of the recording (the live discovery)."""

    last = None
    for m in bag.messages([PRIMITIVES_TOPIC]):
        last = m
    return None if last is None else [primitive_from_msg(p) for p in deserialize(last).primitives]


def run_phase1(bag, out: Path, settings: Phase1Settings, summary: dict) -> None:
    stats = OrderStats()
    log(f"Phase I: replaying {', '.join(PHASE1_TOPICS)} into the execution assembler")
    t0 = time.perf_counter()
    res = rebuild_phase1(read(bag, PHASE1_TOPICS, "Phase I", stats), out, settings,
                         source=f"recording {bag.path}", log=log)

    log(f"Phase I: {len(res.executions)} executions from "
        + ", ".join(f"{n} {t}" for t, n in res.counts.items())
        + f" ({stats.reordered} put back in log-time order) in {time.perf_counter() - t0:.1f} s;"
        f" {len(res.dropped)} dropped, {len(res.unfinished)} never ended")
    log(f"discovered {len(res.primitives)} primitives:\n" + table_report(res.primitives))
    log(f"wrote {res.dataset}, {out / 'primitives.json'}, {out / 'table_i.md'}, figure5_*.png")
    s = {"executions": len(res.executions), "messages": res.counts,
         "reordered": stats.reordered, "dropped": res.dropped, "unfinished": res.unfinished,
         "primitives": len(res.primitives)}
    live = recorded_primitives(bag) if PRIMITIVES_TOPIC in bag.topics else None
    if live is not None:
        cmp = compare_primitives(res.primitives, live)
        same = not cmp["only_a"] and not cmp["only_b"]
        log(f"recorded live primitives: {len(live)}; offline signatures "
            f"{'equal' if same else 'DIFFER'} ({cmp['common']} common, offline only "
            f"{cmp['only_a']}, live only {cmp['only_b']}); largest quartile difference "
            f"{cmp['max_quartile_difference']:.3g} m/s")
        s["live_comparison"] = {k: (v if not isinstance(v, list) else [list(x) for x in v])
                                for k, v in cmp.items()}
    summary["phase1"] = s


def run_phase2(bag, out: Path, learning, behavior: str | None, summary: dict) -> None:
    stats = OrderStats()
    log(f"Phase II: collecting {', '.join(PHASE2_TOPICS)}")
    res = rebuild_relations(read(bag, PHASE2_TOPICS, "Phase II", stats), out,
                            source=f"recording {bag.path}", log=log)
    log(f"Phase II: {res.instances} relation instances -> {res.dataset}"
        + (f"; {len(res.rejected)} rejected" if res.rejected else ""))
    s = {"instances": res.instances, "rejected": res.rejected,
         "duplicate_trials": res.duplicate_trials}
    summary["phase2"] = s
    if res.instances == 0:
        raise OfflineError("no relation instances in the recording: nothing to learn")
    log("learning: effect categories (Algorithm 2) and the effect predictor ...")
    learn_relations(res, out, learning, behavior, log=log)
    r = res.learning
    labels = [f"{c.id} {c.label} ({c.member_count})" for c in r.clustering.categories_]
    log(f"learned in {res.seconds:.1f} s: {len(labels)} categories: {', '.join(labels)}; "
        f"balanced test accuracy {r.computed.test_balanced_accuracy:.3f}{resplit_note(r)}")
    log(f"wrote {res.model} and reports in {out / 'reports'}")
    s.update({"categories": [c.label for c in r.clustering.categories_],
              "test_balanced_accuracy": r.computed.test_balanced_accuracy,
              "seconds": res.seconds, "model": str(res.model)})


def parse_overrides(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise OfflineError(f"--set wants KEY=VALUE, got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m affordance_ros.tools.learn_from_bag",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("bag", help="bag directory (metadata.yaml + .mcap) or one .mcap file")
    ap.add_argument("--output", "-o", required=True, help="output directory")
    ap.add_argument("--phase1", action="store_true", help="Phase I: executions + discovery")
    ap.add_argument("--phase2", action="store_true", help="Phase II: relations + learning")
    ap.add_argument("--discovery-config", default=None,
                    help="primitive_discovery parameter file (default: the package's)")
    ap.add_argument("--learning-config", default=None,
                    help="affordance_learner parameter file (default: the package's)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a learning setting, e.g. --set n_test=100 (repeatable)")
    ap.add_argument("--behavior", default=None, help="behaviour to learn (default: the only one)")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace executions.jsonl / relations.jsonl left by an earlier run")
    args = ap.parse_args(argv)
    try:
        bag = open_bag(args.bag)
        topics = bag.topics
        phases = [p for p, flag in (("phase1", args.phase1), ("phase2", args.phase2)) if flag]
        if not phases:
            phases = [p for p, need in (("phase1", PHASE1_TOPICS), ("phase2", PHASE2_TOPICS))
                      if all(t in topics for t in need)]
            if not phases:
                raise OfflineError(f"{args.bag} holds neither the Phase I topics "
                                   f"({', '.join(PHASE1_TOPICS)}) nor {PHASE2_TOPICS[0]}")
        for p in phases:
            need = PHASE1_TOPICS if p == "phase1" else PHASE2_TOPICS
            missing = [t for t in need if t not in topics]
            if missing:
                raise OfflineError(f"{p}: the recording has no {', '.join(missing)}")
            check_topics(bag, need)
        check_topics(bag, [PRIMITIVES_TOPIC])
        out = Path(args.output)
        for p, name in (("phase1", "executions.jsonl"), ("phase2", "relations.jsonl")):
            old = out / p / name
            if p in phases and old.exists() and args.overwrite:
                old.unlink()
        log(f"bag {bag.path}: {len(bag.files)} file(s), {len(topics)} topics; "
            f"phases: {', '.join(phases)}; output {out}")
        summary: dict = {"bag": str(bag.path)}
        if "phase1" in phases:
            path = Path(args.discovery_config or default_config("primitive_discovery.yaml"))
            settings = Phase1Settings.from_yaml(path)
            log(f"discovery settings from {path}")
            run_phase1(bag, out / "phase1", settings, summary)
        if "phase2" in phases:

            path = Path(args.learning_config or default_config("affordance_learner.yaml"))
            params = dict(node_parameters(path, "affordance_learner").get("learning") or {})
            params.update(parse_overrides(args.set))
            learning = config_from_parameters(LearningConfig, params, strict=True)
            behavior = args.behavior or node_parameters(path, "affordance_learner").get(
                "behavior") or None
            log(f"learning settings from {path}" + (f" with {args.set}" if args.set else ""))
            run_phase2(bag, out / "phase2", learning, behavior, summary)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
        log(f"done: {out / 'summary.json'}")
        return 0
    except (BagError, OfflineError, MessageTypeError, OSError, ValueError) as exc:
        # ValueError: DatasetError / LearningError from the core, bad settings
        log(f"error: {exc}")
        return 1


if __name__ == "__main__":
    sys.exit(main())
