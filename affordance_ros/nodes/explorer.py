"""explorer: the experiment orchestrator. Runs the Phase I and Phase II trials through the
node graph.

Phase I: for every trial of core.phase1.exploration.trial_specs (the same seeded trials the batch
mode runs) it resets the cell and places the small object (sim: sim_bridge ~/reset and
~/spawn_object; hardware, `operator_mode`: it waits until an operator has placed the object
and called ~/object_placed), resets the touch filter, and sends swing_hand to the
motion_controller's ~/execute_behavior action. primitive_discovery records the executions from
the streams; at the end the explorer asks it to run discovery (~/run_discovery).

Phase II: for every trial of core.phase2.exploration.phase2_trials (objects of random shape, size
and orientation; random approach direction alpha) it places the object (sim) or waits for the
operator, perceives f0 from /perception/objects (the object nearest the spot, in the world
frame of /camera/pose) and the convolved touch C from /tactile/signal_throttle, executes the
discovered grasp primitive (selected by its signature, `phase2.behavior_signature`) aimed at
the perceived object, waits until the perceived features stop changing with the hand still at
the object, brings the arm home where the next trial needs it (operator mode,
`home_after_trial`; in simulation the next ~/reset puts it at rest), and publishes the
relation instance on /relation_instances (and
appends it to <output_dir>/relations.jsonl). At the end it asks affordance_learner to learn
(~/train).

Checks (`run: check`): new single objects at the spot, /predict_effect before the grasp, the
learner's ~/categorize_effect of what the grasp did after it (<output_dir>/checks.jsonl).

Scene (`run: scene`, core.phase2.scene): `scene.objects` objects at once (sim: ~/reset, then
one ~/spawn_object per object without clearing; operator mode: it logs what to place where
and waits for ~/object_placed), one perception, /predict_effect for every detected object,
then the grasp on each, nearest the robot base first, perceiving again before every grasp;
after each grasp the object leaves the scene (sim: ~/reset and the others spawned again where
they stand; operator mode: the operator takes it away and calls ~/object_placed). Per object
one record in <output_dir>/scenes.jsonl (predicted vs observed category); per scene the range
image (scene_NNN_depth.npy) and the figure with the predictions drawn on it (scene_NNN.png).

Every finished trial is appended to the output files: restarting the explorer with the same
settings continues after the last finished trial.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger

from affordance_interfaces.action import ExecuteBehavior
from affordance_interfaces.msg import (
    BehaviorPrimitiveArray,
    ObjectArray,
    RelationInstance,
    TouchSignal,
)
from affordance_interfaces.srv import (
    CategorizeEffect,
    GetObjectGroundTruth,
    PredictEffect,
    RunDiscovery,
    SpawnObject,
)
from affordance_ros.core.motion.execution import placement_jitter
from affordance_ros.core.perception.stages import as_pose
from affordance_ros.core.phase1.discovery import table_report
from affordance_ros.core.phase1.exploration import trial_specs
from affordance_ros.core.phase2.dataset import RelationWriter
from affordance_ros.core.phase2.exploration import (
    CheckConfig,
    ExplorerConfig,
    Phase2Config,
    check_trials,
    phase2_trials,
    select_primitive,
)
from affordance_ros.core.phase2.scene import (
    SCENES_FORMAT,
    match_summary,
    run_scene,
    scene_layout,
)
from affordance_ros.core.phase2.trial import Frame, Outcome, SeenObject, TrialError, phase2_trial
from affordance_ros.core.recording.jsonl import DatasetError, JsonlWriter
from affordance_ros.core.report.scene_figure import draw_scene_predictions, scene_label
from affordance_ros.nodes.common import (
    ACK_TIMEOUT,
    declare_config,
    declare_setting,
    latched_qos,
    run_node,
    sleep_wall,
    stamp_to_sec,
    stream_qos,
    wait_done,
    wait_for_acks,
)
from affordance_ros.nodes.conversions import (
    ConversionError,
    camera_info_intrinsics,
    image_to_array,
    primitive_from_msg,
    primitives_from_array,
)

TRIALS_FORMAT = "affordance_ros/explorer_phase1_trials"


class ExplorerError(RuntimeError):
    pass


class Explorer(Node):
    def __init__(self):
        super().__init__("explorer")
        # phase2.preset (quick | default | paper) is not a field: it sets the three counts
        preset = declare_setting(self, "phase2.preset", "", "sets the three object counts: "
                                 "quick (150/30/30), default (600/120/120), paper "
                                 "(2000/400/400); '' = the counts given")
        cfg = declare_config(self, ExplorerConfig)
        if preset:
            cfg = replace(cfg, phase2=Phase2Config.from_dict(
                {**asdict(cfg.phase2), "preset": preset}))
        self.config = cfg
        self.run_mode, self.stages = cfg.run, cfg.stages
        self.operator_mode = cfg.operator_mode
        self.phase1, self.phase2 = cfg.phase1, cfg.phase2
        self.behavior_signature = cfg.phase2.behavior_signature
        self.perception_timeout = cfg.perception_timeout
        self.train_after_phase2 = cfg.train_after_phase2
        self.check_count, self.check_seed = cfg.check.count, cfg.check.seed
        self.object_shape = cfg.trial_object.shape
        self.object_dimensions = list(cfg.trial_object.dimensions)
        self.object_mass = cfg.trial_object.mass
        self.object_spot = list(cfg.object_spot)
        self.settle_time = cfg.settle_time
        self.action_timeout, self.service_timeout = cfg.action_timeout, cfg.service_timeout
        self.discovery_timeout = cfg.discovery_timeout
        self.output_dir = Path(cfg.output_dir)
        self.exit_when_done, self.trial_limit = cfg.exit_when_done, cfg.trial_limit
        self.home_after_trial = cfg.operator_mode or cfg.home_after_trial
        sim = cfg.sim_bridge
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.reset_client = self.create_client(Trigger, f"{sim}/reset")
        self.spawn_client = self.create_client(SpawnObject, f"{sim}/spawn_object")
        self.touch_reset_client = self.create_client(Trigger, cfg.tactile_reset_service)
        self.discovery_client = self.create_client(RunDiscovery, cfg.discovery_service)
        self.action = ActionClient(self, ExecuteBehavior, cfg.behavior_action)
        self.truth_client = self.create_client(GetObjectGroundTruth,
                                               f"{sim}/object_ground_truth")
        self.train_client = self.create_client(Trigger, cfg.learner_train_service)
        self.predict_client = self.create_client(PredictEffect, "/predict_effect")
        self.categorize_client = self.create_client(CategorizeEffect, cfg.categorize_service)
        self.relation_pub = self.create_publisher(RelationInstance, "/relation_instances",
                                                  stream_qos(100))
        self.objects_msgs: list[ObjectArray] = []  # frames since the last clear
        self.new_frame = Future()  # the next /perception/objects frame (frame_after waits)
        self.camera_pose = None  # (rotation, translation) world <- optical
        self.convolved_touch = 0.0
        self.create_subscription(ObjectArray, "/perception/objects", self.on_objects,
                                 stream_qos(10))
        self.create_subscription(PoseStamped, "/camera/pose", self.on_camera_pose,
                                 latched_qos())
        # C of f0 (Phase II, checks, scenes): only the newest value is used, so the throttled
        # stream (the 240 Hz one costs CPU the real-time graph needs) and a short queue
        if self.stages != ["phase1"]:
            self.create_subscription(TouchSignal, "/tactile/signal_throttle", self.on_touch,
                                     stream_qos(2))
        self.create_subscription(BehaviorPrimitiveArray, "/behaviors/primitives",
                                 self.on_primitives, latched_qos())
        # the scene's range image for its figure: the depth frames and intrinsics by stamp
        self.depth_msgs: dict[int, Image] = {}
        self.info_msgs: dict[int, CameraInfo] = {}
        if "scene" in self.stages:
            self.create_subscription(Image, "/camera/depth/image",
                                     lambda m: self._keep(self.depth_msgs, m), stream_qos(5))
            self.create_subscription(CameraInfo, "/camera/camera_info",
                                     lambda m: self._keep(self.info_msgs, m), stream_qos(5))
        self._placed = False
        self.create_service(Trigger, "~/object_placed", self.on_object_placed)
        self.done = False
        self.primitives = []
        if self.run_mode != "idle":
            self._start_timer = self.create_timer(0.2, self.start, clock=self._steady)
        self.get_logger().info(
            f"explorer: run={self.run_mode}, operator_mode={self.operator_mode}, Phase I "
            f"{self.phase1.open_trials} open + {self.phase1.clenched_trials} clenched trials, "
            f"seed {self.phase1.seed}")

    # ------------------------------------------------------------------ helpers
    async def sleep(self, seconds: float) -> None:
        await sleep_wall(self, seconds, self._steady)

    async def wait_future(self, future: Future, timeout: float, what: str):
        if not await wait_done(self, [future], timeout, self._steady):
            raise ExplorerError(f"{what}: no answer within {timeout:.0f} s")
        return future.result()

    async def call(self, client, request, what: str, timeout: float | None = None,
                   attempts: int = 1):
        """Call `client`; idempotent calls pass attempts > 1 and ask again after `timeout`,
        because rmw_fastrtps drops a response when the server has not yet matched a new
        client's response reader (see GraphProbe.call)."""
        timeout = self.service_timeout if timeout is None else timeout
        deadline = time.monotonic() + self.service_timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise ExplorerError(f"service {client.srv_name} ({what}) not available")
            await self.sleep(0.1)
        for attempt in range(1, attempts + 1):
            future = client.call_async(request)
            try:
                return await self.wait_future(future, timeout, what)
            except ExplorerError:
                client.remove_pending_request(future)
                if attempt == attempts:
                    raise
                self.get_logger().warning(
                    f"{client.srv_name} ({what}): no answer within {timeout:.0f} s; "
                    f"asking again ({attempt + 1}/{attempts})")

    def on_objects(self, msg: ObjectArray) -> None:
        self.objects_msgs.append(msg)
        del self.objects_msgs[:-20]
        if not self.new_frame.done():
            self.new_frame.set_result(msg)

    def on_camera_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        self.camera_pose = as_pose(((p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))

    def on_touch(self, msg: TouchSignal) -> None:
        self.convolved_touch = float(msg.convolved)

    def on_primitives(self, msg: BehaviorPrimitiveArray) -> None:
        self.primitives = primitives_from_array(msg, self.get_logger().error)

    @staticmethod
    def _keep(store: dict, msg) -> None:
        st = msg.header.stamp
        store[st.sec * 1_000_000_000 + st.nanosec] = msg
        while len(store) > 10:
            del store[min(store)]

    def on_object_placed(self, request, response):
        self._placed = True
        response.success, response.message = True, "continuing"
        return response

    # ------------------------------------------------------------------ Phase I
    def start(self) -> None:
        # A plain executor task, not the timer's own coroutine: a suspended coroutine callback
        # keeps its (mutually exclusive) callback group busy, so the timers that wake it up
        # could never run.
        self._start_timer.cancel()
        self.executor.create_task(self.explore)

    async def explore(self):
        try:
            stages = self.stages
            if "phase1" in stages:
                await self.run_phase1()
            if "phase2" in stages:
                await self.run_phase2()
            if "check" in stages and self.check_count > 0:
                await self.run_checks()
            if "scene" in stages and self.config.scene.scenes > 0:
                await self.run_scenes()
            self.write_status(True, "")
        except ExplorerError as exc:
            self.get_logger().error(f"exploration stopped: {exc}")
            self.write_status(False, str(exc))
        self.done = True
        if self.exit_when_done:
            # The last relation instance was published a moment ago: let the reliable
            # subscribers (learner, recorder) have it before the process goes away.
            if wait_for_acks(self, [self.relation_pub]):
                self.get_logger().warning(f"/relation_instances: not every subscriber "
                                          f"acknowledged the last messages within "
                                          f"{ACK_TIMEOUT:g} s")
            self.get_logger().info("exploration finished; exiting")
            rclpy.try_shutdown()

    def write_status(self, ok: bool, error: str) -> None:
        """<output_dir>/explorer_status.json: how the last run ended (for scripts)."""
        try:
            self.output_dir.mkdir(parents=True, exist_ok=True)
            (self.output_dir / "explorer_status.json").write_text(json.dumps(
                {"ok": ok, "error": error, "run": self.run_mode}))
        except OSError as exc:
            self.get_logger().error(f"cannot write the explorer status: {exc}")

    async def wait_for_operator(self, what: str) -> None:
        """Operator mode: log what to do and wait until ~/object_placed is called."""
        self._placed = False
        self.get_logger().info(f"operator: {what} and call "
                               f"{self.get_fully_qualified_name()}/object_placed")
        while not self._placed:
            await self.sleep(0.1)

    async def place_object(self, spec, shape=None, dimensions=None, orientation=None,
                           mass=None, settle: bool = True):
        """Sim: reset the cell and spawn the object (returns its ground truth ObjectState);
        operator mode: wait for ~/object_placed (returns None). `settle`: then wait
        settle_time (Phase II's trial waits for its f0 frame instead)."""
        if self.operator_mode:
            await self.wait_for_operator(f"place the object at {self.object_spot}")
            return
        res = await self.call(self.reset_client, Trigger.Request(), "reset the cell",
                              attempts=3)
        if not res.success:
            raise ExplorerError(f"cell reset failed: {res.message}")
        if shape is None:  # Phase I: the small object, with its placement jitter
            dx, dy, yaw = placement_jitter(spec.object_seed, self.phase1.position_jitter,
                                           self.phase1.yaw_jitter)
            shape, dimensions, mass = self.object_shape, self.object_dimensions, self.object_mass
            orientation = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        else:
            dx = dy = 0.0
        req = SpawnObject.Request(shape=shape, dimensions=[float(v) for v in dimensions],
                                  use_pose=True, rest_on_table=True, clear_existing=True,
                                  mass=float(mass or 0.0))
        req.pose.position.x = float(self.object_spot[0] + dx)
        req.pose.position.y = float(self.object_spot[1] + dy)
        o = req.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in orientation)
        res = await self.call(self.spawn_client, req, "spawn the trial object", attempts=3)
        if not res.success:
            raise ExplorerError(f"spawning the trial object failed: {res.message}")
        if settle:
            await self.sleep(self.settle_time)
        return res.object

    async def execute(self, goal: ExecuteBehavior.Goal):
        deadline = time.monotonic() + self.service_timeout
        while not self.action.server_is_ready():
            if time.monotonic() > deadline:
                raise ExplorerError("action server /motion_controller/execute_behavior is not "
                                    "available")
            await self.sleep(0.1)
        handle = await self.wait_future(self.action.send_goal_async(goal), self.service_timeout,
                                        "send the behaviour goal")
        if not handle.accepted:
            raise ExplorerError(f"goal {goal.behavior} rejected")
        res = await self.wait_future(handle.get_result_async(), self.action_timeout,
                                     f"execution {goal.execution_id}")
        return res.result

    def open_log(self, name: str, header: dict, match_keys: tuple[str, ...]) -> JsonlWriter:
        """output_dir/name, append-only; resumed only if its header matches on match_keys."""
        try:
            return JsonlWriter(self.output_dir / name, header, match_keys=match_keys)
        except (DatasetError, OSError) as exc:
            raise ExplorerError(str(exc)) from exc

    async def run_phase1(self) -> None:
        cfg = self.phase1
        specs = trial_specs(cfg)
        if self.trial_limit > 0:
            specs = specs[: self.trial_limit]
        header = {"format": TRIALS_FORMAT, "version": 1, "phase1": asdict(cfg),
                  "operator_mode": self.operator_mode}
        log = self.open_log("phase1_trials.jsonl", header, ("format", "version", "phase1"))
        done = {(r["hand_state"], r["index"]) for r in log.existing}
        todo = [s for s in specs if s.key not in done]
        self.get_logger().info(f"Phase I: {len(todo)} trials to run ({len(done)} done before)")
        t_start = time.monotonic()
        try:
            for k, spec in enumerate(todo, start=1):
                await self.place_object(spec)
                await self.call(self.touch_reset_client, Trigger.Request(), "reset touch",
                                attempts=3)
                goal = ExecuteBehavior.Goal(
                    behavior="swing_hand", parameters=[spec.speed, spec.alpha],
                    hand_clenched=spec.hand_state == "clenched",
                    disable_reflex=spec.disable_reflex,
                    reflex_disable_fraction=spec.disable_fraction if spec.disable_reflex
                    else -1.0, execution_id=spec.execution_id)
                result = await self.execute(goal)
                log.append({"hand_state": spec.hand_state, "index": spec.index,
                            "spec": asdict(spec), "success": bool(result.success),
                            "summary": result.summary,
                            "final_touch_state": int(result.final_touch_state)})
                elapsed = time.monotonic() - t_start
                eta = elapsed / k * (len(todo) - k)
                self.get_logger().info(
                    f"[Phase I {k}/{len(todo)}] {spec.hand_state} V={spec.speed:.3f} m/s"
                    + (f", reflex off at {spec.disable_fraction:.2f} of the swing"
                       if spec.disable_reflex else "")
                    + f": {result.summary} ({60 * k / elapsed:.1f} exec/min, ETA {eta:.0f} s)")
        finally:
            log.close()
        await self.sleep(1.0)  # the last execution's samples reach primitive_discovery
        res = await self.call(self.discovery_client, RunDiscovery.Request(), "run discovery",
                              timeout=self.discovery_timeout)
        if not res.success:
            raise ExplorerError(f"discovery failed: {res.message}")
        self.primitives = [primitive_from_msg(m) for m in res.primitives]
        self.get_logger().info(f"Phase I done: {len(self.primitives)} primitives\n"
                               + table_report(self.primitives))


    # ------------------------------------------------------------------ Phase II
    async def frame_after(self, settle: float) -> ObjectArray:
        """The first /perception/objects frame whose image was taken `settle` seconds (of
        the graph's clock: sim time with use_sim_time) or more after now."""
        t_min = self.get_clock().now().nanoseconds * 1e-9 + settle
        deadline = time.monotonic() + self.perception_timeout + settle
        while True:
            for msg in reversed(self.objects_msgs):
                if stamp_to_sec(msg.header.stamp) >= t_min:
                    return msg
            left = deadline - time.monotonic()
            if left <= 0:
                raise ExplorerError(f"no /perception/objects within {self.perception_timeout:.0f}"
                                    f" s (is range_features running?)")
            self.new_frame = Future()  # completed by on_objects
            await wait_done(self, [self.new_frame], left, self._steady)

    def seen_objects(self, msg: ObjectArray) -> list[SeenObject]:
        """Perceived objects with their centres in the world frame (of /camera/pose)."""
        out = []
        for o in msg.objects:
            p = np.array([o.position.x, o.position.y, o.position.z])
            world = None
            if self.camera_pose is not None:
                rot, trans = self.camera_pose
                world = rot @ p + trans
            out.append(SeenObject(world, np.asarray(o.features, float),
                                  tuple(float(s.width) for s in o.surfaces)))
        return out

    async def grasp_trial(self, trial, grasp, execution_id: int, before_grasp=None):
        """One Phase II trial through the graph: core.phase2.trial's procedure on this
        node's GraphTrialCell. Returns the RelationRecord."""
        try:
            return await phase2_trial(GraphTrialCell(self, execution_id), trial, grasp,
                                      self.phase2, before_grasp)
        except TrialError as exc:
            raise ExplorerError(str(exc)) from exc

    async def grasp_primitive(self):
        deadline = time.monotonic() + self.service_timeout
        while not self.primitives:
            if time.monotonic() > deadline:
                raise ExplorerError("no primitives on /behaviors/primitives (run Phase I or "
                                    "start primitive_discovery with a primitives_file)")
            await self.sleep(0.1)
        try:
            return select_primitive(self.primitives, self.behavior_signature)
        except ValueError as exc:
            raise ExplorerError(str(exc)) from exc

    async def run_checks(self) -> None:
        """Live /predict_effect checks: new objects, predict, execute, compare the category of
        what happened (affordance_learner ~/categorize_effect) with the prediction."""
        grasp = await self.grasp_primitive()
        trials = check_trials(CheckConfig(self.check_count, self.check_seed), self.phase2)
        log = self.open_log("checks.jsonl", {"format": "affordance_ros/predict_checks",
                                             "version": 1}, ("format", "version"))
        matches = 0
        try:
            for k, trial in enumerate(trials, start=1):
                pred = {}

                async def predict(f0, trial=trial, pred=pred):
                    req = PredictEffect.Request(behavior=grasp.name,
                                                parameters=[float(trial.alpha)],
                                                features=[float(v) for v in f0])
                    pred["res"] = await self.call(self.predict_client, req, "predict_effect",
                                                  attempts=3)

                rec = await self.grasp_trial(trial, grasp, 300001 + trial.index, predict)
                f0, f_after = np.asarray(rec.features_before), np.asarray(rec.features_after)
                p = pred["res"]
                if not p.success:
                    raise ExplorerError(f"/predict_effect failed: {p.message}")
                obs = await self.call(self.categorize_client, CategorizeEffect.Request(
                    behavior=grasp.name, effect=(f_after - f0).tolist()), "categorize effect",
                    attempts=3)
                match = obs.success and obs.category_id == p.category_id
                matches += int(match)
                log.append({"trial": trial.index, "shape": trial.shape,
                            "dimensions": list(trial.dimensions), "alpha": trial.alpha,
                            "predicted": {"id": p.category_id, "label": p.category_label,
                                          "probabilities": list(p.probabilities)},
                            "observed": {"id": obs.category_id, "label": obs.category_label,
                                         "message": obs.message},
                            "match": bool(match), "grasp": rec.extra["grasp"],
                            "home": rec.extra["home"],
                            "features_before": f0.tolist(), "effect": (f_after - f0).tolist()})
                self.get_logger().info(
                    f"[check {k}/{len(trials)}] box {np.round(trial.dimensions, 2).tolist()} m, "
                    f"alpha {trial.alpha:+.2f}: predicted '{p.category_label}' "
                    f"(p={max(p.probabilities) if p.probabilities else 0:.2f}), observed "
                    f"'{obs.category_label or obs.message}' -> "
                    f"{'MATCH' if match else 'MISMATCH'}")
        finally:
            log.close()
        self.get_logger().info(f"predict_effect checks: {matches}/{len(trials)} predictions "
                               f"matched the executed grasp")

    async def run_scenes(self) -> None:
        """Scene mode (core.phase2.scene): `scene.scenes` scenes of `scene.objects` objects;
        per object one record in scenes.jsonl, per scene its range image and figure.
        Restarting with the same settings skips the scenes whose records are complete."""
        cfg = self.config.scene
        grasp = await self.grasp_primitive()
        header = {"format": SCENES_FORMAT, "version": 1, "behavior": grasp.name,
                  "scene": json.loads(json.dumps(asdict(cfg))),
                  "operator_mode": self.operator_mode}
        log = self.open_log("scenes.jsonl", header, ("format", "version", "scene"))
        rows: dict[int, set] = {}
        for r in log.existing:
            rows.setdefault(r["scene"], set()).add(r["object"])
        done = {s for s, objs in rows.items()
                if objs and len(objs) == next(r["detected"] for r in log.existing
                                              if r["scene"] == s)}
        all_records = []
        try:
            for index in range(cfg.scenes):
                if index in done:
                    continue
                try:
                    specs = scene_layout(cfg, index)
                except ValueError as exc:
                    raise ExplorerError(str(exc)) from exc
                records = await self.run_one_scene(index, specs, grasp, log)
                all_records += records
        finally:
            log.close()
        s = match_summary(all_records)
        self.get_logger().info(
            f"scenes: {s['grasped']}/{s['objects']} detected objects grasped, "
            f"{s['matched']}/{s['categorised']} categorised outcomes matched the prediction")

    async def run_one_scene(self, index: int, specs, grasp, log) -> list[dict]:
        cfg = self.config.scene
        figure = self.output_dir / f"scene_{index:03d}.png"
        title = f"scene {index}: predicted -> observed ({grasp.name})"
        image = {}

        async def predict(f0, alpha):
            res = await self.call(self.predict_client, PredictEffect.Request(
                behavior=grasp.name, parameters=[float(alpha)],
                features=[float(v) for v in f0]), "predict_effect", attempts=3)
            if not res.success:
                raise ExplorerError(f"/predict_effect failed: {res.message}")
            return {"id": int(res.category_id), "label": res.category_label,
                    "probabilities": [round(float(v), 4) for v in res.probabilities]}

        async def categorize(effect):
            res = await self.call(self.categorize_client, CategorizeEffect.Request(
                behavior=grasp.name, effect=[float(v) for v in effect]), "categorize effect",
                attempts=3)
            return {"id": int(res.category_id), "label": res.category_label,
                    "message": res.message}

        def draw(records):
            if "depth" in image:
                try:
                    draw_scene_predictions(image["depth"], records, figure, title=title)
                except OSError as exc:
                    self.get_logger().error(f"scene figure: {exc}")

        def on_predicted(records, img):
            if img is not None:
                image["depth"] = img[0]
                np.save(self.output_dir / f"scene_{index:03d}_depth.npy", img[0],
                        allow_pickle=False)
            draw(records)
            self.get_logger().info(
                f"[scene {index}] {len(records)} object(s) detected, predicted: "
                + "; ".join(scene_label(r)[0] for r in records))

        def on_record(rec):
            rec["figure"] = figure.name
            log.append(rec)
            if rec.get("grasped"):
                self.get_logger().info(
                    f"[scene {index}, grasp {rec['step'] + 1}] object {rec['object']}: "
                    f"predicted '{rec['predicted']['label']}', observed "
                    f"'{rec['observed']['label'] or rec['observed']['message']}' -> "
                    f"{'MATCH' if rec['match'] else 'MISMATCH'}")
            else:
                self.get_logger().warning(f"[scene {index}] object {rec['object']}: "
                                          f"{rec.get('skipped', 'not grasped')}")

        self.get_logger().info(f"[scene {index}] placing {len(specs)} objects")
        records = await run_scene(
            GraphSceneCell(self, 400000 + 100 * index), index, specs, grasp, self.phase2, cfg,
            predict, categorize, on_record=on_record, on_predicted=on_predicted)
        draw(records)
        return records

    async def run_phase2(self) -> None:
        cfg = self.phase2
        grasp = await self.grasp_primitive()
        try:
            writer = RelationWriter(self.output_dir / "relations.jsonl", source="graph",
                                    config={"phase2": asdict(cfg), "behavior": grasp.name})
        except (ValueError, OSError) as exc:
            raise ExplorerError(str(exc)) from exc
        trials = phase2_trials(cfg)
        if self.trial_limit > 0:
            trials = trials[: self.trial_limit]
        todo = [t for t in trials if t.index not in writer.completed_trials]
        self.get_logger().info(f"Phase II: behaviour {grasp.name}, {len(todo)} trials to run "
                               f"({len(trials) - len(todo)} done before)")
        t_start = time.monotonic()
        try:
            for k, trial in enumerate(todo, start=1):
                rec = await self.grasp_trial(trial, grasp, 200001 + trial.index)
                d = rec.to_dict()
                writer.append(d)
                msg = RelationInstance(trial_id=trial.index, behavior=grasp.name,
                                       parameters=[float(trial.alpha)],
                                       features_before=d["features_before"],
                                       features_after=d["features_after"],
                                       effect=d["effect"], object_shape=rec.shape,
                                       object_dimensions=rec.dimensions)
                msg.header.stamp = self.get_clock().now().to_msg()
                self.relation_pub.publish(msg)
                elapsed = time.monotonic() - t_start
                eff = np.asarray(d["effect"])
                self.get_logger().info(
                    f"[Phase II {k}/{len(todo)}] {trial.shape} "
                    f"{np.round(trial.dimensions, 2).tolist()} m, alpha {trial.alpha:+.2f}: "
                    f"dC {eff[0]:+.2f}, dvisibility {eff[1]:+.0f}, |dpos| "
                    f"{np.linalg.norm(eff[2:5]):.2f} m ({60 * k / elapsed:.1f} trials/min, ETA "
                    f"{elapsed / k * (len(todo) - k):.0f} s)")
        finally:
            writer.close()
        if self.train_after_phase2:
            res = await self.call(self.train_client, Trigger.Request(), "train the learner",
                                  timeout=self.discovery_timeout)
            if not res.success:
                raise ExplorerError(f"learning failed: {res.message}")
            self.get_logger().info(f"Phase II done: {res.message}")


