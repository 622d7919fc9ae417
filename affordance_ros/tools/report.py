"""The run report: Markdown + self-contained HTML, next to the paper's reported values.

    from affordance_ros.tools.report import write_report
    report = write_report("output/run/report", phase1_dir="output/run/phase1",
                          phase2_dir="output/run/phase2", scene_png="output/run/scene.png",
                          config={...}, timings={"phase1": 61.2, ...},
                          benchmarks="output/benchmarks/benchmarks.json",
                          predict_checks=[{"object": "box 0.12x0.10x0.15", "predicted":
                                           "grasped", "outcome": "grasped", "match": True}])
    print(report.markdown, report.html, report.headline)

    python -m affordance_ros.tools.report --phase1 DIR --phase2 DIR --out DIR
        [--scene PNG | --demo-scene] [--benchmarks benchmarks.json] [--timings timings.json]
        [--config run.json|run.yaml] [--predict-checks checks.json] [--relations relations.jsonl]
        [--scenes scenes.jsonl]

Inputs (each optional; a missing one gives its section a "not run" line, never an error):
* phase1_dir: what `phase1_batch` / primitive_discovery write (primitives.json, table_i.csv,
  figure5_open.png, figure5_clenched.png, executions.jsonl for the grasp/hit threshold);
* phase2_dir: what `core.phase2.learning.write_reports` writes (summary.md,
  table2_channels.csv, table3_categories.csv, confusion_matrix.csv/.png, learning_curve.csv/.png);
* relations: the Phase II relations.jsonl (its simulator ground truth: where the grasp left
  the objects; no table for a dataset without it);
* scene_png: a figure from `core.report.scene_figure` (render_scene_figure / demo_scene_figure);
* config: any (nested) dict; timings: {stage: seconds} (a value may also be a dict with
  "seconds" and other fields); benchmarks: benchmarks.json of `scripts/benchmark` (path, its
  folder, or the loaded dict); predict_checks: [{object, predicted, outcome, match, ...}];
* scenes: the explorer's scenes.jsonl (scene mode, core.phase2.scene), its figures beside it;
* paper: overrides of PAPER (the reference values shown beside ours).
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from affordance_ros.core.perception.tactile import TouchState
from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.core.phase1.exploration import load_phase1_dataset
from affordance_ros.core.phase2.dataset import (
    STILL_DISTANCE,
    grasp_outcome_summary,
    read_relation_records,
)
from affordance_ros.core.phase2.scene import SCENES_FORMAT, match_summary
from affordance_ros.core.recording.jsonl import read_jsonl
from affordance_ros.core.report.doc import Doc
from affordance_ros.core.report.paper import paper_reference
from affordance_ros.core.report.scene_figure import demo_scene_figure

REPO = Path(__file__).resolve().parents[2]
DEFAULT_BENCHMARKS = REPO / "output" / "benchmarks" / "benchmarks.json"

PAPER = paper_reference()  # core/report/paper.yaml


@dataclass
class Report:
    out_dir: Path
    markdown: Path
    html: Path
    figures: list[Path] = field(default_factory=list)
    headline: dict = field(default_factory=dict)  # the summary figures (also at the top)
    not_run: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------------- inputs

def read_csv_rows(path: Path) -> tuple[list[str], list[list[str]]] | None:
    if not path.is_file():
        return None
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else None


def load_benchmarks(benchmarks) -> dict | None:
    """benchmarks.json (path or folder) or an already loaded dict; None if absent."""
    if benchmarks is None or isinstance(benchmarks, dict):
        return benchmarks
    p = Path(benchmarks)
    if p.is_dir():
        p = p / "benchmarks.json"
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return {"error": f"cannot read {p}: {exc}"}


def _held_at_end(record: dict) -> bool:
    status = (record.get("outcome") or {}).get("object_status")
    if status is not None:
        return status == "in_hand"
    touch = record.get("touch_state") or []
    return bool(touch) and int(touch[-1]) == int(TouchState.ON)


def _execution_counts(dataset_path: Path, seed: int | None = None) -> dict:
    """{open_trials, clenched_trials, seed} of a Phase I executions.jsonl as executed (the
    primitives' metadata of a graph run does not carry them); {} when unreadable. The header
    of a graph run's file (primitive_discovery's) holds the default Phase I settings, not the
    explorer's: its seed is `seed` (the run's), left out when not given."""
    try:
        ds = load_phase1_dataset(dataset_path)
        with open(dataset_path, encoding="utf-8") as f:
            graph = json.loads(f.readline()).get("source") == "graph"
    except (ValueError, OSError):
        return {}
    hands = [r["hand_state"] for r in ds.records]
    out = {"open_trials": hands.count("open"), "clenched_trials": hands.count("clenched")}
    seed = seed if graph else ds.config.seed
    return out if seed is None else {**out, "seed": seed}


def grasp_threshold(dataset_path: Path) -> dict | None:
    """Grasp / no-grasp split of the open-hand, reflex-enabled Phase I trials: the speed V
    that best separates "object in the hand at the end" (slow) from the rest (a one-split
    decision stump); with the bracketing speeds, the errors and the counts. "In the hand" is
    the simulator's object status where the record has it (batch), else the touch still ON
    when the execution ended (graph executions, hardware)."""
    if not dataset_path.is_file():
        return None

    try:
        ds = load_phase1_dataset(dataset_path)
    except (ValueError, OSError):
        return None
    pts = sorted((float(r["spec"]["speed"]), _held_at_end(r)) for r in ds.records
                 if r["hand_state"] == "open" and not r["spec"]["disable_reflex"])
    if len(pts) < 2 or all(g for _, g in pts) or not any(g for _, g in pts):
        return None
    best = None
    for i in range(1, len(pts)):  # split between pts[i-1] and pts[i]
        errors = sum(1 for _, g in pts[:i] if not g) + sum(1 for _, g in pts[i:] if g)
        if best is None or errors < best[0]:
            best = (errors, i)
    errors, i = best
    lo, hi = pts[i - 1][0], pts[i][0]
    return {"threshold": 0.5 * (lo + hi), "bracket": (lo, hi), "errors": errors,
            "trials": len(pts), "grasped": sum(1 for _, g in pts if g)}


def phase2_headline(phase2_dir: Path) -> dict:
    """Accuracies and split sizes from summary.md (written by write_reports)."""
    out: dict = {}
    s = phase2_dir / "summary.md"
    if not s.is_file():
        return out
    text = s.read_text()
    m = re.search(r"effect predictor \(computed features\): balanced test accuracy "
                  r"\*\*([0-9.]+)\*\*", text)
    if m:
        out["accuracy"] = float(m.group(1))
    m = re.search(r"perfect object information: balanced test accuracy \*\*([0-9.]+)\*\*", text)
    if m:
        out["accuracy_perfect"] = float(m.group(1))
    m = re.search(r"on (\d+) further balanced splits .*?computed mean \*\*([0-9.]+)\*\* "
                  r"\(([0-9.]+)-([0-9.]+)\)", text)
    if m:
        out.update(resplits=int(m.group(1)), accuracy_resplits=float(m.group(2)),
                   accuracy_resplits_range=(float(m.group(3)), float(m.group(4))))
    m = re.search(r"further balanced splits .*?perfect mean \*\*([0-9.]+)\*\*", text)
    if m:
        out["accuracy_perfect_resplits"] = float(m.group(1))
    m = re.search(r"instances: (\d+), categorised (\d+), train (\d+), held-out test (\d+)", text)
    if m:
        out.update(instances=int(m.group(1)), categorised=int(m.group(2)),
                   n_train=int(m.group(3)), n_test=int(m.group(4)))
    m = re.search(r"behaviour `([^`]+)`", text)
    if m:
        out["behavior"] = m.group(1)
    return out


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    items = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            items += _flatten(v, key + ".")
        else:
            items.append((key, v))
    return items


def _fmt(v, nd: int = 3) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e5):
            return f"{v:.{nd}g}"
        s = f"{v:.{nd}f}"
        return s.rstrip("0").rstrip(".") if "." in s else s
    if isinstance(v, (list, tuple)):
        return ", ".join(_fmt(x, nd) for x in v)
    return str(v)


# -------------------------------------------------------------------------------- sections

def _section_config(doc: Doc, config: dict | None, timings: dict | None, rep: Report) -> None:
    doc.heading(2, "8. Run configuration and stage timings")
    if config:
        doc.table(["setting", "value"], [[k, _fmt(v)] for k, v in _flatten(config)],
                  "Configuration")
    else:
        doc.not_run("Configuration (none given)")
        rep.not_run.append("configuration")
    if timings:
        rows, figures, total = [], [], 0.0
        for stage, v in timings.items():
            extra = ""
            if isinstance(v, dict):
                extra = ", ".join(f"{k} {_fmt(x)}" for k, x in v.items() if k != "seconds")
                v = v.get("seconds")
            if _is_figure_key(stage):  # a count or a rate the pipeline logged, not a time
                figures.append([stage, _fmt(v)])
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                if stage != "total":
                    total += float(v)
                rows.append([stage, f"{float(v):.1f}", extra])
            else:
                rows.append([stage, _fmt(v), extra])
        if "total" not in timings and total > 0:
            rows.append(["total (sum)", f"{total:.1f}", ""])
        doc.table(["stage", "wall time [s]", "notes"], rows, "Stage timings")
        if figures:
            doc.table(["figure", "value"], figures, "Counts and rates logged by the run")
    else:
        doc.not_run("Stage timings (none given)")
        rep.not_run.append("timings")


def _is_figure_key(key: str) -> bool:
    return bool(re.search(r"per_min|per_s|_executions$|_trials$|_count$|count_", key))


def _section_phase1(doc: Doc, phase1_dir: Path | None, paper: dict, rep: Report,
                    seed: int | None = None) -> None:
    doc.heading(2, "2. Phase I: behaviour primitives (Table I, Figure 5)")
    prims_file = phase1_dir / "primitives.json" if phase1_dir else None
    if prims_file is None or not prims_file.is_file():
        doc.not_run("Phase I (no primitives.json)")
        rep.not_run.append("phase1")
        return

    try:
        primitives = load_primitives(prims_file)
        meta = json.loads(prims_file.read_text()).get("metadata", {})
    except ValueError as exc:
        doc.para(f"Phase I primitives unreadable: {exc}")
        rep.not_run.append("phase1")
        return
    by_label: dict = {}
    for p in primitives:
        if p.label:
            by_label.setdefault((p.label, p.hand_state), []).append(p)
    p1 = meta.get("phase1") or _execution_counts(phase1_dir / "executions.jsonl", seed)
    doc.para(f"{meta.get('executions', '?')} swing-hand executions ({p1.get('open_trials', '?')}"
             f" open, {p1.get('clenched_trials', '?')} clenched"
             f"{', seed ' + str(p1['seed']) if 'seed' in p1 else ''}); "
             f"**{len(primitives)} primitives** discovered "
             f"({sum(p.hand_state == 'open' for p in primitives)} open hand, "
             f"{sum(p.hand_state == 'clenched' for p in primitives)} clenched). Labels come "
             f"from the paper's signatures, for this comparison only.")

    rows, found = [], 0
    for label, hand, sig, note in paper["table_i"]:
        ours = by_label.get((label, hand), [])
        found += bool(ours)
        if ours:
            desc = "; ".join(f"{p.signature} {'reflex' if p.reflex else 'no reflex'} "
                             f"{'->obj' if p.direction == 'towards_object' else '->self'}"
                             for p in ours)
            ini = "; ".join(f"{p.initial_velocity[0]:.2f}-{p.initial_velocity[1]:.2f}"
                            for p in ours)
            fin = "; ".join(f"{p.final_velocity[0]:.2f}-{p.final_velocity[1]:.2f}"
                            for p in ours)
            segs = "; ".join(str(p.segment_count) for p in ours)
            rows.append([label, hand, sig, note, "found", desc, ini, fin, segs])
        else:
            rows.append([label, hand, sig, note, "**missing**", "", "", "", ""])
    unlabelled = [p for p in primitives if not p.label]
    rep.headline["paper_primitives_found"] = f"{found}/{len(paper['table_i'])}"
    rep.headline["primitives"] = len(primitives)

    left, right = doc.sub(), doc.sub()
    left.table(["paper", "hand", "touch", "paper's description", "here", "our primitive(s)",
                "initial speed Q1-Q3 [m/s]", "final speed Q1-Q3 [m/s]", "segments"], rows,
               f"Table I side by side: the paper's primitives vs this run "
               f"({found}/{len(rows)} found)")
    thr = grasp_threshold(phase1_dir / "executions.jsonl")
    if thr:
        rep.headline["grasp_speed_threshold"] = round(thr["threshold"], 3)
        left.para(f"Grasp/hit speed threshold: paper ~{paper['grasp_speed_threshold']} m/s; "
                  f"here **{thr['threshold']:.2f} m/s** (best split of {thr['trials']} "
                  f"open-hand, reflex-enabled trials, {thr['grasped']} grasped: between "
                  f"V = {thr['bracket'][0]:.3f} and {thr['bracket'][1]:.3f} m/s, "
                  f"{thr['errors']} trial(s) on the wrong side).")
    else:
        left.para("Grasp/hit speed threshold: not available (no executions.jsonl with both "
                  "grasps and misses).")
    right.image(phase1_dir / "figure5_open.png", "Figure 5 (open hand): initial / final hand "
                "speed of every primitive's segments", "phase1_figure5_open.png")
    doc.row(left, right)
    doc.image(phase1_dir / "figure5_clenched.png", "Figure 5 (clenched hand)",
              "phase1_figure5_clenched.png")
    if unlabelled:
        doc.para(f"{len(unlabelled)} further primitive(s) have no counterpart in the paper's "
                 "Table I (e.g. reflex-disabled variants, rare segment orders); all are in the "
                 "full table below.")
    table = read_csv_rows(phase1_dir / "table_i.csv")
    if table:
        header, rows = table
        keep = ["label", "hand", "initial_touch", "final_touch", "reflex", "direction",
                "initial_speed_q1", "initial_speed_q3", "final_speed_q1", "final_speed_q3",
                "parent_speed_median", "segments", "executions"]
        idx = [header.index(k) for k in keep if k in header]
        doc.table([header[i] for i in idx], [[r[i] or "-" for i in idx] for r in rows],
                  "Table I (this run, all discovered primitives)")


def matches_paper_category(name: str, paper_name: str) -> bool:
    """Whether a suggested category name (core.phase2.effects) is the paper's category: the same
    words up to a numbering suffix, "pushed (2)", and "and moved", which names a grasped
    object that also moved ("grasped and moved" is the paper's "grasped")."""
    base = re.sub(r" \(\d+\)$", "", name or "")
    return base in (paper_name, f"{paper_name} and moved")


def _grasp_outcomes(doc: Doc, relations, rep: Report) -> None:
    """Where the grasp left the objects (ground truth of a simulated run's relation
    instances); nothing when the dataset has none (hardware) or is absent."""
    if relations is None or not Path(relations).is_file():
        return
    summary = grasp_outcome_summary(read_relation_records(relations))
    if not summary:
        return
    rep.headline["grasp_still_share"] = summary["all"]["still_share"]
    doc.table(["shape", "trials", f"moved < {100 * STILL_DISTANCE:.0f} cm",
               "median moved [cm]", "felt (tactile)", "hand closure (median)"],
              [[name, row["n"], f"{100 * row['still_share']:.0f} %",
                f"{100 * row['median_displacement']:.1f}", f"{100 * row['felt_share']:.0f} %",
                _fmt(row["median_closure"], 2)] for name, row in summary.items()],
              "Where the grasp left the objects (simulator ground truth at the grasp's end; "
              "the paper's \"grasped\" leaves the object in place)")


def _section_phase2(doc: Doc, phase2_dir: Path | None, paper: dict, rep: Report,
                    relations=None) -> None:
    doc.heading(2, "3. Phase II: effect categories (Tables II-III)")
    if phase2_dir is None or not (phase2_dir / "table3_categories.csv").is_file():
        doc.not_run("Phase II learning (no table3_categories.csv)")
        rep.not_run.append("phase2")
        _grasp_outcomes(doc, relations, rep)
        return
    head = phase2_headline(phase2_dir)
    t2 = read_csv_rows(phase2_dir / "table2_channels.csv")
    t3 = read_csv_rows(phase2_dir / "table3_categories.csv")

    ours2: dict[str, dict] = {}
    if t2:
        h, rows = t2
        for r in rows:
            d = dict(zip(h, r))
            c = ours2.setdefault(d["channel"], {"ks": [], "accepted": None})
            c["ks"].append(d["k"])
            if d.get("accepted") == "yes":
                c["accepted"] = d["k"]
    rows = []
    for ch, (seq, k) in paper["table_ii"].items():
        o = ours2.get(ch)
        if o is None:
            rows.append([ch, seq, "-", "-", ""])
            continue
        ours_k = int(o["accepted"]) if o["accepted"] else None
        rows.append([ch, seq, " -> ".join(o["ks"]),
                     f"{ours_k} categories" if ours_k else "none accepted",
                     "same" if ours_k == k else "differs"])
    doc.table(["channel", "paper: k per attempt", "here: k per attempt", "here: accepted",
               "vs paper"], rows, "Table II side by side (channel categories, Algorithm 2)")

    cats = []
    if t3:
        h, r3 = t3
        cats = [dict(zip(h, r)) for r in r3]
    rows, matched = [], set()
    for name in paper["table_iii"]:
        ours = [c for c in cats if matches_paper_category(c.get("suggested name"), name)]
        matched.update(c["id"] for c in ours)
        rows.append([name, "found" if ours else "**missing**",
                     "; ".join(f"id {c['id']}: {c['members']} members, one-vs-rest "
                               f"{c.get('one-vs-rest bal. acc.', '-')}" for c in ours)])
    found = sum(row[1] == "found" for row in rows)
    rows += [["-", f"extra: {c.get('suggested name')}", f"id {c['id']}: {c['members']} members"]
             for c in cats if c["id"] not in matched]
    rep.headline["categories"] = len(cats)
    rep.headline["paper_categories_found"] = f"{found}/{len(paper['table_iii'])}"
    doc.table(["paper category", "here", "details"], rows,
              f"Table III side by side (effect categories; {len(cats)} here, "
              f"{len(paper['table_iii'])} in the paper)")
    _grasp_outcomes(doc, relations, rep)

    acc, accp = head.get("accuracy"), head.get("accuracy_perfect")
    if acc is not None:
        rep.headline["accuracy"] = acc
    if accp is not None:
        rep.headline["accuracy_perfect"] = accp
    if "accuracy_resplits" in head:
        rep.headline["accuracy_resplits"] = head["accuracy_resplits"]
    n_cat = len(cats) or 1
    pa = paper.get("prediction_accuracy")
    gain = paper.get("perfect_information_gain")
    rows = [["effect prediction accuracy (held-out)",
             _fmt(pa) if pa is not None else "not transcribed",
             f"{acc:.3f} (balanced; chance {1 / n_cat:.3f})" if acc is not None else "-"],
            ["perfect object information gain",
             f"~{100 * gain:.0f} %" if gain is not None else "not transcribed",
             f"{100 * (accp - acc):+.1f} points ({accp:.3f})"
             if acc is not None and accp is not None else "not run"],
            ["... mean over further balanced splits (computed / perfect)", "-",
             f"{head['accuracy_resplits']:.3f} ({head['accuracy_resplits_range'][0]:.3f}-"
             f"{head['accuracy_resplits_range'][1]:.3f}, {head['resplits']} splits) / "
             f"{_fmt(head.get('accuracy_perfect_resplits'))}"
             if "accuracy_resplits" in head else "not run"],
            ["train / test instances", f"{paper['n_train']} / {paper['n_test']}",
             f"{head.get('n_train', '?')} / {head.get('n_test', '?')}"],
            ["relation instances", paper["objects"],
             f"{head.get('instances', '?')} ({head.get('categorised', '?')} categorised)"]]
    doc.table(["", "paper", "here"], rows, "Effect prediction")

    for fname, cap in (("table2_channels.csv", "Table II (this run, every attempt)"),
                       ("table3_categories.csv", "Table III (this run)")):
        t = read_csv_rows(phase2_dir / fname)
        if t:
            doc.table(t[0], t[1], cap)

    doc.heading(2, "4. Figure 6 and the confusion matrix")
    left, right = doc.sub(), doc.sub()
    left.image(phase2_dir / "learning_curve.png", "Figure 6: balanced test accuracy vs "
               "training-set size", "phase2_learning_curve.png")
    lc = read_csv_rows(phase2_dir / "learning_curve.csv")
    if lc:
        left.table(lc[0], [[_fmt(float(v)) if v else "-" for v in r] for r in lc[1]],
                   "Learning curve")
    right.image(phase2_dir / "confusion_matrix.png", "Confusion matrix (held-out test set)",
                "phase2_confusion_matrix.png")
    cm = read_csv_rows(phase2_dir / "confusion_matrix.csv")
    if cm:
        right.table(cm[0], cm[1], "Confusion matrix (rows: true, columns: predicted)")
    doc.row(left, right)


def _section_scene(doc: Doc, scene_png, rep: Report) -> None:
    doc.heading(2, "1. Perception: range image with detected objects and surfaces")
    if scene_png is None or not Path(scene_png).is_file():
        doc.not_run("Range-image figure")
        rep.not_run.append("scene")
        return
    doc.image(scene_png, "Left: depth image [m]; right: Algorithm 1's objects, each surface "
              "coloured (grey border: eroded pixels, blue: table)", "perception_scene.png")


def _section_predict(doc: Doc, checks: list[dict] | None, rep: Report) -> None:
    doc.heading(2, "5. Live /predict_effect checks")
    if not checks:
        doc.not_run("Live predict_effect checks")
        rep.not_run.append("predict_checks")
        return
    first = ["object", "predicted", "outcome", "match"]
    extra = [k for c in checks for k in c if k not in first]
    extra = list(dict.fromkeys(extra))
    rows = [[_fmt(c.get(k, "")) if k != "match" else ("yes" if c.get("match") else "**NO**")
             for k in first + extra] for c in checks]
    ok = sum(1 for c in checks if c.get("match"))
    rep.headline["predict_checks"] = f"{ok}/{len(checks)}"
    uncategorised = sum(1 for c in checks if c.get("outcome categorised") is False)
    doc.para(f"**{ok} of {len(checks)}** predictions for new objects matched the category of "
             f"the executed grasp's outcome."
             + (f" {uncategorised} of the {len(checks)} outcomes fell in a combination of "
                f"channel categories discarded as unpredictable, which no prediction can "
                f"match ({ok} of {len(checks) - uncategorised} categorised outcomes matched)."
                if uncategorised else ""))
    doc.table(["object", "predicted category", "executed outcome category", "match", *extra],
              rows)
    predicted = list(dict.fromkeys(str(c.get("predicted", "")) for c in checks))
    observed = list(dict.fromkeys(str(c.get("outcome", "")) for c in checks))
    counts = [[p] + [str(sum(1 for c in checks if str(c.get("predicted", "")) == p
                             and str(c.get("outcome", "")) == o)) for o in observed]
              for p in predicted]
    doc.table(["predicted \\ observed", *observed], counts,
              "Live checks in total: predicted (rows) vs observed (columns) category")


def read_scene_records(path) -> list[dict]:
    """The scene mode's records (scenes.jsonl, core.phase2.scene): the last record of every
    (scene, object), in grasp order within a scene (a scene run again after an interruption
    replaces its earlier records)."""
    latest = {}
    for r in read_jsonl(path, SCENES_FORMAT).records:
        latest.pop((r["scene"], r["object"]), None)
        latest[(r["scene"], r["object"])] = r
    return sorted(latest.values(), key=lambda r: (r["scene"], r["order"]))


def prediction_counts(records: list[dict]) -> str:
    """"Predicted: grasped 3, pushed 1" (how many objects got each predicted category)."""
    counts: dict[str, int] = {}
    for r in records:
        counts[r["predicted"]["label"]] = counts.get(r["predicted"]["label"], 0) + 1
    return "Predicted: " + ", ".join(f"{k} {v}" for k, v in
                                     sorted(counts.items(), key=lambda kv: -kv[1]))


def scene_rows(records: list[dict]) -> list[list[str]]:
    rows = []
    for r in records:
        t = r.get("truth")
        truth = (f"{t['shape']} {'x'.join(f'{v:.2f}' for v in t['dimensions'])} m"
                 if t else "")
        centre = "" if r.get("centre") is None else \
            f"({r['centre'][0]:.2f}, {r['centre'][1]:.2f})"
        p = r["predicted"]
        obs = r.get("observed")
        observed = r.get("skipped", "not grasped") if not obs else \
            (obs["label"] or "uncategorised")
        match = "" if not obs or obs["id"] < 0 else ("yes" if r["match"] else "**NO**")
        rows.append([str(r["scene"]), str(r["object"]), str(r["order"] + 1), truth, centre,
                     f"{r['alpha']:+.2f}",
                     f"{p['label']} ({max(p['probabilities'] or [0]):.2f})", observed, match])
    return rows


def _section_scenes(doc: Doc, scenes, rep: Report) -> None:
    doc.heading(2, "6. Scene mode: several objects, predicted vs observed (paper Figure 7)")
    if scenes is None or not Path(scenes).is_file():
        doc.not_run("Scene mode (explorer run: scene)")
        rep.not_run.append("scenes")
        return
    records = read_scene_records(scenes)
    s = match_summary(records)
    n_scenes = len({r["scene"] for r in records})
    uncategorised = s["grasped"] - s["categorised"]
    if s["categorised"]:
        rep.headline["scene_matches"] = (f"{s['matched']}/{s['categorised']} "
                                         f"({100 * s['match_fraction']:.0f} %)")
    doc.para(f"{s['objects']} object(s) detected in {n_scenes} scene(s), {s['grasped']} "
             f"grasped, nearest the robot base first, perceived again before every grasp. "
             f"**{s['matched']} of {s['categorised']}** categorised outcomes matched the "
             f"category /predict_effect gave for the object in the scene's first perception"
             + (f"; {uncategorised} outcome(s) fell in a combination of channel categories "
                f"discarded as unpredictable" if uncategorised else "") + ". "
             + prediction_counts(records) + ".")
    doc.table(["scene", "object", "grasp", "ground truth", "detected centre [m]", "alpha",
               "predicted (p)", "observed", "match"], scene_rows(records))
    folder = Path(scenes).parent
    for figure in dict.fromkeys(r.get("figure") for r in records if r.get("figure")):
        doc.image(folder / figure, f"{figure}: the scene's range image; per detected object "
                  "'object: predicted -> observed' (green: match, red: mismatch, white: "
                  "not compared)", f"scene_mode_{figure}")


def benchmark_rows(bench: dict) -> list[list[str]]:
    rows = []
    for key, r in bench.get("results", {}).items():
        if r.get("value") is None:
            rows.append([r.get("label", key), "not measured", "", "", r.get("note", "")])
            continue
        runs = r.get("runs") or []
        rows.append([r.get("label", key), _fmt(r["value"]), r.get("unit", ""),
                     f"{len(runs)}: " + ", ".join(_fmt(x) for x in runs) if runs else "",
                     r.get("note", "")])
    return rows


def _section_benchmarks(doc: Doc, bench: dict | None, rep: Report) -> None:
    doc.heading(2, "7. Benchmarks (this machine)")
    if not bench:
        doc.not_run("Benchmarks (run `scripts/benchmark`)")
        rep.not_run.append("benchmarks")
        return
    if "error" in bench:
        doc.para(bench["error"])
        rep.not_run.append("benchmarks")
        return
    m = bench.get("machine", {})
    doc.para(f"`scripts/benchmark`{' --quick' if bench.get('quick') else ''}, "
             f"{bench.get('generated', '?')}, {m.get('cpus', '?')} CPU(s), "
             f"{m.get('python', '')} on {m.get('platform', '')}; total "
             f"{_fmt(bench.get('wall_time_s', '?'))} s"
             + (f" (rerun part, merged into the run of {bench['merged_from']})"
                if bench.get("merged_from") else "") + ". Value = median over the runs listed.")
    doc.table(["figure", "median", "unit", "runs", "notes"], benchmark_rows(bench))


# ------------------------------------------------------------------------------------- API

def write_report(out_dir, *, phase1_dir=None, phase2_dir=None, relations=None, scene_png=None,
                 config: dict | None = None, timings: dict | None = None, benchmarks=None,
                 predict_checks: list[dict] | None = None, scenes=None,
                 paper: dict | None = None,
                 title: str = "affordance_ros run report", embed_images: bool = True) -> Report:
    """Write out_dir/report.md and out_dir/report.html (figures copied to out_dir/figures/).
    Every input is optional; see the module docstring."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ref = {**PAPER, **(paper or {})}
    rep = Report(out, out / "report.md", out / "report.html")
    body = Doc(out)  # results first, as a paper's results section; the set-up at the end
    _section_scene(body, scene_png, rep)
    _section_phase1(body, Path(phase1_dir) if phase1_dir else None, ref, rep,
                    seed=(config or {}).get("seed"))
    _section_phase2(body, Path(phase2_dir) if phase2_dir else None, ref, rep, relations)
    _section_predict(body, predict_checks, rep)
    _section_scenes(body, scenes, rep)
    _section_benchmarks(body, load_benchmarks(benchmarks), rep)
    _section_config(body, config, timings, rep)

    doc = Doc(out)
    doc.heading(1, title)
    doc.para(f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')} on {platform.node()} "
             f"({platform.platform()}). Reproduction of {ref['citation']}; the paper's values "
             f"are shown beside ours where it gives them.")
    labels = {"primitives": "primitives discovered",
              "paper_primitives_found": "paper's Table I primitives found",
              "grasp_speed_threshold": "grasp/hit threshold V* [m/s] (paper ~"
                                       f"{ref['grasp_speed_threshold']})",
              "categories": "effect categories",
              "paper_categories_found": "paper's Table III categories found",
              "accuracy": "effect prediction, balanced test accuracy",
              "accuracy_perfect": "... with perfect object information",
              "accuracy_resplits": "effect prediction, mean over further balanced splits",
              "grasp_still_share": f"grasps that left the object within "
                                   f"{100 * STILL_DISTANCE:.0f} cm (ground truth)",
              "predict_checks": "live /predict_effect matched the executed grasp",
              "scene_matches": "scene mode: predictions matched (categorised outcomes)"}
    paper_says = {"paper_primitives_found": f"{len(ref['table_i'])} primitives",
                  "grasp_speed_threshold": f"~{ref['grasp_speed_threshold']}",
                  "categories": str(len(ref["table_iii"])),
                  "paper_categories_found": ", ".join(ref["table_iii"]),
                  "accuracy_perfect": f"~{100 * ref['perfect_information_gain']:.0f} % above "
                                      "computed"}
    doc.table(["headline", "here", "paper"],
              [[labels[k], _fmt(rep.headline[k]), paper_says.get(k, "")]
               for k in labels if k in rep.headline]
              or [["(nothing run)", "", ""]], "Summary")
    if rep.not_run:
        doc.para("Not run in this report: " + ", ".join(rep.not_run) + ".")
    doc.blocks += body.blocks
    doc.figures += body.figures
    rep.markdown.write_text(doc.to_markdown())
    rep.html.write_text(doc.to_html(title, embed_images))
    rep.figures = list(dict.fromkeys(doc.figures))
    return rep


def _load_mapping(path: str | None):
    if not path:
        return None
    text = Path(path).read_text()
    if path.endswith((".yaml", ".yml")):
        import yaml

        return yaml.safe_load(text)
    return json.loads(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="report folder")
    ap.add_argument("--phase1", help="Phase I output folder (primitives.json, table_i.csv ...)")
    ap.add_argument("--phase2", help="Phase II learning report folder (summary.md, tables ...)")
    ap.add_argument("--scene", help="range-image figure PNG")
    ap.add_argument("--demo-scene", action="store_true",
                    help="render the range-image figure of a demo scene (PyBullet, ~1 s)")
    ap.add_argument("--benchmarks", help="benchmarks.json of scripts/benchmark (or its folder)")
    ap.add_argument("--timings", help="JSON {stage: seconds} (or timings.json with 'stages')")
    ap.add_argument("--config", help="run configuration, JSON or YAML")
    ap.add_argument("--predict-checks", help="JSON list of {object, predicted, outcome, match}")
    ap.add_argument("--relations", help="Phase II relations.jsonl (where the grasp left the "
                    "objects, from its simulator ground truth)")
    ap.add_argument("--scenes", help="the scene mode's scenes.jsonl (its figures beside it)")
    ap.add_argument("--no-embed", action="store_true", help="HTML references figures/ instead")
    args = ap.parse_args(argv)
    try:
        scene = args.scene
        if args.demo_scene:

            scene = Path(args.out) / "scene.png"
            Path(args.out).mkdir(parents=True, exist_ok=True)
            demo_scene_figure(scene)
        timings = _load_mapping(args.timings)
        if isinstance(timings, dict) and isinstance(timings.get("stages"), dict):
            timings = timings["stages"]
        rep = write_report(args.out, phase1_dir=args.phase1, phase2_dir=args.phase2,
                           relations=args.relations, scene_png=scene,
                           config=_load_mapping(args.config), timings=timings,
                           benchmarks=args.benchmarks,
                           predict_checks=_load_mapping(args.predict_checks),
                           scenes=args.scenes, embed_images=not args.no_embed)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for k, v in rep.headline.items():
        print(f"{k}: {v}")
    if rep.not_run:
        print("not run: " + ", ".join(rep.not_run))
    print(f"wrote {rep.markdown} and {rep.html} ({len(rep.figures)} figures)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
