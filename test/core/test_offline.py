"""core.offline.sessions / core.phase1.execution_feed without ROS: log-time ordering, the nodes'
YAML settings, and a replayed synthetic stream assembled as the assembler assembles it when fed
directly."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
import pytest

from affordance_ros.core.offline.sessions import (
    OfflineError,
    OrderStats,
    Phase1Settings,
    config_from_parameters,
    log_time_order,
    node_parameters,
    rebuild_phase1,
)
from affordance_ros.core.phase1.discovery import DiscoveryConfig
from affordance_ros.core.phase1.execution_feed import END_EVENTS, EVENT_STARTED
from affordance_ros.core.phase1.exploration import load_phase1_dataset
from affordance_ros.core.phase2.learning import LearningConfig

CONFIG = Path(__file__).resolve().parents[2] / "config"


def test_log_time_order_fixes_small_swaps_and_keeps_ties_in_file_order():
    msgs = [("a", 10, 1), ("b", 5, 2), ("a", 20, 3), ("b", 20, 4), ("a", 15, 5), ("a", 40, 6)]
    stats = OrderStats()
    out = list(log_time_order(msgs, window_ns=100, stats=stats))
    assert [t for _, t, _ in out] == [5, 10, 15, 20, 20, 40]
    assert [m for *_, m in out] == [2, 1, 5, 3, 4, 6]
    assert stats.messages == 6 and stats.reordered == 2 and stats.late == 0
    # a window shorter than the swap: the late message still comes out, counted as late
    stats = OrderStats()
    out = list(log_time_order([("a", 0, 1), ("a", 50, 2), ("a", 60, 3), ("a", 10, 4)],
                              window_ns=5, stats=stats))
    assert [m for *_, m in out] == [1, 2, 4, 3] and stats.late == 1


def test_settings_come_from_the_nodes_yaml_files():
    s = Phase1Settings.from_yaml(CONFIG / "primitive_discovery.yaml")
    assert s.discovery == DiscoveryConfig()  # the YAML mirrors the core defaults
    assert s.parent_behaviors == ("swing_hand",) and s.finalize_timeout == 1.0
    learning = node_parameters(CONFIG / "affordance_learner.yaml", "affordance_learner")
    cfg = config_from_parameters(LearningConfig, learning["learning"], strict=True)
    assert cfg == LearningConfig()
    with pytest.raises(OfflineError, match="unknown LearningConfig setting.*bogus"):
        config_from_parameters(LearningConfig, {"bogus": 1}, strict=True)
    with pytest.raises(OfflineError, match="no ros__parameters for nobody"):
        node_parameters(CONFIG / "affordance_learner.yaml", "nobody")


def test_event_constants_match_the_message():
    msg = pytest.importorskip("affordance_interfaces.msg")
    e = msg.BehaviorEvent
    assert EVENT_STARTED == e.STARTED
    assert END_EVENTS == {e.SUCCEEDED: "succeeded", e.CANCELED: "canceled", e.FAILED: "failed"}


def stamp(t):
    sec = int(t)
    return NS(sec=sec, nanosec=int(round((t - sec) * 1e9)))


def synthetic_stream(n_exec=4, rate=1000.0):
    """Messages of n_exec swings at `rate` Hz: touch pulses in the middle of each swing; the
    end event is logged before the last hand-state sample (it can overtake it on the graph)."""
    out = []
    t = 1.0
    for k in range(1, n_exec + 1):
        eid = 100 + k
        log = int(t * 1e9)
        out.append(("/behaviors/events", log, NS(header=NS(stamp=stamp(t)), execution_id=eid,
                                                  behavior="swing_hand", parameters=[0.1 * k, 0.0],
                                                  hand_clenched=False, event=EVENT_STARTED)))
        n = 800
        for i in range(n):
            ti = t + i / rate
            out.append(("/tactile/signal", int(ti * 1e9) + 30_000, NS(
                header=NS(stamp=stamp(ti)), raw=0.5 if 300 < i < 500 else 0.0, convolved=0.0,
                binary=300 < i < 500, touch_state=0)))
            hand = ("/hand/state", int(ti * 1e9) + 10_000, NS(
                header=NS(stamp=stamp(ti)), execution_id=eid, speed=0.1 * k * np.sin(i / n * 3),
                direction=1 if i < n // 2 else 2, reflex_enabled=True))
            if i == n - 1:
                out.append(("/behaviors/events", int(ti * 1e9) + 5_000, NS(
                    header=NS(stamp=stamp(ti)), execution_id=eid, behavior="swing_hand",
                    parameters=[0.1 * k, 0.0], hand_clenched=False, event=3)))
            out.append(hand)
        t += n / rate + 0.5  # idle between swings
    return out


def test_rebuild_phase1_writes_the_dataset_and_the_report(tmp_path):
    stream = synthetic_stream()
    shuffled = stream[:]
    shuffled[10], shuffled[11] = shuffled[11], shuffled[10]  # file order != log-time order
    lines = []
    res = rebuild_phase1(log_time_order(shuffled), tmp_path, log=lines.append)
    assert len(res.executions) == 4 and not res.dropped and not res.unfinished
    assert res.counts["/tactile/signal"] == 3200
    assert all(len(s.t) == 800 for s in res.executions)
    ds = load_phase1_dataset(tmp_path / "executions.jsonl")
    assert sorted(r["index"] for r in ds.records) == [101, 102, 103, 104]
    assert ds.records[0]["outcome"] == {"result": "succeeded"}
    assert (tmp_path / "primitives.json").exists() and (tmp_path / "table_i.md").exists()
    assert any("execution 104 assembled" in line for line in lines)
    with pytest.raises(OfflineError, match="exists"):
        rebuild_phase1(iter(stream), tmp_path, log=lines.append)


def test_rebuild_phase1_without_executions_says_what_it_saw(tmp_path):
    stream = [m for m in synthetic_stream(1) if m[0] == "/tactile/signal"]
    with pytest.raises(OfflineError, match="/tactile/signal 800, /hand/state 0"):
        rebuild_phase1(iter(stream), tmp_path, log=lambda s: None)
