"""Phase I through the real node graph (the session's smoke pipeline run: explorer +
sim_bridge + tactile_preprocessor + motion_controller + primitive_discovery processes) discovers
the same primitive signatures as the batch mode on the same trials, and the discovered grasp and
carry primitives execute through motion_controller."""

import json

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

SIM_TIME = {"use_sim_time": True}


def signatures(primitives):
    return {(p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction)
            for p in primitives}


def test_phase1_graph_matches_batch(smoke_pipeline, tmp_path):
    """Seed 551, 12 open + 3 clenched (the smoke preset): 6 slow open swings (V <= 0.14 m/s,
    reflex on) that grasp and carry, 5 fast ones (V >= 0.6) that hit, and two at V ~0.37 where
    grasp vs. hit is a race that one physics step of timing difference between the two modes
    can flip (scripts/measure_grasp_threshold.py measures the race). The graph finds grasp,
    carry and hit, and every swing outside the race makes the same first contact as in the
    batch."""
    from affordance_ros.core.phase1.discovery import discover_primitives, load_primitives
    from affordance_ros.core.phase1.exploration import (
        Phase1Config,
        load_phase1_dataset,
        run_phase1_batch,
    )
    from affordance_ros.tools.pipeline import PRESETS

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    out = smoke_pipeline.out
    open_trials, clenched_trials = PRESETS["smoke"]["p1_graph"]
    n_trials = open_trials + clenched_trials

    # --- batch mode on the same trials, moving to the start pose as the graph does
    cfg = Phase1Config(seed=smoke_pipeline.seed, open_trials=open_trials,
                       clenched_trials=clenched_trials, teleport_prepare=False)
    run_phase1_batch(cfg, tmp_path / "batch" / "executions.jsonl", workers=2)
    batch = discover_primitives(load_phase1_dataset(tmp_path / "batch" /
                                                    "executions.jsonl").executions())
    assert any(p.label == "grasp" for p in batch) and any(p.label == "hit" for p in batch)

    # --- the node graph: primitive_discovery stored every execution and wrote the primitives
    # it published (the recording holds what went out on /behaviors/primitives)
    explorer_log = (out / "logs" / "explorer-phase1" / "explorer.out").read_text()
    assert f"[Phase I {n_trials}/{n_trials}]" in explorer_log and "Phase I done" in \
        explorer_log, explorer_log[-3000:]
    graph = load_primitives(out / "phase1" / "primitives.json")
    stored = load_phase1_dataset(out / "phase1" / "executions.jsonl")
    assert len(stored.records) == n_trials
    assert signatures(published_primitives(out / "session")) == signatures(graph)
    assert (out / "phase1" / "table_i.md").read_text().count("| grasp |") == 1
    assert (out / "phase1" / "figure5_open.png").stat().st_size > 10_000
    trials = [json.loads(line) for line in
              (out / "explorer" / "phase1_trials.jsonl").read_text().splitlines()[1:]]
    assert len(trials) == n_trials and all(t["success"] for t in trials)

    # same trials, same primitives as the batch mode. The two modes' physics differ by DDS
    # timing (a reflex sample later, a trajectory start a step off; more so on a loaded
    # machine, where a starved controller's setpoint burst can also knock a held box out of
    # the hand during the carry), so which groups clear the noise filter (3 executions) is
    # load-dependent and not compared. What must agree is what each swing's first contact
    # did (grasped: touch ON, hit: ONF, or no contact), trial by trial, except the swings in
    # the grasp-vs-hit race band (V 0.25-0.5 m/s, scripts/measure_grasp_threshold.py), where
    # one physics step of timing decides it.
    assert {("open", "off", "on", True, "towards_object"),  # grasp
            ("open", "on", "on", True, "towards_self"),  # carry
            ("open", "off", "onf", True, "towards_object")} <= signatures(graph)  # hit
    batch_contacts = first_contacts(load_phase1_dataset(tmp_path / "batch" /
                                                        "executions.jsonl"))
    graph_contacts = first_contacts(stored)
    assert batch_contacts.keys() == graph_contacts.keys()
    outside_race = [k for k, (v, _) in batch_contacts.items() if not 0.25 <= v <= 0.5]
    assert len(outside_race) >= 10
    differing = {k: (batch_contacts[k], graph_contacts[k][1]) for k in outside_race
                 if batch_contacts[k][1] != graph_contacts[k][1]}
    assert not differing, f"execution: ((V, batch's first contact), graph's): {differing}"
    kinds = {c for _, c in batch_contacts.values()}
    assert {"ON", "ONF"} <= kinds, kinds  # the comparison sees grasps and hits


