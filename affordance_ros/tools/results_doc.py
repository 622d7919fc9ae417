"""docs/results.md, written from the benchmarks' outputs (never edited by hand).

    python -m affordance_ros.tools.results_doc [--out docs/results.md] [--main output/default ...]

Reads what the measuring commands write (each optional: a missing input gives its section a
"not measured" line with the command that measures it):

* `python scripts/benchmark_phase2.py --seeds 0 1 2`
  -> output/benchmark_phase2/benchmark_phase2.json
* `python scripts/benchmark_phase1.py` -> output/benchmark_phase1/summary.json
* `python scripts/grasp_displacement.py --primitives P --json output/grasp_displacement.json`
* `python scripts/benchmark_exploration.py --runs 3 --json output/benchmark_exploration.json`
* `scripts/main.sh` -> output/default (run.json, timings.json, phase1/, phase2/, explorer/)

Every section names the commit and time its figures were measured at (the inputs' provenance).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.core.phase2.exploration import select_primitive
from affordance_ros.core.phase2.model import EffectModel, ModelFormatError
from affordance_ros.core.recording.jsonl import DatasetError, read_jsonl
from affordance_ros.core.report.paper import paper_reference
from affordance_ros.tools.phase2_batch import SIGNATURE
from affordance_ros.tools.provenance import provenance
from affordance_ros.tools.report import phase2_headline

REPO = Path(__file__).resolve().parents[2]
OUTPUT = REPO / "output"
CHECKS_FORMAT = "affordance_ros/predict_checks"  # explorer's checks.jsonl
PAPER = paper_reference()
PAPER_TABLE_II = {ch: k for ch, (k, _) in PAPER["table_ii"].items()}


def figures_table(runs: list[dict]) -> str:
    """benchmark_phase2's runs as one Markdown table: a row per figure, a column per seed,
    then over seeds and the paper's value."""
    def row(name, cells, over, paper):
        return f"| {name} | " + " | ".join(cells) + f" | {over} | {paper} |"

    lines = ["| figure | " + " | ".join(f"seed {r['seed']}" for r in runs)
             + " | over seeds | paper |", "|---|" + "---|" * (len(runs) + 2)]
    for ch, paper in PAPER_TABLE_II.items():
        cells = [(f"{r['channels'][ch]['k']}" + ("" if r["channels"][ch]["accepted"]
                                                  else " (rejected)"))
                 if ch in r["channels"] else "not clustered" for r in runs]
        accepted = PAPER["table_ii"][ch][1]
        same = sum(r["channels"].get(ch, {}).get("accepted_k") == accepted for r in runs)
        lines.append(row(f"Table II {ch}: k", cells, f"{same} of {len(runs)} accept as many "
                         "as the paper", paper if accepted is None else
                         f"{paper} ({accepted} accepted)"))
    for name in PAPER["table_iii"]:
        cells = [str(next((n for label, n in r["categories"] if label == name), "-"))
                 for r in runs]
        found = sum(c != "-" for c in cells)
        lines.append(row(f"Table III {name}: members", cells,
                         f"found in {found} of {len(runs)}", "found"))
    others = [", ".join(f"{label} [{n}]" for label, n in r["categories"]
                        if label not in PAPER["table_iii"]) or "-" for r in runs]
    lines.append(row("other categories", others, "", "none"))
    for key, name, paper, fmt in (
            ("categorised_share", "instances in kept categories", ">= 0.80 (target)", ".3f"),
            ("computed_accuracy", "balanced accuracy, computed features", ">= 0.85 (target)",
             ".3f"),
            ("perfect_accuracy", "balanced accuracy, perfect object information",
             "computed + ~0.05", ".3f"),
            ("grasp_still_share", "objects moved < 2 cm by the grasp's end",
             ">= 0.50 (target)", ".3f"),
            ("n_test", "held-out test instances", "600", ".0f"),
            ("trials_per_minute", "trials/min", "-", ".0f")):
        values = [None if r.get(key) is None else float(r[key]) for r in runs]
        cells = ["-" if v is None else f"{v:{fmt}}" for v in values]
        known = [v for v in values if v is not None and np.isfinite(v)]
        over = (f"{np.mean(known):{fmt}} ({min(known):{fmt}}-{max(known):{fmt}})"
                if known else "-")
        lines.append(row(name, cells, over, paper))
    return "\n".join(lines)


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _source(data: dict | None, command: str) -> str:
    """The benchmark script's command as it was run (arguments included, when its output
    recorded them; else `command`) and the commit and time it ran at."""
    p = (data or {}).get("provenance") or {}
    ran = p.get("command", "")
    if command.startswith("python scripts/") and ran.split(" ")[0].endswith(".py"):
        command = f"python scripts/{ran}"
    where = (f"commit {p['commit']}, {p['measured']}" if p else "provenance not recorded")
    return f"`{command}` ({where})"


