"""End to end: the main command's --quick preset (scripts/main.sh --quick), every node a real
process: primitives found, effect categories found, a predictor clearly above chance, a report
and a recording an independent reader (rosbags) can read."""

import json
import os
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim, pytest.mark.timeout(1500)]


def test_quick_pipeline_end_to_end(tmp_path):
    from rosbags.highlevel import AnyReader

    from affordance_ros.core.discovery import load_primitives
    from affordance_ros.core.effect_model import EffectModel

    out = tmp_path / "quick"
    env = dict(os.environ)
    proc = subprocess.run([sys.executable, "-m", "affordance_ros.tools.pipeline", "--quick",
                           "--output", str(out)], env=env, capture_output=True, text=True,
                          timeout=1400)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-6000:]

    # Phase I (20 executions in the quick preset): the grasp Phase II needs and the hit
    prims = load_primitives(out / "phase1" / "primitives.json")
    assert {"grasp", "hit"} <= {p.label for p in prims}, prims
    assert len(prims) >= 6

    # Phase II: effect categories and a predictor well above chance
    model = EffectModel.load(out / "phase2" / "model.npz")
    n = len(model.categories)
    assert n >= 2, model.labels
    acc = model.training["test_balanced_accuracy"]
    assert acc > 1.0 / n + 0.2, (acc, n)
    assert (out / "phase2" / "table3_categories.csv").exists()

    # live checks ran on new objects, and the report has every section's inputs
    checks = (out / "explorer" / "checks.jsonl").read_text().splitlines()[1:]
    assert len(checks) == 2 and all("predicted" in json.loads(c) for c in checks)
    report = (out / "report" / "report.md").read_text()
    assert "Table I" in report and "predict_effect" in report
    timings = json.loads((out / "timings.json").read_text())
    assert timings["total"] > 0

    # the session recording: readable by rosbags, with the pipeline's streams in it
    with AnyReader([out / "session"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        relations = [reader.deserialize(raw, con.msgtype) for con, _, raw in
                     reader.messages([c for c in reader.connections
                                      if c.topic == "/relation_instances"])]
    for topic in ("/tactile/signal", "/hand/state", "/behaviors/events",
                  "/behaviors/primitives", "/perception/objects", "/effect_categories"):
        assert counts.get(topic, 0) > 0, (topic, sorted(counts))
    assert len(relations) == 2  # the Phase II trials run through the graph
    assert all(len(r.effect) == 32 for r in relations)
