"""affordance_learner: effect categories and the /predict_effect service. Thin adapter around
core.phase2.model.EffectModel (prediction) and core.phase2.learning (training).

* loads `model_path` at start (if set); `~/train` (std_srvs/Trigger) learns a new model from
  `dataset_path` (a relation-instance JSON Lines file) or, when that is empty, from the relation
  instances received on /relation_instances, saves it to `model_output_path` and the reports to
  `report_dir` (when set);
* /relation_instances (RelationInstance) are buffered, and appended to `relation_log_path`;
* /perception/objects and /tactile/signal_throttle give f0 = (C, object features) when a
  request has no features;
* publishes the categories latched on /effect_categories.

Training runs in its own callback group on a multi-threaded executor, so /predict_effect keeps
answering (from the previous model) while a model is being learnt.
"""

from __future__ import annotations

import functools
import sys
import threading
import time

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger

from affordance_interfaces.msg import (
    EffectCategory,
    EffectCategoryArray,
    ObjectArray,
    RelationInstance,
    TouchSignal,
)
from affordance_interfaces.srv import CategorizeEffect, PredictEffect
from affordance_ros.core.phase2.dataset import (
    DatasetError,
    RelationDataset,
    RelationRecord,
    RelationWriter,
    read_relations,
)
from affordance_ros.core.phase2.features import ENTITY_LENGTH, entity_vector
from affordance_ros.core.phase2.learning import (
    LearningConfig,
    LearningError,
    learn_affordances,
    resplit_note,
    write_clustering_tables,
    write_reports,
)
from affordance_ros.core.phase2.model import EffectModel, ModelFormatError, ModelInputError
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    latched_qos,
    log_problems,
    non_negative,
    run_node,
    stream_qos,
)

# The learner's files: one path parameter each ('' = none), an attribute of the same name.
FILE_PARAMETERS = {
    "model_path": ".npz effect model to load at start ('' = none until ~/train)",
    "dataset_path": "relation-instance JSON Lines for ~/train ('' = the /relation_instances "
                    "received)",
    "model_output_path": "where ~/train saves the new model ('' = keep it in memory only)",
    "report_dir": "Table II/III, confusion matrix and learning curve of ~/train ('' = none)",
    "relation_log_path": "append the received /relation_instances here ('' = memory only)",
}


