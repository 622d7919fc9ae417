"""All benchmarks in one command (`scripts/benchmark`): runs each benchmark script in its own
process with `--json`, prints its own output as it goes, and writes the medians to
<out>/benchmarks.json + benchmarks.md (the run report's benchmark section reads the JSON).

    flock /tmp/affordance_cpu.lock scripts/benchmark            # ~10-12 min on 2 cores
    flock /tmp/affordance_cpu.lock scripts/benchmark --quick    # ~4 min, fewer runs
    scripts/benchmark --dry-run                                 # list what would run
    scripts/benchmark --only perception tactile --out /tmp/b

Graph throughput (exploration through the node graph) is not measured here: it is read from
the `timings.json` the main pipeline writes (newest output/*/timings.json, or --timings).
Keys read: `phase1_graph_executions_per_min`, or `phase1_graph_executions` with the stage
`Phase I through the graph` [s]; `phase2_graph_trials_per_min`, or `phase2_graph_trials`
with a stage `Phase II through the graph` [s]. Absent -> "not measured".

benchmarks.json: {"generated", "quick", "machine": {...}, "wall_time_s",
"results": {key: {"label", "value" (median, None = not measured), "unit", "runs", "note",
"benchmark"}}, "benchmarks": {name: {"seconds", "returncode", "log"}}}.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from affordance_ros.tools.provenance import provenance

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = REPO / "scripts"
DEFAULT_OUT = REPO / "output" / "benchmarks"


def _med(v) -> float | None:
    v = [x for x in (v or []) if x is not None]
    return float(statistics.median(v)) if v else None


def result(label: str, value, unit: str, runs=None, note: str = "") -> dict:
    return {"label": label, "value": None if value is None else float(value), "unit": unit,
            "runs": [float(x) for x in runs] if runs else [], "note": note}


# ------------------------------------------------------------------- JSON -> report entries

def write_figures(path: str | None, figures) -> None:
    """What a benchmark script writes with --json `path` (nothing without): its figures, which
    this command reads back."""
    if path:
        if isinstance(figures, dict):
            figures = {**figures, "provenance": provenance()}
        Path(path).write_text(json.dumps(figures, indent=2))


def _perception(j: dict) -> dict:
    out = {}
    for n in (1, 5):
        s = j["scenes"].get(f"{n}_objects_pose")
        if s:
            out[f"perception_latency_{n}obj"] = result(
                f"perception latency, core, {n} object(s)", s["median_ms"], "ms",
                note=f"median over {s['frames']} frames; p99 {s['p99_ms']:.2f} ms, "
                     f"{s['found']} found")
    filt = j.get("self_filter") or {}
    if filt:
        worst = max(filt, key=lambda k: filt[k]["filter_ms"])
        f = filt[worst]
        out["perception_self_filter"] = result(
            "robot self-filter cost per frame (FK + mask), worst scene", f["filter_ms"], "ms",
            runs=f["filter_ms_runs"],
            note=f"{worst}: perception {f['without_ms']:.2f} ms without, {f['with_ms']:.2f} "
                 f"ms with the filter ({f['found_without']} -> {f['found_with']} objects)")
    return out


def _range_features(j: dict) -> dict:
    ok = [float(r) for r, v in j.items() if _med(v["answered"]) >= 0.99]
    per = ", ".join(f"{float(r):g}/s: {100 * _med(v['answered']):.0f}%" for r, v in j.items())
    return {"range_features_lossless_rate": result(
        "range_features node: highest input rate answered >= 99%", max(ok) if ok else None,
        "frames/s", note=f"median answered per rate: {per}")}


def _tactile(j: dict) -> dict:
    c = j["core_samples_per_s"]
    out = {"tactile_core": result("tactile throughput, TouchPerception core", c["median"],
                                  "samples/s", c["runs"])}
    n = j.get("node")
    if n:
        per = ", ".join(f"{float(r):g}/s: {100 * _med(v['answered']):.1f}%"
                        for r, v in n["per_rate"].items())
        out["tactile_node"] = result(
            "tactile throughput, tactile_preprocessor over DDS", n["best_signals_per_s"],
            "signals/s", n["best_signals_per_s_runs"],
            f"highest input rate answered >= 99.9%: {n['max_lossless_rate']}; answered: {per}")
    return out


def _predict(j: dict) -> dict:
    return {"predict_effect_dds": result(
        "predict_effect latency over DDS (/predict_effect)", j["predict_median_ms"], "ms",
        note=f"median of {j['calls']} calls; p99 {j['predict_p99_ms']:.2f} ms; bare SetBool "
             f"median {j['setbool_median_ms']:.3f} ms")}


def _sim(j: dict) -> dict:
    out = {"sim_rtf_inprocess": result(
        "simulator real-time factor, in-process (240 Hz, camera 2 Hz)", _med(j["rtf"]["2.0"]),
        "x", j["rtf"]["2.0"], f"camera 10 Hz: {_med(j['rtf']['10.0']):.1f}x"),
        "sim_steps": result("physics steps/s, hand pressing an object",
                            _med(j["step_rate_press"]), "steps/s", j["step_rate_press"],
                            f"arm idle: {_med(j['step_rate_idle']):.0f} steps/s; camera frame "
                            f"{_med(j['camera_frame_ms']):.1f} ms")}
    return out


def _sim_bridge(j: dict) -> dict:
    out = {}
    for key, v in j.items():
        label = ("sim_bridge real-time factor over DDS, all streams read" if key.startswith(
            "all") else "sim_bridge real-time factor over DDS, camera + /clock read")
        note = f"camera {key.rsplit('_', 1)[1]}"
        if v.get("received"):
            note += f"; joint/tactile received {100 * _med(v['received']):.0f}%"
        out[f"sim_bridge_rtf_{key}"] = result(label, _med(v["rtf"]), "x", v["rtf"], note)
    return out


def _workers(key: str) -> str:
    """benchmark_exploration's run keys: "1", "2" (local workers) or "ray_2"."""
    return f"Ray, {key[4:]} workers" if key.startswith("ray_") else f"{key} worker(s)"


