"""Batch execution of a swing-hand plan on an in-process SimCell (240 Hz lock-step).

Every physics step: the arm follows the plan's trajectory points (`SimCell.follow_trajectory`),
the cell's 16 tactile zones go through `TouchPerception`, the TouchSample into the
`GraspReflex`, whose ramped hand targets are applied for the next step. This is exactly the
loop the motion_controller node runs over ROS (joint trajectory once, then reflex.update per
/tactile/signal sample), without DDS. The record holds the per-step time series the primitive
discovery needs plus object ground truth at the start, at every phase start, when the reflex
was disabled and at the end.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from affordance_ros.core.cell.hand import HAND_JOINT_NAMES, NUM_TACTILE_ZONES
from affordance_ros.core.motion.config import MotionConfig
from affordance_ros.core.motion.goals import swing_disable_time
from affordance_ros.core.motion.grasp_reflex import GraspReflex, hand_closure
from affordance_ros.core.motion.primitives import plan_primitive
from affordance_ros.core.motion.swing_hand import SwingHandPlan, plan_swing_hand
from affordance_ros.core.perception.tactile import (
    TouchPerception,
    TouchSegment,
    TouchState,
    TouchTransition,
    touch_segments,
)


@dataclass
class ExecutionRecord:
    """Time series of one execution, one row per physics step (after the step)."""

    plan: SwingHandPlan
    start_time: float  # [s] sim time of t = 0
    t: np.ndarray  # (N,) [s] execution time (0 = plan start)
    phase: np.ndarray  # (N,) int index into plan.phases
    direction: np.ndarray  # (N,) int Direction
    palm_position: np.ndarray  # (N, 3) [m]
    palm_velocity: np.ndarray  # (N, 3) [m/s]
    palm_speed: np.ndarray  # (N,) [m/s] |hand_velocity|
    contacts: np.ndarray  # (N, 16) bool tactile zones
    raw: np.ndarray  # (N,)
    convolved: np.ndarray  # (N,)
    binary: np.ndarray  # (N,) bool
    palm_contact: np.ndarray  # (N,) bool
    touch_state: np.ndarray  # (N,) int TouchState of the open segment (OFF / ON / PENDING)
    reflex_enabled: np.ndarray  # (N,) bool
    reflex_triggered: np.ndarray  # (N,) bool
    closure: np.ndarray  # (N,) measured hand closure 0 (open) .. 1 (fist)
    closure_command: np.ndarray  # (N,) closure of the reflex's targets
    hand_positions: np.ndarray  # (N, 16) [rad] measured
    object_positions: np.ndarray  # (N, n_objects, 3) [m]
    transitions: list[TouchTransition]  # touch-state changes as the stream decided them
    objects_start: list  # ObjectState list before the first step
    objects_at: dict[str, list]  # phase name / "reflex_disabled" -> ObjectState list
    objects_end: list  # after the last step
    trigger_time: float | None  # [s] execution time the reflex fired
    disable_time: float | None  # [s] execution time the reflex was disabled
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)

    def phase_mask(self, name: str) -> np.ndarray:
        idx = [k for k, p in enumerate(self.plan.phases) if p.name == name]
        return np.isin(self.phase, idx)

    def touch_segments(self) -> list[TouchSegment]:
        """Touch segments (OFF / ON / ONF) of the binary series (batch segmentation)."""
        return touch_segments(self.binary, self.t, self.meta.get("onf_duration", 0.15))

    def segment_states(self) -> list[TouchState]:
        return [s.state for s in self.touch_segments()]

    def object_displacement(self, index: int = 0) -> np.ndarray:
        """End minus start position [m] of object `index`."""
        return self.objects_end[index].position - self.objects_start[index].position

    def final_status(self, index: int = 0) -> str:
        return self.objects_end[index].status

    def summary(self) -> str:
        segs = " ".join(s.state.name for s in self.touch_segments())
        out = [self.plan.summary(), f"touch: {segs}",
               f"reflex fired at {self.trigger_time}, disabled at {self.disable_time}"]
        for k, o in enumerate(self.objects_end):
            disp = self.object_displacement(k)
            out.append(f"object {k}: {self.objects_start[k].status} -> {o.status}, "
                       f"moved {np.round(disp, 3).tolist()} m")
        return "\n".join(out)


def execute_swing_hand(cell, plan: SwingHandPlan, reflex: GraspReflex | None = None,
                       perception: TouchPerception | None = None, *,
                       teleport_start: bool = False,
                       hand_max_velocity: float | None = None,
                       holding: bool = False,
                       reset_perception: bool = True) -> ExecutionRecord:
    """Run `plan` on `cell` (a SimCell) from now, stepping physics to the plan's end.

    The arm must be at plan.start_configuration (`teleport_start=True` teleports arm and hand
    there first: only before contact). `reflex` and `perception` are reset for this execution
    (defaults: new ones with default configs). Hand targets go to the cell with
    max_velocities = `hand_max_velocity` (default: the hand joints' velocity limit), above
    omega, so the reflex's own ramp sets the closing speed. `holding`: the hand already
    closed on something (a primitive after a grasp), the reflex keeps the grip."""
    reflex = reflex or GraspReflex()
    perception = perception or TouchPerception()
    if teleport_start:
        cell.set_arm_configuration(plan.start_configuration)
        cell.set_joint_configuration(HAND_JOINT_NAMES, plan.initial_hand_positions)
    vmax = (hand_max_velocity if hand_max_velocity is not None
            else max(cell.joint_limits[n].velocity for n in HAND_JOINT_NAMES))
    t0 = cell.time
    if reset_perception:  # False: continue the touch filter of the previous execution
        perception.reset()
    reflex.reset(plan.hand_clenched, plan.reflex_disable_time, start_time=t0,
                 holding=cell.joint_state().positions[7:] if holding else None)
    cell.follow_trajectory(plan.joint_names, plan.trajectory_points(), start_time=t0)
    measured = cell.joint_state().positions[7:]
    last_targets = reflex.update(t0, None, measured)
    cell.set_hand_targets(last_targets, max_velocities=vmax)
    last_closure = hand_closure(last_targets)  # recomputed only when the targets change

    n = int(math.ceil(plan.duration / cell.timestep - 1e-9))
    n_obj = len(cell.object_ids)
    rows = {k: [] for k in ("t", "phase", "direction", "palm_position", "palm_velocity",
                            "contacts", "raw", "convolved", "binary", "palm_contact",
                            "touch_state", "reflex_enabled", "reflex_triggered",
                            "closure_command", "hand_positions", "object_positions")}
    transitions: list[TouchTransition] = []
    objects_start = cell.object_ground_truth()
    objects_at: dict[str, list] = {}
    phase_index = {id(p): k for k, p in enumerate(plan.phases)}
    last_phase = -1
    was_enabled = reflex.enabled
    step = 0
    while step < n:
        step += 1
        cell.step()
        now = cell.time
        t = now - t0
        reading = cell.tactile()
        sample = perception.process(now, reading.contact, reading.force, reading.zone_names)
        transitions.extend(sample.transitions)
        stopped = plan.stop_on_touch(t, sample.touch_state, reflex.config)
        if stopped is not None:
            plan = stopped
            cell.follow_trajectory(plan.joint_names, plan.trajectory_points(after=t),
                                   start_time=now)
            phase_index = {id(p): k for k, p in enumerate(plan.phases)}
            n = step + int(math.ceil((plan.duration - t) / cell.timestep - 1e-9))
        hand_q = cell.hand_positions()
        targets = reflex.update(now, sample, hand_q)
        if not np.array_equal(targets, last_targets):  # targets persist in the cell
            cell.set_hand_targets(targets, max_velocities=vmax)
            last_targets = targets
            last_closure = hand_closure(targets)

        ph = plan.phase_at(t)
        k = phase_index[id(ph)]
        if k != last_phase:
            objects_at.setdefault(ph.name, cell.object_ground_truth())
            last_phase = k
        if was_enabled and not reflex.enabled:
            objects_at["reflex_disabled"] = cell.object_ground_truth()
        was_enabled = reflex.enabled

        pos, velocity = cell.palm_motion()
        rows["t"].append(t)
        rows["phase"].append(k)
        rows["direction"].append(int(ph.direction))
        rows["palm_position"].append(pos)
        rows["palm_velocity"].append(velocity)
        rows["contacts"].append(reading.contact)
        rows["raw"].append(sample.raw)
        rows["convolved"].append(sample.convolved)
        rows["binary"].append(sample.binary)
        rows["palm_contact"].append(sample.palm_contact)
        rows["touch_state"].append(int(sample.touch_state))
        rows["reflex_enabled"].append(reflex.enabled)
        rows["reflex_triggered"].append(reflex.triggered)
        rows["closure_command"].append(last_closure)
        rows["hand_positions"].append(hand_q)
        rows["object_positions"].append(cell.object_positions())

    arr = {k: np.asarray(v) for k, v in rows.items()}
    hand_positions = arr["hand_positions"].reshape(-1, len(HAND_JOINT_NAMES))
    velocity = arr["palm_velocity"].reshape(-1, 3)
    return ExecutionRecord(
        plan=plan, start_time=t0, t=arr["t"], phase=arr["phase"], direction=arr["direction"],
        palm_position=arr["palm_position"].reshape(-1, 3), palm_velocity=velocity,
        palm_speed=np.linalg.norm(velocity, axis=1),
        contacts=arr["contacts"].reshape(-1, NUM_TACTILE_ZONES), raw=arr["raw"],
        convolved=arr["convolved"], binary=arr["binary"].astype(bool),
        palm_contact=arr["palm_contact"].astype(bool), touch_state=arr["touch_state"],
        reflex_enabled=arr["reflex_enabled"].astype(bool),
        reflex_triggered=arr["reflex_triggered"].astype(bool),
        closure=np.array([hand_closure(q) for q in hand_positions]),
        closure_command=arr["closure_command"], hand_positions=hand_positions,
        object_positions=arr["object_positions"].reshape(len(arr["t"]), n_obj, 3),
        transitions=transitions, objects_start=objects_start, objects_at=objects_at,
        objects_end=cell.object_ground_truth(), trigger_time=reflex.trigger_time,
        disable_time=reflex.status().disable_time,
        meta={"onf_duration": perception.config.onf_duration, "hand_max_velocity": vmax})


@dataclass(frozen=True)
class TrialObject:
    """An object for swing-hand trials (SimCell.spawn_object arguments)."""

    shape: str = "box"
    dimensions: tuple[float, ...] = (0.05, 0.05, 0.07)  # [m] box x, y, z (standing)
    mass: float = 0.2  # [kg]


DEFAULT_TRIAL_OBJECT = TrialObject()
"""The default small object of Phase I: a 5 x 5 x 7 cm box standing at the object spot, 0.2 kg
(the object the grasp/hit physics is measured on: scripts/measure_grasp_threshold.py,
scripts/reflex_timing.py)."""


def placement_jitter(seed: int, jitter: float, yaw_jitter: float) -> tuple[float, float, float]:
    """(dx, dy [m], yaw [rad]) of a trial object's placement error, from its seed (the same
    numbers in batch trials and in the explorer node)."""
    rng = np.random.default_rng([int(seed), 7])
    dx, dy = rng.uniform(-jitter, jitter, 2)
    return float(dx), float(dy), float(rng.uniform(-yaw_jitter, yaw_jitter))


def reset_with_trial_object(cell, obj: TrialObject, seed: int, jitter: float,
                            yaw_jitter: float) -> None:
    """Reset the cell and spawn `obj` at the object spot, off by placement_jitter(seed)."""
    dx, dy, yaw = placement_jitter(seed, jitter, yaw_jitter)
    cell.reset()
    spot = np.asarray(cell.config.object_spot, float)
    cell.spawn_object(obj.shape, obj.dimensions, position=spot + [dx, dy],
                      orientation=[0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)],
                      mass=obj.mass)


def run_swing_hand_trial(cell, speed: float, alpha: float = 0.0, hand_clenched: bool = False,
                         reflex_disable_time: float = -1.0,
                         reflex_disable_phase: tuple[str, float] | None = None,
                         reflex_disable_fraction: float | None = None,
                         config: MotionConfig | None = None, seed: int = 0,
                         jitter: float = 0.005, yaw_jitter: float = 0.05,
                         obj: TrialObject = DEFAULT_TRIAL_OBJECT,
                         settle_steps: int = 48) -> ExecutionRecord:
    """One swing-hand trial on a fresh cell state: reset, spawn `obj` at the object spot with
    a start pose jittered by `seed` (x, y uniform in +-jitter [m], yaw in +-yaw_jitter [rad]),
    plan towards the nominal spot (the jitter stands for perception error), let the object
    settle, execute. `reflex_disable_phase=("withdraw", 0.5)` disables the reflex half-way
    through that phase, `reflex_disable_fraction` at that fraction of the swing proper (reach
    start .. withdraw end, core.motion.goals.swing_disable_time; < 0 never); either overrides
    reflex_disable_time. The hand is set to the plan's initial
    posture (open / fist) in free space; with config.prepare_duration == 0 the arm is also
    teleported to the swing's start pose."""
    cfg = config or MotionConfig()
    reset_with_trial_object(cell, obj, seed, jitter, yaw_jitter)
    plan = plan_swing_hand(cell.kinematics, speed, alpha, hand_clenched, reflex_disable_time,
                           cfg, start_configuration=cell.joint_state().positions[:7])
    if reflex_disable_phase is not None:
        name, fraction = reflex_disable_phase
        ph = plan.phase(name)
        plan = dataclasses.replace(plan,
                                   reflex_disable_time=ph.start + float(fraction) * ph.duration)
    elif reflex_disable_fraction is not None:
        plan = dataclasses.replace(plan, reflex_disable_time=swing_disable_time(
            plan.phases, float(reflex_disable_fraction)))
    if cfg.prepare_duration == 0:
        cell.set_arm_configuration(plan.start_configuration)
    # The execution starts with the plan's hand (open or fist), set in free space.
    cell.set_joint_configuration(HAND_JOINT_NAMES, plan.initial_hand_positions)
    cell.step(int(settle_steps))
    return execute_swing_hand(cell, plan, GraspReflex(cfg), TouchPerception())


