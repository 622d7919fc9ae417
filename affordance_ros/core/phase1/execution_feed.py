"""Phase I stream messages -> ExecutionAssembler -> executions dataset; discovery outputs.

The translation primitive_discovery does live and core.offline.sessions does from a recording,
kept in one place so both hand the assembler and discovery the same values. Messages are duck-typed
(the fields of affordance_interfaces TouchSignal / HandState / BehaviorEvent), so this module
needs no rclpy.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from affordance_ros.core.phase1.discovery import (
    DiscoveryConfig,
    ExecutionSeries,
    Primitive,
    save_primitives,
)
from affordance_ros.core.phase1.execution_stream import AssembledExecution, ExecutionAssembler
from affordance_ros.core.phase1.exploration import TrialSpec, execution_record_dict
from affordance_ros.core.phase1.report import write_phase1_report

# affordance_interfaces/msg/BehaviorEvent constants
EVENT_STARTED = 0
END_EVENTS = {3: "succeeded", 4: "canceled", 5: "failed"}  # SUCCEEDED, CANCELED, FAILED


def stamp_seconds(stamp) -> float:
    """builtin_interfaces/Time -> s; the same arithmetic as nodes.common.stamp_to_sec."""
    return stamp.sec + stamp.nanosec * 1e-9


def feed_touch(assembler: ExecutionAssembler, msg) -> None:
    """A /tactile/signal TouchSignal."""
    assembler.on_touch(stamp_seconds(msg.header.stamp), msg.raw, msg.convolved, msg.binary,
                       msg.touch_state)


def feed_hand_state(assembler: ExecutionAssembler, msg) -> None:
    """A /hand/state HandState."""
    assembler.on_hand_state(stamp_seconds(msg.header.stamp), msg.execution_id, msg.speed,
                            msg.direction, msg.reflex_enabled)


def feed_event(assembler: ExecutionAssembler, msg) -> None:
    """A /behaviors/events BehaviorEvent (phase changes and the like are not needed)."""
    if msg.event == EVENT_STARTED:
        assembler.on_started(msg.execution_id, msg.behavior, msg.parameters, msg.hand_clenched)
    elif msg.event in END_EVENTS:
        assembler.on_ended(msg.execution_id, stamp_seconds(msg.header.stamp),
                           END_EVENTS[msg.event])


def execution_spec(series: ExecutionSeries) -> TrialSpec:
    """The dataset's trial description of an execution seen on the graph (id as index)."""
    return TrialSpec(series.hand_state, int(series.execution_id),
                     float(series.parameters.get("V", 0.0)),
                     float(series.parameters.get("alpha", 0.0)), False, -1.0, 0)


def execution_record(ex: AssembledExecution) -> dict:
    """One executions.jsonl line for an assembled execution."""
    return execution_record_dict(execution_spec(ex.series), ex.series, raw=ex.raw,
                                 convolved=ex.convolved, touch_state=ex.touch_state,
                                 outcome={"result": ex.outcome})


def write_discovery_outputs(primitives: list[Primitive], executions: list[ExecutionSeries],
                            config: DiscoveryConfig, output_dir: str | Path, source: str) -> None:
    """primitives.json, Table I and Figure 5 in `output_dir` (OSError propagates)."""
    out = Path(output_dir)
    save_primitives(primitives, out / "primitives.json",
                    {"source": source, "executions": len(executions),
                     "discovery": asdict(config)})
    write_phase1_report(primitives, executions, out, config)