def _exploration(j: dict) -> dict:
    out = {}
    for w, runs in j.get("phase1", {}).items():
        out[f"phase1_batch_{w}w"] = result(f"Phase I batch exploration, {_workers(w)}",
                                           _med(runs), "executions/min", runs)
    p2 = j.get("phase2", {})
    if "error" in p2 or not p2:
        out["phase2_batch"] = result("Phase II batch exploration", None, "trials/min",
                                     note=p2.get("error", "not run"))
    for w, runs in p2.items():
        if w != "error":
            out[f"phase2_batch_{w}w"] = result(f"Phase II batch exploration, {_workers(w)}",
                                               _med(runs), "trials/min", runs)
    floor = j.get("phase2_physics_floor")
    if floor:
        out["phase2_physics_floor"] = result(
            "Phase II physics floor, 1 worker (stepSimulation alone)",
            floor["floor_trials_per_min_1_worker"], "trials/min", None,
            f"{floor['steps_per_trial']:.0f} steps a trial, "
            f"{100 * floor['physics_share']:.0f}% of its wall time")
    return out


def _learning(j: dict) -> dict:
    acc = j.get("test_balanced_accuracy")
    return {
        "learning_time": result(
            f"learning stage (Algorithm 2 + predictor search), {j['instances']} instances",
            _med(j["learning_stage_s"]), "s", j["learning_stage_s"],
            f"{j['categories']} categories, balanced test accuracy {acc:.3f}"),
        "predict_effect_inprocess": result(
            "predict_effect latency in-process (EffectModel.predict)", j["predict_median_ms"],
            "ms", note=f"median of {j['predict_calls']} calls; p99 {j['predict_p99_ms']:.3f} ms"),
    }


def _recorder(j: dict) -> dict:
    runs = j["runs"]
    drops = sum(1 for r in runs if r["dropped"])
    return {"recorder_throughput": result(
        "session_recorder throughput (camera 30 Hz + 2 x 1 kHz)",
        _med([r["msgs_per_s"] for r in runs]), "msgs/s", [r["msgs_per_s"] for r in runs],
        f"{_med([r['mb_per_s'] for r in runs]):.2f} MB/s, recorder CPU "
        f"{100 * _med([r['cpu'] for r in runs]):.0f} % of a core, runs with drops "
        f"{drops}/{len(runs)}")}


@dataclass(frozen=True)
class Benchmark:
    name: str
    script: str
    what: str
    args: tuple[str, ...]
    quick_args: tuple[str, ...]
    summarize: Callable[[dict], dict]


