"""affordance_learner over DDS: train from a synthetic relation dataset, latched categories,
/predict_effect from given and from perceived features, and the documented errors."""

import numpy as np
import pytest

pytestmark = pytest.mark.graph

LEARNING = {"learning.n_opt": 2, "learning.n_train": 400, "learning.n_test": 120,
            "learning.learning_curve": [100], "learning.perfect_baseline": False,
            "learning.n_jobs": 1}


@pytest.fixture
def dataset(tmp_path):
    from affordance_ros.core.phase2.dataset import RelationWriter
    from affordance_ros.core.phase2.synthetic import generate_dataset

    ds = generate_dataset(700, seed=21)
    path = tmp_path / "relations.jsonl"
    with RelationWriter(path, source="toy world") as w:
        for rec in ds.records():
            w.append(rec)
    return ds, path


def request(behavior="grasp", parameters=(0.2,), features=(), index=0):
    from affordance_interfaces.srv import PredictEffect

    return PredictEffect.Request(behavior=behavior, parameters=list(parameters),
                                 features=[float(v) for v in features], object_index=index)


def test_train_predict_and_bad_requests(launch, probe, share_dir, dataset, tmp_path):
    from std_srvs.srv import Trigger

    from affordance_interfaces.msg import (
        EffectCategoryArray,
        ObjectArray,
        ObjectFeatures,
        RelationInstance,
        TouchSignal,
    )
    from affordance_interfaces.srv import PredictEffect
    from affordance_ros.core.phase2.dataset import read_relations
    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.nodes.common import latched_qos, stream_qos

    ds, path = dataset
    model_file = tmp_path / "model.npz"
    node = launch("affordance_learner", params_files=[share_dir / "config/affordance_learner.yaml"],
                  parameters={"dataset_path": str(path), "model_output_path": str(model_file),
                              "report_dir": str(tmp_path / "reports"),
                              "relation_log_path": str(tmp_path / "received.jsonl"),
                              "perception_timeout": 0.0, **LEARNING})
    predict = probe.node.create_client(PredictEffect, "/predict_effect")
    train = probe.node.create_client(Trigger, "/affordance_learner/train")
    categories = probe.collect(EffectCategoryArray, "/effect_categories", latched_qos())

    res = probe.call(predict, request(features=ds.features_before[0]), timeout=15.0, attempts=3)
    assert not res.success and res.category_id == -1
    assert res.message.startswith("no model loaded")

    # training runs beside the executor: /predict_effect still answers meanwhile
    assert train.wait_for_service(timeout_sec=15.0)
    training = train.call_async(Trigger.Request())
    res = probe.call(predict, request(features=ds.features_before[0]), timeout=15.0)
    assert not training.done() and res.message.startswith("no model loaded")
    probe.wait_until(training.done, 120.0, "the ~/train response")
    res = training.result()
    assert res.success, res.message
    assert "categories" in res.message and model_file.exists()
    assert (tmp_path / "reports" / "table3_categories.md").exists()
    probe.wait_until(lambda: len(categories) >= 1, 10.0, "/effect_categories")
    model = EffectModel.load(model_file)
    assert [c.label for c in categories[-1].categories] == model.labels
    assert len(model.labels) >= 3 and categories[-1].categories[0].channel_clusters

    # explicit features: the service answers what the saved model says
    for i in range(5):
        res = probe.call(predict, request(features=ds.features_before[i],
                                          parameters=ds.alpha[i]), attempts=3)
        want = model.predict(ds.features_before[i], ds.alpha[i])
        assert res.success, res.message
        assert res.category_id == want.category_id and res.category_label == want.label
        np.testing.assert_allclose(res.probabilities, want.probabilities, atol=1e-12)
        np.testing.assert_allclose(res.prototype_effect, want.prototype)
        assert list(res.category_labels) == model.labels

    bad = [
        (request(features=ds.features_before[0][:31]), "features have 31 entries, expected 32"),
        (request(behavior="push", features=ds.features_before[0]),
         "unknown behaviour 'push': the model predicts the effects of 'grasp'"),
        (request(parameters=(0.1, 0.2), features=ds.features_before[0]),
         "parameters have 2 entries"),
        (request(features=[np.nan] * 32), "NaN"),
        (request(), "no object in view: no /perception/objects message received"),
    ]
    for req, text in bad:
        res = probe.call(predict, req, attempts=3)
        assert not res.success and text in res.message, res.message
        assert res.category_id == -1

    # perceived features: f0 = (latest convolved touch, object features)
    objects_pub = probe.node.create_publisher(ObjectArray, "/perception/objects", stream_qos(10))
    touch_pub = probe.node.create_publisher(TouchSignal, "/tactile/signal_throttle",
                                            stream_qos(100))
    probe.wait_for_subscribers(objects_pub)
    probe.wait_for_subscribers(touch_pub)
    objects_pub.publish(ObjectArray())
    probe.wait_until(lambda: "holds no object" in probe.call(predict, request(),
                                                             attempts=3).message, 10.0,
                     "the empty ObjectArray to arrive")
    f0 = ds.features_before[3].copy()
    f0[0] = 0.0
    objects_pub.publish(ObjectArray(objects=[ObjectFeatures(visibility=1.0,
                                                            features=list(f0[1:]))]))
    touch_pub.publish(TouchSignal(convolved=0.0))
    probe.wait_until(lambda: probe.call(predict, request(parameters=ds.alpha[3]),
                                        attempts=3).success, 10.0,
                     "a prediction from /perception/objects")
    res = probe.call(predict, request(parameters=ds.alpha[3]), attempts=3)
    assert res.category_id == model.predict(f0, ds.alpha[3]).category_id
    res = probe.call(predict, request(index=2), attempts=3)
    assert not res.success and "object_index 2 out of range: 1 object(s) in view" in res.message

    # relation instances are appended to the log
    rel_pub = probe.node.create_publisher(RelationInstance, "/relation_instances",
                                          stream_qos(100))
    probe.wait_for_subscribers(rel_pub)
    for i in range(3):
        rel_pub.publish(RelationInstance(
            trial_id=i, behavior="grasp", parameters=list(ds.alpha[i]),
            features_before=list(ds.features_before[i]), features_after=list(ds.features_after[i]),
            effect=list(ds.effect[i]), object_shape=ds.shape[i],
            object_dimensions=list(ds.dimensions[i])))
    rel_pub.publish(RelationInstance(trial_id=9, behavior="grasp", features_before=[1.0]))

    def logged():
        try:
            return len(read_relations(tmp_path / "received.jsonl")) == 3
        except Exception:
            return False

    probe.wait_until(lambda: logged() and "rejected relation instance 9" in node.output(), 10.0,
                     "3 logged relation instances and one rejected")
    node.assert_alive()


