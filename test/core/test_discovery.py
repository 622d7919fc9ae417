"""Primitive discovery on hand-built executions with known segment structure."""

import numpy as np
import pytest

from affordance_ros.core.perception.tactile import TouchState
from affordance_ros.core.phase1.discovery import (
    TOWARDS_OBJECT,
    TOWARDS_SELF,
    DiscoveryConfig,
    ExecutionSeries,
    discover_primitives,
    load_primitives,
    save_primitives,
    segment_execution,
    table_report,
)

RATE = 240.0


def execution(eid, touch=(), reflex_off_at=None, hand="open", speed_scale=1.0, dur=2.0):
    """Reach for 1 s (towards the object), withdraw for 1 s; touch = [(t0, t1), ...]."""
    t = np.arange(int(dur * RATE)) / RATE
    direction = np.where(t < 1.0, TOWARDS_OBJECT, TOWARDS_SELF)
    speed = speed_scale * np.abs(np.sin(np.pi * t))  # 0 at the ends and at the reversal
    binary = np.zeros(t.size, bool)
    for t0, t1 in touch:
        binary[(t >= t0) & (t < t1)] = True
    reflex = np.ones(t.size, bool) if reflex_off_at is None else t < reflex_off_at
    return ExecutionSeries(eid, hand, t, speed, direction, binary, reflex, {"V": speed_scale})


def sig(seg):
    return (seg.initial_touch.name, seg.final_touch.name, seg.reflex,
            {1: "obj", 2: "self"}[seg.direction])


def test_grasp_and_carry():
    segs = segment_execution(execution(1, touch=[(1.0, 9.0)]))
    assert [sig(s) for s in segs] == [("OFF", "ON", True, "obj"), ("ON", "ON", True, "self")]
    assert segs[0].t_end == pytest.approx(1.0 - 1 / RATE)
    assert segs[1].start == 240


def test_hit_is_off_onf_then_move_hand():
    segs = segment_execution(execution(2, touch=[(0.9, 0.95)]))
    assert [sig(s) for s in segs] == [
        ("OFF", "ONF", True, "obj"), ("ONF", "OFF", True, "obj"),
        ("OFF", "OFF", True, "obj"), ("OFF", "OFF", True, "self")]
    assert segs[1].t_end - segs[1].t_start < DiscoveryConfig().onf_duration


def test_reversal_right_after_a_touch_change_is_not_a_separate_segment():
    # touch ends 2 samples before the reversal: the 2-sample sliver is merged away
    segs = segment_execution(execution(3, touch=[(0.5, 1.0 - 2 / RATE)]))
    assert [sig(s) for s in segs][-1] == ("OFF", "OFF", True, "self")
    assert all(s.end - s.start >= 3 for s in segs[1:])


def test_release_when_the_reflex_is_disabled():
    segs = segment_execution(execution(4, touch=[(1.0, 1.5)], reflex_off_at=1.3))
    assert [sig(s) for s in segs] == [
        ("OFF", "ON", True, "obj"), ("ON", "ON", True, "self"), ("ON", "OFF", False, "self"),
        ("OFF", "OFF", False, "self")]
    assert segs[2].t_start == pytest.approx(1.3, abs=1 / RATE)


def test_grouping_quartiles_and_noise_filter():
    rng = np.random.default_rng(0)
    runs = [execution(i, touch=[(1.0, 9.0)], speed_scale=s)
            for i, s in enumerate(rng.uniform(0.05, 0.2, 40))]
    runs += [execution(100 + i, touch=[(0.9, 0.95)], speed_scale=s)
             for i, s in enumerate(rng.uniform(0.4, 0.7, 40))]
    runs.append(execution(999, touch=[(0.2, 0.6)]))  # one odd execution: off->on early...
    prims = {p.name: p for p in discover_primitives(runs)}
    grasp = prims["open_off_on_reflex_towards_object"]
    hit = prims["open_off_onf_reflex_towards_object"]
    assert grasp.label == "grasp" and hit.label == "hit"
    assert prims["open_on_on_reflex_towards_self"].label == "carry"
    assert prims["open_off_off_reflex_towards_self"].label == "move-hand-2"
    # final speed at contact: |sin(pi t)| x scale; the grasp's range lies below the hit's
    assert grasp.final_velocity[1] < hit.final_velocity[0]
    finals = [abs(np.sin(np.pi * (1.0 - 1 / RATE))) * r.parameters["V"] for r in runs[:40]]
    finals.append(np.sin(np.pi * (0.2 - 1 / RATE)))  # the odd execution touches at 0.2 s
    assert grasp.final_velocity == pytest.approx(tuple(np.percentile(finals, [25, 75])))
    assert grasp.execution_count == 41  # the odd one also grasps...
    # ...but its on->off towards the object happens once: below min_group_count, dropped
    assert "open_on_off_reflex_towards_object" not in prims


def test_primitives_file_round_trip_and_report(tmp_path):
    runs = [execution(i, touch=[(1.0, 9.0)], speed_scale=0.1 + 0.01 * i) for i in range(5)]
    prims = discover_primitives(runs)
    path = tmp_path / "primitives.json"
    save_primitives(prims, path, {"seed": 1})
    assert load_primitives(path) == prims
    report = table_report(prims)
    assert "| grasp | open | off->on |" in report
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not an affordance_ros primitives file"):
        load_primitives(tmp_path / "bad.json")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(ValueError, match="cannot read"):
        load_primitives(tmp_path / "broken.json")


def test_series_validation():
    with pytest.raises(ValueError, match="hand_state"):
        execution(1, hand="fist")
    ex = execution(1)
    with pytest.raises(ValueError, match="not increasing"):
        ExecutionSeries(1, "open", ex.t[::-1], ex.speed, ex.direction, ex.binary, ex.reflex)
    assert ExecutionSeries.from_dict(ex.to_dict()).to_dict() == ex.to_dict()
    assert TouchState.ONF == 2