class GraphTrialCell:
    """core.phase2.trial's TrialCell on the node graph: sim_bridge services (or an operator)
    place the object, /perception/objects and /tactile/signal_throttle perceive it, the
    motion_controller's action executes the grasp and `home`."""

    ends_with_trial = False  # the next trial starts where this one left the arm

    def __init__(self, explorer: Explorer, execution_id: int):
        self.node = explorer
        self.execution_id = execution_id
        self.object_spot = tuple(explorer.object_spot)

    async def place(self, trial) -> list[float] | None:
        # phase2_trial's f0 frame is taken settle_time after this returns
        truth = await self.node.place_object(trial, trial.shape, trial.dimensions,
                                             trial.orientation, settle=False)
        if truth is None:
            return None
        p, q = truth.pose.position, truth.pose.orientation
        return [p.x, p.y, p.z, q.x, q.y, q.z, q.w]

    async def reset_touch(self) -> None:
        await self.node.call(self.node.touch_reset_client, Trigger.Request(), "reset touch",
                             attempts=3)

    async def perceive(self, settle: float, record: bool) -> Frame:
        msg = await self.node.frame_after(settle)
        return Frame(self.node.seen_objects(msg), self.node.convolved_touch)

    async def grasp(self, trial, behavior, target, half_extent: float) -> Outcome:
        goal = ExecuteBehavior.Goal(behavior=behavior.name, parameters=[trial.alpha],
                                    execution_id=self.execution_id)
        if target is not None:
            goal.use_target = True
            goal.target.x, goal.target.y = float(target[0]), float(target[1])
            # z 0: the primitive keeps its reach height (the palm's lowest above the table)
            goal.target.z = float(target[2]) if len(target) > 2 else 0.0
            goal.target_half_extent = float(half_extent)
        result = await self.node.execute(goal)
        # C at the grasp's end is the controller's last touch sample of the execution, as the
        # batch cell's: this node's own newest sample comes tens of ms later, by when a
        # closing hand may have lost the object (docs/design-notes.md, "C at the grasp's end")
        return Outcome(result.summary, float(result.final_touch))

    async def home(self) -> Outcome:
        # in simulation the cell's ~/reset before the next trial (a scene's remove() resets
        # too) puts the arm at rest, so the move would only cost time; an operator needs the
        # arm out of the way
        if not self.node.home_after_trial:
            return Outcome("not run", self.node.convolved_touch)
        result = await self.node.execute(ExecuteBehavior.Goal(behavior="home"))
        return Outcome(result.summary, float(result.final_touch))

    async def ground_truth(self) -> dict | None:
        node = self.node
        if node.operator_mode or not node.truth_client.service_is_ready():
            return None
        res = await node.call(node.truth_client, GetObjectGroundTruth.Request(),
                              "object ground truth", attempts=3)
        if not res.success or not res.objects:
            return None
        o = res.objects[0]
        p, q = o.pose.position, o.pose.orientation
        return {"position": [p.x, p.y, p.z], "orientation": [q.x, q.y, q.z, q.w],
                "status": o.status}


