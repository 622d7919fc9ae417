"""The run report, built from small real outputs: the session's Phase I batch (PyBullet), a
small Phase II learning run on the toy world, a rendered range-image figure."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def outputs(tmp_path_factory, phase1_batch_run):
    from affordance_ros.core.phase2.learning import (
        LearningConfig,
        learn_affordances,
        write_reports,
    )
    from affordance_ros.core.phase2.synthetic import generate_dataset
    from affordance_ros.core.report.scene_figure import demo_scene_figure

    root = tmp_path_factory.mktemp("run")
    p1 = phase1_batch_run
    p2 = root / "phase2"
    learned = learn_affordances(generate_dataset(500, seed=3), LearningConfig(
        n_train=300, n_test=90, n_opt=2, learning_curve=(60, 150, 300), n_jobs=1))
    write_reports(learned, p2)
    scene = root / "scene.png"
    perceived = demo_scene_figure(scene)
    return {"root": root, "phase1": p1, "phase2": p2, "scene": scene, "learned": learned,
            "perceived": perceived}


def _md_images(md: str) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)


def test_full_report(outputs, tmp_path):
    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.tools.benchmark import graph_throughput, result
    from affordance_ros.tools.report import write_report

    timings_file = tmp_path / "timings.json"
    timings_file.write_text(json.dumps({"Phase I through the graph": 120.0,
                                        "phase1_graph_executions": 30, "total": 300.0}))
    bench = {"generated": "now", "quick": True, "wall_time_s": 12.0,
             "machine": {"cpus": 2, "python": "3.11", "platform": "linux"},
             "results": {"tactile_core": result("tactile core", 60000.0, "samples/s",
                                                [59000.0, 60000.0, 61000.0]),
                         **graph_throughput(timings_file)}}
    checks = [{"object": "box 0.10x0.12x0.20 m", "predicted": "grasped", "outcome": "grasped",
               "match": True, "p(predicted)": 0.91},
              {"object": "sphere 0.30 m", "predicted": "pushed", "outcome": "disappeared",
               "match": False, "outcome categorised": True},
              {"object": "box 0.30x0.30x0.30 m", "predicted": "pushed",
               "outcome": "the effect falls in a combination discarded as unpredictable",
               "match": False, "outcome categorised": False}]
    from affordance_ros.core.phase2.dataset import RelationWriter
    from affordance_ros.core.phase2.synthetic import generate_dataset

    relations = tmp_path / "relations.jsonl"
    with RelationWriter(relations) as w:  # ground truth of 3 grasps: 1 box still, 2 moved
        for rec, shape, moved in zip(generate_dataset(3, seed=4).records(),
                                     ("box", "box", "sphere"), (0.01, 0.05, 0.30)):
            rec["object"]["shape"] = shape
            rec.update(object_displacement_grasp_end=[moved, 0.0, 0.0], tactile_contact=True,
                       status_grasp_end="on_table", closure_at_grasp_end=0.4)
            w.append(rec)
    rep = write_report(tmp_path / "report", phase1_dir=outputs["phase1"],
                       phase2_dir=outputs["phase2"], relations=relations,
                       scene_png=outputs["scene"],
                       config={"preset": "quick", "phase2": {"boxes": 10, "seed": 0}},
                       timings={"Phase I": 12.3, "phase1_graph_executions": 30,
                                "total": 40.0},
                       benchmarks=bench, predict_checks=checks,
                       scenes=scene_file(tmp_path))
    md, html = rep.markdown.read_text(), rep.html.read_text()
    assert rep.not_run == []
    assert "not run" not in md.lower()

    # every figure the Markdown shows exists; the HTML embeds the same ones
    images = _md_images(md)
    # Figure 5 x2, Figure 6, confusion matrix, range image, the scene's figure
    assert len(images) == 6
    for rel in images:
        assert (rep.out_dir / rel).is_file()
    assert html.count("<img src=\"data:image/png;base64,") == len(images)

    # headline figures come from the inputs
    primitives = load_primitives(outputs["phase1"] / "primitives.json")
    assert rep.headline["primitives"] == len(primitives)
    assert rep.headline["accuracy"] == pytest.approx(
        outputs["learned"].computed.test_balanced_accuracy, abs=5e-4)
    resplit_mean = np.mean([r["computed"] for r in outputs["learned"].resplits])
    assert rep.headline["accuracy_resplits"] == pytest.approx(resplit_mean, abs=5e-4)
    assert f"{resplit_mean:.3f} (" in md and ", 3 splits) / " in md
    assert rep.headline["categories"] == len(outputs["learned"].clustering.categories_)
    assert rep.headline["predict_checks"] == "1/3"
    assert "**1 of 3** predictions" in md
    assert "1 of the 3 outcomes fell in a combination" in md and "(1 of 2 categorised" in md
    grasp = [p for p in primitives if p.label == "grasp"]
    assert ("| grasp | open | off->on |" in md) and (
        ("found" if grasp else "**missing**") in md.split("| grasp | open | off->on |")[1]
        .split("\n")[0])

    # where the grasp left the objects, per shape and in total
    assert rep.headline["grasp_still_share"] == pytest.approx(1 / 3)
    assert "| box | 2 | 50 % | 3.0 | 100 % | 0.4 |" in md
    assert "| all | 3 | 33 % | 5.0 |" in md

    # the paper's values stand beside ours
    assert "0.22 m/s" in md and "2200 / 600" in md and "~5 %" in md
    for cat in ("disappeared", "grasped and disappeared", "grasped", "pushed"):
        assert f"| {cat} |" in md
    assert "| shape | none accepted |" in md

    # configuration flattened, counts kept apart from stage times, benchmarks incl. graph rate
    assert "| phase2.boxes | 10 |" in md
    assert "| Phase I | 12.3 |" in md and "| phase1_graph_executions | 30 |" in md
    assert "| tactile core | 60000 | samples/s |" in md
    assert "| Phase I exploration through the graph | 15 | executions/min |" in md
    assert "Phase II exploration through the graph | not measured" in md


def test_missing_inputs_say_not_run(tmp_path):
    from affordance_ros.tools.report import write_report

    rep = write_report(tmp_path / "r", phase1_dir=tmp_path / "nope", phase2_dir=tmp_path,
                       benchmarks=tmp_path / "absent.json")
    md = rep.markdown.read_text()
    assert rep.html.is_file() and rep.figures == [] and rep.headline == {}
    # in the report's order: results first, the run's set-up last
    assert rep.not_run == ["scene", "phase1", "phase2", "predict_checks", "scenes",
                           "benchmarks", "configuration", "timings"]
    assert md.count(": not run.") == 8
    assert "<img" not in rep.html.read_text()


def test_scene_figure_and_threshold(outputs):
    from affordance_ros.tools.report import grasp_threshold

    # the demo scene's four objects are all seen, each with its visible faces
    objs = outputs["perceived"].objects
    assert len(objs) == 4 and all(len(o.surfaces) >= 1 for o in objs)
    assert outputs["scene"].stat().st_size > 10_000

    thr = grasp_threshold(outputs["phase1"] / "executions.jsonl")
    assert thr is not None
    lo, hi = thr["bracket"]
    assert lo < thr["threshold"] < hi and 0 < thr["grasped"] < thr["trials"]
    assert 0.05 < thr["threshold"] < 0.45  # slow swings grasp, fast ones do not


def test_graph_run_counts_and_threshold_from_its_executions(outputs, tmp_path):
    """A graph run's records carry no simulator object status and its primitives' metadata no
    Phase I config: the counts come from executions.jsonl, "grasped" from the touch held ON."""
    from affordance_ros.tools.report import grasp_threshold, write_report

    src, p1 = outputs["phase1"], tmp_path / "phase1"
    p1.mkdir()
    lines = (src / "executions.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines[1:]]
    for r in records:
        r["outcome"].pop("object_status", None)
    (p1 / "executions.jsonl").write_text("\n".join([lines[0], *map(json.dumps, records)]) + "\n")
    prims = json.loads((src / "primitives.json").read_text())
    prims["metadata"].pop("phase1", None)
    (p1 / "primitives.json").write_text(json.dumps(prims))
    for name in ("table_i.csv", "figure5_open.png", "figure5_clenched.png"):
        (p1 / name).write_bytes((src / name).read_bytes())

    by_status = grasp_threshold(src / "executions.jsonl")
    by_touch = grasp_threshold(p1 / "executions.jsonl")
    assert by_touch is not None and 0.05 < by_touch["threshold"] < 0.45
    assert by_touch["trials"] == by_status["trials"]
    assert abs(by_touch["grasped"] - by_status["grasped"]) <= 0.1 * by_status["trials"]
    md = write_report(tmp_path / "r", phase1_dir=p1).markdown.read_text()
    n_open = sum(r["hand_state"] == "open" for r in records)
    assert f"({n_open} open, {len(records) - n_open} clenched, seed " in md
    assert "here **" in md.split("Grasp/hit speed threshold")[1].split("\n")[0]

    # primitive_discovery writes the default Phase I settings into a graph run's header: the
    # seed is the run's (its config), not the header's 0
    header = json.loads(lines[0])
    header["source"], header["config"]["seed"] = "graph", 0
    (p1 / "executions.jsonl").write_text(
        "\n".join([json.dumps(header), *map(json.dumps, records)]) + "\n")
    md = write_report(tmp_path / "g", phase1_dir=p1, config={"seed": 551}).markdown.read_text()
    assert f"({n_open} open, {len(records) - n_open} clenched, seed 551)" in md
    md = write_report(tmp_path / "u", phase1_dir=p1).markdown.read_text()  # seed unknown
    assert f"({n_open} open, {len(records) - n_open} clenched)" in md and "seed ?" not in md


def test_cli(outputs, tmp_path):
    from affordance_ros.tools.report import main

    timings = tmp_path / "t.json"
    timings.write_text(json.dumps({"Phase I": 3.0}))
    out = tmp_path / "cli"
    assert main(["--phase1", str(outputs["phase1"]), "--phase2", str(outputs["phase2"]),
                 "--out", str(out), "--timings", str(timings), "--no-embed"]) == 0
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for rel in _md_images(md):
        assert (out / rel).is_file()
        assert f'src="{rel}"' in html  # --no-embed: relative references
    assert "Range-image figure: not run." in md
    assert "| Phase I | 3.0 |" in md
    assert Path(out / "figures" / "phase2_confusion_matrix.png").is_file()


def test_paper_category_matching_ignores_numbering_and_moved():
    from affordance_ros.tools.report import matches_paper_category

    assert matches_paper_category("grasped and moved", "grasped")
    assert matches_paper_category("grasped and moved (3)", "grasped")
    assert matches_paper_category("pushed (2)", "pushed")
    assert matches_paper_category("grasped and disappeared", "grasped and disappeared")
    assert not matches_paper_category("grasped and disappeared", "grasped")
    assert not matches_paper_category("disappeared", "grasped and disappeared")
    assert not matches_paper_category("pushed", "grasped")
    assert not matches_paper_category(None, "pushed")


def scene_file(folder: Path) -> Path:
    """A scenes.jsonl as the explorer writes it (core.phase2.scene records) with its figure:
    three objects, grasped in the order 1, 0, 2; the first a match, the second a mismatch,
    the third's outcome uncategorised; and a first, interrupted, record of the scene's first
    object that the later one replaces."""
    from affordance_ros.core.phase2.scene import SCENES_FORMAT, scene_record
    from affordance_ros.core.phase2.trial import SeenObject
    from affordance_ros.core.recording.jsonl import JsonlWriter
    from affordance_ros.core.report.scene_figure import draw_scene_predictions

    def rec(k, order, pred, obs, label_obs):
        r = scene_record(0, k, 3, order, SeenObject(np.array([0.5 + 0.05 * k, 0.1, 0.8]),
                                                     np.zeros(31)), 0.1,
                         {"id": 7 + k, "shape": "box", "dimensions": [0.1, 0.12, 0.09],
                          "position": [0.5, 0.1, 0.8]}, (40.0 + 30 * k, 70.0),
                         {"id": pred, "label": ["grasped", "pushed"][pred],
                          "probabilities": [0.8, 0.2]})
        r.update(grasped=True, observed={"id": obs, "label": label_obs, "message": ""},
                 match=obs >= 0 and obs == pred, figure="scene_000.png")
        return r

    records = [rec(1, 0, 0, 0, "grasped"), rec(0, 1, 1, 0, "grasped"), rec(2, 2, 1, -1, "")]
    path = folder / "scenes.jsonl"
    with JsonlWriter(path, {"format": SCENES_FORMAT, "version": 1}) as w:
        w.append({**records[0], "match": False})  # an interrupted first run of the scene
        for r in records:
            w.append(r)
    draw_scene_predictions(np.full((144, 176), 1.2, np.float32), records,
                           folder / "scene_000.png")
    return path


def test_scene_mode_section(tmp_path):
    """The scene section from a scenes.jsonl as the explorer writes it: the predicted vs
    observed table in grasp order, the match fraction over categorised outcomes (headline),
    the scene's figure; a scene run again after an interruption counts once."""
    from affordance_ros.tools.report import read_scene_records, write_report

    path = scene_file(tmp_path)
    assert [r["object"] for r in read_scene_records(path)] == [1, 0, 2]
    rep = write_report(tmp_path / "report", scenes=path)
    md = rep.markdown.read_text()
    assert rep.headline["scene_matches"] == "1/2 (50 %)"
    assert "3 object(s) detected in 1 scene(s), 3 grasped" in md
    assert "**1 of 2** categorised outcomes matched" in md
    assert "1 outcome(s) fell in a combination" in md and "Predicted: pushed 2, grasped 1." in md
    table = [line for line in md.splitlines() if line.startswith("| 0 |")]
    assert table == [
        "| 0 | 1 | 1 | box 0.10x0.12x0.09 m | (0.55, 0.10) | +0.10 | grasped (0.80) | grasped "
        "| yes |",
        "| 0 | 0 | 2 | box 0.10x0.12x0.09 m | (0.50, 0.10) | +0.10 | pushed (0.80) | grasped "
        "| **NO** |",
        "| 0 | 2 | 3 | box 0.10x0.12x0.09 m | (0.60, 0.10) | +0.10 | pushed (0.80) | "
        "uncategorised |  |"]
    assert (tmp_path / "report" / "figures" / "scene_mode_scene_000.png").is_file()
    assert "scenes" not in rep.not_run
    # numbered in order, each number once (4 only comes with a Phase II run)
    assert re.findall(r"^## (\d)\.", md, re.MULTILINE) == list("1235678")
