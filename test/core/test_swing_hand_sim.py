"""swing-hand + palmar grasp reflex: plan, reflex, and the paper's Figure 2 outcomes in the sim.

The qualitative outcomes on the default small object (5 x 5 x 7 cm box, 0.2 kg), each over
three seeds (object start pose jittered per seed), asserted from ground truth and the touch
signal: slow open hand -> grasp and carry; fast -> hit (brief ONF touch, knocked away);
reflex disabled on the way back -> release; clenched fist -> tapped / pushed, never grasped.
"""

import copy
from pathlib import Path

import numpy as np
import pytest

from affordance_ros.core.cell.hand import FIST, HAND_JOINT_NAMES, hand_vector
from affordance_ros.core.motion import (
    Direction,
    GraspReflex,
    MotionConfig,
    PlanningError,
    plan_swing_hand,
)
from affordance_ros.core.motion.execution import run_swing_hand_trial
from affordance_ros.core.perception.tactile import TouchPerception, TouchSample, TouchState
from affordance_ros.core.sim.cell import SimCell

ROOT = Path(__file__).resolve().parents[2]
SEEDS = (0, 1, 2)
SLOW, FAST = 0.1, 0.7  # [m/s]; the grasp/hit threshold is ~0.22 m/s


CELL_SEED = 5  # of the module's simulated cell (conftest: cell)


# ------------------------------------------------------------------ config
def test_yaml_equals_defaults_and_rejects_unknown_keys():
    path = ROOT / "config" / "motion_controller.yaml"
    assert MotionConfig.from_yaml(path) == MotionConfig()
    import yaml

    params = yaml.safe_load(path.read_text())["motion_controller"]["ros__parameters"]
    assert params == MotionConfig().to_dict()  # same names, same order-free values
    with pytest.raises(ValueError, match="unknown MotionConfig setting"):
        MotionConfig.from_dict({"closing_sped": 1.0})
    with pytest.raises(ValueError):
        MotionConfig.from_dict({"closing_speed": 0.0})
    with pytest.raises(ValueError, match="expected 7"):
        MotionConfig.from_dict({"rest_pose": [0.0] * 6})
    assert MotionConfig.from_dict(MotionConfig().to_dict()) == MotionConfig()


# ------------------------------------------------------------------ plan (no physics)
def test_plan_speed_phases_and_straight_reach(cell):
    kin = cell.kinematics
    for v in (0.15, 0.4, 0.7):
        plan = plan_swing_hand(kin, v)
        assert [p.name for p in plan.phases] == ["prepare", "reach", "withdraw", "hold"]
        assert [p.direction for p in plan.phases] == [
            Direction.NONE, Direction.TOWARDS_OBJECT, Direction.TOWARDS_SELF, Direction.NONE]
        reach = plan.phase("reach")
        assert plan.direction_at(reach.start + 0.01) == Direction.TOWARDS_OBJECT
        assert plan.direction_at(plan.phase("withdraw").end - 0.01) == Direction.TOWARDS_SELF
        # V = the palm's peak speed on the reach, at mid-reach (FK of the sampled plan)
        ts = np.linspace(reach.start, reach.end, 400)
        palm = np.array([kin.forward_kinematics(plan.sample(t)[0])[0] for t in ts])
        speed = np.linalg.norm(np.gradient(palm, ts, axis=0), axis=1)
        assert speed.max() == pytest.approx(v, rel=0.02)
        assert ts[speed.argmax()] == pytest.approx(reach.start + reach.duration / 2, abs=0.02)
        assert plan.reach_peak_speed == pytest.approx(v)
        # the palm moves on the straight line start -> through at the reach height
        a, b = plan.waypoints["start"], plan.waypoints["through"]
        u = (b - a) / np.linalg.norm(b - a)
        r = palm - a
        off_line = np.linalg.norm(r - np.outer(r @ u, u), axis=1)
        assert off_line.max() < 0.002
        np.testing.assert_allclose(u, plan.approach_direction, atol=1e-9)
        # the reach goes through the object centre (+ overshoot), the carry back and up
        c = plan.object_position
        assert (b - c) @ u == pytest.approx(MotionConfig().overshoot, abs=1e-6)
        carry = plan.waypoints["carry"]
        assert carry[0] < c[0] - 0.1 and carry[2] > c[2] + 0.15
        # duration follows V: T = 1.875 L / V
        length = np.linalg.norm(b - a)
        assert reach.duration == pytest.approx(1.875 * length / v, rel=1e-6)
    slow = plan_swing_hand(kin, 0.0)  # V -> 0: the slowest swing (max duration)
    assert slow.phase("reach").duration == MotionConfig().max_swing_duration
    assert 0.08 < slow.reach_peak_speed < 0.12


