"""run_node tells a shutdown race (RuntimeError from spin while SIGINT shuts the context down)
from a real error (RuntimeError with the context still up)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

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


def test_sigint_inside_a_destructor_exits_without_a_traceback(tmp_path):
    """A KeyboardInterrupt raised inside __del__ is swallowed with a traceback on stderr (e.g.
    in rclpy's Future.__del__ in motion_controller). run_node's SIGINT handler must not
    raise: rclpy's own handler shuts the context down, which ends spin."""
    log = tmp_path / "probe.out"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name(
            "sigint_probe_node.py"))], stdout=out, stderr=subprocess.STDOUT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"))
        try:
            deadline = time.monotonic() + 30
            while "spinning" not in log.read_text() and time.monotonic() < deadline:
                assert proc.poll() is None, log.read_text()
                time.sleep(0.05)
            time.sleep(0.5)  # the timer churns destructors now
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    text = log.read_text()
    assert rc == 0, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text


def _spin_in_thread(node, context):
    """rclpy.spin's loop on a private executor in a thread; returns (thread, executor)."""
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin():
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    return thread, executor


@pytest.mark.parametrize("with_wake", [False, True], ids=["rclpy alone", "run_node's wake"])
def test_a_signal_seen_before_the_context_is_down_still_ends_spin(with_wake):
    """rclpy's signal handling wakes the wait set (its signal guard condition) and shuts the
    context down from another thread without the on_shutdown callbacks. When the executor
    wakes first it finds the context up and waits again, with no timeout: rclpy alone then
    spins forever on an idle graph (the control case); run_node's handler wakes it once the
    context is down."""
    from affordance_ros.nodes.common import _QuietSigint, _shutdown_wake

    context = rclpy.Context()
    context.init(args=[])
    node = rclpy.create_node("wake_probe", context=context)
    thread, executor = _spin_in_thread(node, context)
    try:
        time.sleep(0.3)  # waiting in the middleware now
        executor._sigint_gc.trigger()  # what rclpy's signal thread does first
        time.sleep(0.3)  # the executor woke, found the context up and waits again
        assert thread.is_alive()
        handler = _QuietSigint(context=context)
        if with_wake:
            handler.wake = _shutdown_wake(node)
        handler(signal.SIGINT, None)  # the Python handler rclpy chains to
        context.handle.shutdown()  # then the context goes down, with no callbacks
        thread.join(timeout=3.0)
        assert thread.is_alive() is not with_wake
    finally:
        if context.ok():
            context.shutdown()
        executor.wake()  # the control case's executor ends now
        thread.join(timeout=3.0)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.destroy()