def _missing(command: str) -> str:
    return f"Not measured: run `{command}`."


def _begin(title: str, command: str, data: dict | None, needs: str | None = None
           ) -> tuple[list[str], bool]:
    """A section's heading, and whether its input is there (if not, the line that says which
    command measures it follows the heading)."""
    out = [f"## {title}", ""]
    if not data or (needs and not data.get(needs)):
        return out + [_missing(command), ""], False
    return out, True


# --- sections ---------------------------------------------------------------------------------

def phase2_section(data: dict, cmd: str) -> list[str]:
    runs = data["runs"]
    out = [f"{len(runs)} seed(s) x {runs[0]['trials']} trials ({data.get('preset')} preset: "
            f"{PAPER['objects']}), grasp `{data.get('grasp')}`, {data.get('workers')} workers; "
            f"{_source(data, cmd)}.", "", figures_table(runs), ""]
    for r in runs:
        res = [x for x in r.get("resplits") or [] if "computed" in x]
        if res:
            comp = [x["computed"] for x in res]
            perf = [x["perfect"] for x in res if "perfect" in x]
            out.append(f"- seed {r['seed']}: on {len(res)} further balanced splits, computed "
                       f"{np.mean(comp):.3f} +- {np.std(comp):.3f}"
                       + (f", perfect {np.mean(perf):.3f} +- {np.std(perf):.3f}" if perf
                          else "") + f"; learning {r.get('learning_s', '-')} s")
    return out + [""]


def phase1_section(data: dict, cmd: str) -> list[str]:
    rows = data["rows"]
    out = [f"{_source(data, cmd)}: {data['all_table_i_signatures_and_grasp_below_hit']} of "
            f"{data['seeds']} seeds find every Table I signature with the grasp's final speed "
            f"below the hit's; the discovered grasp then carry lifts the box in "
            f"{_pct(data.get('grasp_carry_success_mean'))} of the trials.", "",
            "| seed | executions | primitives | extra open-hand groups | missing | grasp final "
            "speed Q1-Q3 [m/s] | hit final speed Q1-Q3 [m/s] | grasp + carry lifts | "
            "executions/min |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['seed']} | {r['executions']} | {r['primitives']} | "
                   f"{r['extra_open_groups']} | {', '.join(r['missing']) or 'none'} | "
                   f"{_q(r.get('grasp_final_q'))} | {_q(r.get('hit_final_q'))} | "
                   f"{_pct(r.get('grasp_carry_success'))} | {r.get('executions_per_min') or '-'} |")
    return out + [""]


def displacement_section(data: dict, cmd: str) -> list[str]:
    out = [f"The first {data['summary'].get('all', {}).get('n', '?')} trials of the paper-size "
            f"schedule, {_source(data, cmd)}, settings {data.get('settings') or 'as configured'}:",
            "", "| shape | trials | moved < 2 cm | median moved [cm] | felt by a tactile zone |",
            "|---|---|---|---|---|"]
    for name, r in data["summary"].items():
        out.append(f"| {name} | {r['n']} | {_pct(r['still_share'])} | "
                   f"{100 * r['median_displacement']:.1f} | {_pct(r['felt_share'])} |")
    return out + [""]


