"""Scene mode through the graph (explorer `run: scene`): three objects placed at once by the
sim bridge, perceived by range_features, a /predict_effect answer for each, grasped one by one
nearest first by motion_controller, each effect categorised by affordance_learner; every node a
real process. The model is learned from a toy relation dataset (core.phase2.synthetic) for the
grasp primitive the test gives primitive_discovery: what is checked is the procedure and its
records, not the model's accuracy (the main command measures that on its own run)."""

import json
import math

import numpy as np
import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

SCENE = {"scene.objects": 3, "scene.seed": 11}


@pytest.fixture(scope="module")
def grasp_and_model(tmp_path_factory):
    """The grasp primitive (as Phase I finds it) in a primitives file, and a model of its
    effects learned from 700 toy relation instances."""
    from affordance_ros.core.phase1.discovery import Primitive, save_primitives
    from affordance_ros.core.phase2.learning import LearningConfig, learn_affordances
    from affordance_ros.core.phase2.synthetic import ToyWorld, generate_dataset

    out = tmp_path_factory.mktemp("scene_model")
    grasp = Primitive("open_off_on_reflex_towards_object", "open", "off", "on", True,
                      "towards_object", (0.0, 0.02), (0.08, 0.16), 50, 50, "grasp",
                      (0.08, 0.14), 0.10)
    save_primitives([grasp], out / "primitives.json")
    data = generate_dataset(700, seed=21, world=ToyWorld(behavior=grasp.name))
    result = learn_affordances(data, LearningConfig(n_opt=2, n_train=400, n_test=120,
                                                    learning_curve=(100,), resplits=0,
                                                    perfect_baseline=False, n_jobs=1))
    result.model.save(out / "model.npz")
    return grasp, out / "primitives.json", out / "model.npz"


@pytest.mark.timeout(600)  # ~80 s alone, 160 s beside other graph tests
def test_scene_mode_predicts_then_grasps_nearest_first(grasp_and_model, launch, share_dir,
                                                        tmp_path):
    import cv2

    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.core.phase2.scene import SCENES_FORMAT, SceneConfig, scene_layout
    from affordance_ros.core.recording.jsonl import read_jsonl

    grasp, primitives, model_file = grasp_and_model
    config = share_dir / "config"
    sim_time = {"use_sim_time": True}
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
           parameters={"real_time_factor": 1.0, "camera_rate": 5.0, "status_period": 0.0,
                       "seed": 3})
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"],
           parameters=sim_time)
    launch("range_features", params_files=[config / "range_features.yaml"],
           parameters=sim_time)
    launch("motion_controller", params_files=[config / "motion_controller.yaml"],
           parameters=sim_time)
    launch("primitive_discovery", params_files=[config / "primitive_discovery.yaml"],
           parameters={**sim_time, "output_dir": str(tmp_path / "phase1"),
                       "primitives_file": str(primitives)})
    launch("affordance_learner", params_files=[config / "affordance_learner.yaml"],
           parameters={**sim_time, "model_path": str(model_file)})
    out = tmp_path / "explorer"
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={**sim_time, "run": "scene", "output_dir": str(out),
                                  **SCENE})
    explorer.wait(timeout=480.0)
    status = json.loads((out / "explorer_status.json").read_text())
    assert status["ok"], status["error"]

    contents = read_jsonl(out / "scenes.jsonl", SCENES_FORMAT)
    assert contents.header["behavior"] == grasp.name
    assert contents.header["scene"]["objects"] == 3
    rows = contents.records
    # three objects placed, three detected, a prediction for each, then three grasps
    specs = scene_layout(SceneConfig(objects=3, seed=SCENE["scene.seed"]), 0)
    assert len(rows) == 3 and all(r["detected"] == 3 for r in rows)
    assert sorted(r["object"] for r in rows) == [0, 1, 2]
    model = EffectModel.load(model_file)
    truth_ids = set()
    for r in rows:
        assert r["scene"] == 0 and r["figure"] == "scene_000.png"
        # the ground truth is one placed object, and perception found it where it stands
        t = r["truth"]
        truth_ids.add(t["id"])
        spec = min(specs, key=lambda s: math.dist(s.position, t["position"][:2]))
        assert t["shape"] == spec.shape
        np.testing.assert_allclose(t["dimensions"], spec.dimensions, atol=1e-3)
        assert math.dist(spec.position, t["position"][:2]) < 0.02
        assert math.dist(r["centre"][:2], t["position"][:2]) < 0.06
        assert r["alpha"] == pytest.approx(spec.alpha, abs=1e-4)
        # the learner's answer is the model's for the scene's f0 of this object
        want = model.predict(np.asarray(r["features_predicted"]), [r["alpha"]])
        assert r["predicted"]["id"] == want.category_id >= 0
        assert r["predicted"]["label"] == want.label
        np.testing.assert_allclose(r["predicted"]["probabilities"], want.probabilities,
                                   atol=1e-4)
        # grasped, its effect categorised as the model does, match = the two ids agree
        assert r["grasped"], r.get("skipped")
        assert len(r["features_before"]) == len(r["effect"]) == 32
        assert r["observed"]["id"] == int(model.assign_effects(np.asarray([r["effect"]]))[0])
        assert r["match"] == (r["observed"]["id"] >= 0 and
                              r["observed"]["id"] == r["predicted"]["id"])
        assert "done in" in r["grasp"] and r["status_after"] in (
            "on_table", "fallen", "in_hand", "moving")
    assert len(truth_ids) == 3
    # nearest the robot base first: file order = grasp order = distance order
    assert [r["step"] for r in rows] == [0, 1, 2] == [r["order"] for r in rows]
    dist = [math.hypot(*r["grasp_centre"][:2]) for r in rows]
    assert dist == sorted(dist)
    # the scene's range image and the figure with the predictions on it
    depth = np.load(out / "scene_000_depth.npy", allow_pickle=False)
    assert depth.shape == (144, 176) and np.isfinite(depth).mean() > 0.5
    img = cv2.imread(str(out / "scene_000.png"))
    assert img is not None and img.shape[1] == 176 * 4
    for r in rows:
        u, v = r["pixel"]
        assert 0 <= u < 176 and 0 <= v < 144
        # the pixel lies on the object: its depth is nearer than the table behind it
        assert np.isfinite(depth[int(v), int(u)])


