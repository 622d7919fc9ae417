"""End to end: the main command's smoke preset (`scripts/main.sh --preset smoke --seed 551`,
the session's shared run), every node a real process: primitives found, effect categories
found, a predictor clearly above chance, Phase II trials and live /predict_effect checks through
the graph consistent with the model, a report and a recording an independent reader (rosbags)
can read."""

import json

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]


def test_smoke_pipeline_end_to_end(smoke_pipeline):
    from rosbags.highlevel import AnyReader

    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.core.phase2.dataset import read_relations
    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.tools.pipeline import PRESETS

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    out, preset = smoke_pipeline.out, PRESETS["smoke"]
    run = json.loads((out / "run.json").read_text())
    assert run["preset"] == "smoke" and run["seed"] == smoke_pipeline.seed

    # Phase I through the graph: the grasp Phase II needs and the hit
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

    # Phase II trials through the graph, after the batch ones in the same dataset: the grasp
    # primitive on an object that was seen before acting
    ds = read_relations(out / "explorer" / "relations.jsonl")
    graph = ds.trial >= preset["p2_batch"]
    assert graph.sum() == preset["p2_graph"], ds.trial[-5:]
    assert len(set(ds.behavior)) == 1
    assert np.all(ds.features_before[graph, 1] == 1.0)
    # the grasp's reach ends on touch ON in the node as in the batch (core.motion.execution)
    motion_log = (out / "logs" / "motion_controller" / "motion_controller.out").read_text()
    assert "ends the movement; holding" in motion_log, motion_log[-3000:]

    # live checks: the explorer's predicted category is the model's for that f0 and alpha,
    # and the observed category is the model's category of the effect the grasp produced
    checks = [json.loads(c) for c in
              (out / "explorer" / "checks.jsonl").read_text().splitlines()[1:]]
    assert len(checks) == preset["checks"]
    for c in checks:
        expected = model.predict(c["features_before"], [c["alpha"]])
        assert c["predicted"]["id"] == expected.category_id
        assert c["observed"]["id"] == int(model.assign_effects(c["effect"])[0])
        assert c["match"] == (c["predicted"]["id"] == c["observed"]["id"])
    report = (out / "report" / "report.md").read_text()
    assert "Table I" in report and "predict_effect" in report
    timings = json.loads((out / "timings.json").read_text())
    assert timings["total"] > 0

    # the session recording: readable by rosbags, with the pipeline's streams in it, and the
    # graph trials' relation instances on the wire as in the dataset
    with AnyReader([out / "session"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        relations = [reader.deserialize(raw, con.msgtype) for con, _, raw in
                     reader.messages([c for c in reader.connections
                                      if c.topic == "/relation_instances"])]
    for topic in ("/tactile/signal", "/hand/state", "/behaviors/events",
                  "/behaviors/primitives", "/perception/objects", "/effect_categories"):
        assert counts.get(topic, 0) > 0, (topic, sorted(counts))
    assert len(relations) == preset["p2_graph"]
    assert all(len(r.effect) == 32 for r in relations)
    np.testing.assert_allclose([list(r.effect) for r in relations], ds.effect[graph])