def run_primitive_trial(cell, primitives, alpha: float = 0.0, config: MotionConfig | None = None,
                        seed: int = 0, jitter: float = 0.005, yaw_jitter: float = 0.05,
                        obj: TrialObject = DEFAULT_TRIAL_OBJECT, settle_steps: int = 48,
                        holding_closure: float = 0.2) -> list[ExecutionRecord]:
    """Execute discovered primitives one after the other (e.g. grasp, then carry) on a fresh
    cell with `obj` placed as in run_swing_hand_trial; the same planning and hand-over rules
    as the motion_controller node (a towards-self primitive starting with the hand closed
    beyond `holding_closure` keeps its grip while the reflex is on)."""

    cfg = config or MotionConfig()
    reset_with_trial_object(cell, obj, seed, jitter, yaw_jitter)
    cell.step(int(settle_steps))
    records = []
    for prim in primitives:
        state = cell.joint_state()
        plan = plan_primitive(cell.kinematics, prim, alpha, None, cfg,
                              start_configuration=state.positions[:7])
        holding = (prim.direction == "towards_self"
                   and hand_closure(state.positions[7:]) > holding_closure)
        records.append(execute_swing_hand(cell, plan, GraspReflex(cfg), TouchPerception(),
                                          holding=holding))
    return records
