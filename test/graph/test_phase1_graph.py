"""Phase I through the real node graph: explorer + sim_bridge + tactile_preprocessor +
motion_controller + primitive_discovery processes discover the same primitive signatures as
the batch mode on the same trials, and the discovered grasp and carry primitives execute."""

import json

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

SIM_TIME = {"use_sim_time": True}
# Seed 551, 12 open + 3 clenched: 6 slow open swings (V <= 0.14 m/s, reflex on) that grasp
# and carry, 5 fast ones (V >= 0.6) that hit, and two at V ~0.37 where grasp vs. hit is a race
# that one physics step of timing difference between the two modes can flip. So grasp (7 in
# the batch), carry (6) and hit (5) all clear the noise filter (min_group_count 3) with a margin
# of 2 or more executions in either mode: with 3-execution groups, one raced trial lost the
# graph its carry (scripts/measure_grasp_threshold.py measures the race).
PHASE1 = {"seed": 551, "open_trials": 12, "clenched_trials": 3}
N_TRIALS = PHASE1["open_trials"] + PHASE1["clenched_trials"]


def signatures(primitives):
    return {(p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction)
            for p in primitives}


def test_phase1_graph_matches_batch_and_grasp_primitive_grasps(launch, probe, share_dir,
                                                                tmp_path):
    from rclpy.action import ActionClient
    from std_srvs.srv import Trigger

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.msg import BehaviorPrimitiveArray
    from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
    from affordance_ros.core.discovery import discover_primitives, load_primitives
    from affordance_ros.core.phase1 import Phase1Config, load_phase1_dataset, run_phase1_batch
    from affordance_ros.nodes.common import latched_qos
    from affordance_ros.nodes.conversions import primitive_from_msg

    # --- batch mode on the same trials
    cfg = Phase1Config(**PHASE1)
    run_phase1_batch(cfg, tmp_path / "batch" / "executions.jsonl", workers=1)
    batch = discover_primitives(load_phase1_dataset(tmp_path / "batch" /
                                                    "executions.jsonl").executions())
    assert any(p.label == "grasp" for p in batch) and any(p.label == "hit" for p in batch)

    # --- the node graph
    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 1.0, "camera_rate": 0.0, "status_period": 0.0})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"],
           parameters=SIM_TIME)
    launch("motion_controller", params_files=[config / "motion_controller.yaml"],
           parameters=SIM_TIME)
    discovery = launch("primitive_discovery",
                       params_files=[config / "primitive_discovery.yaml"],
                       parameters={**SIM_TIME, "output_dir": str(tmp_path / "graph")})
    published = probe.collect(BehaviorPrimitiveArray, "/behaviors/primitives", latched_qos())
    probe.wait_matched(published, timeout=20.0)
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"output_dir": str(tmp_path / "explorer"),
                                  **{f"phase1.{k}": v for k, v in PHASE1.items()}})
    explorer.wait(timeout=400.0)
    out = explorer.output()
    assert f"[Phase I {N_TRIALS}/{N_TRIALS}]" in out and "Phase I done" in out, out[-3000:]

    # primitive_discovery stored every execution, published and wrote the primitives
    probe.wait_until(lambda: len(published) >= 1, 20.0, "/behaviors/primitives")
    graph = [primitive_from_msg(m) for m in published[-1].primitives]
    stored = load_phase1_dataset(tmp_path / "graph" / "executions.jsonl")
    assert len(stored.records) == N_TRIALS, discovery.output()[-3000:]
    assert signatures(load_primitives(tmp_path / "graph" / "primitives.json")) == \
        signatures(graph)
    assert (tmp_path / "graph" / "table_i.md").read_text().count("| grasp |") == 1
    assert (tmp_path / "graph" / "figure5_open.png").stat().st_size > 10_000
    trials = [json.loads(line) for line in
              (tmp_path / "explorer" / "phase1_trials.jsonl").read_text().splitlines()[1:]]
    assert len(trials) == N_TRIALS and all(t["success"] for t in trials)

    # same trials, same primitive signatures as the batch mode. The two modes' physics differ
    # by DDS timing (a reflex sample later, a trajectory start a step off), so a group right
    # at the noise filter (min_group_count = 3 executions) may pass in one mode only: such
    # borderline groups are tolerated, nothing with a margin is.
    assert {("open", "off", "on", True, "towards_object"),  # grasp
            ("open", "on", "on", True, "towards_self"),  # carry
            ("open", "off", "onf", True, "towards_object")} <= signatures(graph)  # hit
    by_sig = {**{s: p for p in batch for s in [signatures([p]).pop()]},
              **{s: p for p in graph for s in [signatures([p]).pop()]}}
    differing = signatures(graph) ^ signatures(batch)
    assert all(by_sig[s].execution_count <= 4 for s in differing), (
        f"graph only: {signatures(graph) - signatures(batch)}, "
        f"batch only: {signatures(batch) - signatures(graph)}; "
        f"executions: {[(s, by_sig[s].execution_count) for s in differing]}")
    assert len(differing) <= 1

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