def exploration_section(data: dict, cmd: str) -> list[str]:
    out = [_source(data, cmd) + ", medians over the runs:", "",
            "| workers | Phase I executions/min | 400 executions | Phase II trials/min | "
            "2800 trials |", "|---|---|---|---|---|"]
    for key in sorted(set(data.get("phase1", {})) | set(data.get("phase2", {}))):
        if key == "error":
            continue
        p1 = data.get("phase1", {}).get(key)
        p2 = data.get("phase2", {}).get(key)
        m1 = statistics.median(p1) if p1 else None
        m2 = statistics.median(p2) if isinstance(p2, list) and p2 else None
        name = f"Ray, {key[4:]}" if key.startswith("ray_") else f"{key} local"
        out.append(f"| {name} | {_f(m1, '.0f')} | {_minutes(400, m1)} | {_f(m2, '.0f')} | "
                   f"{_minutes(2800, m2)} |")
    floor = data.get("phase2_physics_floor")
    if floor:
        out += ["", f"A Phase II trial: {floor['steps_per_trial']:.0f} physics steps (median "
                f"{floor['median_steps_per_trial']:.0f}), {floor['physics_s_per_trial']:.2f} s "
                f"of its {floor['wall_s_per_trial']:.2f} s in `stepSimulation`: at most "
                f"{floor['floor_trials_per_min_1_worker']:.0f} trials/min a worker."]
    if data.get("ray_startup_s") is not None:
        out.append(f"Ray start-up (not in the runs): {data['ray_startup_s']:.1f} s.")
    return out + [""]


def main_run_row(folder: Path) -> list[str] | None:
    run, timings = _load(folder / "run.json"), _load(folder / "timings.json")
    if not run or not timings:
        return None
    stages = {k: v for k, v in timings.items() if isinstance(v, (int, float))}

    def stage(name):
        v = stages.get(name)
        return "-" if v is None else f"{v:.0f}"

    cats, instances, categorised = "-", None, None
    try:
        model = EffectModel.load(folder / "phase2" / "model.npz")
        cats = ", ".join(f"{c.label} {c.member_count}" for c in model.categories)
        instances = model.training.get("instances")
        categorised = model.training.get("instances_categorised")
    except (ModelFormatError, OSError):
        pass
    head = phase2_headline(folder / "phase2")
    checks = _checks(folder / "explorer" / "checks.jsonl")
    try:  # the grasp the run used, picked as the explorer picks it
        grasp = select_primitive(load_primitives(folder / "phase1" / "primitives.json"),
                                 SIGNATURE)
        grasp_v = f"{grasp.parent_speed_median:.3f}"
    except (ValueError, OSError):
        grasp_v = "-"
    share = (f" ({categorised} of {instances} instances, {_pct(categorised / instances)})"
             if instances else "")
    prov = (run.get("provenance") or {})
    return [prov.get("commit", "-"), prov.get("measured", "-"), f"{run.get('preset')} / "
            f"{run.get('seed')}", f"{stages.get('total', float('nan')) / 60:.1f} min",
            " / ".join(stage(s) for s in ("Phase I through the graph", "Phase II batch",
                                          "Phase II through the graph",
                                          "learning (affordance_learner ~/train)",
                                          "live predict_effect checks")),
            grasp_v, cats + share, _f(head.get("accuracy"), ".2f"), str(head.get("n_test", "-")),
            checks]


def _checks(path: Path) -> str:
    try:
        rows = read_jsonl(path, CHECKS_FORMAT).records
    except DatasetError:
        return "-"
    if not rows:
        return "-"
    ok = sum(r["match"] for r in rows)
    cat = [r for r in rows if r["observed"]["id"] >= 0]
    return (f"{ok} of {len(rows)}; {sum(r['match'] for r in cat)} of {len(cat)} categorised "
            "outcomes")


