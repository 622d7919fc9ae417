"""Learning offline from a recording (tools.learn_from_bag, core.offline.sessions) against the
live graph: the smoke pipeline's session recording gives its live Phase I primitives and
executions again, and recorded /relation_instances give the relation dataset back exactly and a
learned model."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.graph



def key(p):
    return (p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction)


def recorder(launch, out_dir, name, topics):
    return launch("session_recorder", parameters={"output_dir": str(out_dir), "bag_name": name,
                                                  "status_period": 0.0, "topics": topics})


def wait_recording(probe, node, topics, timeout=30.0):
    probe.wait_until(lambda: all(f"recording {t} (" in node.output() for t in topics), timeout,
                     f"session_recorder subscribed to {', '.join(topics)}")


def learn_from_bag(*args) -> int:
    from affordance_ros.tools.learn_from_bag import main

    return main([str(a) for a in args])


@pytest.mark.sim
def test_offline_phase1_from_a_recording_gives_the_live_primitives(smoke_pipeline, share_dir,
                                                                   tmp_path, capsys):
    """The smoke pipeline's session recording (Phase I and Phase II through the graph, every
    stream but the images) against what its live primitive_discovery stored and published."""
    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.core.phase1.exploration import load_phase1_dataset
    from affordance_ros.tools.pipeline import PRESETS

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    run = smoke_pipeline.out
    config = share_dir / "config"
    live = load_primitives(run / "phase1" / "primitives.json")
    live_ds = load_phase1_dataset(run / "phase1" / "executions.jsonl")
    n = sum(PRESETS["smoke"]["p1_graph"])
    assert len(live_ds.records) == n
    assert len(live) >= 4

    # --- offline, from the bag only
    out = tmp_path / "offline"
    assert learn_from_bag(run / "session", "--output", out, "--phase1",
                          "--discovery-config", config / "primitive_discovery.yaml") == 0
    log = capsys.readouterr().out
    assert "discovered" in log and "offline signatures equal" in log, log[-3000:]
    offline = load_primitives(out / "phase1" / "primitives.json")
    offline_ds = load_phase1_dataset(out / "phase1" / "executions.jsonl")

    # same executions, sample for sample: the same messages went through the same assembler
    assert len(offline_ds.records) == len(live_ds.records) == n
    by_id = {r["index"]: r for r in live_ds.records}
    for r in offline_ds.records:
        mine, theirs = r["series"], by_id[r["index"]]["series"]
        assert len(mine["t"]) == len(theirs["t"]), r["index"]
        assert mine == theirs, r["index"]
        assert r["raw"] == by_id[r["index"]]["raw"] and r["outcome"] == \
            by_id[r["index"]]["outcome"]

    # same primitives: signatures, counts and quartile ranges
    assert {key(p) for p in offline} == {key(p) for p in live}
    lp = {key(p): p for p in live}
    for p in offline:
        q = lp[key(p)]
        assert (p.name, p.label, p.segment_count, p.execution_count) == \
            (q.name, q.label, q.segment_count, q.execution_count)
        for field in ("initial_velocity", "final_velocity", "parent_speed"):
            np.testing.assert_allclose(getattr(p, field), getattr(q, field), rtol=0, atol=1e-9)
    assert (out / "phase1" / "table_i.md").read_text().count("| grasp |") == \
        (run / "phase1" / "table_i.md").read_text().count("| grasp |")
    assert (out / "phase1" / "figure5_open.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())["phase1"]
    assert summary["executions"] == n and not summary["dropped"]
    assert summary["live_comparison"]["max_quartile_difference"] <= 1e-9

    # a second run refuses to append to the first one's dataset
    assert learn_from_bag(run / "session", "--output", out, "--phase1") == 1
    assert "exists" in capsys.readouterr().out


def test_offline_phase2_from_recorded_relation_instances(launch, probe, tmp_path, capsys):
    from affordance_interfaces.msg import RelationInstance
    from affordance_ros.core.phase2.dataset import read_relations
    from affordance_ros.core.phase2.synthetic import generate_dataset
    from affordance_ros.core.recording import open_bag
    from affordance_ros.nodes.common import stream_qos

    n = 300
    source = generate_dataset(n, seed=11).records()
    pub = probe.node.create_publisher(RelationInstance, "/relation_instances", stream_qos(1000))
    rec = recorder(launch, tmp_path, "phase2", ["/relation_instances"])
    wait_recording(probe, rec, ["/relation_instances"])
    probe.wait_for_subscribers(pub, timeout=20.0)
    for r in source:
        msg = RelationInstance(trial_id=r["trial"], behavior=r["behavior"],
                               parameters=r["alpha"], features_before=r["features_before"],
                               features_after=r["features_after"], effect=r["effect"],
                               object_shape=r["object"]["shape"],
                               object_dimensions=r["object"]["dimensions"])
        msg.header.stamp = probe.node.get_clock().now().to_msg()
        pub.publish(msg)
        probe.spin_for(0.002)
    probe.spin_for(2.0)
    rec.stop()
    bag = open_bag(tmp_path / "phase2")
    assert sum(1 for _ in bag.messages(["/relation_instances"])) == n

    out = tmp_path / "offline"
    assert learn_from_bag(tmp_path / "phase2", "--output", out) == 0  # phase found by topic
    log = capsys.readouterr().out
    assert f"{n} relation instances" in log and "categories" in log, log[-3000:]

    # the dataset round-trips exactly (the message carries no pose or seed)
    data = read_relations(out / "phase2" / "relations.jsonl")
    assert len(data) == n and not data.problems
    for mine, theirs in zip(data.records(), source):
        for k in ("trial", "behavior", "alpha", "features_before", "features_after", "effect"):
            assert mine[k] == theirs[k], (theirs["trial"], k)
        assert mine["object"]["shape"] == theirs["object"]["shape"]
        assert mine["object"]["dimensions"] == theirs["object"]["dimensions"]

    summary = json.loads((out / "summary.json").read_text())["phase2"]
    assert summary["instances"] == n and not summary["rejected"]
    assert len(summary["categories"]) >= 2 and summary["test_balanced_accuracy"] > 0.5
    assert (out / "phase2" / "model.npz").stat().st_size > 0
    assert any((out / "phase2" / "reports").iterdir())
