"""sim_bridge: the PyBullet cell in place of the Motoman arm, the Gifu hand and the SR-4000.

Publishes exactly what the hardware drivers publish (/joint_states, /tactile/contacts,
/camera/depth/image + /camera/confidence + /camera/camera_info with one stamp, /camera/pose)
plus /clock, and follows the same commands (/arm_controller/joint_trajectory,
/hand_controller/commands). Sim-only services: ~/reset, ~/pause, ~/spawn_object,
~/object_ground_truth.

Time runs in lock-step: the main thread steps the physics, publishes the streams that are due
on the sim clock and paces itself to `real_time_factor` (1 = wall clock, 10 = ten times
faster, 0 = as fast as possible). Commands and services run on an executor thread that sleeps
in the middleware until something arrives (a spin_once per step costs ~0.7 ms, more than the
physics step) and apply between two steps under `self.lock`.
"""

from __future__ import annotations

import array
import functools
import math
import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from affordance_interfaces.msg import ObjectState, TactileContacts
from affordance_interfaces.srv import GetObjectGroundTruth, SpawnObject
from affordance_ros.core.common.pacing import Pacer
from affordance_ros.core.sim import SimCell, SimCellConfig
from affordance_ros.core.sim.lockstep import StreamSchedule
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_setting,
    non_negative,
    run_node,
    sec_to_stamp,
    stamp_to_sec,
    stream_qos,
)
from affordance_ros.nodes.conversions import set_pose
from affordance_ros.nodes.driver_topics import CommandRefusals, create_driver_topics