BENCHMARKS = (
    Benchmark("perception", "benchmark_perception.py", "perception core latency per frame",
              ("--frames", "300"), ("--frames", "200", "--renders", "8", "--filter-runs", "1"),
              _perception),
    Benchmark("range_features", "benchmark_range_features.py",
              "range_features node: frames/s answered over DDS",
              ("--runs", "3", "--seconds", "3", "--rates", "30", "54", "100", "200"),
              ("--runs", "1", "--seconds", "2", "--rates", "30", "100"), _range_features),
    Benchmark("tactile", "benchmark_tactile.py",
              "tactile throughput: TouchPerception core and tactile_preprocessor over DDS",
              ("--runs", "5", "--node-runs", "3", "--seconds", "3"),
              ("--runs", "3", "--samples", "20000", "--node-runs", "1", "--seconds", "2",
               "--rates", "1000", "4000"), _tactile),
    Benchmark("predict_effect", "benchmark_predict_effect.py",
              "/predict_effect round trip over DDS vs bare SetBool",
              ("--calls", "1000"), ("--calls", "300"), _predict),
    Benchmark("sim", "benchmark_sim.py", "simulator in-process: steps/s, real-time factor",
              ("--runs", "5", "--seconds", "10"), ("--runs", "3", "--seconds", "5"), _sim),
    Benchmark("sim_bridge", "benchmark_sim_bridge.py",
              "sim_bridge over DDS: real-time factor",
              ("--runs", "3", "--seconds", "6", "--camera-rates", "2"),
              ("--runs", "1", "--seconds", "4", "--camera-rates", "2"), _sim_bridge),
    Benchmark("exploration", "benchmark_exploration.py",
              "Phase I executions/min and Phase II trials/min in batch mode, 1 and 2 workers "
              "and Ray on 2",
              ("--runs", "3", "--phase1-trials", "20", "--phase2-trials", "12"),
              ("--runs", "1", "--phase1-trials", "12", "--phase2-trials", "6"), _exploration),
    Benchmark("learning", "benchmark_learning.py",
              "learning stage time and in-process predict latency",
              ("--n", "2800", "--skip-grid", "--repeat", "3", "--calls", "1000"),
              ("--n", "1000", "--skip-grid", "--repeat", "2", "--calls", "300"), _learning),
    Benchmark("recorder", "benchmark_recorder.py", "session_recorder msgs/s, MB/s, drops",
              ("--runs", "3", "--duration", "8"), ("--runs", "1", "--duration", "4"),
              _recorder),
)
NAMES = tuple(b.name for b in BENCHMARKS)


def newest_timings(root: Path = REPO / "output") -> Path | None:
    found = sorted(root.glob("*/timings.json"), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def graph_throughput(path: Path | None) -> dict:
    """The graph-mode exploration rates from a pipeline's timings.json, or not measured."""
    t = {}
    if path is not None and path.is_file():
        try:
            t = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            t = {}
    src = f"from {path}" if t else "no pipeline timings.json (run scripts/main.sh)"
    out = {}
    for phase, unit, count_key, stage in (
            ("phase1", "executions/min", "phase1_graph_executions", "Phase I through the graph"),
            ("phase2", "trials/min", "phase2_graph_trials", "Phase II through the graph")):
        rate = t.get(f"{count_key}_per_min")
        if rate is None and t.get(count_key) and t.get(stage):
            rate = 60.0 * float(t[count_key]) / float(t[stage])
        label = f"{'Phase I' if phase == 'phase1' else 'Phase II'} exploration through the graph"
        out[f"{phase}_graph"] = result(label, rate, unit, [rate] if rate is not None else None,
                                       f"one pipeline run, {src}" if rate is not None else
                                       f"not measured: {src}" if not t else
                                       f"not measured: {path} has no {count_key}")
    return out


def _run_one(b: Benchmark, quick: bool, log_dir: Path, timeout: float) -> tuple[dict, dict]:
    args = list(b.quick_args if quick else b.args)
    with tempfile.TemporaryDirectory(prefix=f"bench-{b.name}-") as tmp:
        jpath = Path(tmp) / "out.json"
        cmd = [sys.executable, str(SCRIPTS / b.script), *args, "--json", str(jpath)]
        log = log_dir / f"{b.name}.log"
        print(f"\n=== {b.name}: {b.what}\n$ {' '.join(cmd[1:])}", flush=True)
        t0 = time.monotonic()
        with open(log, "w") as f:
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, cwd=REPO, start_new_session=True)
            # A hung benchmark (e.g. a DDS wait) is killed with its node processes.
            watchdog = threading.Timer(timeout, os.killpg, (proc.pid, signal.SIGKILL))
            watchdog.start()
            try:
                for line in proc.stdout:
                    sys.stdout.write("  " + line)
                    sys.stdout.flush()
                    f.write(line)
                rc = proc.wait()
            finally:
                watchdog.cancel()
        seconds = time.monotonic() - t0
        info = {"seconds": round(seconds, 1), "returncode": rc, "log": str(log),
                "command": " ".join(cmd[1:-2])}
        if rc != 0 or not jpath.is_file():
            print(f"=== {b.name}: FAILED (exit {rc}); log {log}", flush=True)
            return {}, {**info, "error": f"exit {rc}"}
        try:
            figures = b.summarize(json.loads(jpath.read_text()))
        except (KeyError, TypeError, ValueError) as exc:
            return {}, {**info, "error": f"unexpected JSON: {exc!r}"}
    for v in figures.values():
        v["benchmark"] = b.name
    print(f"=== {b.name}: {seconds:.0f} s", flush=True)
    return figures, info


def _fmt(v) -> str:
    if v is None:
        return "not measured"
    return f"{v:.3g}" if abs(v) < 10 else f"{v:.0f}"


