"""Phase II and /predict_effect through the real node graph: sim_bridge, tactile_preprocessor,
range_features, motion_controller, primitive_discovery (discovered primitives from a file),
affordance_learner (a model learnt from batch Phase II trials) and the explorer, which runs
Phase II trials and live checks: perceive a new object, /predict_effect, execute the grasp,
categorise what happened."""

import json
import time

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

SIM_TIME = {"use_sim_time": True}


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """Phase I batch (seed 7, 10 + 3 trials) -> primitives; Phase II batch (90 trials, a third
    spheres so that some effects are predictable at this size) ->
    a model. In-process, the same cores as the graph."""
    from affordance_ros.core.affordance_learning import LearningConfig, learn_affordances
    from affordance_ros.core.discovery import discover_primitives, save_primitives
    from affordance_ros.core.phase1 import Phase1Config, load_phase1_dataset, run_phase1_batch
    from affordance_ros.core.phase2 import Phase2Config, run_phase2_batch, select_primitive
    from affordance_ros.core.relation_dataset import read_relations

    out = tmp_path_factory.mktemp("learned")
    run_phase1_batch(Phase1Config(seed=7, open_trials=10, clenched_trials=3),
                     out / "executions.jsonl", workers=2)
    prims = discover_primitives(load_phase1_dataset(out / "executions.jsonl").executions())
    save_primitives(prims, out / "primitives.json")
    grasp = select_primitive(prims, "open off->on reflex towards_object")
    cfg = Phase2Config(seed=3, boxes=45, cylinders=15, spheres=30)  # spheres: roll away
    res = run_phase2_batch(cfg, grasp, out / "relations.jsonl", workers=2)
    assert res.executed + res.planning_failures == 90
    result = learn_affordances(read_relations(out / "relations.jsonl"),
                               LearningConfig(n_train=60, n_test=20, n_opt=2,
                                              learning_curve=(), perfect_baseline=False,
                                              n_jobs=2, min_category_size=5,
                                              balance="class_weight",
                                              # 90 trials, not 2800: a lower bar keeps a
                                              # few categories for the graph checks
                                              accuracy_threshold=0.6))
    result.model.save(out / "model.npz")
    return out, grasp, result


def test_phase2_trials_and_live_predict_checks_over_the_graph(learned, launch, probe,
                                                               share_dir, tmp_path):
    from affordance_interfaces.msg import RelationInstance
    from affordance_interfaces.srv import CategorizeEffect, PredictEffect, SpawnObject
    from affordance_ros.core.effect_model import EffectModel
    from affordance_ros.core.relation_dataset import read_relations
    from affordance_ros.nodes.common import stream_qos

    out, grasp, result = learned
    model = EffectModel.load(out / "model.npz")
    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 1.0, "camera_rate": 5.0, "status_period": 0.0})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"],
           parameters=SIM_TIME)
    launch("range_features", params_files=[config / "range_features.yaml"],
           parameters=SIM_TIME)
    motion = launch("motion_controller", params_files=[config / "motion_controller.yaml"],
                    parameters=SIM_TIME)
    launch("primitive_discovery", params_files=[config / "primitive_discovery.yaml"],
           parameters={**SIM_TIME, "output_dir": str(tmp_path / "phase1"),
                       "primitives_file": str(out / "primitives.json")})
    launch("affordance_learner", params_files=[config / "affordance_learner.yaml"],
           parameters={"model_path": str(out / "model.npz")})
    relations = probe.collect(RelationInstance, "/relation_instances", stream_qos(100))
    predict = probe.node.create_client(PredictEffect, "/predict_effect")
    categorize = probe.node.create_client(CategorizeEffect,
                                          "/affordance_learner/categorize_effect")
    probe.wait_for_service(predict, timeout=30.0)

    # --- documented errors, the node keeps serving
    bad = probe.call(predict, PredictEffect.Request(behavior="juggle", parameters=[0.0]),
                     attempts=3)
    assert not bad.success and "unknown behaviour 'juggle'" in bad.message
    bad = probe.call(predict, PredictEffect.Request(behavior=grasp.name, parameters=[0.0],
                                                    features=[0.0] * 5), attempts=3)
    assert not bad.success and "features have 5 entries" in bad.message
    bad = probe.call(categorize, CategorizeEffect.Request(effect=[0.0] * 3), attempts=3)
    assert not bad.success and "effect has 3 entries" in bad.message

    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"run": "phase2,check", "trial_limit": 2,
                                  "train_after_phase2": False, "check.count": 2,
                                  "output_dir": str(tmp_path / "explorer"),
                                  "phase2.seed": 5})
    probe.wait_matched(relations, timeout=30.0)
    explorer.wait(timeout=240.0)
    log = explorer.output()
    assert "[Phase II 2/2]" in log and "predict_effect checks:" in log, log[-3000:]
    # the grasp's reach ends on touch ON in the node as in the batch (core.motion.execution)
    assert "ends the movement; holding" in motion.output(), motion.output()[-3000:]

    # Phase II relation instances: in the dataset and on the wire, consistent
    ds = read_relations(tmp_path / "explorer" / "relations.jsonl")
    assert len(ds) == 2 and set(ds.behavior) == {grasp.name}
    probe.wait_until(lambda: len(relations) >= 2, 10.0, "/relation_instances")
    np.testing.assert_allclose([list(m.effect) for m in relations[:2]], ds.effect)
    assert all(ds.features_before[:, 1] == 1.0)  # the placed object was seen before acting

    # live checks: the explorer's predicted category is the model's for that f0 and alpha,
    # and the observed category is the model's category of the effect the grasp produced
    checks = [json.loads(line) for line in
              (tmp_path / "explorer" / "checks.jsonl").read_text().splitlines()[1:]]
    assert len(checks) == 2
    for c in checks:
        expected = model.predict(c["features_before"], [c["alpha"]])
        assert c["predicted"]["id"] == expected.category_id
        assert c["observed"]["id"] == int(model.assign_effects(c["effect"])[0])
        assert c["match"] == (c["predicted"]["id"] == c["observed"]["id"])

    # /predict_effect on the object in view (empty features = /perception/objects)
    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    assert probe.call(spawn, SpawnObject.Request(shape="box", dimensions=[0.09, 0.09, 0.12],
                                                 clear_existing=True), timeout=20.0).success
    probe.spin_for(1.5)  # a few camera frames of the new scene
    res = probe.call(predict, PredictEffect.Request(behavior=grasp.name, parameters=[0.0]),
                     attempts=3)
    assert res.success, res.message
    assert 0 <= res.category_id < len(model.categories)
    assert res.category_label == model.categories[res.category_id].label
    assert sum(res.probabilities) == pytest.approx(1.0)