def test_trajectory_points_and_plan_independence(cell):
    plan = plan_swing_hand(cell.kinematics, 0.3, alpha=0.3, hand_clenched=True,
                           reflex_disable_time=2.5)
    pts = plan.trajectory_points()
    t = np.array([p["time_from_start"] for p in pts])
    assert t[0] > 0 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(plan.duration)
    assert all(len(p["positions"]) == 7 and len(p["velocities"]) == 7 for p in pts)
    np.testing.assert_allclose(pts[-1]["velocities"], 0)
    np.testing.assert_allclose(plan.start_configuration, MotionConfig().rest_pose)
    np.testing.assert_allclose(plan.initial_hand_positions, hand_vector(FIST))
    # no simulator / kinematics reference inside: the node can hold and copy it freely
    clone = copy.deepcopy(plan)
    assert clone.summary() == plan.summary()
    assert not any(isinstance(v, SimCell) for v in vars(plan).values())
    for bad in (-0.1, 0.8, float("nan")):
        with pytest.raises(PlanningError):
            plan_swing_hand(cell.kinematics, bad)
    with pytest.raises(PlanningError, match="unreachable"):
        plan_swing_hand(cell.kinematics, 0.3, alpha=-1.2)  # hand would come from behind


# ------------------------------------------------------------------ reflex (no physics)
def touch(t, palm=False, binary=False):
    return TouchSample(t, 0.0, 0.0, binary, TouchState.OFF, 0.0, palm)


def test_reflex_trigger_rule_latching_and_ramp():
    cfg = MotionConfig()
    dt = 1 / 240
    r = GraspReflex(cfg)
    r.reset(start_time=10.0)
    assert r.enabled and not r.triggered
    np.testing.assert_allclose(r.update(10.0, touch(10.0)), 0)
    r.update(10 + dt, touch(10 + dt, palm=False, binary=True))  # fingers only: no trigger
    r.update(10 + 2 * dt, touch(10 + 2 * dt, palm=True, binary=False))  # palm glitch: none
    assert not r.triggered
    t = 10 + 3 * dt
    r.update(t, touch(t, palm=True, binary=True))
    assert r.triggered and r.trigger_time == pytest.approx(3 * dt)
    prev = r.targets
    for _ in range(48):  # 0.2 s without any contact: keeps closing (latching)
        t += dt
        out = r.update(t, touch(t))
    step = (out - prev) / 0.2
    closable = np.asarray(hand_vector(FIST)) > 0
    np.testing.assert_allclose(step[closable], cfg.closing_speed, rtol=1e-6)  # omega
    assert 0 < r.closure < 1
    for _ in range(2000):
        t += dt
        out = r.update(t, None)
    np.testing.assert_allclose(out, hand_vector(FIST))
    r.disable(t)  # opens at opening_speed, even with an object inside
    t += 0.1
    out = r.update(t, touch(t, palm=True, binary=True))
    np.testing.assert_allclose(out[closable],
                               np.asarray(hand_vector(FIST))[closable] - 0.1 * cfg.opening_speed)
    for _ in range(1000):
        t += dt
        out = r.update(t, touch(t, palm=True, binary=True))
    np.testing.assert_allclose(out, 0)
    assert not r.enabled and r.triggered


def test_reflex_disable_time_clenched_and_anti_windup():
    cfg = MotionConfig(trigger_requires_binary=False)
    r = GraspReflex(cfg)
    r.reset(disable_time=0.5, start_time=1.0)
    r.update(1.49, None)
    assert r.enabled
    r.update(1.5, touch(1.5, palm=True))
    assert not r.enabled and not r.triggered  # disabled before it fired: never fires
    r.reset(hand_clenched=True, disable_time=0.1)
    for t in np.arange(0, 1, 0.01):
        out = r.update(t, touch(t, palm=True, binary=True))
        np.testing.assert_allclose(out, hand_vector(FIST))
    assert not r.enabled and not r.triggered and r.closure == pytest.approx(1.0)
    r.reset()
    r.update(0.0, touch(0.0, palm=True))  # palm alone fires with trigger_requires_binary off
    assert r.triggered
    blocked = np.full(16, 0.4)
    for t in np.arange(0.01, 3.0, 0.01):
        out = r.update(t, None, measured=blocked)
    assert out.max() <= 0.4 + cfg.max_lead + 1e-9  # setpoints stay near a blocked finger
    r.disable(3.0)
    out = r.update(3.01, None, measured=blocked)
    assert out.max() <= 0.4  # opening starts from the measured fingers


def test_closing_speed_in_the_sim_is_omega(cell):
    """The reflex's ramp alone sets the finger speed (the cell's cap is the joint limit)."""
    cell.reset()
    cell.step(5)
    cfg = MotionConfig()
    r = GraspReflex(cfg)
    r.reset(start_time=cell.time)
    vmax = cell.config.hand.joint_velocity_limit
    i = HAND_JOINT_NAMES.index("index_joint_1")
    q = []
    for k in range(240):
        cell.step()
        sample = touch(cell.time, palm=k == 0, binary=k == 0)  # one palm touch at the start
        cell.set_hand_targets(r.update(cell.time, sample, cell.joint_state().positions[7:]),
                              max_velocities=vmax)
        q.append(cell.joint_state().positions[7 + i])
    speed = (q[200] - q[80]) / (120 * cell.timestep)
    assert speed == pytest.approx(cfg.closing_speed, rel=0.05)


