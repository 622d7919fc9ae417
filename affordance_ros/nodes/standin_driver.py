"""standin_driver: a small process that replaces sim_bridge the way the real drivers would.

Not the simulator: no PyBullet, no /clock (wall-clock ROS time, use_sim_time false), none of
the sim-only services. It publishes and follows the driver topics of docs/hardware.md:

* /joint_states (7 arm + 16 hand joints, sim_bridge's names and order) at joint_state_rate;
  the arm follows /arm_controller/joint_trajectory kinematically, the hand follows
  /hand_controller/commands at a capped speed;
* /tactile/contacts: the 16 zones, never in contact (no physics), at tactile_rate;
* /camera/depth/image + /camera/confidence + /camera/camera_info (one stamp) at camera_rate
  and the latched /camera/pose: the sim camera's intrinsics and mount, ray-cast against the
  table and the objects an operator placed with ~/place_object (removed by ~/clear_objects).

Core: affordance_ros/core/drivers/standin.py.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from affordance_interfaces.msg import ObjectState, TactileContacts
from affordance_interfaces.srv import SpawnObject
from affordance_ros.core.drivers.standin import (
    CAMERA_FRAME,
    KinematicRobot,
    ObjectTable,
    StandinConfig,
    SyntheticRangeCamera,
    parse_urdf_limits,
    zone_names,
)
from affordance_ros.nodes.common import (
    LiveParameters,
    declare_config,
    declare_setting,
    run_node,
    stamp_to_sec,
)
from affordance_ros.nodes.conversions import set_pose
from affordance_ros.nodes.driver_topics import CommandRefusals, create_driver_topics


def default_urdf() -> Path | None:
    """The installed cell URDF (joint limits), or the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory("affordance_ros")) / "urdf" / "cell.urdf"
    except Exception:  # not installed: running from the source tree
        path = Path(__file__).resolve().parents[2] / "urdf" / "cell.urdf"
    return path if path.is_file() else None


