"""The hardware swap: sim_bridge replaced by standin_driver, the rest of the Phase II graph
unchanged (tactile_preprocessor, range_features, motion_controller, primitive_discovery with
the smoke pipeline's primitives from a file, affordance_learner with its model, the explorer
in operator mode): perception, /predict_effect and a live check work, bad requests get
documented errors. Phase II trials and live checks in simulation are checked on the smoke
pipeline's own run (test_pipeline.py)."""

import json
import time

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]


def test_hardware_swap_standin_driver_operator_mode(smoke_pipeline, launch, probe, share_dir,
                                                     tmp_path, standin_cell):
    """sim_bridge replaced by standin_driver (no PyBullet, wall-clock time, no sim-only
    services): the explorer in operator mode, perception and /predict_effect work unchanged."""
    from std_srvs.srv import Trigger

    from affordance_interfaces.srv import CategorizeEffect, PredictEffect, SpawnObject
    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.core.phase2.exploration import select_primitive
    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.tools.phase2_batch import SIGNATURE

    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    out = smoke_pipeline.out
    grasp = select_primitive(load_primitives(out / "phase1" / "primitives.json"), SIGNATURE)
    model = EffectModel.load(out / "phase2" / "model.npz")
    config = share_dir / "config"
    standin_cell(out / "phase1" / "primitives.json", out / "phase2" / "model.npz")
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"run": "check", "operator_mode": True, "check.count": 1,
                                  "output_dir": str(tmp_path / "explorer")})
    place = probe.node.create_client(SpawnObject, "/standin_driver/place_object")
    placed = probe.node.create_client(Trigger, "/explorer/object_placed")
    predict = probe.node.create_client(PredictEffect, "/predict_effect")
    categorize = probe.node.create_client(CategorizeEffect,
                                          "/affordance_learner/categorize_effect")
    probe.wait_for_service(placed, timeout=30.0)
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
    assert 0 <= res.category_id < len(model.categories)
    assert res.category_label == model.categories[res.category_id].label
    assert sum(res.probabilities) == pytest.approx(1.0)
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
    assert check["home"].startswith("home")  # no cell reset: the arm goes out of the way
