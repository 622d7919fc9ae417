"""Learning offline from a recorded session: the Phase I and Phase II datasets rebuilt from the
recorded topics, then discovery and learning, with the same core calls as the live nodes.

Phase I: /tactile/signal, /hand/state and /behaviors/events go, in log-time order, through
core.phase1.execution_feed into an ExecutionAssembler configured like primitive_discovery (its
YAML), which is polled every `poll_period` of recording time as the node's timer polls it; every
assembled execution is appended to executions.jsonl as the node appends it, and discovery plus
the Table I / Figure 5 report run on all of them, as the node's ~/run_discovery does.

Phase II: every /relation_instances message becomes a RelationRecord (as affordance_learner
turns it into one), appended to relations.jsonl; learn_affordances on that file gives the model
and the Table II / III reports, as the learner's ~/train does.

Messages come in as (topic, log_time_ns, message) with duck-typed ROS message objects
(affordance_ros.tools.learn_from_bag deserializes them with rclpy), so this module needs no ROS.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.common import config as common_config
from affordance_ros.core.phase1.discovery import (
    DiscoveryConfig,
    ExecutionSeries,
    Primitive,
    discover_primitives,
)
from affordance_ros.core.phase1.execution_feed import (
    execution_record,
    feed_event,
    feed_hand_state,
    feed_touch,
    write_discovery_outputs,
)
from affordance_ros.core.phase1.execution_stream import ExecutionAssembler
from affordance_ros.core.phase1.exploration import Phase1Config, dataset_header
from affordance_ros.core.phase2.dataset import (
    DatasetError,
    RelationRecord,
    RelationWriter,
    read_relations,
)
from affordance_ros.core.phase2.learning import (
    LearningConfig,
    learn_affordances,
    write_reports,
)
from affordance_ros.core.recording.jsonl import JsonlWriter

PHASE1_TOPICS = ("/tactile/signal", "/hand/state", "/behaviors/events")
PHASE2_TOPICS = ("/relation_instances",)
PRIMITIVES_TOPIC = "/behaviors/primitives"

Log = Callable[[str], None]


class OfflineError(RuntimeError):
    """The recording cannot give the requested dataset (the message says why)."""


# -- configuration: the nodes' YAML files ------------------------------------------------------
def node_parameters(path: str | Path, node: str) -> dict:
    """The ros__parameters of `node` in a ROS 2 parameter file (nested groups stay dicts)."""
    try:
        return common_config.node_parameters(path, node)
    except ValueError as exc:
        raise OfflineError(str(exc)) from None


def config_from_parameters(config_cls, params: dict, strict: bool = False):
    """A config dataclass from parameter values (common.config's conversion). `strict`:
    unknown keys are errors; otherwise only the class's fields are taken (a node's file also
    holds the node's own settings)."""
    try:
        return common_config.config_from_dict(
            config_cls, params if strict else common_config.fields_of(config_cls, params))
    except (TypeError, ValueError) as exc:
        raise OfflineError(f"invalid {config_cls.__name__} settings: {exc}") from None


@dataclass(frozen=True)
class Phase1Settings:
    """What primitive_discovery reads from its parameters (config/primitive_discovery.yaml)."""

    discovery: DiscoveryConfig = field(default_factory=DiscoveryConfig)
    parent_behaviors: tuple[str, ...] = ("swing_hand",)
    buffer_seconds: float = 120.0
    finalize_timeout: float = 1.0

    @classmethod
    def from_yaml(cls, path: str | Path) -> Phase1Settings:
        p = node_parameters(path, "primitive_discovery")
        return cls(config_from_parameters(DiscoveryConfig, p),
                   tuple(p.get("parent_behaviors", cls.parent_behaviors)),
                   float(p.get("buffer_seconds", cls.buffer_seconds)),
                   float(p.get("finalize_timeout", cls.finalize_timeout)))


# -- message order -----------------------------------------------------------------------------
@dataclass
class OrderStats:
    messages: int = 0
    reordered: int = 0  # logged earlier than a message before them in the file (put back)
    late: int = 0  # arrived after the window had passed their log time (fed anyway, late)


def log_time_order(messages: Iterable[tuple[str, int, object]], window_ns: int = 2_000_000_000,
                   stats: OrderStats | None = None) -> Iterator[tuple[str, int, object]]:
    """Messages sorted by log time with a bounded buffer: the recorder writes them as they
    arrive, so the file order is log-time order up to small swaps between topics; holding
    `window_ns` of recording fixes those without loading the whole session."""
    stats = stats if stats is not None else OrderStats()
    heap: list = []
    counter = itertools.count()  # ties: file order
    released = latest = None
    for topic, t, msg in messages:
        stats.messages += 1
        if released is not None and t < released:
            stats.late += 1
        if latest is not None and t < latest:
            stats.reordered += 1
        latest = t if latest is None else max(latest, t)
        heapq.heappush(heap, (t, next(counter), topic, msg))
        while heap and heap[0][0] < t - window_ns:
            released, _, tp, m = heapq.heappop(heap)
            yield tp, released, m
    while heap:
        released, _, tp, m = heapq.heappop(heap)
        yield tp, released, m


# -- Phase I -----------------------------------------------------------------------------------
@dataclass
class Phase1Result:
    executions: list[ExecutionSeries]
    primitives: list[Primitive]
    dataset: Path
    dropped: list[str]  # executions the assembler could not assemble, with the reasons
    counts: dict[str, int]  # messages fed per topic
    unfinished: list[int]  # executions that never ended in the recording


def rebuild_phase1(messages: Iterable[tuple[str, int, object]], output_dir: str | Path,
                   settings: Phase1Settings | None = None, *, poll_period: float = 0.5,
                   source: str = "recording", log: Log = print) -> Phase1Result:
    """executions.jsonl, primitives.json, table_i.md/.csv and figure5_*.png in `output_dir`
    from the Phase I topics (log-time ordered: see log_time_order)."""
    cfg = settings or Phase1Settings()
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    dataset = out / "executions.jsonl"
    if dataset.exists():
        raise OfflineError(f"{dataset} exists: rebuilding appends nothing to an old dataset "
                           f"(remove it or choose another output directory)")
    assembler = ExecutionAssembler(cfg.parent_behaviors, buffer_seconds=cfg.buffer_seconds,
                                   finalize_timeout=cfg.finalize_timeout)
    feeders = {"/tactile/signal": feed_touch, "/hand/state": feed_hand_state,
               "/behaviors/events": feed_event}
    counts = dict.fromkeys(feeders, 0)
    executions: list[ExecutionSeries] = []
    dropped: list[str] = []
    period_ns = max(int(poll_period * 1e9), 1)  # <= 0: poll before every message
    next_poll = None
    writer = JsonlWriter(dataset, dataset_header(Phase1Config(), source),
                         match_keys=("format", "version"))

    def store(batch):
        for ex in batch:
            executions.append(ex.series)
            writer.append(execution_record(ex))
            s = ex.series
            log(f"execution {s.execution_id} assembled ({s.hand_state}, "
                f"V={float(s.parameters.get('V', 0.0)):.3f}, {len(s.t)} samples, "
                f"{ex.outcome}); {len(executions)} in all")
        while assembler.dropped:
            dropped.append(assembler.dropped.pop(0))
            log(f"warning: dropped {dropped[-1]}")

    try:
        for topic, t, msg in messages:
            feed = feeders.get(topic)
            if feed is None:
                continue
            # the node's timer fires between callbacks: poll before the message that crosses
            # the next period boundary of recording time
            if next_poll is None:
                next_poll = t + period_ns
            elif t >= next_poll:
                store(assembler.poll())
                next_poll += period_ns * ((t - next_poll) // period_ns + 1)
            feed(assembler, msg)
            counts[topic] += 1
        store(assembler.poll(force=True))  # as the node's ~/run_discovery and close() do
    finally:
        writer.close()
    unfinished = assembler.pending_ids()
    if not executions:
        raise OfflineError("no execution could be assembled from the recording (messages: "
                           + ", ".join(f"{k} {v}" for k, v in counts.items()) + ")")
    primitives = discover_primitives(executions, cfg.discovery)
    write_discovery_outputs(primitives, executions, cfg.discovery, out, source)
    return Phase1Result(executions, primitives, dataset, dropped, counts, unfinished)


def primitive_key(p: Primitive) -> tuple:
    return (p.hand_state, p.initial_touch, p.final_touch, p.reflex, p.direction)


def compare_primitives(a: list[Primitive], b: list[Primitive]) -> dict:
    """Signatures only in a / only in b, and the largest quartile-range difference [m/s]
    (initial, final, parent speed) over the signatures both hold."""
    ka, kb = {primitive_key(p): p for p in a}, {primitive_key(p): p for p in b}
    worst = 0.0
    for k in set(ka) & set(kb):
        for name in ("initial_velocity", "final_velocity", "parent_speed"):
            diff = np.abs(np.subtract(getattr(ka[k], name), getattr(kb[k], name)))
            worst = max(worst, float(np.max(diff)))
    return {"only_a": sorted(set(ka) - set(kb)), "only_b": sorted(set(kb) - set(ka)),
            "common": len(set(ka) & set(kb)), "max_quartile_difference": worst}


# -- Phase II ----------------------------------------------------------------------------------
def relation_record(msg):
    """A RelationInstance message -> RelationRecord, as affordance_learner.on_relation does."""

    return RelationRecord(trial=int(msg.trial_id), behavior=msg.behavior,
                          alpha=list(msg.parameters), features_before=list(msg.features_before),
                          features_after=list(msg.features_after), effect=list(msg.effect),
                          shape=msg.object_shape, dimensions=list(msg.object_dimensions))


@dataclass
class Phase2Result:
    dataset: Path
    instances: int
    rejected: list[str]
    duplicate_trials: list[int]
    learning: object | None = None  # LearningResult
    model: Path | None = None
    reports: dict = field(default_factory=dict)
    seconds: float = 0.0


def rebuild_relations(messages: Iterable[tuple[str, int, object]], output_dir: str | Path,
                      source: str = "recording", log: Log = print) -> Phase2Result:
    """relations.jsonl in `output_dir` from the /relation_instances messages."""

    out = Path(output_dir)
    dataset = out / "relations.jsonl"
    if dataset.exists():
        raise OfflineError(f"{dataset} exists (remove it or choose another output directory)")
    rejected, seen, dup = [], set(), []
    n = 0
    with RelationWriter(dataset, source=source) as writer:
        for topic, _, msg in messages:
            if topic not in PHASE2_TOPICS:
                continue
            try:
                writer.append(relation_record(msg))
            except DatasetError as exc:
                rejected.append(f"relation instance {msg.trial_id}: {exc}")
                log(f"warning: rejected {rejected[-1]}")
                continue
            n += 1
            if msg.trial_id in seen:
                dup.append(int(msg.trial_id))
            seen.add(msg.trial_id)
            if n % 500 == 0:
                log(f"{n} relation instances")
    if dup:
        log(f"warning: {len(dup)} trial ids occur more than once (kept every instance, as the "
            f"learner does): {sorted(set(dup))[:10]}")
    return Phase2Result(dataset, n, rejected, dup)


def learn_relations(result: Phase2Result, output_dir: str | Path, config=None,
                    behavior: str | None = None, log: Log = print) -> Phase2Result:
    """learn_affordances on the rebuilt dataset: model.npz and reports/ in `output_dir`."""

    out = Path(output_dir)
    data = read_relations(result.dataset)
    for problem in data.problems:
        log(f"warning: {problem}")
    t0 = time.perf_counter()
    learned = learn_affordances(data, config or LearningConfig(), behavior,
                                str(result.dataset))
    result.seconds = time.perf_counter() - t0
    result.learning = learned
    result.model = out / "model.npz"
    learned.model.save(result.model)
    result.reports = write_reports(learned, out / "reports")
    return result