class SimBridge(Node):
    def __init__(self):
        super().__init__("sim_bridge")
        p = functools.partial(declare_setting, self)

        config_file = p("sim_config_file", "", "SimCellConfig YAML; '' = built-in defaults "
                        "(= config/sim_cell.yaml)")
        seed = p("seed", 0, "seeds objects, camera noise and IK restarts")
        self.real_time_factor = float(p(
            "real_time_factor", 1.0, "sim time per wall time: 1 = wall-clock pace, 10 = 10x "
            "faster, 0 = as fast as possible", read_only=False, lo=0.0))
        rates = {
            "clock": p("clock_rate", 100.0, "[Hz of sim time] /clock; every use_sim_time node "
                       "takes each one; 0 = off", lo=0.0),
            "joint_states": p("joint_state_rate", 240.0, "[Hz] /joint_states; 0 = off",
                              lo=0.0),
            "tactile": p("tactile_rate", 240.0, "[Hz] /tactile/contacts; 0 = off", lo=0.0),
            "camera": p("camera_rate", 2.0, "[Hz] depth + confidence + camera_info (one "
                        "stamp); 0 = off", lo=0.0),
        }
        self.camera_noise = p("camera_noise", True, "~1 cm depth noise of the SR-4000",
                              read_only=False)
        self.render_without_subscribers = p(
            "render_without_subscribers", False, "render camera frames nobody subscribed to "
            "(benchmarks only)", read_only=False)
        self.hand_max_velocity = float(p(
            "hand_max_velocity", 2.0, "[rad/s] finger servo limit (0 = the sim config's): "
            "the controller ramps its own setpoints at up to 2 rad/s (opening), and setpoints "
            "that arrive in bursts then move the fingers no faster", lo=0.0))
        self.world_frame = p("world_frame", "world", "frame of /camera/pose")
        self.status_period = float(p("status_period", 10.0, "[s wall] progress log line; "
                                     "0 = silent", read_only=False, lo=0.0))
        self.status_due = time.monotonic() + self.status_period
        depth = p("qos_depth", 1000, "keep-last depth of the reliable stream writers: ~4 s of "
                  "240 Hz a slow recorder may lag", lo=1, hi=100000)

        config = SimCellConfig.from_yaml(config_file) if config_file else SimCellConfig()
        self.cell = SimCell(config, seed=seed)
        self.schedule = StreamSchedule(rates, start_time=self.cell.time)
        self.pacer = Pacer(self.real_time_factor, start=self.cell.time)
        self.live = LiveParameters(self)
        self.live.parameter("real_time_factor", self.real_time_factor,
                            non_negative, self._set_real_time_factor)
        self.live.parameter("camera_noise", self.camera_noise, bool,
                            lambda v: setattr(self, "camera_noise", v))
        self.live.parameter("render_without_subscribers", self.render_without_subscribers,
                            bool, lambda v: setattr(self, "render_without_subscribers", v))
        self.live.parameter("status_period", self.status_period,
                            non_negative, self._set_status_period)

        # 240 Hz: a keep-last 10 writer drops ticks a reader (a recorder) is 40 ms late for
        self.clock_pub = self.create_publisher(Clock, "/clock", stream_qos(depth))
        self.pubs = create_driver_topics(self, depth, self.on_trajectory, self.on_hand_command)
        self.create_service(Trigger, "~/reset", self.on_reset)
        # Pause: no stepping, no streams (sim time stands still, so every use_sim_time node
        # idles too) - e.g. while batch-mode workers need the CPU.
        self.paused = False
        self.create_service(SetBool, "~/pause", self.on_pause)
        self.create_service(SpawnObject, "~/spawn_object", self.on_spawn)
        self.create_service(GetObjectGroundTruth, "~/object_ground_truth", self.on_ground_truth)

        self.lock = threading.Lock()  # the cell is touched by the loop and by callbacks
        self._joint_names = list(self.cell.joint_names)
        self._zone_names = list(self.cell.tactile().zone_names)
        self.refuse = CommandRefusals(self.get_logger())
        self.frames = 0
        self._publish_camera_pose()
        self.get_logger().info(
            f"PyBullet cell ready (seed {seed}, dt {self.cell.timestep:.5f} s, "
            f"real_time_factor {self.real_time_factor:g}, rates {self.schedule.rates})")

    # ------------------------------------------------------------------ main loop
    def run(self) -> None:
        """Step, publish what is due; pace to real_time_factor. Callbacks run on another
        thread (see module docstring) and take self.lock, so they land between steps."""
        publish = {"clock": self.publish_clock, "joint_states": self.publish_joint_states,
                   "tactile": self.publish_tactile, "camera": self.publish_camera}
        while rclpy.ok(context=self.context):
            if self.paused:
                time.sleep(0.05)
                continue
            with self.lock:
                self.cell.step()
                t = self.cell.time
                try:
                    for stream in self.schedule.due(t):
                        publish[stream](t)
                except Exception:  # a publish racing SIGINT's context shutdown: just stop
                    if rclpy.ok(context=self.context):
                        raise
                    break
            wait = self.pacer.wait_time(t)
            if wait > 0:
                time.sleep(wait)
            if self.status_period > 0 and time.monotonic() > self.status_due:
                self.status_due += self.status_period
                self.get_logger().info(
                    f"sim time {t:.1f} s, real-time factor {self.pacer.achieved(t):.1f}, "
                    f"{self.frames} camera frames, {self.refuse.count} commands refused")

    def _set_real_time_factor(self, rate: float) -> None:
        # One new Pacer, swapped in whole: the loop paces outside the lock and must never see
        # the new rate with the old origin (a long sleep).
        with self.lock:
            self.real_time_factor = rate
            self.pacer = Pacer(rate, start=self.cell.time)

    def _set_status_period(self, period: float) -> None:
        self.status_due = time.monotonic() + period  # first line one period from now
        self.status_period = period

    # ------------------------------------------------------------------ streams
    def publish_clock(self, t: float) -> None:
        self.clock_pub.publish(Clock(clock=sec_to_stamp(t)))

    def publish_joint_states(self, t: float) -> None:
        js = self.cell.joint_state()
        # array('d') takes rclpy's fast path for float64[] (lists are checked item by item)
        msg = JointState(name=self._joint_names, position=float_array(js.positions),
                         velocity=float_array(js.velocities), effort=float_array(js.efforts))
        msg.header.stamp = sec_to_stamp(t)
        msg.header.frame_id = "base_link"
        self.pubs.joint_states.publish(msg)

    def publish_tactile(self, t: float) -> None:
        reading = self.cell.tactile()
        msg = TactileContacts(zone_names=self._zone_names, contact=reading.contact.tolist(),
                              force=float_array(reading.force))
        msg.header.stamp = sec_to_stamp(t)
        msg.header.frame_id = "palm"
        self.pubs.tactile.publish(msg)

    def publish_camera(self, t: float) -> None:
        # Rendering costs ~130 physics steps: skip it when nobody listens.
        if not self.render_without_subscribers and not self.pubs.camera_listened():
            return
        image = self.cell.render_camera(noise=self.camera_noise)
        self.pubs.publish_camera(image.depth, image.confidence, image.intrinsics,
                                 sec_to_stamp(t), image.frame_id)
        self.frames += 1

    def _publish_camera_pose(self) -> None:
        position, orientation = self.cell.camera_pose()
        self.pubs.publish_camera_pose(position, orientation, sec_to_stamp(self.cell.time),
                                      self.world_frame)

    # ------------------------------------------------------------------ commands
    def on_trajectory(self, msg: JointTrajectory) -> None:
        points = [{"positions": list(pt.positions),
                   "velocities": list(pt.velocities) or None,
                   "time_from_start": stamp_to_sec(pt.time_from_start)} for pt in msg.points]
        start = stamp_to_sec(msg.header.stamp)
        now = self.cell.time
        # ROS convention: a zero stamp means "start now"; a stamp in the past starts now too
        # (the points are not replayed faster to catch up).
        start = now if start <= 0 or start < now else start
        try:
            with self.lock:
                self.cell.follow_trajectory(list(msg.joint_names), points, start_time=start)
        except ValueError as exc:
            self.refuse("/arm_controller/joint_trajectory", exc)
            return
        self.get_logger().debug(
            f"following {len(points)}-point trajectory from t={start:.3f} s")

    def on_hand_command(self, msg: Float64MultiArray) -> None:
        try:
            values = [float(v) for v in msg.data]
            bad = [i for i, v in enumerate(values) if not math.isfinite(v)]
            if bad:
                raise ValueError(f"non-finite hand target(s) at index {bad}")
            maxv = self.hand_max_velocity if self.hand_max_velocity > 0 else None
            with self.lock:
                self.cell.set_hand_targets(values, max_velocities=maxv)
        except ValueError as exc:
            self.refuse("/hand_controller/commands", exc)

    # ------------------------------------------------------------------ services
    def on_reset(self, request, response):
        with self.lock:
            self.cell.reset()
            self.pacer.restart(self.cell.time)
        response.success, response.message = True, "arm at rest, hand open, objects removed"
        self.get_logger().info("reset")
        return response

    def on_pause(self, request, response):
        with self.lock:
            self.paused = bool(request.data)
            if not self.paused:
                self.pacer.restart(self.cell.time)  # no catching up on the paused wall time
        response.success = True
        response.message = f"{'paused' if self.paused else 'running'} at sim time " \
                           f"{self.cell.time:.3f} s"
        self.get_logger().info(response.message)
        return response

    def on_spawn(self, request, response):
        with self.lock:
            return self._spawn(request, response)

    def _spawn(self, request, response):
        try:
            if request.clear_existing:
                self.cell.remove_objects()
            position = orientation = None
            if request.use_pose:
                pp, po = request.pose.position, request.pose.orientation
                position = (pp.x, pp.y) if request.rest_on_table else (pp.x, pp.y, pp.z)
                orientation = (po.x, po.y, po.z, po.w)
                if not all(math.isfinite(v) for v in (*position, *orientation)):
                    raise ValueError("pose has non-finite values")
                if np.linalg.norm(orientation) < 1e-9:
                    raise ValueError("pose orientation is a zero quaternion")
            if not (math.isfinite(request.mass) and request.mass >= 0):
                raise ValueError(f"mass must be >= 0 (0 = default), got {request.mass}")
            body = self.cell.spawn_object(request.shape or None,
                                          list(request.dimensions) or None,
                                          position=position, orientation=orientation,
                                          mass=request.mass or None)
        except ValueError as exc:
            response.success, response.message = False, f"spawn refused: {exc}"
            self.get_logger().error(response.message)
            return response
        state = next(s for s in self.cell.object_ground_truth() if s.id == body)
        response.success = True
        response.object = object_state_msg(state)
        response.message = (f"spawned {state.shape} {np.round(state.dimensions, 3).tolist()} m "
                            f"at {np.round(state.position, 3).tolist()}")
        self.get_logger().info(response.message)
        return response

    def on_ground_truth(self, request, response):
        with self.lock:
            response.stamp = sec_to_stamp(self.cell.time)
            states = self.cell.object_ground_truth()
        response.success = True
        response.objects = [object_state_msg(s) for s in states]
        response.message = f"{len(response.objects)} object(s)"
        return response

    def close(self) -> None:
        self.cell.close()