class GraphSceneCell(GraphTrialCell):
    """core.phase2.scene's SceneCell on the node graph: the trial cell's perception and
    behaviours, several objects at once (sim: ~/reset, ~/spawn_object without clearing;
    operator mode: an operator), the range image of the last recorded frame."""

    def __init__(self, explorer: Explorer, execution_base: int):
        super().__init__(explorer, execution_base)
        self.last_msg: ObjectArray | None = None

    async def perceive(self, settle: float, record: bool) -> Frame:
        msg = await self.node.frame_after(settle)
        if record:
            self.last_msg = msg
        return Frame(self.node.seen_objects(msg), self.node.convolved_touch,
                     self.node.camera_pose)

    async def grasp(self, trial, behavior, target, half_extent: float) -> Outcome:
        """The trial cell's grasp, a new execution id each; a grasp the motion_controller
        could not execute (e.g. not plannable at this object) raises TrialError."""
        self.execution_id += 1
        goal = ExecuteBehavior.Goal(behavior=behavior.name, parameters=[trial.alpha],
                                    execution_id=self.execution_id, use_target=True,
                                    target_half_extent=float(half_extent))
        goal.target.x, goal.target.y = float(target[0]), float(target[1])
        goal.target.z = float(target[2]) if len(target) > 2 else 0.0
        result = await self.node.execute(goal)
        if not result.success:
            raise TrialError(result.summary)
        return Outcome(result.summary, float(result.final_touch))

    async def spawn(self, shape, dimensions, position, orientation, rest_on_table: bool):
        node = self.node
        req = SpawnObject.Request(shape=shape, dimensions=[float(v) for v in dimensions],
                                  use_pose=True, rest_on_table=rest_on_table,
                                  clear_existing=False)
        pp = req.pose.position
        pp.x, pp.y = float(position[0]), float(position[1])
        pp.z = float(position[2]) if len(position) > 2 else 0.0
        o = req.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in orientation)
        # not idempotent (a repeated call would add a second object): asked once
        res = await node.call(node.spawn_client, req, f"spawn a scene {shape}")
        if not res.success:
            raise ExplorerError(f"spawning a scene object failed: {res.message}")
        return res.object

    async def reset(self) -> None:
        node = self.node
        res = await node.call(node.reset_client, Trigger.Request(), "reset the cell",
                              attempts=3)
        if not res.success:
            raise ExplorerError(f"cell reset failed: {res.message}")

    async def place_scene(self, specs) -> list[dict] | None:
        node = self.node
        if node.operator_mode:
            what = "; ".join(f"{s.shape} {np.round(s.dimensions, 2).tolist()} m at "
                             f"({s.position[0]:.2f}, {s.position[1]:.2f})" for s in specs)
            await node.wait_for_operator(f"place the scene's objects: {what}")
            return None
        await self.reset()
        for s in specs:
            await self.spawn(s.shape, s.dimensions, s.position, s.orientation, True)
        await node.sleep(node.settle_time)
        return await self.scene_truth()

    async def remove(self, target: dict | None, centre) -> None:
        node = self.node
        if node.operator_mode:
            await node.wait_for_operator(f"take away the object grasped at ({centre[0]:.2f}, "
                                         f"{centre[1]:.2f})")
            return
        truth = await self.scene_truth()
        if target is None or truth is None:
            return
        # no sim service removes one object: clear the cell and spawn the others again
        # where they stand (objects fallen off the table stay away)
        await self.reset()
        for t in truth:
            if t["id"] == target["id"] or t["status"] == "fallen":
                continue
            await self.spawn(t["shape"], t["dimensions"], t["position"], t["orientation"],
                             False)
        await node.sleep(node.settle_time)

    async def scene_truth(self) -> list[dict] | None:
        node = self.node
        if node.operator_mode or not node.truth_client.service_is_ready():
            return None
        res = await node.call(node.truth_client, GetObjectGroundTruth.Request(),
                              "object ground truth", attempts=3)
        if not res.success:
            return None
        out = []
        for o in res.objects:
            p, q = o.pose.position, o.pose.orientation
            out.append({"id": int(o.id), "shape": o.shape, "dimensions": list(o.dimensions),
                        "position": [p.x, p.y, p.z], "orientation": [q.x, q.y, q.z, q.w],
                        "status": o.status})
        return out

    async def scene_image(self):
        """The depth frame of the last recorded /perception/objects (same stamp) and each
        object's centre projected with that frame's camera_info."""
        msg = self.last_msg
        if msg is None:
            return None
        st = msg.header.stamp
        key = st.sec * 1_000_000_000 + st.nanosec
        depth, info = self.node.depth_msgs.get(key), self.node.info_msgs.get(key)
        if depth is None or info is None:
            self.node.get_logger().warning("scene figure: no depth image with the stamp of "
                                           "the scene's perception")
            return None
        try:
            fx, fy, cx, cy, _, _ = camera_info_intrinsics(info)
            image = image_to_array(depth)
        except ConversionError as exc:
            self.node.get_logger().warning(f"scene figure: {exc}")
            return None
        pixels = []
        for o in msg.objects:
            x, y, z = o.position.x, o.position.y, o.position.z
            pixels.append((fx * x / z + cx, fy * y / z + cy) if z > 0 else None)
        return image, pixels


def main(args=None) -> int:
    return run_node(Explorer, args)


if __name__ == "__main__":
    sys.exit(main())
