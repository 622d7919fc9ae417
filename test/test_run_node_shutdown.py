"""run_node tells a shutdown race (RuntimeError from spin while SIGINT shuts the context down)
from a real error (RuntimeError with the context still up)."""

from __future__ import annotations

import threading

import pytest

rclpy = pytest.importorskip("rclpy")

from affordance_ros.nodes.common import run_node  # noqa: E402

CONVERT_ERROR = "Unable to convert call argument '0' to Python object"


def make_node():
    return rclpy.create_node("run_node_probe")


def test_runtime_error_while_the_context_shuts_down_is_a_clean_exit():
    def spin(node):
        # what rclpy's signal thread does a moment after SIGINT, while spin has already failed
        threading.Timer(0.1, rclpy.shutdown).start()
        raise RuntimeError(CONVERT_ERROR)

    assert run_node(make_node, args=[], spin=spin) == 0
    assert not rclpy.ok()


def test_runtime_error_with_the_context_up_is_raised():
    def spin(node):
        raise RuntimeError(CONVERT_ERROR)

    with pytest.raises(RuntimeError, match="Unable to convert"):
        run_node(make_node, args=[], spin=spin)
    assert not rclpy.ok()  # run_node still shut rclpy down
