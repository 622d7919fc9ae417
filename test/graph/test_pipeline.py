"""End to end: the main command's smoke preset (`scripts/main.sh --preset smoke --seed 551`,
the session's shared run), every node a real process: primitives found, effect categories
found, a predictor clearly above chance, Phase II trials and live /predict_effect checks through
the graph consistent with the model, a report and a recording an independent reader (rosbags)
can read."""

import json
from dataclasses import asdict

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
    # the scene: every detected object predicted (the model's answer for its f0 and alpha),
    # grasped in turn, its effect categorised as the model does; the table in the summary
    from affordance_ros.tools.report import read_scene_records

    scene = read_scene_records(out / "explorer" / "scenes.jsonl")
    assert len(scene) == scene[0]["detected"] >= 1
    for r in scene:
        expected = model.predict(r["features_predicted"], [r["alpha"]])
        assert r["predicted"]["id"] == expected.category_id
        if r["grasped"]:
            assert r["observed"]["id"] == int(model.assign_effects(r["effect"])[0])
    assert (out / "explorer" / "scene_000.png").is_file()
    assert "Scene mode:" in smoke_pipeline.log and "categorised outcomes matched" in \
        smoke_pipeline.log
    report = (out / "report" / "report.md").read_text()
    assert "Table I" in report and "predict_effect" in report and "Scene mode" in report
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



def test_smoke_pipeline_console_shows_the_work(smoke_pipeline):
    """Every long stage's bar reached its count (the graph stages' from the records the
    explorer appended), learning showed its elapsed time, and the run ended with where to
    look."""
    import re

    from affordance_ros.tools.pipeline import PRESETS

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    log, p = smoke_pipeline.log, PRESETS["smoke"]
    n1 = sum(p["p1_graph"])
    for desc, n in (("Phase I graph executions", n1), ("Phase II batch trials", p["p2_batch"]),
                    ("Phase II graph trials", p["p2_graph"]), ("live checks", p["checks"])):
        assert re.search(rf"{desc}: 100%\|[^|]*\| {n}/{n} \[", log), (desc, log[-6000:])
    assert re.search(r"stopping nodes: 100%\|[^|]*\| (\d+)/\1 \[", log)
    assert re.search(r"Phase I graph executions: +\d+%\|[^|]*\| [1-9]\d*/", log)  # it moved
    assert "learning (~/train reports no progress): " in log
    html = smoke_pipeline.out / "report" / "report.html"
    tail = log[log.index("Where to look:"):]
    assert f"xdg-open {html}" in tail and str(smoke_pipeline.out / "session") in tail
    assert html.is_file()