def test_loads_model_file_and_survives_a_corrupt_one(launch, probe, dataset, tmp_path):
    from affordance_interfaces.srv import PredictEffect
    from affordance_ros.core.phase2.learning import LearningConfig, learn_affordances

    ds, _ = dataset
    result = learn_affordances(ds, LearningConfig(n_opt=2, n_train=400, n_test=120,
                                                  learning_curve=(), perfect_baseline=False,
                                                  n_jobs=1))
    good = result.model.save(tmp_path / "good.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(good.read_bytes()[:1000])
    broken = launch("affordance_learner", parameters={"model_path": str(bad)}, name="broken")
    client = probe.node.create_client(PredictEffect, "/predict_effect")
    res = probe.call(client, request(features=ds.features_before[0]), timeout=15.0, attempts=3)
    assert not res.success and res.message.startswith("no model loaded")
    assert "is not a readable .npz model file" in broken.output()
    broken.stop()

    node = launch("affordance_learner", parameters={"model_path": str(good)})
    # a node start (it imports scikit-learn) on a busy machine
    probe.wait_until(lambda: "loaded" in node.output(), 30.0, "model loaded")
    res = probe.call(client, request(features=ds.features_before[5], parameters=ds.alpha[5]),
                     timeout=15.0, attempts=3)
    assert res.success
    assert res.category_id == result.model.predict(ds.features_before[5], ds.alpha[5]).category_id
    node.assert_alive()


def test_a_training_without_categories_fails_with_its_tables(launch, probe, share_dir,
                                                             dataset, tmp_path):
    """~/train on data where Algorithm 2 accepts nothing (a bar no check can pass) answers
    failure and says why in Table II / III, and the learner keeps serving."""
    from std_srvs.srv import Trigger

    _, path = dataset
    node = launch("affordance_learner", params_files=[share_dir / "config/affordance_learner.yaml"],
                  parameters={"dataset_path": str(path), "report_dir": str(tmp_path / "reports"),
                              **LEARNING, "learning.accuracy_threshold": 1.0})
    train = probe.node.create_client(Trigger, "/affordance_learner/train")
    res = probe.call(train, Trigger.Request(), timeout=120.0)
    assert not res.success
    assert "1 predictable effect category" in res.message, res.message
    assert f"Table II / III in {tmp_path / 'reports'}" in res.message
    table2 = (tmp_path / "reports" / "table2_channels.md").read_text()
    assert "| yes |" not in table2 and "| tactile |" in table2
    assert "no predictor" in (tmp_path / "reports" / "summary.md").read_text()
    assert not (tmp_path / "reports" / "confusion_matrix.md").exists()
    node.assert_alive()