class AffordanceLearner(Node):
    def __init__(self):
        super().__init__("affordance_learner")
        p = functools.partial(declare_setting, self)

        for name, description in FILE_PARAMETERS.items():
            setattr(self, name, p(name, "", description))
        self.train_behavior = p("behavior", "", "behaviour to learn ('' = the only one in the "
                                "data)")
        self.perception_timeout = float(p(
            "perception_timeout", 2.0, "[s wall] an older /perception/objects frame counts as "
            "'no object in view' for /predict_effect (0 = any age)", read_only=False, lo=0.0))
        self.learning = declare_config(self, LearningConfig, prefix="learning.")
        self.live = LiveParameters(self)
        # a float attribute swap: atomic for the executor's threads
        self.live.parameter("perception_timeout", self.perception_timeout,
                            non_negative, lambda v: setattr(self, "perception_timeout", v))

        self.model: EffectModel | None = None
        self.objects: ObjectArray | None = None
        self.objects_received = 0.0  # monotonic time of the latest /perception/objects
        self.touch: float | None = None  # latest convolved touch C
        self.buffer: list[dict] = []
        self.log_writer = None
        if self.relation_log_path:
            try:
                self.log_writer = RelationWriter(self.relation_log_path,
                                                 source="affordance_learner")
            except (DatasetError, OSError) as exc:
                self.get_logger().error(f"relation instances will not be logged: {exc}")
        self._lock = threading.Lock()

        self.categories_pub = self.create_publisher(EffectCategoryArray, "/effect_categories",
                                                    latched_qos())
        self.create_subscription(ObjectArray, "/perception/objects", self.on_objects,
                                 stream_qos(10))
        # only the newest convolved touch is used (f0 of the object in view): the throttled
        # stream, not the 240 Hz one
        self.create_subscription(TouchSignal, "/tactile/signal_throttle", self.on_touch,
                                 stream_qos(2))
        self.create_subscription(RelationInstance, "/relation_instances", self.on_relation,
                                 stream_qos(100))
        self.create_service(PredictEffect, "/predict_effect", self.on_predict)
        self.create_service(CategorizeEffect, "~/categorize_effect", self.on_categorize)
        # its own group: while its callback awaits the training thread, the node's default
        # group (every other callback) stays free to run, and a second ~/train waits its turn
        self.create_service(Trigger, "~/train", self.on_train,
                            callback_group=MutuallyExclusiveCallbackGroup())
        self._training: threading.Thread | None = None
        if self.model_path:
            try:
                self.set_model(EffectModel.load(self.model_path), f"loaded {self.model_path}")
            except ModelFormatError as exc:
                self.get_logger().error(f"no model: {exc}")
        else:
            self.get_logger().info("no model_path: call ~/train to learn a model")

    # -- inputs ------------------------------------------------------------------------------
    def on_objects(self, msg: ObjectArray) -> None:
        self.objects = msg
        self.objects_received = time.monotonic()

    def on_touch(self, msg: TouchSignal) -> None:
        self.touch = float(msg.convolved)

    def on_relation(self, msg: RelationInstance) -> None:
        rec = RelationRecord(trial=int(msg.trial_id), behavior=msg.behavior,
                             alpha=list(msg.parameters),
                             features_before=list(msg.features_before),
                             features_after=list(msg.features_after), effect=list(msg.effect),
                             shape=msg.object_shape, dimensions=list(msg.object_dimensions))
        try:
            d = rec.to_dict()
            if self.log_writer is not None:
                self.log_writer.append(d)
        except (DatasetError, OSError) as exc:
            self.get_logger().error(f"rejected relation instance {msg.trial_id}: {exc}")
            return
        with self._lock:
            self.buffer.append(d)

    # -- model -------------------------------------------------------------------------------
    def set_model(self, model: EffectModel, how: str) -> None:
        self.model = model  # one reference swap: requests see the old or the new model
        out = EffectCategoryArray()
        out.header.stamp = self.get_clock().now().to_msg()
        for c in model.categories:
            out.categories.append(EffectCategory(
                id=c.id, label=c.label, prototype=[float(v) for v in c.prototype],
                member_count=c.member_count,
                channel_clusters=[f"{k}:{v}" for k, v in c.channel_clusters.items()]))
        self.categories_pub.publish(out)
        self.get_logger().info(
            f"{how}: behaviour {model.behavior!r}, {len(model.categories)} categories "
            f"({', '.join(model.labels)})")

    async def on_train(self, request, response):
        """Learning takes seconds to minutes: it runs in a thread of its own while the executor
        goes on serving /predict_effect and the streams, and the response waits for it."""
        done = Future()

        def work():
            try:
                done.set_result(self.train(response))
            except BaseException as exc:  # handed to the awaiting service callback
                done.set_exception(exc)
            finally:
                executor = self.executor
                if executor is not None:
                    executor.wake()  # resume the awaiting callback now, not at the next message

        self._training = threading.Thread(target=work, name="train", daemon=True)
        self._training.start()
        return await done

    def train(self, response):
        """Algorithm 2 + the predictor on the dataset (or the relation instances received), the
        model saved and published; fills and returns the ~/train response."""
        try:
            if self.dataset_path:
                data = log_problems(self, read_relations(self.dataset_path))
                source = self.dataset_path
            else:
                with self._lock:
                    records = list(self.buffer)
                if not records:
                    raise LearningError("no dataset_path and no relation instances received on "
                                        "/relation_instances")
                data = RelationDataset.from_records(records)
                source = "/relation_instances"
            t0 = time.perf_counter()
            result = learn_affordances(data, self.learning, self.train_behavior or None, source)
            seconds = time.perf_counter() - t0
            saved = ""
            if self.model_output_path:
                result.model.save(self.model_output_path)
                saved = f", saved to {self.model_output_path}"
            if self.report_dir:
                write_reports(result, self.report_dir)
        except (LearningError, DatasetError, OSError, ValueError) as exc:
            response.success = False
            response.message = f"training failed: {exc}"
            clustering = getattr(exc, "clustering", None)
            if clustering is not None and self.report_dir:  # Table II / III say why
                try:
                    write_clustering_tables(clustering, self.learning, self.report_dir,
                                            str(exc))
                    response.message += f" (Table II / III in {self.report_dir})"
                except OSError as write_exc:
                    response.message += f"; its tables could not be written: {write_exc}"
            self.get_logger().error(response.message)
            return response
        self.set_model(result.model, f"trained on {len(data)} instances from {source}")
        response.success = True
        response.message = (
            f"trained on {len(data)} instances in {seconds:.1f} s: "
            f"{len(result.model.categories)} categories ({', '.join(result.model.labels)}), "
            f"balanced test accuracy {result.computed.test_balanced_accuracy:.3f}"
            f"{resplit_note(result)}{saved}")
        return response

    # -- /predict_effect -------------------------------------------------------------------
    def _loaded_model(self) -> EffectModel:
        """The current model, read once so that a request uses one model even while ~/train
        swaps in a new one."""
        model = self.model
        if model is None:
            raise ModelInputError("no model loaded: set model_path or call "
                                  "/affordance_learner/train")
        return model

    def _perceived_features(self, index: int) -> np.ndarray:
        if self.objects is None:
            raise ModelInputError("no object in view: no /perception/objects message received "
                                  "(give features or start perception)")
        age = time.monotonic() - self.objects_received
        if self.perception_timeout > 0 and age > self.perception_timeout:
            raise ModelInputError(f"no object in view: the latest /perception/objects is "
                                  f"{age:.1f} s old (perception_timeout "
                                  f"{self.perception_timeout} s)")
        objects = self.objects.objects
        if not objects:
            raise ModelInputError("no object in view: the latest /perception/objects holds no "
                                  "object")
        if index >= len(objects):
            raise ModelInputError(f"object_index {index} out of range: {len(objects)} object(s) "
                                  f"in view")
        try:
            return entity_vector(self.touch if self.touch is not None else 0.0,
                                 objects[index].features)
        except ValueError as exc:
            raise ModelInputError(f"perceived object {index}: {exc}") from None

    def on_predict(self, request, response):
        response.category_id = -1
        try:
            model = self._loaded_model()
            if request.behavior != model.behavior:
                raise ModelInputError(f"unknown behaviour {request.behavior!r}: the model "
                                      f"predicts the effects of {model.behavior!r}")
            if len(request.features) == 0:
                f0 = self._perceived_features(int(request.object_index))
            elif len(request.features) != ENTITY_LENGTH:
                raise ModelInputError(
                    f"features have {len(request.features)} entries, expected {ENTITY_LENGTH} "
                    f"(C, visibility, position x y z, 3 surfaces x 9) or none (use "
                    f"/perception/objects)")
            else:
                f0 = np.asarray(request.features, float)
            pred = model.predict(f0, np.asarray(request.parameters, float))
        except ModelInputError as exc:
            response.success = False
            response.message = str(exc)
            self.get_logger().warning(f"/predict_effect: {exc}")
            return response
        response.success = True
        response.message = "" if self.touch is not None or len(request.features) else \
            "no /tactile/signal_throttle yet: C = 0 assumed"
        response.category_id = int(pred.category_id)
        response.category_label = pred.label
        response.prototype_effect = [float(v) for v in pred.prototype]
        response.probabilities = [float(v) for v in pred.probabilities]
        response.category_labels = list(pred.labels)
        return response

    def on_categorize(self, request, response):
        """The category an observed effect falls in (checks a prediction against the outcome
        of executing the behaviour)."""
        response.category_id = -1
        try:
            model = self._loaded_model()
            if request.behavior and request.behavior != model.behavior:
                raise ModelInputError(f"unknown behaviour {request.behavior!r}: the model "
                                      f"knows the effects of {model.behavior!r}")
            if len(request.effect) != ENTITY_LENGTH:
                raise ModelInputError(f"effect has {len(request.effect)} entries, expected "
                                      f"{ENTITY_LENGTH}")
            cid = int(model.assign_effects(np.asarray(request.effect, float))[0])
        except ModelInputError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f"~/categorize_effect: {exc}")
            return response
        response.success = True
        response.category_id = cid
        if cid >= 0:
            response.category_label = model.categories[cid].label
        else:
            response.message = "the effect falls in a combination discarded as unpredictable"
        return response

    def close(self) -> None:
        if self._training is not None:
            self._training.join()  # a model half written is worse than a late exit
        if self.log_writer is not None:
            self.log_writer.close()


def _spin(node) -> None:
    # Not a MultiThreadedExecutor: in rclpy 7.1 it costs most of a core to take the 100 Hz
    # /clock alone (86 % here against 10 % single-threaded); ~/train runs in its own thread.
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    finally:
        executor.shutdown()


def main(args=None) -> int:
    return run_node(AffordanceLearner, args, spin=_spin)


if __name__ == "__main__":
    sys.exit(main())
