"""Learning offline from a recording (tools.learn_from_bag, core.offline) against the live graph:
a recorded short Phase I run gives the live primitives and executions again, and recorded
/relation_instances give the relation dataset back exactly and a learned model."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.graph

SIM_TIME = {"use_sim_time": True}
# Seed 7, 8 open + 3 clenched: slow and fast swings, reflex disabled in some; the batch mode
# finds 8 primitives on these trials (grasp, carry and hit among them).
PHASE1 = {"seed": 7, "open_trials": 8, "clenched_trials": 3}
# what primitive_discovery listens to, and what it published (the live result)
PHASE1_TOPICS = ["/tactile/signal", "/hand/state", "/behaviors/events", "/behaviors/primitives"]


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
def test_offline_phase1_from_a_recording_gives_the_live_primitives(launch, probe, share_dir,
                                                                   tmp_path, capsys):
    from affordance_interfaces.msg import BehaviorPrimitiveArray
    from affordance_ros.core.discovery import load_primitives
    from affordance_ros.core.phase1 import load_phase1_dataset
    from affordance_ros.nodes.common import latched_qos
    from affordance_ros.nodes.conversions import primitive_from_msg

    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 1.0, "camera_rate": 0.0, "status_period": 0.0})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"],
           parameters=SIM_TIME)
    launch("motion_controller", params_files=[config / "motion_controller.yaml"],
           parameters=SIM_TIME)
    discovery = launch("primitive_discovery",
                       params_files=[config / "primitive_discovery.yaml"],
                       parameters={**SIM_TIME, "output_dir": str(tmp_path / "live")})
    published = probe.collect(BehaviorPrimitiveArray, "/behaviors/primitives", latched_qos())
    probe.wait_matched(published, timeout=20.0)
    rec = recorder(launch, tmp_path, "phase1", PHASE1_TOPICS)
    wait_recording(probe, rec, PHASE1_TOPICS)
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"output_dir": str(tmp_path / "explorer"),
                                  **{f"phase1.{k}": v for k, v in PHASE1.items()}})
    explorer.wait(timeout=400.0)
    assert "Phase I done" in explorer.output(), explorer.output()[-3000:]
    probe.wait_until(lambda: len(published) >= 1, 20.0, "/behaviors/primitives")
    probe.spin_for(1.0)  # the recorder gets the primitives too
    rec.stop()  # SIGINT: the bag is finished cleanly
    assert (tmp_path / "phase1" / "metadata.yaml").exists(), rec.output()[-2000:]

    live = [primitive_from_msg(m) for m in published[-1].primitives]
    live_ds = load_phase1_dataset(tmp_path / "live" / "executions.jsonl")
    n = PHASE1["open_trials"] + PHASE1["clenched_trials"]
    assert len(live_ds.records) == n, discovery.output()[-3000:]
    assert len(live) >= 4

    # --- offline, from the bag only
    out = tmp_path / "offline"
    assert learn_from_bag(tmp_path / "phase1", "--output", out, "--phase1",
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
        (tmp_path / "live" / "table_i.md").read_text().count("| grasp |")
    assert (out / "phase1" / "figure5_open.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())["phase1"]
    assert summary["executions"] == n and not summary["dropped"]
    assert summary["live_comparison"]["max_quartile_difference"] <= 1e-9

    # a second run refuses to append to the first one's dataset
    assert learn_from_bag(tmp_path / "phase1", "--output", out, "--phase1") == 1
    assert "exists" in capsys.readouterr().out


def test_offline_phase2_from_recorded_relation_instances(launch, probe, tmp_path, capsys):
    from affordance_interfaces.msg import RelationInstance
    from affordance_ros.core.recording import open_bag
    from affordance_ros.core.relation_dataset import read_relations
    from affordance_ros.core.synthetic_relations import generate_dataset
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