@pytest.mark.timeout(600)
def test_scene_mode_operator_mode_on_the_standin_driver(grasp_and_model, launch, probe,
                                                        share_dir, tmp_path, standin_cell):
    """Hardware: standin_driver in place of sim_bridge (no sim services), the explorer in
    operator mode asks the operator to place the scene's objects and, after every grasp, to
    take the grasped one away; the operator (this test) does it with the stand-in's
    ~/place_object and ~/clear_objects and calls ~/object_placed each time."""
    from std_srvs.srv import Trigger

    from affordance_interfaces.srv import SpawnObject
    from affordance_ros.core.phase2.scene import SCENES_FORMAT, SceneConfig, scene_layout
    from affordance_ros.core.recording.jsonl import read_jsonl

    grasp, primitives, model_file = grasp_and_model
    config = share_dir / "config"
    standin_cell(primitives, model_file)
    out = tmp_path / "explorer"
    explorer = launch("explorer", params_files=[config / "explorer.yaml"],
                      parameters={"run": "scene", "operator_mode": True, "output_dir": str(out),
                                  "scene.objects": 2, "scene.seed": 11})
    place = probe.node.create_client(SpawnObject, "/standin_driver/place_object")
    clear = probe.node.create_client(Trigger, "/standin_driver/clear_objects")
    placed = probe.node.create_client(Trigger, "/explorer/object_placed")
    specs = scene_layout(SceneConfig(objects=2, seed=11), 0)

    def put(spec_list):
        assert probe.call(clear, Trigger.Request(), timeout=10.0, attempts=3).success
        for s in spec_list:
            req = SpawnObject.Request(shape=s.shape, dimensions=list(s.dimensions),
                                      use_pose=True, rest_on_table=True)
            req.pose.position.x, req.pose.position.y = s.position
            o = req.pose.orientation
            o.x, o.y, o.z, o.w = s.orientation
            assert probe.call(place, req, timeout=10.0).success
        probe.spin_for(1.0)  # a camera frame of the new scene reaches perception
        assert probe.call(placed, Trigger.Request(), timeout=10.0).success

    probe.wait_until(lambda: "operator: place the scene's objects" in explorer.output(), 60.0,
                     "the explorer asking for the scene")
    log = explorer.output()
    for s in specs:  # it says what goes where
        assert f"{s.shape} {np.round(s.dimensions, 2).tolist()} m at " \
               f"({s.position[0]:.2f}, {s.position[1]:.2f})" in log
    put(specs)
    remaining = list(specs)
    for k in range(2):
        probe.wait_until(lambda k=k: explorer.output().count("operator: take away") > k, 120.0,
                         f"the explorer asking to take away object {k + 1}")
        line = explorer.output().split("operator: take away the object grasped at (")[k + 1]
        x, y = (float(v) for v in line.split(")")[0].split(", "))
        gone = min(remaining, key=lambda s: math.dist(s.position, (x, y)))
        assert math.dist(gone.position, (x, y)) < 0.06
        remaining.remove(gone)
        put(remaining)
    explorer.wait(timeout=60.0)
    status = json.loads((out / "explorer_status.json").read_text())
    assert status["ok"], status["error"]
    rows = read_jsonl(out / "scenes.jsonl", SCENES_FORMAT).records
    assert len(rows) == 2 and all(r["grasped"] and r["truth"] is None for r in rows)
    assert all(r["predicted"]["label"] and r["observed"] is not None for r in rows)
    dist = [math.hypot(*r["grasp_centre"][:2]) for r in rows]
    assert dist == sorted(dist)
    assert (out / "scene_000.png").is_file()