def test_graph_trial_is_the_batch_trial(smoke_pipeline):
    """The explorer's Phase II trial through the graph and the same seeded trial in the batch
    cell (core.phase2.trial: one procedure, two cells) give the same relation instance, up to
    what differs between a real-time graph and the in-process cell (the camera's noise, a
    prepare move instead of a teleport, the reflex's DDS latency)."""
    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.core.phase2.dataset import read_relations
    from affordance_ros.core.phase2.exploration import (
        Phase2Config,
        phase2_trials,
        run_phase2_trial,
        select_primitive,
    )
    from affordance_ros.tools.cell_demo import config_file
    from affordance_ros.tools.phase2_batch import phase2_config_from_yaml
    from affordance_ros.tools.pipeline import PRESETS

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    out, preset = smoke_pipeline.out, PRESETS["smoke"]
    ds = read_relations(out / "explorer" / "relations.jsonl")
    k = int(np.flatnonzero(ds.trial >= preset["p2_batch"])[0])
    cfg, signature = phase2_config_from_yaml(config_file("explorer"))
    cfg = Phase2Config.from_dict({**asdict(cfg), "preset": preset["p2_preset"],
                                  "seed": smoke_pipeline.seed})
    trial = phase2_trials(cfg)[int(ds.trial[k])]
    grasp = select_primitive(load_primitives(out / "phase1" / "primitives.json"), signature)
    batch = run_phase2_trial(trial, grasp, cfg)
    assert ds.behavior[k] == batch["behavior"] and ds.seed[k] == batch["seed"]
    # no move home in either: the batch cell is discarded, the sim's ~/reset before the
    # next trial puts the arm at rest
    (graph_record,) = [r for r in map(json.loads, (out / "explorer" / "relations.jsonl")
                                      .read_text().splitlines()[1:])
                       if r["trial"] == ds.trial[k]]
    assert graph_record["home"] == "not run"
    assert ds.alpha[k][0] == pytest.approx(batch["alpha"][0])
    assert ds.shape[k] == batch["object"]["shape"]
    assert ds.dimensions[k] == pytest.approx(batch["object"]["dimensions"])
    f0_graph, f0_batch = ds.features_before[k], np.asarray(batch["features_before"])
    eff_graph, eff_batch = ds.effect[k], np.asarray(batch["effect"])
    assert f0_graph[1] == f0_batch[1] == 1.0  # seen before acting, in both
    np.testing.assert_allclose(f0_graph[2:5], f0_batch[2:5], atol=0.03)  # centre, in noise
    assert eff_graph[1] == eff_batch[1], (eff_graph[:5], eff_batch[:5])  # visibility change
    # touch change: felt in both or in neither. How many finger zones end on the object is
    # not reproducible between the two cells (a palm-only touch of 0.06 in one, palm and four
    # fingertips, 0.31, in the other: the fingers' miss of docs/design-notes.md "One
    # combination discarded a round"), whether the hand touched it is.
    assert (eff_graph[0] > 0.03) == (eff_batch[0] > 0.03), (eff_graph[0], eff_batch[0])
    if eff_graph[1] == 0:  # still seen: it moved alike
        np.testing.assert_allclose(eff_graph[2:5], eff_batch[2:5], atol=0.05)


def test_one_time_base_in_the_recording(smoke_pipeline):
    """Every stamped message of the main command's recording is in sim time, as its log time
    is: no node of the simulated graph stamps with the wall clock."""
    from rosbags.highlevel import AnyReader

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    wall_clock = 1.0e9  # [s] any wall-clock stamp of this century is beyond this
    stamped = {}
    with AnyReader([smoke_pipeline.out / "session"]) as reader:
        seen: dict[str, int] = {}
        for con, _, raw in reader.messages():
            n = seen[con.topic] = seen.get(con.topic, 0) + 1
            if n > 20 and n % 500:  # a sample of each 240 Hz stream, every rare message
                continue
            msg = reader.deserialize(raw, con.msgtype)
            header = getattr(msg, "header", None)
            if header is None:
                continue
            t = header.stamp.sec + header.stamp.nanosec * 1e-9
            lo, hi = stamped.get(con.topic, (t, t))
            stamped[con.topic] = (min(lo, t), max(hi, t))
    assert {"/relation_instances", "/effect_categories", "/tactile/signal",
            "/joint_states"} <= set(stamped), sorted(stamped)
    wall = {topic: span for topic, span in stamped.items() if span[1] > wall_clock}
    assert not wall, wall


def test_results_page_reads_the_main_run(smoke_pipeline, tmp_path):
    """docs/results.md's generator on the smoke run: its row holds the run's preset, the
    model's categories with their member counts and the live checks as the files have them;
    the sections without inputs name the command that measures them."""
    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.tools.results_doc import write_results

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    out = smoke_pipeline.out
    text = write_results(tmp_path / "results.md", [out], inputs=tmp_path / "no-benchmarks")
    row = next(line for line in text.splitlines() if "| smoke / " in line)
    run = json.loads((out / "run.json").read_text())
    assert row.startswith(f"| {run['provenance']['commit']} |")
    model = EffectModel.load(out / "phase2" / "model.npz")
    for c in model.categories:
        assert f"{c.label} {c.member_count}" in row
    checks = (out / "explorer" / "checks.jsonl").read_text().splitlines()[1:]
    matched = sum(json.loads(c)["match"] for c in checks)
    assert f"{matched} of {len(checks)};" in row
    assert "Not measured: run `python scripts/benchmark_phase2.py --seeds 0 1 2`." in text