def float_array(values: np.ndarray) -> array.array:
    return array.array("d", np.ascontiguousarray(values, dtype=np.float64).tobytes())


def object_state_msg(state) -> ObjectState:
    msg = ObjectState(id=int(state.id), shape=state.shape,
                      dimensions=[float(d) for d in state.dimensions], status=state.status)
    set_pose(msg.pose, state.position, state.orientation)
    (msg.linear_velocity.x, msg.linear_velocity.y,
     msg.linear_velocity.z) = map(float, state.linear_velocity)
    return msg


def spin_lockstep(node: SimBridge) -> None:
    """Callbacks on an executor thread, the physics loop on this one.

    Shutdown order matters: the executor thread must have left its wait set before the
    executor is shut down and the node destroyed (otherwise rclpy can abort or segfault,
    cf. ros2/rclpy#968), so it spins in short slices until told to stop and is joined first."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()

    def spin_callbacks() -> None:
        while not stop.is_set() and rclpy.ok(context=node.context):
            try:
                executor.spin_once(timeout_sec=0.1)  # waits in the middleware, GIL released
            except ExternalShutdownException:
                break
            except Exception:
                if not rclpy.ok(context=node.context):
                    break  # SIGINT shut the context down between the check and the wait
                raise

    spinner = threading.Thread(target=spin_callbacks, daemon=True)
    spinner.start()
    try:
        node.run()
    finally:
        stop.set()
        spinner.join(timeout=5.0)
        executor.shutdown(timeout_sec=1.0)


def main(args=None) -> int:
    return run_node(SimBridge, args, spin=spin_lockstep)


if __name__ == "__main__":
    sys.exit(main())

