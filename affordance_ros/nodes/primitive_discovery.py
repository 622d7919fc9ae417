"""primitive_discovery: Phase I behaviour-primitive discovery over the node graph.

Listens to /tactile/signal, /hand/state and /behaviors/events, assembles every swing-hand
execution (core.phase1.execution_stream), appends it to the append-only executions dataset and, on
request (~/run_discovery, affordance_interfaces/RunDiscovery) or every `discover_every`
executions, runs core.phase1.discovery on all executions so far: the primitives go out latched on
/behaviors/primitives and into <output_dir>/primitives.json with the Table-I report and the
Figure-5 plots. With `primitives_file` set it publishes that file's primitives at start.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from rclpy.node import Node

from affordance_interfaces.msg import (
    BehaviorEvent,
    BehaviorPrimitiveArray,
    HandState,
    TouchSignal,
)
from affordance_interfaces.srv import RunDiscovery
from affordance_ros.core.phase1.discovery import (
    DiscoveryConfig,
    discover_primitives,
    load_primitives,
    table_report,
)
from affordance_ros.core.phase1.execution_feed import (
    execution_record,
    feed_event,
    feed_hand_state,
    feed_touch,
    write_discovery_outputs,
)
from affordance_ros.core.phase1.execution_stream import ExecutionAssembler
from affordance_ros.core.phase1.exploration import Phase1Config, dataset_header, load_phase1_dataset
from affordance_ros.core.recording.jsonl import DatasetError, JsonlWriter
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    latched_qos,
    log_problems,
    non_negative_int,
    run_node,
    stream_qos,
)
from affordance_ros.nodes.conversions import primitive_to_msg


class PrimitiveDiscovery(Node):
    def __init__(self):
        super().__init__("primitive_discovery")
        self.discovery_config = declare_config(self, DiscoveryConfig)
        p = functools.partial(declare_setting, self)

        self.output_dir = Path(p("output_dir", "affordance_output/phase1", "executions.jsonl "
                                 "(append-only), primitives.json, table_i.md/.csv, "
                                 "figure5_*.png go here"))
        self.primitives_file = p("primitives_file", "", "publish these primitives at start "
                                 "('' = none until discovery)")
        self.discover_every = int(p("discover_every", 0, "also discover after every N stored "
                                    "executions (0 = on request only)", read_only=False,
                                    lo=0))
        self.write_report = bool(p("write_report", True, "write the Phase I report files "
                                   "after each discovery", read_only=False))
        behaviors = tuple(p("parent_behaviors", ("swing_hand",), "executions of these "
                            "behaviours are discovery input"))
        self.assembler = ExecutionAssembler(
            behaviors, buffer_seconds=float(p("buffer_seconds", 120.0, "[s] touch samples "
                                              "kept for assembling executions", lo=0.0)),
            finalize_timeout=float(p("finalize_timeout", 1.0, "[s stream time] wait for late "
                                     "samples after an execution ends", lo=0.0)))
        self.live = LiveParameters(self)
        self.live.config(self.discovery_config,
                         lambda c: setattr(self, "discovery_config", c))
        self.live.parameter("discover_every", self.discover_every, non_negative_int,
                            lambda v: setattr(self, "discover_every", v))
        self.live.parameter("write_report", self.write_report, bool,
                            lambda v: setattr(self, "write_report", v))

        self.executions = []  # ExecutionSeries, resumed from the dataset + new ones
        self.writer = None
        self.output_dir.mkdir(parents=True, exist_ok=True)
        dataset = self.output_dir / "executions.jsonl"
        try:
            self.writer = JsonlWriter(dataset, dataset_header(Phase1Config(), "graph"),
                                      match_keys=("format", "version"))
            if self.writer.existing:
                self.executions = load_phase1_dataset(dataset).executions()
                self.get_logger().info(f"resumed {len(self.executions)} executions from "
                                       f"{dataset}")
            log_problems(self, self.writer)
        except (DatasetError, OSError, ValueError) as exc:
            self.get_logger().error(f"executions dataset unusable, keeping them in memory "
                                    f"only: {exc}")
        self.dataset_path = dataset

        qos = stream_qos(1000)
        self.create_subscription(TouchSignal, "/tactile/signal", self.on_touch, qos)
        self.create_subscription(HandState, "/hand/state", self.on_hand, qos)
        self.create_subscription(BehaviorEvent, "/behaviors/events", self.on_event,
                                 stream_qos(100))
        self.pub = self.create_publisher(BehaviorPrimitiveArray, "/behaviors/primitives",
                                         latched_qos())
        self.create_service(RunDiscovery, "~/run_discovery", self.on_run_discovery)
        self.create_timer(0.5, self.on_poll)  # wall/ROS clock: finalise ended executions
        if self.primitives_file:
            try:
                self.publish(load_primitives(self.primitives_file), "file")
            except ValueError as exc:
                self.get_logger().error(str(exc))
        self.get_logger().info(f"primitive discovery ready: {len(self.executions)} executions, "
                               f"output {self.output_dir}")

    # ------------------------------------------------------------------ streams
    # (core.phase1.execution_feed: the same translation core.offline.sessions replays a
    # recording through)
    def on_touch(self, msg: TouchSignal) -> None:
        feed_touch(self.assembler, msg)

    def on_hand(self, msg: HandState) -> None:
        feed_hand_state(self.assembler, msg)

    def on_event(self, msg: BehaviorEvent) -> None:
        feed_event(self.assembler, msg)

    def on_poll(self, force: bool = False) -> None:
        for ex in self.assembler.poll(force=force):
            self.store(ex)
        while self.assembler.dropped:
            self.get_logger().warning(f"dropped {self.assembler.dropped.pop(0)}")

    def store(self, ex) -> None:
        s = ex.series
        self.executions.append(s)
        if self.writer is not None:
            try:
                self.writer.append(execution_record(ex))
            except OSError as exc:
                self.get_logger().error(f"cannot append to {self.dataset_path}: {exc}")
        self.get_logger().info(
            f"execution {s.execution_id} stored ({s.hand_state}, "
            f"V={float(s.parameters.get('V', 0.0)):.3f}, "
            f"{len(s.t)} samples, {ex.outcome}); {len(self.executions)} in all")
        if self.discover_every > 0 and len(self.executions) % self.discover_every == 0:
            self.discover()

    # ------------------------------------------------------------------ discovery
    def discover(self, executions=None, source: str = "live"):
        executions = self.executions if executions is None else executions
        primitives = discover_primitives(executions, self.discovery_config)
        self.publish(primitives, source)
        if self.write_report:
            try:
                write_discovery_outputs(primitives, executions, self.discovery_config,
                                        self.output_dir, source)
            except OSError as exc:
                self.get_logger().error(f"cannot write the Phase I report: {exc}")
        self.get_logger().info(f"discovered {len(primitives)} primitives from "
                               f"{len(executions)} executions ({source}):\n"
                               + table_report(primitives))
        return primitives

    def publish(self, primitives, source: str) -> None:
        msg = BehaviorPrimitiveArray(primitives=[primitive_to_msg(p) for p in primitives])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.get_logger().info(f"published {len(primitives)} primitives ({source}) on "
                               f"/behaviors/primitives")

    def on_run_discovery(self, request, response):
        try:
            if request.dataset:
                ds = log_problems(self, load_phase1_dataset(request.dataset))
                primitives = self.discover(ds.executions(), request.dataset)
            else:
                self.on_poll(force=True)  # executions that ended but wait for samples
                if not self.executions:
                    response.success, response.message = False, "no executions collected yet"
                    return response
                primitives = self.discover()
        except (DatasetError, ValueError, OSError) as exc:
            response.success, response.message = False, f"discovery failed: {exc}"
            self.get_logger().error(response.message)
            return response
        response.success = True
        response.message = f"{len(primitives)} primitives"
        response.primitives = [primitive_to_msg(p) for p in primitives]
        return response

    def close(self) -> None:
        self.on_poll(force=True)
        if self.writer is not None:
            self.writer.close()


def main(args=None) -> int:
    return run_node(PrimitiveDiscovery, args)


if __name__ == "__main__":
    sys.exit(main())