def write_markdown(doc: dict, path: Path) -> None:
    m = doc["machine"]
    merged = f" (merged into the run of {doc['merged_from']})" if doc.get("merged_from") else ""
    lines = ["# Benchmarks", "",
             f"`scripts/benchmark{' --quick' if doc['quick'] else ''}` on {doc['generated']}: "
             f"{m['cpus']} CPUs, load average {m['loadavg']} at start, {m['python']}, "
             f"{m['platform']}; {doc['wall_time_s']:.0f} s in all"
             f"{merged}. Value = median over the runs listed.", "",
             "| figure | median | unit | runs | notes |", "|---|---|---|---|---|"]
    for r in doc["results"].values():
        runs = ", ".join(_fmt(x) for x in r.get("runs") or [])
        lines.append(f"| {r.get('label', '?')} | {_fmt(r.get('value'))} | {r.get('unit', '')} "
                     f"| {runs} | {r.get('note', '').replace('|', '/')} |")
    failed = {k: v for k, v in doc["benchmarks"].items() if "error" in v}
    if failed:
        lines += ["", "Failed: " + ", ".join(f"{k} ({v['error']}, log {v['log']})"
                                             for k, v in failed.items())]
    path.write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="scripts/benchmark", description="Run every benchmark script, print the figures "
        "and write benchmarks.json + benchmarks.md. Run it under "
        "`flock /tmp/affordance_cpu.lock` on a shared machine.")
    ap.add_argument("--quick", action="store_true", help="fewer runs and shorter runs (~4 min)")
    ap.add_argument("--only", nargs="+", choices=NAMES, metavar="NAME",
                    help=f"run only these ({', '.join(NAMES)})")
    ap.add_argument("--skip", nargs="+", choices=NAMES, metavar="NAME", default=[])
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default: %(default)s)")
    ap.add_argument("--timings", help="pipeline timings.json for the graph throughput "
                                      "(default: newest output/*/timings.json)")
    ap.add_argument("--timeout", type=float, default=600.0, help="[s] per benchmark")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other benchmarks' figures already in <out>/benchmarks.json")
    ap.add_argument("--retries", type=int, default=1, help="reruns of a failed benchmark")
    ap.add_argument("--dry-run", action="store_true", help="list the benchmarks and commands")
    args = ap.parse_args(argv)

    chosen = [b for b in BENCHMARKS if (not args.only or b.name in args.only)
              and b.name not in args.skip]
    if args.dry_run:
        for b in chosen:
            a = " ".join(b.quick_args if args.quick else b.args)
            print(f"{b.name:15s} {b.what}\n{'':15s} scripts/{b.script} {a}")
        print(f"{'graph':15s} exploration through the graph, read from the pipeline's "
              f"timings.json ({args.timings or newest_timings() or 'none yet'})")
        return 0

    out = Path(args.out)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    doc = {"generated": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                       "python": platform.python_version(), "node": platform.node(),
                       "loadavg": " ".join(f"{x:.2f}" for x in os.getloadavg())},
           "results": {}, "benchmarks": {}}
    prev = out / "benchmarks.json"
    if args.merge and prev.is_file():  # keep the figures of the benchmarks not rerun now
        old = json.loads(prev.read_text())
        rerun = {b.name for b in chosen} | {"pipeline"}
        doc["results"] = {k: v for k, v in old.get("results", {}).items()
                          if v.get("benchmark") not in rerun}
        doc["benchmarks"] = {k: v for k, v in old.get("benchmarks", {}).items()
                             if k not in rerun}
        doc["merged_from"] = old.get("generated")
    t0 = time.monotonic()
    for b in chosen:
        figures, info = _run_one(b, args.quick, out / "logs", args.timeout)
        for _ in range(args.retries if "error" in info else 0):
            # e.g. a node's shutdown race fails a run whose figures were fine: try again,
            # but keep the failure on record
            print(f"=== {b.name}: retrying once ({info['error']})", flush=True)
            failed = info
            figures, info = _run_one(b, args.quick, out / "logs", args.timeout)
            info["retried_after"] = failed["error"]
        doc["results"].update(figures)
        doc["benchmarks"][b.name] = info
    graph = graph_throughput(Path(args.timings) if args.timings else newest_timings())
    doc["results"].update({k: {**v, "benchmark": "pipeline"} for k, v in graph.items()})
    doc["wall_time_s"] = round(time.monotonic() - t0, 1)
    (out / "benchmarks.json").write_text(json.dumps(doc, indent=2))
    write_markdown(doc, out / "benchmarks.md")
    print("\n" + (out / "benchmarks.md").read_text())
    print(f"wrote {out / 'benchmarks.json'} and {out / 'benchmarks.md'}")
    return 1 if any("error" in v for v in doc["benchmarks"].values()) else 0


if __name__ == "__main__":
    sys.exit(main())
