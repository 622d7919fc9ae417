"""Main job (next stage): the simulated robot cell as a real node graph, swing-hand trials.

Starts four node executables, each in its own process and resolved as `ros2 run` resolves
them, with their installed parameter files, in one isolated DDS domain:

    sim_bridge            PyBullet arm + hand + range camera (real time, camera at 2 Hz)
    tactile_preprocessor  /tactile/contacts -> /tactile/signal, /tactile/touch_state
    range_features        camera frames -> /perception/objects (Algorithm 1 features)
    motion_controller     swing-hand + palmar grasp reflex, action ~/execute_behavior

and then shows, talking to them over DDS only:

1. perception: the default trial object (5 x 5 x 7 cm box, 0.2 kg) spawned through
   /sim_bridge/spawn_object; its ground truth next to what range_features perceives (centre
   taken from the camera frame to the world frame with the latched /camera/pose);
2. swing-hand trials (paper Sec. III-A, Figure 2): a slow open-hand swing grasps and carries
   the object, a fast one hits it; without --quick also a slow one whose reflex is disabled on
   the way back (releases it) and a clenched-fist one (never grasps). Per trial: the touch
   states published during the execution, the action result, the object's ground-truth
   status and displacement, and OK / MISMATCH against the expected outcome;
3. a clean shutdown of every node (SIGINT; a crash or unclean exit raises) and a RESULT line.

    python -m affordance_ros.tools.cell_demo [--quick]

Exit code 0 when every trial's outcome is as expected and every node exited cleanly, else 1.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import quaternion_to_matrix
from affordance_ros.core.motion import DEFAULT_TRIAL_OBJECT as obj
from affordance_ros.core.motion import ArmKinematics, MotionConfig, plan_swing_hand
from affordance_ros.nodes.common import latched_qos, stamp_to_sec, stream_qos
from affordance_ros.tools.graph import (
    GraphProbe,
    NodeProcess,
    NodeProcessError,
    isolated_domain,
)
from affordance_ros.tools.ros2run import package_prefix

STATE_NAMES = {0: "OFF", 1: "ON", 2: "ONF"}
SIM_TIME = {"use_sim_time": True}
SIM_BRIDGE = {"real_time_factor": 1.0, "camera_rate": 2.0, "status_period": 0.0}
NODES = (  # (executable, parameter overrides), in start order; stopped in reverse
    ("sim_bridge", SIM_BRIDGE),
    ("tactile_preprocessor", SIM_TIME),
    ("range_features", SIM_TIME),
    ("motion_controller", SIM_TIME),
)
STARTUP_TIMEOUT = 60.0  # [s wall] node processes import rclpy / PyBullet on 2 shared cores
CALL_TIMEOUT = 10.0  # [s wall] one service call
SETTLE_TIME = 1.0  # [s sim] after a spawn: the object drops onto the table and comes to rest
POLL_PERIOD = 0.25  # [s wall] ground-truth snapshots during an execution
HIT_MIN_DISPLACEMENT = 0.03  # [m]


def config_file(node: str) -> Path:
    """The installed parameter file of `node` (<prefix>/share/affordance_ros/config)."""

    return package_prefix("affordance_ros") / "share/affordance_ros/config" / f"{node}.yaml"


# ---------------------------------------------------------------------- the graph
class Cell:
    """The probe's view of the running graph: clients, subscriptions, bounded waits that
    also notice a node process dying."""

    def __init__(self, probe: GraphProbe, nodes: list[NodeProcess]):
        from geometry_msgs.msg import PoseStamped
        from rclpy.action import ActionClient
        from std_srvs.srv import Trigger

        from affordance_interfaces.action import ExecuteBehavior
        from affordance_interfaces.msg import BehaviorEvent, ObjectArray, TouchSignal, TouchState
        from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject

        self.probe, self.nodes = probe, nodes
        node = probe.node
        self.spawn_client = node.create_client(SpawnObject, "/sim_bridge/spawn_object")
        self.truth_client = node.create_client(GetObjectGroundTruth,
                                               "/sim_bridge/object_ground_truth")
        self.reset_client = node.create_client(Trigger, "/sim_bridge/reset")
        self.tactile_reset_client = node.create_client(Trigger, "/tactile_preprocessor/reset")
        self.action = ActionClient(node, ExecuteBehavior, "/motion_controller/execute_behavior")
        qos = stream_qos(10000)
        self.touch_states = probe.collect(TouchState, "/tactile/touch_state", qos)
        self.events = probe.collect(BehaviorEvent, "/behaviors/events", qos)
        self.objects = probe.collect(ObjectArray, "/perception/objects", qos)
        self.camera_pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())
        # Only the newest /tactile/signal stamp: it says how far the touch stream has got.
        self.signal_time = -1.0

        def on_signal(msg):
            self.signal_time = stamp_to_sec(msg.header.stamp)

        self._signal_sub = node.create_subscription(TouchSignal, "/tactile/signal", on_signal,
                                                    qos)

    def wait_until(self, predicate, timeout: float, what: str) -> None:
        def check():
            for n in self.nodes:
                n.assert_alive()
            return predicate()

        self.probe.wait_until(check, timeout, what)

    def wait_ready(self) -> None:
        """Every service, the action server and every stream matched (bounded waits)."""
        probe, t = self.probe, STARTUP_TIMEOUT
        for client in (self.spawn_client, self.truth_client, self.reset_client,
                       self.tactile_reset_client):
            self.wait_until(client.service_is_ready, t, f"service {client.srv_name}")
        self.wait_until(self.action.server_is_ready, t, "action server execute_behavior")
        for received in (self.touch_states, self.events, self.objects, self.camera_pose):
            probe.wait_matched(received, timeout=t)
        self.wait_until(lambda: self._signal_sub.get_publisher_count() > 0, t,
                        "a publisher on /tactile/signal")
        self.wait_until(lambda: self.signal_time >= 0, t, "the first /tactile/signal")

    def call(self, client, request, timeout: float = CALL_TIMEOUT):
        for n in self.nodes:
            n.assert_alive()
        return self.probe.call(client, request, timeout=timeout)

    def ground_truth(self):
        """(sim time [s], [ObjectState]) from /sim_bridge/object_ground_truth."""
        from affordance_interfaces.srv import GetObjectGroundTruth

        res = self.call(self.truth_client, GetObjectGroundTruth.Request())
        return stamp_to_sec(res.stamp), list(res.objects)

    def settle(self, sim_seconds: float) -> None:
        """Let the physics run `sim_seconds` of sim time (at least that long on the wall)."""
        t0, _ = self.ground_truth()
        self.probe.spin_for(sim_seconds)  # real_time_factor 1: sim time ~ wall time
        self.wait_until(lambda: self.ground_truth()[0] >= t0 + sim_seconds, 30.0,
                        f"{sim_seconds:g} s of sim time")

    def spawn_default_object(self):
        from affordance_interfaces.srv import SpawnObject

        res = self.call(self.spawn_client, SpawnObject.Request(
            shape=obj.shape, dimensions=list(obj.dimensions), mass=obj.mass))
        if not res.success:
            raise RuntimeError(f"spawn_object failed: {res.message}")
        return res

    def reset(self) -> None:
        """Arm to rest, hand open, objects removed; touch filter cleared."""
        from std_srvs.srv import Trigger

        for client in (self.reset_client, self.tactile_reset_client):
            res = self.call(client, Trigger.Request())
            if not res.success:
                raise RuntimeError(f"{client.srv_name} failed: {res.message}")


# ---------------------------------------------------------------------- helpers
def position(p) -> np.ndarray:
    return np.array([p.x, p.y, p.z])


def camera_to_world(pose_msg, point) -> np.ndarray:
    q = pose_msg.pose.orientation
    return quaternion_to_matrix([q.x, q.y, q.z, q.w]) @ point + position(pose_msg.pose.position)


def cm(v) -> str:
    return "(" + ", ".join(f"{100 * x:+.1f}" for x in v) + ") cm"


def describe_object(o) -> str:
    dims = " x ".join(f"{100 * d:g}" for d in o.dimensions)
    return (f"{o.shape} {dims} cm at ({o.pose.position.x:.3f}, {o.pose.position.y:.3f}, "
            f"{o.pose.position.z:.3f}) m, {o.status}")


def spin_until_done_or(cell: Cell, future, seconds: float) -> None:
    """Spin until `future` is done or `seconds` have passed (a polling period)."""
    due = time.monotonic() + seconds
    cell.wait_until(lambda: future.done() or time.monotonic() > due, seconds + 1.0,
                    "the polling period")


def wait_future(cell: Cell, what: str, future, timeout: float):
    cell.wait_until(future.done, timeout, what)
    return future.result()


# ---------------------------------------------------------------------- stage 1
def stage_perception(cell: Cell) -> None:
    """Spawn the default trial object, let it settle, compare ground truth and perception."""

    print(f"\n== stage 1: spawn the default trial object ({obj.shape} "
          f"{' x '.join(f'{100 * d:g}' for d in obj.dimensions)} cm, {obj.mass} kg) and "
          f"perceive it")
    res = cell.spawn_default_object()
    print(f"   spawned: {res.message}")
    cell.settle(SETTLE_TIME)
    stamp, objects = cell.ground_truth()
    (gt,) = objects
    print(f"   ground truth (t={stamp:.2f} s): {describe_object(gt)}")

    # the first frame taken after the settle (camera at 2 Hz of sim time)
    cell.wait_until(lambda: cell.objects and stamp_to_sec(cell.objects[-1].header.stamp) >= stamp,
                    30.0, "a /perception/objects frame after the settle")
    frame = next(m for m in cell.objects if stamp_to_sec(m.header.stamp) >= stamp)
    cell.wait_until(lambda: cell.camera_pose, 10.0, "the latched /camera/pose")
    print(f"   perceived (frame t={stamp_to_sec(frame.header.stamp):.2f} s, "
          f"{frame.header.frame_id}): {len(frame.objects)} object(s)")
    truth = position(gt.pose.position)
    if not frame.objects:
        print("     (nothing perceived on the table)")
    for o in frame.objects:
        centre = camera_to_world(cell.camera_pose[-1], position(o.position))
        error = np.linalg.norm(centre - truth)
        print(f"     object {o.id}: {o.pixel_count} px, {len(o.surfaces)} surface(s), centre "
              f"in world ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) m, "
              f"{100 * error:.1f} cm from the ground truth")


# ---------------------------------------------------------------------- stage 2
@dataclass(frozen=True)
class Trial:
    name: str
    expected: str  # grasped / hit / released / clenched
    speed: float  # V [m/s]
    hand_clenched: bool = False
    reflex_disable_time: float = -1.0  # [s from the plan start], < 0 = never

    def goal(self):
        from affordance_interfaces.action import ExecuteBehavior

        disable = self.reflex_disable_time >= 0
        return ExecuteBehavior.Goal(behavior="swing_hand", parameters=[self.speed, 0.0],
                                    hand_clenched=self.hand_clenched, disable_reflex=disable,
                                    reflex_disable_time=max(self.reflex_disable_time, 0.0))

    def describe(self) -> str:
        hand = "clenched fist" if self.hand_clenched else "open hand"
        reflex = (f", reflex disabled at t={self.reflex_disable_time:.2f} s"
                  if self.reflex_disable_time >= 0 else "")
        return f"V={self.speed:g} m/s, {hand}{reflex}"


@dataclass
class TrialRun:
    trial: Trial
    result: object = None  # ExecuteBehavior.Result
    plan: str = ""  # the controller's plan summary (STARTED event)
    touch: list = field(default_factory=list)  # (state name, segment start [s from plan start])
    statuses: list = field(default_factory=list)  # (t [s from plan start], status), changes
    start: object = None  # ObjectState before the goal
    end: object = None  # ObjectState after the result
    wall: float = 0.0

    @property
    def displacement(self) -> np.ndarray:
        return position(self.end.pose.position) - position(self.start.pose.position)

    def verdict(self) -> tuple[bool, str]:
        kind = self.trial.expected
        end, states = self.end.status, [s for s, _ in self.touch]
        ever_in_hand = any(s == "in_hand" for _, s in self.statuses) or end == "in_hand"
        moved = float(np.linalg.norm(self.displacement))
        if not self.result.success:
            return False, f"the execution failed: {self.result.summary}"
        if kind == "grasped":
            return end == "in_hand", f"expected in_hand at the end, got {end}"
        if kind == "hit":
            ok = end != "in_hand" and moved > HIT_MIN_DISPLACEMENT and "ONF" in states
            return ok, (f"expected a hit (not in hand, moved > {100 * HIT_MIN_DISPLACEMENT:g}"
                        f" cm, an ONF touch): {end}, moved {100 * moved:.1f} cm, touch "
                        f"{states}")
        if kind == "released":
            return end != "in_hand", f"expected released (not in hand at the end), got {end}"
        if kind == "clenched":
            return not ever_in_hand, ("expected never in hand, got "
                                      f"{[s for _, s in self.statuses]}")
        raise ValueError(f"unknown expected outcome {kind!r}")


def plan_release_time(speed: float) -> tuple[float, str]:
    """Plan the slow swing in-process (the controller's core and its installed config) and
    pick the middle of the withdraw phase: the object is in the hand then, the reflex is
    disabled and the hand opens on the way back."""

    config = MotionConfig.from_yaml(config_file("motion_controller"))
    kinematics = ArmKinematics.from_sim_config(SimCellConfig())
    try:
        plan = plan_swing_hand(kinematics, speed, 0.0, False, -1.0, config,
                               start_configuration=np.array(config.rest_pose))
    finally:
        kinematics.close()
    withdraw = plan.phase("withdraw")
    phases = ", ".join(f"{p.name} {p.start:.2f}-{p.end:.2f} s" for p in plan.phases)
    return round(withdraw.start + 0.5 * withdraw.duration, 2), phases


def trials(quick: bool) -> list[Trial]:
    out = [Trial("slow open-hand swing", "grasped", 0.1),
           Trial("fast open-hand swing", "hit", 0.6)]
    if not quick:
        disable, phases = plan_release_time(0.1)
        print(f"   plan of the V=0.1 swing: {phases}; reflex disabled mid-withdraw at "
              f"{disable:.2f} s")
        out += [Trial("slow swing, reflex disabled on the way back", "released", 0.1,
                      reflex_disable_time=disable),
                Trial("clenched-fist swing", "clenched", 0.2, hand_clenched=True)]
    return out


def execute(cell: Cell, trial: Trial, timeout: float = 120.0) -> TrialRun:
    """Send one goal; while it runs, snapshot the object's ground truth every POLL_PERIOD."""
    from affordance_interfaces.msg import BehaviorEvent

    run = TrialRun(trial)
    _, (run.start,) = cell.ground_truth()
    cell.touch_states.clear()
    cell.events.clear()
    wall0 = time.monotonic()
    handle = wait_future(cell, "goal response", cell.action.send_goal_async(trial.goal()),
                            20.0)
    if not handle.accepted:
        raise RuntimeError(f"goal {trial.name} rejected")
    result_future = handle.get_result_async()
    snapshots = []  # (sim time, status)
    deadline = time.monotonic() + timeout
    while not result_future.done():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no result for {trial.name} within {timeout:.0f} s")
        stamp, objects = cell.ground_truth()
        snapshots.append((stamp, objects[0].status))
        spin_until_done_or(cell, result_future, POLL_PERIOD)
    run.result = result_future.result().result
    run.wall = time.monotonic() - wall0
    end_stamp, (run.end,) = cell.ground_truth()
    snapshots.append((end_stamp, run.end.status))

    # The execution's sim-time window from its life-cycle events; plan start = end - duration.
    def event(kind):
        return next((e for e in cell.events
                     if e.execution_id == run.result.execution_id and e.event == kind), None)

    cell.wait_until(lambda: event(BehaviorEvent.SUCCEEDED) or event(BehaviorEvent.FAILED),
                    10.0, "the execution's final /behaviors/events message")
    cell.wait_until(lambda: event(BehaviorEvent.STARTED), 10.0, "the STARTED event")
    started = event(BehaviorEvent.STARTED)
    run.plan = started.detail or started.phase  # the controller puts its plan summary here
    finished = stamp_to_sec((event(BehaviorEvent.SUCCEEDED)
                             or event(BehaviorEvent.FAILED)).header.stamp)
    t0 = finished - run.result.duration
    # every touch state decided up to the end has arrived once /tactile/signal has passed it
    cell.wait_until(lambda: cell.signal_time >= finished, 10.0, "/tactile/signal past the end")
    window = (stamp_to_sec(started.header.stamp), finished)
    run.touch = [(STATE_NAMES[m.state], stamp_to_sec(m.segment_start) - t0)
                 for m in cell.touch_states
                 if window[0] <= stamp_to_sec(m.header.stamp) <= window[1]]
    for stamp, status in snapshots:
        if not run.statuses or run.statuses[-1][1] != status:
            run.statuses.append((stamp - t0, status))
    return run


def report(run: TrialRun) -> bool:
    res = run.result
    print(f"   plan: {run.plan}")
    touch = " -> ".join(f"{s} (from {t:.2f} s)" for s, t in run.touch) or "no change (OFF)"
    print(f"   touch states: {touch}")
    print(f"   result: {'succeeded' if res.success else 'FAILED'}: {res.summary} "
          f"(sim {res.duration:.2f} s, wall {run.wall:.1f} s)")
    statuses = " -> ".join(f"{s} ({t:.2f} s)" if t > 0 else s for t, s in run.statuses)
    print(f"   object status: {statuses}")
    d = run.displacement
    print(f"   object at the end: {describe_object(run.end)}; displaced {cm(d)}, "
          f"|d| = {100 * np.linalg.norm(d):.1f} cm")
    ok, why = run.verdict()
    print(f"   {'OK' if ok else 'MISMATCH'}: expected {run.trial.expected}"
          f"{'' if ok else ' - ' + why}")
    return ok


def stage_trials(cell: Cell, quick: bool) -> list[bool]:
    print("\n== stage 2: swing-hand goals on /motion_controller/execute_behavior")
    outcomes = []
    for k, trial in enumerate(trials(quick)):
        print(f"\n-- trial {k + 1}: {trial.name} ({trial.describe()}), expected: "
              f"{trial.expected}")
        if k > 0:  # the first trial uses the object of stage 1
            cell.reset()
            res = cell.spawn_default_object()
            cell.settle(SETTLE_TIME)
            print(f"   reset the cell, respawned: {res.message}")
        outcomes.append(report(execute(cell, trial)))
    return outcomes


# ---------------------------------------------------------------------- main
def import_pybullet_quietly() -> None:
    """Import PyBullet (the motion core uses it) with its C-level build-time banner sent to
    stderr: printed on the C stdout, it would otherwise land at a random place in the log."""
    import ctypes

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        import pybullet  # noqa: F401

        ctypes.CDLL(None).fflush(None)
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def stage_shutdown(nodes: list[NodeProcess]) -> list[str]:
    """SIGINT every node, the last started first; return the problems (crash, unclean exit)."""
    print("\n== stage 3: stopping the nodes (SIGINT)")
    problems = []
    for node in reversed(nodes):
        try:
            node.stop()
            print(f"   {node.name}: exited cleanly")
        except NodeProcessError as exc:
            problems.append(node.name)
            print(f"   {node.name}: NOT CLEAN - {str(exc).splitlines()[0]}")
            print(tail(node.output()))
    return problems


def tail(text: str, lines: int = 40) -> str:
    return "\n".join("     | " + line for line in text.splitlines()[-lines:])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="only the slow (grasp) and the fast (hit) swing")
    args = parser.parse_args(argv)

    sys.stdout.reconfigure(line_buffering=True)  # log lines appear as they happen
    import_pybullet_quietly()
    # A node that crashes with a signal then prints its Python stacks in its output.
    os.environ.setdefault("PYTHONFAULTHANDLER", "1")
    t_start = time.monotonic()
    print("cell demo: " + ", ".join(name for name, _ in NODES)
          + " as separate processes over DDS" + (" (quick)" if args.quick else ""))
    with isolated_domain() as domain, GraphProbe(domain, "cell_demo") as probe:
        print(f"   ROS_DOMAIN_ID {domain}; starting the nodes")
        # The context managers stop every node also when a stage raises.
        with contextlib.ExitStack() as stack:
            nodes = [stack.enter_context(NodeProcess(name, domain_id=domain,
                                                     params_files=[config_file(name)],
                                                     parameters=params))
                     for name, params in NODES]
            try:
                cell = Cell(probe, nodes)
                cell.wait_ready()
                print(f"   all nodes up, services and streams matched "
                      f"({time.monotonic() - t_start:.1f} s)")
                stage_perception(cell)
                outcomes = stage_trials(cell, args.quick)
            except Exception as exc:
                traceback.print_exc()
                for node in nodes:
                    print(f"   {node.name} ({'running' if node.alive() else 'exited'}), "
                          f"last output:\n{tail(node.output())}")
                print(f"\nRESULT: ERROR - {type(exc).__name__}: {exc}")
                return 1
            problems = stage_shutdown(nodes)
    matched = sum(outcomes)
    ok = matched == len(outcomes) and not problems
    print(f"\nRESULT: {'OK' if ok else 'FAILED'} - {matched}/{len(outcomes)} swing-hand "
          f"outcomes as expected, "
          + (f"unclean exit of {', '.join(problems)}" if problems else "all nodes exited cleanly")
          + f" ({time.monotonic() - t_start:.0f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