def first_contacts(dataset) -> dict:
    """execution id -> (V, the touch state of the execution's first contact: ON, ONF or
    none)."""
    from affordance_ros.core.perception.tactile import TouchState
    from affordance_ros.core.phase1.discovery import DiscoveryConfig, touch_states

    out = {}
    for r in dataset.records:
        series = r["series"]
        states = touch_states(np.asarray(series["binary"], bool), np.asarray(series["t"]),
                              DiscoveryConfig().onf_duration)
        touched = states[states != int(TouchState.OFF)]
        out[series["execution_id"]] = (
            float(series["parameters"]["V"]), TouchState(int(touched[0])).name if touched.size
            else "none")
    return out


def published_primitives(bag):
    """The last /behaviors/primitives message of a recording, read with rosbags."""
    from rosbags.highlevel import AnyReader

    from affordance_ros.nodes.conversions import primitive_from_msg

    with AnyReader([bag]) as reader:
        msgs = [reader.deserialize(raw, con.msgtype) for con, _, raw in
                reader.messages([c for c in reader.connections
                                 if c.topic == "/behaviors/primitives"])]
    assert msgs, "no /behaviors/primitives in the recording"
    return [primitive_from_msg(m) for m in msgs[-1].primitives]


def test_discovered_grasp_and_carry_primitives_execute(smoke_pipeline, swing_loop, launch,
                                                       probe, share_dir, tmp_path):
    from rclpy.action import ActionClient
    from std_srvs.srv import Trigger

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
    from affordance_ros.core.phase1.discovery import load_primitives

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    primitives_file = smoke_pipeline.out / "phase1" / "primitives.json"
    motion = swing_loop(real_time_factor=1.0)
    launch("primitive_discovery", params_files=[share_dir / "config/primitive_discovery.yaml"],
           parameters={**SIM_TIME, "output_dir": str(tmp_path / "phase1"),
                       "primitives_file": str(primitives_file)})
    graph = load_primitives(primitives_file)
    probe.wait_until(lambda: f"{len(graph)} primitives from /behaviors/primitives" in
                     motion.output(), 30.0, "motion_controller holding the primitives")

    # --- the discovered grasp primitive, executed by motion_controller, encloses the box;
    # the discovered carry primitive then lifts it out of the table's reach. In the graph the
    # slow grasp's physics depends on when the reflex's setpoints reach the hand: a setpoint
    # burst from a starved controller process can make the fingers knock the box (touch
    # ON -> OFF -> ON at the end of the grasp, or a box that slips out during the carry;
    # scripts/reflex_timing.py). So up to 3 attempts, each from a reset cell, must hold one
    # grasp-then-carry that lifts the box; a primitive that cannot grasp fails all three.
    (grasp,) = [p for p in graph if p.label == "grasp"]
    (carry,) = [p for p in graph if p.label == "carry"]
    reset = probe.node.create_client(Trigger, "/sim_bridge/reset")
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    truth = probe.node.create_client(GetObjectGroundTruth, "/sim_bridge/object_ground_truth")
    client = ActionClient(probe.node, ExecuteBehavior, "/motion_controller/execute_behavior")
    probe.wait_until(client.server_is_ready, 20.0, "execute_behavior server")

    def execute(name):
        future = client.send_goal_async(ExecuteBehavior.Goal(behavior=name, parameters=[0.0]))
        probe.wait_until(future.done, 20.0, "goal response")
        result = future.result().get_result_async()
        probe.wait_until(result.done, 60.0, f"{name} result")
        return result.result().result

    def grasp_then_carry() -> str:
        """'' when the grasp held the box and the carry lifted it, else what went wrong."""
        assert probe.call(reset, Trigger.Request(), timeout=20.0, attempts=3).success
        assert probe.call(spawn, SpawnObject.Request(
            shape="box", dimensions=[0.05, 0.05, 0.07], mass=0.2, clear_existing=True),
            timeout=20.0, attempts=3).success
        res = execute(grasp.name)
        assert res.success, res.summary
        if res.final_touch_state != 1:  # ON: holding it
            return res.summary
        (before,) = probe.call(truth, GetObjectGroundTruth.Request(), attempts=3).objects
        res = execute(carry.name)
        assert res.success, res.summary
        (after,) = probe.call(truth, GetObjectGroundTruth.Request(), attempts=3).objects
        lifted = after.pose.position.z - before.pose.position.z
        if res.final_touch_state != 1 or after.status != "in_hand" or lifted < 0.1:
            return f"{res.summary}; box {after.status}, lifted {lifted:.3f} m"
        return ""

    failures = []
    while len(failures) < 3 and (problem := grasp_then_carry()):
        failures.append(problem)
    print(f"grasp then carry: {len(failures)} failed attempt(s) before one held: {failures}")
    assert len(failures) < 3, failures
