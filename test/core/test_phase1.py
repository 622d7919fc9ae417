"""Phase I exploration core: seeded trials, the append-only dataset, stream assembly, primitive
planning, and a batch run on the real PyBullet cell that finds the paper's Table I."""

import json

import numpy as np
import pytest

from affordance_ros.core.motion.goals import swing_disable_time
from affordance_ros.core.perception.tactile import TouchState
from affordance_ros.core.phase1.discovery import (
    TABLE_I_OPEN,
    ExecutionSeries,
    discover_primitives,
)
from affordance_ros.core.phase1.execution_stream import ExecutionAssembler
from affordance_ros.core.phase1.exploration import (
    Phase1Config,
    load_phase1_dataset,
    run_phase1_batch,
    trial_spec,
    trial_specs,
)
from affordance_ros.core.recording.jsonl import DatasetError, JsonlWriter, read_jsonl

FMT = "test/format"


# --- append-only dataset --------------------------------------------------------------------

def test_jsonl_survives_a_torn_last_line_and_resumes(tmp_path):
    path = tmp_path / "d.jsonl"
    with JsonlWriter(path, {"format": FMT, "config": {"a": 1}}) as w:
        w.append({"i": 0})
        w.append({"i": 1})
    with open(path, "a") as f:
        f.write('{"i": 2, "x": [1, 2')  # the process died mid-write
    contents = read_jsonl(path, FMT)
    assert [r["i"] for r in contents.records] == [0, 1]
    assert contents.torn_tail and "incomplete last line" in contents.problems[0]
    with JsonlWriter(path, {"format": FMT, "config": {"a": 1}}) as w:  # resume
        assert [r["i"] for r in w.existing] == [0, 1]
        w.append({"i": 2})
    contents = read_jsonl(path, FMT)
    assert [r["i"] for r in contents.records] == [0, 1, 2] and not contents.torn_tail


def test_jsonl_refuses_other_settings_formats_and_corruption(tmp_path):
    path = tmp_path / "d.jsonl"
    JsonlWriter(path, {"format": FMT, "config": {"a": 1}}).close()
    with pytest.raises(DatasetError, match="different settings.*config"):
        JsonlWriter(path, {"format": FMT, "config": {"a": 2}})
    with pytest.raises(DatasetError, match="is not a other/format dataset"):
        read_jsonl(path, "other/format")
    path.write_text('{"format": "test/format"}\n{"i": 0}\nnot json\n{"i": 1}\n')
    with pytest.raises(DatasetError, match="line 3 is corrupt"):
        read_jsonl(path, FMT)
    (tmp_path / "empty.jsonl").write_text("")
    with pytest.raises(DatasetError, match="empty"):
        read_jsonl(tmp_path / "empty.jsonl", FMT)


# --- trials ---------------------------------------------------------------------------------

def test_trial_specs_are_a_pure_function_of_seed_hand_and_index():
    cfg = Phase1Config(seed=3, open_trials=200, clenched_trials=50)
    specs = trial_specs(cfg)
    assert len(specs) == 250 and specs[0].hand_state == "open"
    assert specs[200].hand_state == "clenched" and specs[200].index == 0
    assert trial_spec(cfg, "open", 17) == specs[17]
    assert trial_spec(Phase1Config(seed=4), "open", 17) != specs[17]
    speeds = np.array([s.speed for s in specs])
    assert 0 <= speeds.min() and speeds.max() <= 0.70 and 0.25 < speeds.mean() < 0.45
    disabled = [s for s in specs if s.disable_reflex]
    assert 0.2 < len(disabled) / len(specs) < 0.4  # p = 0.3
    assert all(0 <= s.disable_fraction <= 1 for s in disabled)
    assert all(s.disable_fraction == -1.0 for s in specs if not s.disable_reflex)
    assert len({s.execution_id for s in specs}) == 250


def test_swing_disable_time_spans_reach_start_to_withdraw_end():
    from affordance_ros.core.motion import Direction, Phase

    phases = [Phase("prepare", 0, 2, Direction.NONE), Phase("reach", 2, 3, Direction(1)),
              Phase("withdraw", 3, 5, Direction(2)), Phase("hold", 5, 5.5, Direction.NONE)]
    assert swing_disable_time(phases, 0.0) == 2.0
    assert swing_disable_time(phases, 0.75) == 4.25
    assert swing_disable_time(phases, 1.0) == 5.0
    assert swing_disable_time(phases, -1.0) == -1.0


# --- stream assembly (what primitive_discovery does with the DDS streams) --------------------

