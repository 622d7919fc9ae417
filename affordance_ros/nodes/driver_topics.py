"""The driver topics of docs/hardware.md as the drivers' side sees them, shared by sim_bridge and
standin_driver: both stand in for the Motoman, Gifu and SR-4000 drivers, so they publish and
follow the same topics with the same QoS and fill the camera messages the same way."""

from __future__ import annotations

from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from rclpy.publisher import Publisher
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from affordance_interfaces.msg import TactileContacts
from affordance_ros.nodes.common import latched_qos, stream_qos
from affordance_ros.nodes.conversions import array_to_image, intrinsics_to_camera_info, set_pose


@dataclass(frozen=True)
class DriverPublishers:
    joint_states: Publisher
    tactile: Publisher
    depth: Publisher
    confidence: Publisher
    camera_info: Publisher
    camera_pose: Publisher

    def camera_listened(self) -> bool:
        """Whether any camera stream has a subscriber (rendering a frame is the costly part)."""
        return (self.depth.get_subscription_count() + self.confidence.get_subscription_count()
                + self.camera_info.get_subscription_count()) > 0

    def publish_camera(self, depth, confidence, intrinsics, stamp, frame_id: str) -> None:
        """One range frame: depth and confidence as 32FC1 (depth per REP 118: metres, NaN = no
        return) and the CameraInfo, all with one stamp."""
        self.depth.publish(array_to_image(depth, stamp, frame_id))
        self.confidence.publish(array_to_image(confidence, stamp, frame_id))
        self.camera_info.publish(intrinsics_to_camera_info(intrinsics, stamp, frame_id))

    def publish_camera_pose(self, position, orientation, stamp, frame_id: str) -> None:
        """The camera's optical frame in `frame_id` (position, quaternion xyzw)."""
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id
        set_pose(msg.pose, position, orientation)
        self.camera_pose.publish(msg)


class CommandRefusals:
    """Counts and logs the arm and hand commands a driver refused (malformed or out of limits):
    the driver keeps running and keeps its last command."""

    def __init__(self, logger):
        self.count = 0
        self._logger = logger

    def __call__(self, topic: str, exc: Exception) -> None:
        self.count += 1
        self._logger.error(f"refused command #{self.count} on {topic}: {exc}")


def create_driver_topics(node, depth: int, on_trajectory, on_hand_command) -> DriverPublishers:
    """The publishers of the driver streams (joint and tactile streams keep `depth` messages,
    the camera 10, its pose latched) and the subscriptions to the arm and hand commands."""
    qos = stream_qos(depth)
    cam_qos = stream_qos(10)
    pubs = DriverPublishers(
        joint_states=node.create_publisher(JointState, "/joint_states", qos),
        tactile=node.create_publisher(TactileContacts, "/tactile/contacts", qos),
        depth=node.create_publisher(Image, "/camera/depth/image", cam_qos),
        confidence=node.create_publisher(Image, "/camera/confidence", cam_qos),
        camera_info=node.create_publisher(CameraInfo, "/camera/camera_info", cam_qos),
        camera_pose=node.create_publisher(PoseStamped, "/camera/pose", latched_qos()))
    node.create_subscription(JointTrajectory, "/arm_controller/joint_trajectory", on_trajectory,
                             stream_qos(10))
    node.create_subscription(Float64MultiArray, "/hand_controller/commands", on_hand_command, qos)
    return pubs
