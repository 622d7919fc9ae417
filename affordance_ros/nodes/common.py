"""Shared adapter helpers for the rclpy nodes: parameters from core config dataclasses, time
conversions, QoS profiles, and a standard main()."""

from __future__ import annotations

import array
import dataclasses
import faulthandler
import math
import signal
import threading
import time
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from affordance_ros.core.common.config import config_from_dict, config_to_dict, setting_doc


def stream_qos(depth: int = 100) -> QoSProfile:
    """Reliable keep-last QoS for sensor streams (depth 100 was lossless at 1 kHz here)."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def latched_qos(depth: int = 1) -> QoSProfile:
    """Transient-local QoS: late subscribers get the last message (e.g. primitives, models)."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


# rmw_fastrtps' reliable writers learn of acknowledgements from their periodic heartbeat (3 s by
# default), so an ack wait lasts up to 3 s after the last publish (2.6-3.0 s measured here,
# test/graph/test_acks_graph.py); the bound sits above that.
ACK_TIMEOUT = 5.0


def wait_for_acks(node, publishers, timeout: float = ACK_TIMEOUT) -> list[str]:
    """Wait, within one shared deadline, until every matched reliable subscriber acknowledged
    what `node`'s `publishers` sent, so the last messages are not lost when the process exits.
    Returns the topics still unacknowledged (empty when all were, or the context is down)."""
    deadline = time.monotonic() + timeout
    missing = []
    for pub in publishers:
        left = max(0.0, deadline - time.monotonic())
        if not node.context.ok():
            break
        if not pub.wait_for_all_acked(Duration(seconds=left)):
            missing.append(pub.topic_name)
    return missing


def shutdown_logger(node):
    """The node's logger while its context is up; afterwards (in close(), after Ctrl-C shut
    the context down) a console-only logger of the same name, because the node logger would
    try to publish to /rosout through a publisher that is gone."""
    if node.context.ok():
        return node.get_logger()
    return get_logger(f"{node.get_logger().name}.shutdown")