def test_assembler_pairs_touch_samples_with_the_latest_hand_state():
    a = ExecutionAssembler(finalize_timeout=1.0, min_samples=5)
    a.on_started(5, "swing_hand", [0.1, 0.0], False)
    t_touch = 100 + np.arange(60) / 240.0
    for k, t in enumerate(t_touch[:40]):
        a.on_touch(t, 0.1, 0.05, 20 <= k < 40, int(TouchState.ON) if 20 <= k < 40 else 0)
    t_hand = 100.001 + np.arange(24) / 60.0 * 0.5  # 120 Hz hand state, offset in time
    for k, t in enumerate(t_hand[:22]):
        a.on_hand_state(t, 5, 0.01 * k, 1 if k < 12 else 2, k < 18)
    a.on_ended(5, t_hand[-1] + 0.001, "succeeded")
    assert a.poll() == []  # the touch stream has not passed the execution's end yet
    for t in t_touch[40:]:
        a.on_touch(t, 0, 0, False, 0)
    # the end event and the touch stream overtook the last hand-state samples: wait for them
    assert a.poll() == []
    for k, t in enumerate(t_hand[22:], start=22):
        a.on_hand_state(t, 5, 0.01 * k, 2, False)
    assert a.poll() == []  # nothing says these were the last ones yet
    a.on_hand_state(t_hand[-1] + 0.5 / 60, 0, 0.0, 0, True)  # idle: the hand stream moved on
    (ex,) = a.poll()
    s = ex.series
    inside = t_touch[(t_touch >= t_hand[0]) & (t_touch <= t_hand[-1])]
    assert len(s.t) == len(inside) and s.t[0] == 0.0
    k = np.searchsorted(t_hand, inside, side="right") - 1
    np.testing.assert_allclose(s.speed, 0.01 * k)
    assert list(s.direction) == [1 if i < 12 else 2 for i in k]
    assert s.parameters == {"V": 0.1, "alpha": 0.0} and s.hand_state == "open"
    assert ex.outcome == "succeeded" and a.pending_ids() == []


def test_assembler_ignores_other_behaviours_and_reports_unusable_executions():
    a = ExecutionAssembler(min_samples=5)
    a.on_started(1, "open_off_on_reflex_towards_object", [0.0], False)  # a primitive
    a.on_hand_state(1.0, 1, 0.1, 1, True)
    a.on_hand_state(1.1, 1, 0.1, 1, True)
    a.on_ended(1, 1.1, "succeeded")
    a.on_hand_state(2.0, 2, 0.1, 1, True)  # no start event seen (node started late)
    a.on_hand_state(2.1, 2, 0.1, 1, True)
    a.on_ended(2, 2.1, "succeeded")
    assert a.poll(force=True) == []
    assert a.dropped == ["execution 2: no start event seen"]


# --- primitive planning ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def kinematics():
    from affordance_ros.core.motion import ArmKinematics

    with ArmKinematics.from_sim_config() as kin:
        yield kin


def _primitive(direction, reflex=True, final="on", v=0.1):
    from affordance_ros.core.phase1.discovery import Primitive

    return Primitive("p", "open", "off", final, reflex, direction, (0, 0), (0, 0), 5, 5,
                     "", (v * 0.5, v * 1.5), v)


def test_towards_object_primitive_is_the_reach_then_hold(kinematics):
    from affordance_ros.core.motion import plan_swing_hand
    from affordance_ros.core.motion.primitives import plan_primitive

    plan = plan_primitive(kinematics, _primitive("towards_object"), alpha=0.0)
    full = plan_swing_hand(kinematics, 0.1, 0.0)
    assert [p.name for p in plan.phases] == ["prepare", "reach", "hold"]
    assert plan.phase("reach").end == pytest.approx(full.phase("reach").end)
    np.testing.assert_allclose(plan.palm_positions[-1], full.waypoints["through"], atol=0.005)
    assert plan.behavior == "p" and plan.reflex_disable_time == -1.0
    assert plan.speed == 0.1  # the median V of the executions it was found in
    no_reflex = plan_primitive(kinematics, _primitive("towards_object", reflex=False))
    assert no_reflex.reflex_disable_time == 0.0
    faster = plan_primitive(kinematics, _primitive("towards_object"), speed=0.4)
    assert faster.phase("reach").duration < plan.phase("reach").duration


def test_towards_self_primitive_withdraws_from_where_the_palm_is(kinematics):
    from affordance_ros.core.motion import MotionConfig, plan_swing_hand
    from affordance_ros.core.motion.primitives import plan_primitive

    cfg = MotionConfig()
    full = plan_swing_hand(kinematics, 0.1, 0.0)
    q = full.configurations["through"]
    plan = plan_primitive(kinematics, _primitive("towards_self"), 0.0,
                          start_configuration=q)
    assert [p.name for p in plan.phases] == ["withdraw", "hold"]
    p0 = np.asarray(kinematics.forward_kinematics(q)[0])
    moved = plan.palm_positions[-1] - p0
    np.testing.assert_allclose(moved, [-cfg.withdraw_distance, 0, cfg.withdraw_lift], atol=0.005)


# --- the batch mode on the real simulated cell ---------------------------------------------

