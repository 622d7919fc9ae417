"""A reliable std_msgs/String subscriber in its own process (for the acknowledgement test)."""

import sys

import rclpy
from std_msgs.msg import String

from affordance_ros.nodes.common import run_node, stream_qos


def make_node():
    node = rclpy.create_node("string_sink")
    node.create_subscription(String, "/ack_probe", lambda msg: None, stream_qos(100))
    return node


if __name__ == "__main__":
    sys.exit(run_node(make_node))