# ------------------------------------------------------------------ Figure 2 in the sim
def active_segments(rec):
    return [s for s in rec.touch_segments() if s.state != TouchState.OFF]


@pytest.mark.sim
@pytest.mark.parametrize("seed", SEEDS)
def test_slow_open_hand_grasps_and_carries(cell, seed):
    rec = run_swing_hand_trial(cell, SLOW, seed=seed)
    plan = rec.plan
    assert rec.objects_at["reach"][0].status == "on_table"
    assert rec.final_status() == "in_hand", rec.summary()
    disp = rec.object_displacement()
    assert disp @ plan.approach_direction < -0.08  # carried back towards the robot
    assert disp[2] > 0.15  # and lifted off the table
    reach = plan.phase("reach")
    assert reach.start < rec.trigger_time < reach.end  # palm touch during the reach
    segs = active_segments(rec)
    assert segs[0].state == TouchState.ON and reach.start < segs[0].start < reach.end
    assert segs[-1].state == TouchState.ON and segs[-1].end is None  # still touching at the end
    assert rec.touch_state[-1] == TouchState.ON and rec.closure[-1] > 0.5
    assert not rec.binary[rec.phase_mask("prepare")].any()  # nothing touched on the way


@pytest.mark.sim
@pytest.mark.parametrize("seed", SEEDS)
def test_fast_swing_hits_the_object(cell, seed):
    rec = run_swing_hand_trial(cell, FAST, seed=seed)
    plan = rec.plan
    segs = active_segments(rec)
    assert [s.state for s in segs] == [TouchState.ONF], rec.summary()  # brief touch only
    assert segs[0].end - segs[0].start < 0.15
    assert rec.trigger_time is not None  # the palm felt it: the reflex fired, too late
    assert all(o[0].status != "in_hand" for o in rec.objects_at.values())
    assert rec.final_status() != "in_hand"
    disp = rec.object_displacement()
    along = disp @ plan.approach_direction
    assert along > 0.08  # knocked away from the robot ...
    palm_turn = (plan.waypoints["through"] - plan.object_position) @ plan.approach_direction
    assert along > palm_turn + 0.025 + 0.03  # ... well past where the palm turned back
    assert abs(disp[2]) < 0.01  # still on the table


@pytest.mark.sim
@pytest.mark.parametrize("seed", SEEDS)
def test_reflex_disabled_on_the_way_back_releases(cell, seed):
    rec = run_swing_hand_trial(cell, SLOW, seed=seed, reflex_disable_phase=("withdraw", 0.5))
    assert rec.objects_at["reflex_disabled"][0].status == "in_hand", rec.summary()
    withdraw = rec.plan.phase("withdraw")
    assert rec.disable_time == pytest.approx(withdraw.start + withdraw.duration / 2, abs=0.01)
    assert rec.final_status() != "in_hand"
    assert rec.touch_state[-1] == TouchState.OFF and rec.closure[-1] < 0.1  # hand open
    on = [s for s in active_segments(rec) if s.state == TouchState.ON]
    assert on and on[0].end is not None and on[0].end > rec.disable_time  # on -> off
    disp = rec.object_displacement()
    assert disp @ rec.plan.approach_direction < -0.02  # dropped on the way back
    assert not rec.reflex_enabled[-1] and rec.reflex_enabled[0]


@pytest.mark.sim
@pytest.mark.parametrize("seed", SEEDS)
def test_clenched_hand_never_grasps(cell, seed):
    speed = (0.1, 0.3, 0.6)[seed]  # drag, tap, hit with the fist
    rec = run_swing_hand_trial(cell, speed, hand_clenched=True, seed=seed)
    assert rec.trigger_time is None and not rec.reflex_enabled.any()
    assert rec.closure.min() > 0.9  # a fist all along
    assert all(o[0].status != "in_hand" for o in rec.objects_at.values())
    assert rec.final_status() != "in_hand"
    assert active_segments(rec), rec.summary()  # the fist touched the object ...
    disp = rec.object_displacement()
    assert disp @ rec.plan.approach_direction > 0.03  # ... and pushed it away
    assert abs(disp[2]) < 0.01


def test_perception_and_reflex_are_reusable_step_by_step():
    """The node's loop: one TouchPerception + GraspReflex per execution, no cell needed."""
    perception, reflex = TouchPerception(), GraspReflex()
    reflex.reset(start_time=0.0)
    contacts = np.zeros(16, bool)
    for k in range(20):
        contacts[-1] = 5 <= k < 12  # the palm zone
        sample = perception.process(k / 240, contacts)
        reflex.update(k / 240, sample)
    assert reflex.triggered and reflex.trigger_time == pytest.approx(7 / 240)