def test_batch_resume_and_worker_count_do_not_change_the_records(tmp_path):
    cfg = Phase1Config(seed=11, open_trials=3, clenched_trials=1)
    one = tmp_path / "one.jsonl"
    first = run_phase1_batch(cfg, one, workers=1, specs=trial_specs(cfg)[:2])
    assert (first.executed, first.skipped) == (2, 0)
    resumed = run_phase1_batch(cfg, one, workers=1)
    assert (resumed.executed, resumed.skipped) == (2, 2)
    two = tmp_path / "two.jsonl"
    run_phase1_batch(cfg, two, workers=2)

    def records(path):
        rows = read_jsonl(path, "affordance_ros/phase1_executions").records
        return sorted(json.dumps(r, sort_keys=True) for r in rows)

    assert records(one) == records(two)
    ds = load_phase1_dataset(one)
    assert [e.execution_id for e in ds.executions()] == [1, 2, 3, 100001]
    assert isinstance(ds.executions()[0], ExecutionSeries)
    with pytest.raises(DatasetError, match="different settings"):
        run_phase1_batch(Phase1Config(seed=12, open_trials=3, clenched_trials=1), one)


@pytest.mark.sim
def test_batch_phase1_discovers_the_table_i_signatures(phase1_batch_run):
    """The session's Phase I batch (80 open + 30 clenched instead of 300 + 100, the reflex
    disabled in more trials to keep release frequent enough) on the PyBullet cell."""
    ds = load_phase1_dataset(phase1_batch_run / "executions.jsonl")
    assert ds.config == Phase1Config(seed=1, open_trials=80, clenched_trials=30,
                                     reflex_disable_probability=0.4)
    assert len(ds.records) == 110
    prims = discover_primitives(ds.executions())
    found = {(p.initial_touch, p.final_touch, p.reflex, p.direction): p
             for p in prims if p.hand_state == "open"}
    missing = {k: v for k, v in TABLE_I_OPEN.items() if v not in found}
    assert not missing, f"missing {missing}; found {sorted(found)}"
    grasp, hit = found[TABLE_I_OPEN["grasp"]], found[TABLE_I_OPEN["hit"]]
    assert grasp.final_velocity[1] < hit.final_velocity[0]  # grasp's range lies below hit's
    assert grasp.parent_speed_median < 0.22 < hit.parent_speed_median  # V* ~ 0.22 m/s
    clenched = {(p.initial_touch, p.final_touch, p.direction)
                for p in prims if p.hand_state == "clenched"}
    assert ("off", "onf", "towards_object") in clenched  # tap
    assert ("off", "on", "towards_object") in clenched  # drag (pushing the object)
    assert ("off", "off", "towards_self") in clenched  # move-hand
    assert not any(p.hand_state == "clenched" and p.label == "grasp" for p in prims)


@pytest.mark.sim
def test_a_teleported_prepare_gives_the_executions_of_the_full_trial(kinematics):
    """teleport_prepare (batch mode) skips the ~1.5 s move to the swing's start pose: the
    same seeded trials then feel the same touches (a brief extra or missing bounce at most),
    end in the same touch state with the object where the full trial left it, and trigger
    or disable the reflex in the same trials at the same moments of the swing. A disabled
    reflex's moment comes from the one plan the trial executes."""
    from affordance_ros.core.motion.config import MotionConfig
    from affordance_ros.core.motion.swing_hand import plan_swing_hand
    from affordance_ros.core.phase1.exploration import run_isolated_trial

    full_cfg = Phase1Config(seed=0, teleport_prepare=False)
    fast_cfg = Phase1Config(seed=0, teleport_prepare=True)
    specs = trial_specs(full_cfg)
    specs = specs[:4] + [s for s in specs if s.hand_state == "clenched"][:4]
    assert any(s.disable_reflex for s in specs) and any(not s.disable_reflex for s in specs)
    same_segments = 0
    for spec in specs:
        full = run_isolated_trial(spec, config=full_cfg)
        fast = run_isolated_trial(spec, config=fast_cfg)
        a, b = full["outcome"], fast["outcome"]
        same_segments += a["touch_segments"] == b["touch_segments"]
        assert a["touch_segments"][-1] == b["touch_segments"][-1]
        assert a["object_status"] == b["object_status"]
        np.testing.assert_allclose(a["object_displacement"], b["object_displacement"],
                                   atol=0.02)
        plan = plan_swing_hand(kinematics, spec.speed, spec.alpha,
                               spec.hand_state == "clenched", config=MotionConfig())
        prepare = plan.phase("reach").start  # what the teleported trial leaves out
        for key in ("reflex_triggered_at", "reflex_disabled_at"):
            assert (a[key] is None) == (b[key] is None), (spec, key)
            if a[key] is not None:
                assert a[key] - b[key] == pytest.approx(prepare, abs=0.01)
        if spec.disable_reflex and spec.hand_state == "open":  # a fist has no reflex
            assert a["reflex_disabled_at"] == pytest.approx(  # within one physics step
                swing_disable_time(plan.phases, spec.disable_fraction), abs=1 / 240 + 1e-9)
    assert same_segments >= 6, same_segments
