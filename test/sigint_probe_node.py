"""A node whose main thread is almost always inside a __del__, where a KeyboardInterrupt
cannot propagate and Python prints "Exception ignored in ..." with a traceback. Used by
test_run_node_shutdown to deliver SIGINT there."""

from __future__ import annotations

import signal
import sys
import time

import rclpy

from affordance_ros.nodes.common import run_node


class SlowToCollect:
    def __del__(self):
        end = time.perf_counter() + 0.002
        while time.perf_counter() < end:  # Python bytecode: where a signal handler runs
            pass


def make_node():
    node = rclpy.create_node("sigint_probe")

    def churn():
        for _ in range(50):
            SlowToCollect()

    node.create_timer(0.001, churn)
    node.get_logger().info("spinning")
    return node


if __name__ == "__main__":
    # As in a terminal or CI: a child of a non-interactive shell's background job inherits
    # SIGINT ignored, and Python then never raises KeyboardInterrupt at all.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.exit(run_node(make_node))
