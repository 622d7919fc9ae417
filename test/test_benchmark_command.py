"""scripts/benchmark: the command line, the listing, every script's --json flag, and one real
(fast) benchmark end to end into benchmarks.json / benchmarks.md."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from affordance_ros.tools.benchmark import BENCHMARKS, NAMES, graph_throughput

REPO = Path(__file__).resolve().parents[1]


def _run(*args, timeout=60):
    return subprocess.run([str(REPO / "scripts" / "benchmark"), *args], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO)


def test_help_and_dry_run():
    r = _run("--help")
    assert r.returncode == 0 and "--quick" in r.stdout and "--dry-run" in r.stdout
    r = _run("--dry-run")
    assert r.returncode == 0
    for b in BENCHMARKS:
        assert f"scripts/{b.script} {' '.join(b.args)}" in r.stdout
    assert "graph" in r.stdout
    r = _run("--dry-run", "--quick", "--only", "tactile", "learning")
    listed = [ln.split()[0] for ln in r.stdout.splitlines() if ln and not ln[0].isspace()]
    assert listed == ["tactile", "learning", "graph"]
    assert "--repeat 2" in r.stdout  # the quick arguments
    assert _run("--only", "nonsense").returncode == 2


@pytest.mark.parametrize("name", NAMES)
def test_every_script_takes_json(name):
    b = next(b for b in BENCHMARKS if b.name == name)
    r = subprocess.run([sys.executable, str(REPO / "scripts" / b.script), "--help"],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert "--json" in r.stdout
    for flag in [a for a in b.args + b.quick_args if a.startswith("--")]:
        assert flag in r.stdout, f"{b.script} has no {flag}"


def test_graph_throughput_from_pipeline_timings(tmp_path):
    assert graph_throughput(None)["phase1_graph"]["value"] is None
    t = tmp_path / "timings.json"
    t.write_text(json.dumps({"Phase I through the graph": 90.0, "phase1_graph_executions": 45,
                             "phase2_graph_trials_per_min": 7.5}))
    g = graph_throughput(t)
    assert g["phase1_graph"]["value"] == pytest.approx(30.0)
    assert g["phase2_graph"]["value"] == pytest.approx(7.5)


@pytest.mark.sim
def test_one_benchmark_end_to_end(tmp_path):
    from affordance_ros.tools.benchmark import main

    out = tmp_path / "bench"
    out.mkdir()
    old = {"generated": "earlier", "results": {
        "recorder_throughput": {"label": "rec", "value": 1.0, "benchmark": "recorder"},
        "perception_latency_1obj": {"label": "stale", "value": -1.0, "benchmark": "perception"}},
        "benchmarks": {"recorder": {"seconds": 1.0}}}
    (out / "benchmarks.json").write_text(json.dumps(old))
    assert main(["--quick", "--only", "perception", "--out", str(out), "--merge",
                 "--timings", str(tmp_path / "none.json")]) == 0
    doc = json.loads((out / "benchmarks.json").read_text())
    # --merge keeps the benchmarks not rerun and replaces the rerun one's figures
    assert doc["results"]["recorder_throughput"]["value"] == 1.0
    assert "recorder" in doc["benchmarks"] and doc["merged_from"] == "earlier"
    assert doc["quick"] is True and doc["benchmarks"]["perception"]["returncode"] == 0
    r1 = doc["results"]["perception_latency_1obj"]
    r5 = doc["results"]["perception_latency_5obj"]
    assert r1["unit"] == "ms" and 0 < r1["value"] < 1000 and "1 found" in r1["note"]
    assert "5 found" in r5["note"]
    assert doc["results"]["phase1_graph"]["value"] is None
    md = (out / "benchmarks.md").read_text()
    assert "perception latency, core, 1 object(s)" in md and "not measured" in md
    assert (out / "logs" / "perception.log").read_text().strip()
