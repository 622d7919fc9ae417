"""motion_controller: swing-hand (minimum-jerk reach and pull-back) + the palmar grasp reflex,
as the action server ~/execute_behavior (affordance_interfaces/ExecuteBehavior).

Per goal: plan with core.motion.plan_swing_hand (or, for a discovered primitive named in
/behaviors/primitives or the `primitives_file`, core.motion.plan_primitive) from the current
arm configuration, send the plan as one JointTrajectory on /arm_controller/joint_trajectory,
then run the GraspReflex on every /tactile/signal sample and stream its hand targets on
/hand_controller/commands. The palm's Cartesian velocity (from /joint_states through the
arm's Jacobian) and the reflex state go out on /hand/state; life-cycle events on
/behaviors/events. With use_sim_time the node runs on the bridge's /clock.
"""

from __future__ import annotations

import functools
import sys
import threading
import time

import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from affordance_interfaces.action import ExecuteBehavior
from affordance_interfaces.msg import (
    BehaviorEvent,
    BehaviorPrimitiveArray,
    HandState,
    TouchSignal,
)
from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.hand import ARM_JOINT_NAMES, HAND_JOINT_NAMES
from affordance_ros.core.motion import (
    ArmKinematics,
    GraspReflex,
    MotionConfig,
    PlanningError,
)
from affordance_ros.core.motion.goals import (
    BehaviorRequest,
    GoalError,
    plan_request,
    validate_request,
)
from affordance_ros.core.perception.tactile import TouchSample, TouchState
from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    latched_qos,
    run_node,
    sec_to_stamp,
    sleep_wall,
    stamp_to_sec,
    stream_qos,
)
from affordance_ros.nodes.conversions import primitives_from_array

AUTO_ID_START = 1_000_000_000


def request_from_goal(goal) -> BehaviorRequest:
    return BehaviorRequest(
        goal.behavior, tuple(float(v) for v in goal.parameters), bool(goal.hand_clenched),
        bool(goal.disable_reflex), float(goal.reflex_disable_time),
        float(goal.reflex_disable_fraction),
        (goal.target.x, goal.target.y, goal.target.z) if goal.use_target else None,
        float(goal.target_half_extent) if goal.use_target else 0.0)


class Execution:
    """The goal in flight: its plan, its reflex and its clock."""

    def __init__(self, execution_id: int, plan, reflex: GraspReflex, start: float, handle,
                 parameters=(), config: MotionConfig | None = None):
        self.id = execution_id
        self.config = config or MotionConfig()  # the settings it was planned with
        self.parameters = [float(v) for v in parameters]  # as in the goal
        self.plan = plan
        self.reflex = reflex
        self.start = start
        self.handle = handle
        # "" until the first tick names the phase: a cancel can arrive before it, and a
        # BehaviorEvent string field given None aborts the process in the C conversion
        self.phase = ""
        self.last_touch = TouchState.OFF
        self.last_convolved = 0.0  # C of the last touch sample, the result's final_touch
        self.sent_targets = None  # the hand setpoints last published
        self.done = Future()  # resolved with the action result by MotionController.finish

    def rel(self, t: float) -> float:
        return t - self.start


