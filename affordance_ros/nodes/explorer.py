"""explorer: the experiment orchestrator. Runs the Phase I trials through the node graph.

Phase I: for every trial of core.phase1.trial_specs (the same seeded trials the batch mode
runs) it resets the cell and places the small object (sim: sim_bridge ~/reset and
~/spawn_object; hardware, `operator_mode`: it waits until an operator has placed the object
and called ~/object_placed), resets the touch filter, and sends swing_hand to the
motion_controller's ~/execute_behavior action. primitive_discovery records the executions from
the streams; at the end the explorer asks it to run discovery (~/run_discovery).

Every finished trial is appended to <output_dir>/phase1_trials.jsonl: restarting the explorer
with the same settings continues after the last finished trial.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict
from pathlib import Path

import rclpy
from rclpy.action import ActionClient
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_srvs.srv import Trigger

from affordance_interfaces.action import ExecuteBehavior
from affordance_interfaces.srv import RunDiscovery, SpawnObject
from affordance_ros.core.discovery import table_report
from affordance_ros.core.jsonl_store import DatasetError, JsonlWriter
from affordance_ros.core.motion.execution import placement_jitter
from affordance_ros.core.phase1 import Phase1Config, trial_specs
from affordance_ros.nodes.common import declare_config, run_node
from affordance_ros.nodes.conversions import primitive_from_msg

TRIALS_FORMAT = "affordance_ros/explorer_phase1_trials"


class ExplorerError(RuntimeError):
    pass


class Explorer(Node):
    def __init__(self):
        super().__init__("explorer")
        p = self.declare_parameter
        self.run_mode = p("run", "phase1").value  # phase1 | idle
        self.operator_mode = bool(p("operator_mode", False).value)
        self.phase1 = declare_config(self, Phase1Config, prefix="phase1.")
        self.object_shape = p("trial_object.shape", "box").value
        self.object_dimensions = list(p("trial_object.dimensions", [0.05, 0.05, 0.07]).value)
        self.object_mass = float(p("trial_object.mass", 0.2).value)
        self.object_spot = list(p("object_spot", [0.65, 0.0]).value)
        self.settle_time = float(p("settle_time", 0.3).value)  # [s wall] after spawning
        self.action_timeout = float(p("action_timeout", 60.0).value)  # [s wall]
        self.service_timeout = float(p("service_timeout", 10.0).value)
        self.discovery_timeout = float(p("discovery_timeout", 300.0).value)  # report included
        self.output_dir = Path(p("output_dir", "affordance_output/explorer").value)
        self.exit_when_done = bool(p("exit_when_done", True).value)
        self.trial_limit = int(p("trial_limit", 0).value)  # 0 = all trials of the config
        sim = p("sim_bridge", "/sim_bridge").value
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.reset_client = self.create_client(Trigger, f"{sim}/reset")
        self.spawn_client = self.create_client(SpawnObject, f"{sim}/spawn_object")
        self.touch_reset_client = self.create_client(
            Trigger, p("tactile_reset_service", "/tactile_preprocessor/reset").value)
        self.discovery_client = self.create_client(
            RunDiscovery, p("discovery_service", "/primitive_discovery/run_discovery").value)
        self.action = ActionClient(self, ExecuteBehavior,
                                   p("behavior_action",
                                     "/motion_controller/execute_behavior").value)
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
        future = Future()

        def wake():
            timer.cancel()
            self.destroy_timer(timer)
            future.set_result(None)

        timer = self.create_timer(seconds, wake, clock=self._steady)
        await future

    async def wait_future(self, future: Future, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise ExplorerError(f"{what}: no answer within {timeout:.0f} s")
            await self.sleep(0.02)
        return future.result()

    async def call(self, client, request, what: str, timeout: float | None = None):
        timeout = self.service_timeout if timeout is None else timeout
        deadline = time.monotonic() + self.service_timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise ExplorerError(f"service {client.srv_name} ({what}) not available")
            await self.sleep(0.1)
        return await self.wait_future(client.call_async(request), timeout, what)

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
            if self.run_mode == "phase1":
                await self.run_phase1()
            else:
                raise ExplorerError(f"unknown run mode {self.run_mode!r} (phase1, idle)")
        except ExplorerError as exc:
            self.get_logger().error(f"exploration stopped: {exc}")
        self.done = True
        if self.exit_when_done:
            self.get_logger().info("exploration finished; exiting")
            rclpy.try_shutdown()

    async def place_object(self, spec) -> None:
        if self.operator_mode:
            self._placed = False
            self.get_logger().info(
                f"operator: place the object at {self.object_spot} and call "
                f"{self.get_fully_qualified_name()}/object_placed")
            while not self._placed:
                await self.sleep(0.1)
            return
        res = await self.call(self.reset_client, Trigger.Request(), "reset the cell")
        if not res.success:
            raise ExplorerError(f"cell reset failed: {res.message}")
        dx, dy, yaw = placement_jitter(spec.object_seed, self.phase1.position_jitter,
                                       self.phase1.yaw_jitter)
        req = SpawnObject.Request(shape=self.object_shape, dimensions=self.object_dimensions,
                                  use_pose=True, rest_on_table=True, clear_existing=True,
                                  mass=self.object_mass)
        req.pose.position.x = float(self.object_spot[0] + dx)
        req.pose.position.y = float(self.object_spot[1] + dy)
        req.pose.orientation.z, req.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        res = await self.call(self.spawn_client, req, "spawn the trial object")
        if not res.success:
            raise ExplorerError(f"spawning the trial object failed: {res.message}")
        await self.sleep(self.settle_time)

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

    async def run_phase1(self) -> None:
        cfg = self.phase1
        specs = trial_specs(cfg)
        if self.trial_limit > 0:
            specs = specs[: self.trial_limit]
        header = {"format": TRIALS_FORMAT, "version": 1, "phase1": asdict(cfg),
                  "operator_mode": self.operator_mode}
        try:
            log = JsonlWriter(self.output_dir / "phase1_trials.jsonl", header,
                              match_keys=("format", "version", "phase1"))
        except (DatasetError, OSError) as exc:
            raise ExplorerError(str(exc)) from exc
        done = {(r["hand_state"], r["index"]) for r in log.existing}
        todo = [s for s in specs if s.key not in done]
        self.get_logger().info(f"Phase I: {len(todo)} trials to run ({len(done)} done before)")
        t_start = time.monotonic()
        try:
            for k, spec in enumerate(todo, start=1):
                await self.place_object(spec)
                await self.call(self.touch_reset_client, Trigger.Request(), "reset touch")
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


def main(args=None) -> int:
    return run_node(Explorer, args)


if __name__ == "__main__":
    sys.exit(main())