def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def sec_to_stamp(seconds: float) -> Time:
    sec = int(seconds // 1)
    nanosec = int(round((seconds - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


async def sleep_wall(node, seconds: float, clock) -> None:
    """Await `seconds` on `clock` (a STEADY_TIME rclpy Clock: works without /clock) inside a
    coroutine run as an executor task, without blocking the executor."""
    from rclpy.task import Future

    future = Future()
    if not node.context.ok():  # shutting down: a timer can no longer be made
        return

    def wake():
        timer.cancel()
        node.destroy_timer(timer)
        future.set_result(None)

    timer = node.create_timer(seconds, wake, clock=clock)
    await future


async def wait_done(node, futures, timeout: float, clock) -> bool:
    """Await the first of `futures` (rclpy Futures) to complete, at most `timeout` seconds on
    `clock`, inside a coroutine run as an executor task; True if one did. One timer for the
    deadline: polling with a new short timer each time would rebuild the executor's wait set
    tens of times a second."""
    from rclpy.task import Future

    futures = list(futures)
    if any(f.done() for f in futures):
        return True
    if not node.context.ok():
        return False
    woken = Future()

    def wake(_=None):
        if not woken.done():
            woken.set_result(None)

    timer = node.create_timer(timeout, wake, clock=clock)
    for f in futures:
        f.add_done_callback(wake)
    try:
        await woken
    finally:
        timer.cancel()
        node.destroy_timer(timer)
    return any(f.done() for f in futures)


def log_problems(node, result):
    """Log each of `result.problems` (the lines a dataset reader or writer skipped) as a
    warning, so a partly bad file is used but not silently; returns `result`."""
    for problem in result.problems:
        node.get_logger().warning(problem)
    return result


class SetupError(RuntimeError):
    """A configuration the node cannot start with (already logged)."""


def parameter_descriptor(description: str, default, rng=None,
                         read_only: bool = True) -> ParameterDescriptor:
    """What `ros2 param describe` shows: the description (with unit), a numeric range where
    both bounds are known (one bound goes to additional_constraints), read-only or not."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    lo, hi = rng if rng is not None else (None, None)
    numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
    if numeric and lo is not None and hi is not None:
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    elif lo is not None or hi is not None:
        d.additional_constraints = " and ".join(
            text for text in (f">= {lo:g}" if lo is not None else "",
                              f"<= {hi:g}" if hi is not None else "") if text)
    return d


def declare_setting(node, name: str, default, description: str, *, lo=None, hi=None,
                    read_only: bool = True):
    """Declare one node-level parameter with its descriptor; returns its value."""
    try:
        value = node.declare_parameter(
            name, list(default) if isinstance(default, tuple) else default,
            parameter_descriptor(description, default, (lo, hi), read_only)).value
    except (ParameterException, ValueError, TypeError) as exc:
        node.get_logger().fatal(f"invalid parameter {name}: {exc}")
        raise SetupError(f"{name}: {exc}") from None
    return tuple(value) if isinstance(default, tuple) else value


def declare_config(node, config_cls, prefix: str = ""):
    """Declare one ROS parameter per dataclass field (defaults from the dataclass; a nested
    dataclass field `f` becomes the group `f.`), each described by its `setting` metadata
    (core.common.config: description, range, live or read-only), and return the config built
    from the parameter values with core.common.config's rules, so YAML files, parameter
    overrides and core defaults share names and checks. An empty tuple default is declared
    as a string array (an empty list has no type)."""
    try:
        return config_from_dict(config_cls, _declare_fields(node, config_cls, prefix))
    except (ParameterException, ValueError, TypeError) as exc:
        node.get_logger().fatal(f"invalid parameters: {exc}")
        raise SetupError(str(exc)) from None


def _declare_fields(node, config_cls, prefix: str) -> dict:
    values = {}
    for f in dataclasses.fields(config_cls):
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            raise TypeError(f"{config_cls.__name__}.{f.name} has no default")
        name = prefix + f.name
        if dataclasses.is_dataclass(default):
            values[f.name] = _declare_fields(node, type(default), name + ".")
            continue
        doc = setting_doc(f)
        descriptor = parameter_descriptor(doc["description"], default, doc["range"],
                                          read_only=not doc["live"])
        if isinstance(default, tuple) and not default:
            value = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor).value
            values[f.name] = list(default if value is None else value)
        else:
            values[f.name] = node.declare_parameter(
                name, list(default) if isinstance(default, tuple) else default,
                descriptor).value
    return values


def non_negative(value) -> float:
    """The check of a live number parameter that must be finite and >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0:
        raise ValueError(f"must be a finite number >= 0, got {value!r}")
    return float(value)


def non_negative_int(value) -> int:
    """The check of a live integer parameter that must be >= 0."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"must be an integer >= 0, got {value!r}")
    return value


class LiveParameters:
    """Run-time parameter changes (`ros2 param set`) for the parameters declared live.

    A change is checked first, with the same rules as the YAML (the config dataclass rebuilt
    with the new value, or a node parameter's own check), and refused with the reason if it
    fails; accepted changes are then applied. rclpy itself refuses read-only parameters."""

    def __init__(self, node):
        self.node = node
        self._targets: dict[str, tuple[_LiveTarget, str]] = {}
        self._pending: dict[_LiveTarget, object] = {}
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def config(self, config, apply: Callable, prefix: str = "") -> None:
        """The live fields of `config` (a declared config dataclass): `apply(new_config)`."""
        target = _LiveTarget(config, apply)
        for f in dataclasses.fields(config):
            if setting_doc(f)["live"]:
                self._targets[prefix + f.name] = (target, f.name)

    def parameter(self, name: str, value, check: Callable, apply: Callable) -> None:
        """A live node parameter: `check(value)` returns the value to use or raises
        ValueError (the reason), `apply(value)` uses it."""
        self._targets[name] = (_LiveTarget(value, apply, check), "")

    def _on_set(self, params) -> SetParametersResult:
        pending: dict[_LiveTarget, object] = {}
        for prm in params:
            hit = self._targets.get(prm.name)
            if hit is None:
                continue  # read-only: rclpy refused it already
            target, key = hit
            try:
                pending[target] = target.candidate(pending.get(target, target.current), key,
                                                   prm.value)
            except (ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=f"{prm.name}: {exc}")
        self._pending = pending
        return SetParametersResult(successful=True)

    def _post_set(self, params) -> None:
        pending, self._pending = self._pending, {}
        for target, value in pending.items():
            target.current = value
            target.apply(value)
        if pending:
            self.node.get_logger().info(
                "parameters changed: " + ", ".join(f"{p.name}={p.value!r}" for p in params))


class _LiveTarget:
    def __init__(self, current, apply, check=None):
        self.current, self.apply, self.check = current, apply, check

    def candidate(self, base, key: str, value):
        if self.check is not None:
            return self.check(value)
        data = config_to_dict(base)
        data[key] = list(value) if isinstance(value, (tuple, array.array)) else value
        return config_from_dict(type(base), data)


def reject_unknown_parameters(node) -> None:
    """A parameter given to the node (params file, -p, launch) that it does not declare is a
    typo or a setting from another version: rclpy would ignore it silently, so the node
    stops with its name (SetupError) instead."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    unknown = sorted(n for n in overrides if not node.has_parameter(n))
    if unknown:
        node.get_logger().fatal(
            f"unknown parameter(s) {unknown}: not declared by this node (see `ros2 param "
            f"list` / config/{node.get_name()}.yaml)")
        raise SetupError(f"unknown parameters {unknown}")


def _shut_down_within(seconds: float, context=None) -> bool:
    """True once the context (default: rclpy's) is shut down (rclpy's signal handler does it
    from its own thread, so a moment after the signal), False if it is still up after
    `seconds`."""
    end = time.monotonic() + seconds
    while rclpy.ok(context=context):
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


class _QuietSigint:
    """A Python-level SIGINT / SIGTERM handler that does not raise on the first signal, and
    makes sure the executor sees the shutdown.

    rclpy's C handler shuts the context down and then calls the Python handler that was in
    place at rclpy.init. With Python's default one a KeyboardInterrupt is raised wherever the
    main thread happens to be, e.g. inside rclpy's Future.__del__ ("Exception ignored in ...",
    a traceback on stderr, seen from motion_controller at a graph test's teardown). The
    context shutdown alone ends spin (ExternalShutdownException); a second signal still
    raises KeyboardInterrupt, for a node stuck outside the executor.

    The shutdown alone is not always seen, though: rclpy wakes the executor's wait set with
    its signal guard condition and shuts the context down from another thread, without the
    context's on_shutdown callbacks (no Executor.wake). An executor that wakes, finds the
    context still up and waits again then sleeps until the next message, which after a
    graph stops is never (rclpy.spin waits without a timeout). So the first signal also starts
    a thread that triggers `wake` once the context is down."""

    SIGNALS = ("SIGINT", "SIGTERM")

    def __init__(self, context=None) -> None:
        self.count = 0
        self.previous: dict[int, object] = {}
        self.wake: Callable[[], None] | None = None
        self.context = context  # None: rclpy's default context

    def __call__(self, signum, frame) -> None:
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt
        if self.wake is not None:
            threading.Thread(target=self._wake_after_shutdown, args=(self.wake,),
                             name="wake-after-shutdown", daemon=True).start()

    def _wake_after_shutdown(self, wake: Callable[[], None]) -> None:
        try:
            if _shut_down_within(5.0, self.context):
                wake()
        except Exception:  # noqa: BLE001 - context or node destroyed already: nothing to wake
            pass

    def install(self) -> bool:
        if threading.current_thread() is not threading.main_thread():
            return False  # signal.signal only works on the main thread
        for name in self.SIGNALS:
            signum = getattr(signal, name)
            self.previous[signum] = signal.signal(signum, self)
        return True

    def restore(self) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        self.previous = {}


def _shutdown_wake(node) -> Callable[[], None]:
    """A guard condition in the node's wait set whose trigger wakes whichever executor spins
    it; in a reentrant group so that a busy callback group never keeps it out of the wait."""
    from rclpy.callback_groups import ReentrantCallbackGroup

    guard = node.create_guard_condition(lambda: None, callback_group=ReentrantCallbackGroup())
    return guard.trigger


def run_node(node_factory, args=None, spin=rclpy.spin) -> int:
    """rclpy.init -> spin -> clean shutdown on Ctrl-C / SIGTERM, as ros2/examples nodes do.

    `spin(node)` defaults to rclpy.spin; a node that owns resources releases them in close()."""
    quiet_sigint = _QuietSigint()
    quiet_sigint.install()  # before rclpy.init, which chains its handlers to this one
    # `kill -USR1 <pid>` prints every thread's Python stack: what a node that does not stop
    # is waiting on (NodeProcess.stop asks for it before it kills a node).
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_factory()
        reject_unknown_parameters(node)
        quiet_sigint.wake = _shutdown_wake(node)
        spin(node)
    except SetupError:  # logged where it was raised: exit 1 without a traceback
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # SIGINT shuts the context down under a spinning executor; rclpy then sometimes
        # raises RCLError ("the given context is not valid") from the wait set instead of
        # ExternalShutdownException. A KeyboardInterrupt that landed while rclpy converted a
        # taken message to Python became pybind11's "Unable to convert call argument '0' to
        # Python object" (with Python's default SIGINT handler).
        # Both are a clean shutdown; anything that leaves the context up is not.
        if not _shut_down_within(1.0):
            raise
    finally:
        if node is not None:
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        quiet_sigint.wake = None
        rclpy.try_shutdown()
        quiet_sigint.restore()
    return code