class MotionController(Node):
    def __init__(self):
        super().__init__("motion_controller")
        self.config = declare_config(self, MotionConfig)
        self.live = LiveParameters(self)
        # read when a goal is planned: a change applies from the next goal on
        self.live.config(self.config, lambda c: setattr(self, "config", c))

        p = functools.partial(declare_setting, self)

        urdf_file = p("urdf_file", "", "URDF of the arm's kinematics; '' = the simulated "
                      "cell's generated URDF")
        self.feedback_rate = float(p("feedback_rate", 20.0, "[Hz] action feedback and phase "
                                     "events tick (ROS clock)", lo=0.0))
        self.base_frame = p("base_frame", "base_link", "frame of /hand/state")
        self.joint_state_timeout = float(p("joint_state_timeout", 10.0, "[s wall] a goal "
                                           "fails without /joint_states this long", lo=0.0))
        self.start_lead = float(p("start_lead", 0.1, "[s] first trajectory stamp minus now",
                                  lo=0.0))
        self.holding_closure = float(p("holding_closure", 0.2, "a hand this closed at the start "
                                       "of a towards-self primitive holds something",
                                       lo=0.0, hi=1.0))
        # A controller that falls behind (a loaded machine) then acts on fresh touch and
        # joints instead of working through a backlog. Deep queues here delayed the reflex by
        # 0.3-1 s and lost slow grasps.
        input_depth = int(p("input_qos_depth", 5, "keep-last depth of the control inputs "
                            "(/joint_states, /tactile/signal): only the newest few samples",
                            lo=1, hi=100000))
        # A reliable keep-last writer drops the oldest samples a slow reader has not
        # acknowledged.
        output_depth = int(p("qos_depth", 1000, "keep-last depth of the recorded outputs: ~4 s "
                             "of 240 Hz hand states", lo=1, hi=100000))
        primitives_file = p("primitives_file", "", "primitives.json to execute by name at "
                            "start ('' = wait for /behaviors/primitives)")
        self.kinematics = (ArmKinematics(urdf_file) if urdf_file
                           else ArmKinematics.from_sim_config(SimCellConfig()))

        # Callbacks all run on one executor thread; the lock guards the execution hand-over
        # against a future multi-threaded executor.
        self.lock = threading.Lock()
        self._steady_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.execution: Execution | None = None
        # Ids this controller assigns (goals with execution_id 0) start far above the ones
        # callers number their trials with, so the two never meet in a recording.
        self.next_id = AUTO_ID_START
        self.used_ids: set[int] = set()
        self.accepted = None  # a goal accepted and not yet executing (its id, or "assigned")
        self.q_arm = self.q_hand = None  # latest measured joints
        self.palm_velocity = np.zeros(3)
        self._arm_index = self._hand_index = None
        self._names_seen: list[str] = []
        self.primitives = {}  # name -> core.phase1.discovery.Primitive
        if primitives_file:
            try:
                self.set_primitives(load_primitives(primitives_file), primitives_file)
            except ValueError as exc:
                self.get_logger().error(str(exc))

        qos = stream_qos(max(1, output_depth))
        self.traj_pub = self.create_publisher(JointTrajectory, "/arm_controller/joint_trajectory",
                                              stream_qos(10))
        self.hand_pub = self.create_publisher(Float64MultiArray, "/hand_controller/commands",
                                              qos)
        self.state_pub = self.create_publisher(HandState, "/hand/state", qos)
        self.event_pub = self.create_publisher(BehaviorEvent, "/behaviors/events", qos)
        inputs = stream_qos(max(1, input_depth))
        self.create_subscription(JointState, "/joint_states", self.on_joint_states, inputs)
        self.create_subscription(TouchSignal, "/tactile/signal", self.on_touch, inputs)
        self.create_subscription(BehaviorPrimitiveArray, "/behaviors/primitives",
                                 self.on_primitives, latched_qos())
        self.action_server = ActionServer(
            self, ExecuteBehavior, "~/execute_behavior", execute_callback=self.execute,
            goal_callback=self.on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT)
        self.create_timer(1.0 / self.feedback_rate, self.on_tick)  # ROS clock (sim time)
        self.get_logger().info(
            f"swing_hand ready: omega {self.config.closing_speed} rad/s, "
            f"V <= {self.config.max_speed} m/s")

    # ------------------------------------------------------------------ primitives
    def on_primitives(self, msg: BehaviorPrimitiveArray) -> None:
        self.set_primitives(primitives_from_array(msg, self.get_logger().error),
                            "/behaviors/primitives")

    def set_primitives(self, prims, source: str) -> None:
        self.primitives = {p.name: p for p in prims}
        names = ", ".join(f"{p.name}" + (f" ({p.label})" if p.label else "") for p in prims)
        self.get_logger().info(f"{len(prims)} primitives from {source}: {names}")

    # ------------------------------------------------------------------ sensing
    def on_joint_states(self, msg: JointState) -> None:
        if list(msg.name) != self._names_seen and not self._index_joints(list(msg.name)):
            return
        pos = np.asarray(msg.position, float)
        vel = np.asarray(msg.velocity, float) if len(msg.velocity) == len(pos) else None
        if pos.size != len(self._names_seen):
            return
        self.q_arm, self.q_hand = pos[self._arm_index], pos[self._hand_index]
        if vel is not None:
            self.palm_velocity = self.kinematics.tip_velocity(self.q_arm, vel[self._arm_index])
        self.publish_hand_state(msg.header.stamp)

    def _index_joints(self, names: list[str]) -> bool:
        missing = [n for n in (*ARM_JOINT_NAMES, *HAND_JOINT_NAMES) if n not in names]
        if missing:
            self.get_logger().error(f"/joint_states lacks joints {missing}",
                                    throttle_duration_sec=5.0)
            return False
        self._names_seen = names
        self._arm_index = [names.index(n) for n in ARM_JOINT_NAMES]
        self._hand_index = [names.index(n) for n in HAND_JOINT_NAMES]
        return True

    def on_touch(self, msg: TouchSignal) -> None:
        t = stamp_to_sec(msg.header.stamp)
        with self.lock:
            ex = self.execution
            if ex is None:
                return
            sample = TouchSample(t, msg.raw, msg.convolved, msg.binary,
                                 TouchState(msg.touch_state), msg.segment_duration,
                                 msg.palm_contact)
            was_enabled = ex.reflex.enabled
            targets = ex.reflex.update(t, sample, self.q_hand)
            ex.last_touch = TouchState(msg.touch_state)
            ex.last_convolved = float(msg.convolved)
            # A primitive whose movement ends on touch (grasp): stop the arm where it is.
            t_stop = ex.rel(t)
            stopped = ex.plan.stop_on_touch(t_stop, msg.touch_state, ex.config)
            stop = stopped is not None
            if stop:
                ex.plan = stopped
        # Setpoints go out when they change (the hand holds its last target): an open or
        # settled hand costs the graph nothing, which a loaded 2-core machine needs.
        if not np.array_equal(targets, ex.sent_targets):
            ex.sent_targets = targets
            self.hand_pub.publish(Float64MultiArray(data=[float(v) for v in targets]))
        if stop:  # from now on: slowing down along the same path, then holding
            self.traj_pub.publish(self.trajectory_msg(ex.plan, ex.start + t_stop, t_stop))
            self.get_logger().info(f"execution {ex.id}: touch {TouchState(msg.touch_state).name}"
                                   f" at {ex.rel(t):.2f} s ends the movement; holding")
        if was_enabled and not ex.reflex.enabled:
            self.publish_event(ex, BehaviorEvent.REFLEX_DISABLED, "reflex disabled")

    def publish_hand_state(self, stamp) -> None:
        ex = self.execution
        msg = HandState(speed=float(np.linalg.norm(self.palm_velocity)))
        msg.header.stamp = stamp
        msg.header.frame_id = self.base_frame
        msg.velocity.x, msg.velocity.y, msg.velocity.z = (float(v) for v in self.palm_velocity)
        if ex is not None:
            t = ex.rel(stamp_to_sec(stamp))
            status = ex.reflex.status()
            msg.direction = int(ex.plan.direction_at(t))
            msg.reflex_enabled, msg.reflex_triggered = status.enabled, status.triggered
            msg.closure = float(status.closure)
            msg.behavior, msg.execution_id = ex.plan.behavior, ex.id
        self.state_pub.publish(msg)

    # ------------------------------------------------------------------ action
    def on_goal(self, goal) -> GoalResponse:
        """Refuse, with the reason logged, what cannot run: an invalid goal (core.motion.goals)
        or one while another behaviour executes, or an execution id this controller has
        already run (ids identify executions in the recorded streams)."""
        try:
            validate_request(request_from_goal(goal), self.primitives, self.config)
        except GoalError as exc:
            return self.reject(goal, str(exc))
        if self.execution is not None or self.accepted is not None:
            busy = self.execution.id if self.execution is not None else self.accepted
            return self.reject(goal, f"another behaviour is executing (execution {busy})")
        if goal.execution_id and goal.execution_id in self.used_ids:
            return self.reject(goal, f"execution id {goal.execution_id} was already used")
        # Busy from now on: the execution starts only once its plan is made (~0.1-0.2 s).
        self.accepted = goal.execution_id or "assigned"
        return GoalResponse.ACCEPT

    def reject(self, goal, reason: str) -> GoalResponse:
        self.get_logger().error(f"execute_behavior '{goal.behavior}' rejected: {reason}")
        return GoalResponse.REJECT

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    async def execute(self, handle):
        """Validate and plan, start the execution, then await its end: `on_tick` (a timer on
        the ROS clock) gives feedback and finishes it. A coroutine, so the single-threaded
        executor keeps serving the 240 Hz sensor callbacks meanwhile."""
        goal = handle.request
        result = ExecuteBehavior.Result(execution_id=goal.execution_id or 0)

        def fail(reason: str):
            self.accepted = None
            result.success, result.summary = False, reason
            if self.context.ok():  # else the node is shutting down: nothing to tell
                self.get_logger().error(f"execute_behavior '{goal.behavior}' failed: {reason}")
                handle.abort()
            return result

        config = self.config  # this goal's settings, whatever changes while it runs
        if not await self.wait_for_joint_states():
            return fail(f"no /joint_states within {self.joint_state_timeout:.0f} s")
        try:
            plan, holding = plan_request(request_from_goal(goal), self.primitives,
                                         self.kinematics, config, self.q_arm,
                                         self.q_hand, self.holding_closure)
        except (GoalError, PlanningError) as exc:
            return fail(str(exc))
        disable_time = plan.reflex_disable_time
        params = list(goal.parameters)

        execution_id = goal.execution_id or self.next_id
        if not goal.execution_id:
            self.next_id += 1
        self.used_ids.add(execution_id)
        # Planning blocked this executor (IK, ~0.1-0.2 s): let the queued /clock messages in,
        # then start a little in the future so the bridge and this node share the start time.
        await self.sleep_wall(0.02)
        if not self.context.ok():
            return fail("shutting down")
        start = self.now() + self.start_lead
        reflex = GraspReflex(config)
        reflex.reset(plan.hand_clenched, disable_time, start_time=start, holding=holding)
        ex = Execution(execution_id, plan, reflex, start, handle, params, config)
        with self.lock:
            self.execution = ex
            self.accepted = None
        ex.sent_targets = reflex.targets
        self.hand_pub.publish(Float64MultiArray(data=[float(v) for v in ex.sent_targets]))
        self.traj_pub.publish(self.trajectory_msg(plan, start))
        self.publish_event(ex, BehaviorEvent.STARTED, plan.summary())
        self.get_logger().info(f"execution {execution_id}: {plan.summary()}")
        return await ex.done

    def on_tick(self) -> None:
        """Feedback, phase events, cancel and completion of the execution in flight."""
        ex = self.execution
        if ex is None:
            return
        handle, plan = ex.handle, ex.plan
        t = ex.rel(self.now())
        if handle.is_cancel_requested or not handle.is_active:
            self.finish(ex, "canceled")
            return
        phase = plan.phase_at(min(t, plan.duration)).name
        if phase != ex.phase:
            ex.phase = phase
            self.publish_event(ex, BehaviorEvent.PHASE_CHANGED, phase)
        status = ex.reflex.status()
        handle.publish_feedback(ExecuteBehavior.Feedback(
            phase=phase, progress=float(plan.progress(t)),
            hand_speed=float(np.linalg.norm(self.palm_velocity)),
            touch_state=int(ex.last_touch), reflex_enabled=status.enabled,
            reflex_triggered=status.triggered))
        if t >= plan.duration:
            self.finish(ex, "done")

    def finish(self, ex: Execution, outcome: str) -> None:
        with self.lock:
            self.execution = None
        result = ExecuteBehavior.Result(execution_id=ex.id,
                                        duration=float(ex.rel(self.now())),
                                        final_touch_state=int(ex.last_touch),
                                        final_touch=float(ex.last_convolved))
        if outcome == "canceled":
            self.hold_arm()
            if ex.handle.is_active:
                ex.handle.canceled()
            result.success = False
            result.summary = (f"canceled in phase {ex.phase}" if ex.phase
                              else "canceled before its first phase")
            self.publish_event(ex, BehaviorEvent.CANCELED, ex.phase, detail=result.summary)
        else:
            ex.handle.succeed()
            status = ex.reflex.status()
            result.success = True
            result.summary = (f"{ex.plan.behavior} done in {result.duration:.2f} s: final touch "
                              f"{TouchState(result.final_touch_state).name}, reflex "
                              f"{'triggered' if status.triggered else 'not triggered'}"
                              f"{', disabled' if not status.enabled else ''}")
            self.publish_event(ex, BehaviorEvent.SUCCEEDED, "done", detail=result.summary)
        self.get_logger().info(f"execution {ex.id}: {result.summary}")
        ex.done.set_result(result)

    async def wait_for_joint_states(self) -> bool:
        deadline = time.monotonic() + self.joint_state_timeout
        while self.q_arm is None:
            if time.monotonic() > deadline or not self.context.ok():
                return False
            await self.sleep_wall(0.05)
        return True

    async def sleep_wall(self, seconds: float) -> None:
        """Await `seconds` of wall time without blocking the executor (works without /clock)."""
        await sleep_wall(self, seconds, self._steady_clock)

    # ------------------------------------------------------------------ commands
    def trajectory_msg(self, plan, start: float, after: float = 0.0) -> JointTrajectory:
        """The plan's points after plan time `after`, stamped `start` (= when `after` is)."""
        msg = JointTrajectory(joint_names=list(plan.joint_names))
        msg.header.stamp = sec_to_stamp(start)
        for pt in plan.trajectory_points(after):
            point = JointTrajectoryPoint(positions=[float(v) for v in pt["positions"]],
                                         velocities=[float(v) for v in pt["velocities"]])
            point.time_from_start = _duration(pt["time_from_start"])
            msg.points.append(point)
        return msg

    def hold_arm(self) -> None:
        """Stop where the arm is (a one-point trajectory to the measured configuration)."""
        if self.q_arm is None:
            return
        msg = JointTrajectory(joint_names=list(ARM_JOINT_NAMES))
        q = self.kinematics.clip(self.q_arm)  # pressing on something can push past a limit
        point = JointTrajectoryPoint(positions=[float(v) for v in q])
        point.time_from_start = _duration(0.05)
        msg.points = [point]
        self.traj_pub.publish(msg)

    def publish_event(self, ex: Execution, event: int, phase: str,
                      detail: str = "") -> None:
        msg = BehaviorEvent(execution_id=ex.id, behavior=ex.plan.behavior, event=event,
                            phase=phase, detail=detail,
                            parameters=ex.parameters,
                            hand_clenched=bool(ex.plan.hand_clenched))
        msg.header.stamp = sec_to_stamp(self.now())
        self.event_pub.publish(msg)

    def close(self) -> None:
        self.kinematics.close()


def _duration(seconds: float) -> Duration:
    t = sec_to_stamp(seconds)
    return Duration(sec=t.sec, nanosec=t.nanosec)


def main(args=None) -> int:
    return run_node(MotionController, args)


if __name__ == "__main__":
    sys.exit(main())