def main_section(folders: list[Path]) -> list[str]:
    out = ["## The main command (`scripts/main.sh`)", ""]
    rows = [r for r in (main_run_row(f) for f in folders) if r]
    if not rows:
        return out + [_missing("scripts/main.sh"), ""]
    out += ["Stages [s]: Phase I graph / Phase II batch / Phase II graph / learning / live "
            "checks; the total excludes the setup.", "",
            "| commit | measured | preset / seed | total | stages [s] | grasp V [m/s] | "
            "categories (members) | accuracy | test instances | live checks matched |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


# (title, command that measures it, its output below the inputs folder, a key it must hold,
# the section's body); body None = the main-run rows
SECTIONS = [
    ("Phase II at the paper's size (batch mode)",
     "python scripts/benchmark_phase2.py --seeds 0 1 2",
     "benchmark_phase2/benchmark_phase2.json", "runs", phase2_section),
    ("Phase I in batch mode (Table I)", "python scripts/benchmark_phase1.py",
     "benchmark_phase1/summary.json", "rows", phase1_section),
    ("Where the grasp leaves the objects (simulator ground truth)",
     "python scripts/grasp_displacement.py --primitives P1/primitives.json "
     "--json output/grasp_displacement.json", "grasp_displacement.json", "summary",
     displacement_section),
    ("The main command", "scripts/main.sh", "", None, None),
    ("Exploration throughput (batch mode)",
     "python scripts/benchmark_exploration.py --runs 3 --json output/benchmark_exploration.json",
     "benchmark_exploration.json", None, exploration_section),
]

NOTES = """## How to read the figures

- **Table I** groups every segment of the swing-hand executions by (hand, initial touch, final
  touch, reflex, direction); the labels (grasp, carry, hit, ...) are attached for the report
  only. The grasp/hit split is a race between the fingers' closing (omega 0.8 rad/s) and the
  object leaving the palm, so grasps end slow and hits fast.
- **Table II** lists, per effect channel, the k X-means chose at each attempt of Algorithm 2 (k_max
  drops by one while a cluster fails the one-vs-rest check at 0.75) and whether the channel's
  clusters were accepted. **Table III** holds the kept combinations of the accepted channels,
  named from their prototypes (the members' mean effect); "instances in kept categories" is the
  share of trials whose effect falls in one of them, the rest sit in combinations discarded as
  unpredictable.
- **Balanced accuracy** is the mean per-category recall of the RBF SVM (f0, alpha) -> category on
  a held-out test set that draws the same number of instances from every category (bounded by
  the smallest one, so a small category makes a small, noisy test set); chance is 1 / the
  number of categories. "Perfect object information" replaces the range-image features by the
  object's type and dimensions.
- A **live check** places a new object, asks `/predict_effect`, executes the grasp and
  categorises what happened (`~/categorize_effect`); it cannot match when the outcome falls in a
  discarded combination.
- The batch mode runs the node graph's cores in-process, through the same trial procedure.
  f_after is the frame `observe_hold` after the grasp ended, the hand still closed at the
  object (`observe_after: hold`, the paper's protocol): a pushed ball is seen where it rolled
  by then, not where it stops. With `observe_after: settled` f_after waits for the scene to
  stop changing instead (batch: the simulator's rest test, `observe_until: rest`; graph:
  camera frames), and a large ball is seen to roll off the table.
""".splitlines()


def _pct(v) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{100 * v:.0f} %"


def _q(q) -> str:
    return "-" if not q else f"{q[0]:.2f}-{q[1]:.2f}"


def _f(v, fmt) -> str:
    return "-" if v is None else f"{v:{fmt}}"


def _minutes(n, per_min) -> str:
    return "-" if not per_min else f"{n / per_min:.1f} min"


def write_results(out: Path, main_runs: list[Path], inputs: Path = OUTPUT) -> str:
    me = provenance()
    parts = ["# Results beside the paper's", "",
             f"Written by `python -m affordance_ros.tools.results_doc` (commit {me['commit']}, "
             f"{me['measured']}) from the outputs of the commands each section names; do not "
             "edit by hand. The paper: " + PAPER["citation"].replace("\n", " ") + ".", ""]
    for title, cmd, path, needs, body in SECTIONS:
        if body is None:
            parts += main_section(main_runs)
            continue
        data = _load(inputs / path)
        head, ok = _begin(title, cmd, data, needs)
        parts += head + (body(data, cmd) if ok else [])
    parts += NOTES
    text = "\n".join(parts)
    out.write_text(text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "results.md"))
    ap.add_argument("--inputs", default=str(OUTPUT), help="folder of the benchmark outputs")
    ap.add_argument("--main", nargs="*", help="main-run folders (default: output/default)")
    args = ap.parse_args(argv)
    main_runs = [Path(m) for m in args.main] if args.main else [Path(args.inputs) / "default"]
    write_results(Path(args.out), main_runs, Path(args.inputs))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