class StandinDriver(Node):
    def __init__(self):
        super().__init__("standin_driver")
        self.config = declare_config(self, StandinConfig)
        p = functools.partial(declare_setting, self)

        rates = {"joint_states": p("joint_state_rate", 100.0, "[Hz] /joint_states; 0 = off",
                                   lo=0.0),
                 "tactile": p("tactile_rate", 100.0, "[Hz] /tactile/contacts; 0 = off",
                              lo=0.0),
                 "camera": p("camera_rate", 2.0, "[Hz] depth + confidence + camera_info (one "
                             "stamp); 0 = off", lo=0.0)}
        self.camera_noise = p("camera_noise", True, "~1 cm depth noise like the SR-4000",
                              read_only=False)
        self.render_without_subscribers = p(
            "render_without_subscribers", False, "render camera frames nobody subscribed to "
            "(benchmarks only)", read_only=False)
        self.world_frame = p("world_frame", "world", "frame of /camera/pose")
        urdf_file = p("urdf_file", "", "URDF of the joint limits; '' = installed "
                      "urdf/cell.urdf, 'none' = no limits")
        depth = p("qos_depth", 1000, "keep-last depth of the reliable stream writers: ~4 s of "
                  "240 Hz a slow recorder may lag", lo=1, hi=100000)
        self.live = LiveParameters(self)
        self.live.parameter("camera_noise", self.camera_noise, bool,
                            lambda v: setattr(self, "camera_noise", v))
        self.live.parameter("render_without_subscribers", self.render_without_subscribers,
                            bool, lambda v: setattr(self, "render_without_subscribers", v))

        limits = None
        if urdf_file != "none":
            path = Path(urdf_file) if urdf_file else default_urdf()
            if path is None or not path.is_file():
                raise FileNotFoundError(f"urdf_file {urdf_file!r} not found")
            limits = parse_urdf_limits(path.read_text())
        self.robot = KinematicRobot(self.config, limits=limits)
        self.camera = SyntheticRangeCamera(self.config)
        self.scene = ObjectTable(self.config)
        self._zones = zone_names()
        self._names = list(self.robot.names)
        self.refuse = CommandRefusals(self.get_logger())

        self.pubs = create_driver_topics(self, depth, self.on_trajectory, self.on_hand_command)
        self.create_service(SpawnObject, "~/place_object", self.on_place)
        self.create_service(Trigger, "~/clear_objects", self.on_clear)
        publish = {"joint_states": self.publish_joint_states, "tactile": self.publish_tactile,
                   "camera": self.publish_camera}
        for stream, rate in rates.items():
            if rate < 0 or not math.isfinite(rate):
                raise ValueError(f"{stream} rate must be >= 0 Hz, got {rate}")
            if rate > 0:
                self.create_timer(1.0 / rate, publish[stream])
        self.robot.update(self.now())
        self.publish_camera_pose()
        self.get_logger().info(
            f"stand-in driver (kinematic arm + hand, ray-cast SR-4000) ready: rates {rates} Hz, "
            f"{'URDF joint limits' if limits else 'no joint limits'}")

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------ streams
    def publish_joint_states(self) -> None:
        msg = JointState(name=self._names)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.robot.update(stamp_to_sec(msg.header.stamp))
        msg.position = self.robot.positions.tolist()
        msg.velocity = self.robot.velocities.tolist()
        msg.effort = [0.0] * len(self._names)
        msg.header.frame_id = "base_link"
        self.pubs.joint_states.publish(msg)

    def publish_tactile(self) -> None:
        n = len(self._zones)
        msg = TactileContacts(zone_names=self._zones, contact=[False] * n, force=[0.0] * n)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "palm"
        self.pubs.tactile.publish(msg)

    def publish_camera(self) -> None:
        if not self.render_without_subscribers and not self.pubs.camera_listened():
            return
        depth, confidence = self.camera.render(self.scene.objects, noise=self.camera_noise)
        self.pubs.publish_camera(depth, confidence, self.camera.intrinsics,
                                 self.get_clock().now().to_msg(), CAMERA_FRAME)

    def publish_camera_pose(self) -> None:
        self.pubs.publish_camera_pose(self.camera.position, self.camera.orientation,
                                      self.get_clock().now().to_msg(), self.world_frame)

    # ------------------------------------------------------------------ commands
    def on_trajectory(self, msg: JointTrajectory) -> None:
        points = [{"positions": list(pt.positions), "velocities": list(pt.velocities),
                   "time_from_start": stamp_to_sec(pt.time_from_start)} for pt in msg.points]
        now = self.now()
        start = stamp_to_sec(msg.header.stamp)
        try:  # zero stamp or a stamp in the past: start now (ROS convention)
            end = self.robot.follow_trajectory(list(msg.joint_names), points,
                                               start if start > now else now, now)
        except ValueError as exc:
            self.refuse("/arm_controller/joint_trajectory", exc)
            return
        self.get_logger().debug(f"following {len(points)} points until t={end:.3f} s")

    def on_hand_command(self, msg: Float64MultiArray) -> None:
        try:
            self.robot.update(self.now())
            self.robot.set_hand_targets(list(msg.data))
        except ValueError as exc:
            self.refuse("/hand_controller/commands", exc)

    # ------------------------------------------------------------------ operator services
    def on_place(self, request, response):
        try:
            position = orientation = None
            if request.use_pose:  # else: at the spot, random orientation (as the sim spawns)
                pp, po = request.pose.position, request.pose.orientation
                position = (pp.x, pp.y) if request.rest_on_table else (pp.x, pp.y, pp.z)
                orientation = (po.x, po.y, po.z, po.w)
            obj = self.scene.place(request.shape, list(request.dimensions), position,
                                   orientation, random_orientation=not request.use_pose,
                                   clear_existing=request.clear_existing)
        except ValueError as exc:
            response.success, response.message = False, f"place refused: {exc}"
            self.get_logger().error(response.message)
            return response
        state = ObjectState(id=obj.id, shape=obj.shape, dimensions=list(obj.dimensions),
                            status=ObjectState.STATUS_ON_TABLE)
        set_pose(state.pose, obj.position, obj.orientation)
        response.success, response.object = True, state
        response.message = (f"placed {obj.shape} {np.round(obj.dimensions, 3).tolist()} m at "
                            f"{np.round(obj.position, 3).tolist()}")
        self.get_logger().info(response.message)
        return response

    def on_clear(self, request, response):
        n = self.scene.clear()
        response.success, response.message = True, f"removed {n} object(s)"
        self.get_logger().info(response.message)
        return response


def main(args=None) -> int:
    return run_node(StandinDriver, args)


if __name__ == "__main__":
    sys.exit(main())