def test_hardware_swap_standin_driver_operator_mode(learned, launch, probe, share_dir,
                                                     tmp_path):
    """sim_bridge replaced by standin_driver (no PyBullet, wall-clock time, no sim-only
    services): the explorer in operator mode, perception and /predict_effect work unchanged."""
    from std_srvs.srv import Trigger

    from affordance_interfaces.srv import PredictEffect, SpawnObject

    out, grasp, _ = learned
    config = share_dir / "config"
    launch("standin_driver", params_files=[config / "standin_driver.yaml"],
           parameters={"camera_rate": 5.0})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"])
    launch("range_features", params_files=[config / "range_features.yaml"])
    launch("motion_controller", params_files=[config / "motion_controller.yaml"])
    launch("primitive_discovery", params_files=[config / "primitive_discovery.yaml"],
           parameters={"output_dir": str(tmp_path / "phase1"),
                       "primitives_file": str(out / "primitives.json")})
    launch("affordance_learner", params_files=[config / "affordance_learner.yaml"],
           parameters={"model_path": str(out / "model.npz")})
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"run": "check", "operator_mode": True, "check.count": 1,
                                  "output_dir": str(tmp_path / "explorer")})
    place = probe.node.create_client(SpawnObject, "/standin_driver/place_object")
    placed = probe.node.create_client(Trigger, "/explorer/object_placed")
    predict = probe.node.create_client(PredictEffect, "/predict_effect")
    probe.wait_for_service(placed, timeout=30.0)
    probe.spin_for(1.0)
    # no sim-only service has a server (the explorer's clients for them stay unanswered)
    for name in ("reset", "spawn_object", "object_ground_truth"):
        client = probe.node.create_client(Trigger if name == "reset" else SpawnObject,
                                          f"/sim_bridge/{name}")
        assert not client.service_is_ready(), name

    # the operator puts a box at the spot and says so
    assert probe.call(place, SpawnObject.Request(shape="box", dimensions=[0.1, 0.1, 0.15]),
                      timeout=20.0).success
    # perceived features of the stand-in's camera (5 Hz; the first frames can take a while
    # on a loaded machine: ask again until one has reached the learner, bounded)
    deadline = time.monotonic() + 30.0
    while True:
        probe.spin_for(1.0)
        res = probe.call(predict, PredictEffect.Request(behavior=grasp.name, parameters=[0.0]),
                         attempts=3)
        if res.success or "no /perception/objects" not in res.message \
                or time.monotonic() > deadline:
            break
    assert res.success, res.message
    probe.wait_until(lambda: "operator: place the object" in explorer.output(), 30.0,
                     "the explorer asking the operator")
    assert probe.call(placed, Trigger.Request(), timeout=10.0).success
    explorer.wait(timeout=120.0)
    log = explorer.output()
    assert "operator: place the object" in log and "[check 1/1]" in log, log[-3000:]
    (check,) = [json.loads(line) for line in
                (tmp_path / "explorer" / "checks.jsonl").read_text().splitlines()[1:]]
    assert check["features_before"][1] == 1.0  # the box was seen
    assert check["predicted"]["label"] and "done" in check["grasp"]
