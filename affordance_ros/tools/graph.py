"""Run real node processes and talk to them over DDS, with bounded waits everywhere.

Used by the graph tests, the demo and the benchmarks:

    with isolated_domain() as domain, GraphProbe(domain) as probe:
        with NodeProcess("tactile_preprocessor", domain_id=domain) as node:
            pub = probe.node.create_publisher(TactileContacts, "/tactile/contacts", 100)
            probe.wait_for_subscribers(pub)          # never sleep a fixed time: wait for matching
            ...
        # leaving the block sends SIGINT and raises NodeProcessError on a crash or unclean exit

Executables are resolved the way `ros2 run` resolves them (ament index prefix + lib/<package>).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from affordance_ros.tools.ros2run import resolve_executable

# What a node must never print while it stops: a traceback, a log call after its context
# was shut down, an asyncio task exception nobody retrieved.
UNCLEAN_SHUTDOWN = ("Traceback (most recent call last)",
                    "publisher's context is invalid",
                    "was never retrieved")


def unclean_shutdown_lines(output: str) -> list[str]:
    """The lines of a node's output that show an unclean run or shutdown."""
    return [line for line in output.splitlines()
            if any(marker in line for marker in UNCLEAN_SHUTDOWN)]


class NodeProcessError(RuntimeError):
    pass


@contextlib.contextmanager
def isolated_domain() -> Iterator[int]:
    """Reserve a ROS_DOMAIN_ID no other process on this machine holds (domain_coordinator)."""
    import domain_coordinator

    # Not `with domain_id()`: its generator swallows an OSError raised in the body and then
    # fails with "generator didn't stop", hiding the real error. Hold it, never throw into it.
    reservation = domain_coordinator.domain_id()
    domain = reservation.__enter__()
    try:
        yield domain
    finally:
        reservation.__exit__(None, None, None)


def graph_environment(domain_id: int, log_dir: str | os.PathLike | None = None) -> dict:
    """Environment for a node process: isolated DDS domain, localhost discovery, own log dir."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts with the range setting
    env["PYTHONUNBUFFERED"] = "1"
    if log_dir is not None:
        env["ROS_LOG_DIR"] = str(log_dir)
    return env


class NodeProcess:
    """One node executable as a real subprocess; stop() sends SIGINT and checks the exit."""

    def __init__(self, executable: str, *, domain_id: int, package: str = "affordance_ros",
                 params_files: list[str | os.PathLike] | None = None,
                 parameters: dict | None = None, remappings: dict | None = None,
                 name: str | None = None, log_dir: str | os.PathLike | None = None,
                 extra_args: list[str] | None = None, command: list[str] | None = None):
        """command: run this argv (e.g. [sys.executable, "script.py"]) instead of resolving
        `executable` in the ament index."""
        self.executable = executable
        self.path = Path(command[0]) if command else resolve_executable(package, executable)
        self.name = name or executable
        self._own_log_dir = None
        if log_dir is None:
            self._own_log_dir = tempfile.TemporaryDirectory(prefix=f"{self.name}-")
            log_dir = self._own_log_dir.name
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = graph_environment(domain_id, self.log_dir / "ros")
        args = [*(command or [str(self.path)]), *(extra_args or []), "--ros-args"]
        if name:
            args += ["-r", f"__node:={name}"]
        for f in params_files or []:
            args += ["--params-file", str(f)]
        for key, value in (parameters or {}).items():
            args += ["-p", f"{key}:={_param_literal(value)}"]
        for src, dst in (remappings or {}).items():
            args += ["-r", f"{src}:={dst}"]
        self.args = args
        self.proc: subprocess.Popen | None = None
        self.returncode: int | None = None
        self._final_output: str | None = None  # kept after stop(): the log dir may be gone

    def start(self) -> NodeProcess:
        self._stdout = open(self.log_dir / f"{self.name}.out", "w+b")
        self.proc = subprocess.Popen(self.args, env=self.env, stdout=self._stdout,
                                     stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def output(self) -> str:
        if self._final_output is not None:
            return self._final_output
        if not hasattr(self, "_stdout"):
            return ""
        self._stdout.flush()
        return (self.log_dir / f"{self.name}.out").read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def assert_alive(self) -> None:
        if not self.alive():
            code = None if self.proc is None else self.proc.returncode
            raise NodeProcessError(
                f"{self.name} is not running (exit code {code}); output:\n{self.output()}")

    def stop(self, timeout: float = 10.0, check: bool = True) -> int:
        """SIGINT, wait (bounded), then SIGKILL; with check, fail on a crash or unclean exit."""
        if self.proc is None:
            return 0
        if self.returncode is not None:  # already stopped
            return self.returncode
        crashed_before = self.proc.poll() is not None
        if not crashed_before:
            self.proc.send_signal(signal.SIGINT)
        killed = False
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGUSR1)  # run_node's faulthandler: thread stacks
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=2.0)
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5)
            killed = True
        self.returncode = self.proc.returncode
        out = self._final_output = self.output()
        self._stdout.close()
        if check:
            if crashed_before:
                raise NodeProcessError(
                    f"{self.name} exited on its own with code {self.returncode}:\n{out}")
            if killed:
                raise NodeProcessError(f"{self.name} ignored SIGINT for {timeout}s:\n{out}")
            if self.returncode != 0 or unclean_shutdown_lines(out):
                raise NodeProcessError(
                    f"{self.name} did not exit cleanly (code {self.returncode}; "
                    f"{unclean_shutdown_lines(out)[:3]}):\n{out}")
        return self.returncode

    def wait(self, timeout: float, check: bool = True) -> int:
        """Wait (bounded) for a node that exits by itself (e.g. the explorer when done); with
        check, fail unless it exited with code 0 and no traceback."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired as exc:
            raise NodeProcessError(f"{self.name} still running after {timeout:.0f} s:\n"
                                   f"{self.output()[-4000:]}") from exc
        self.returncode = self.proc.returncode
        out = self._final_output = self.output()
        self._stdout.close()
        if check and (self.returncode != 0 or unclean_shutdown_lines(out)):
            raise NodeProcessError(
                f"{self.name} did not exit cleanly (code {self.returncode}; "
                f"{unclean_shutdown_lines(out)[:3]}):\n{out}")
        return self.returncode

    def __enter__(self) -> NodeProcess:
        return self.start()

    def __exit__(self, exc_type, exc, tb) -> None:
        # Do not mask the test's own failure with a shutdown error.
        self.stop(check=exc_type is None)
        if self._own_log_dir is not None:
            self._own_log_dir.cleanup()


def _param_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_param_literal(v) for v in value) + "]"
    return str(value)


class Received(list):
    """Messages a GraphProbe subscription received, in arrival order."""

    subscription = None


class GraphProbe:
    """An rclpy node in the test process, on its own context in the given domain.

    Spins with spin_once in bounded loops (spin_until_future_complete slows down call after
    call in rclpy 7.1.6).
    """

    def __init__(self, domain_id: int, name: str = "graph_probe"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ.pop("ROS_LOCALHOST_ONLY", None)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._subscriptions: list = []

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_until(self, predicate: Callable[[], bool], timeout: float,
                   what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                raise TimeoutError(f"timed out after {timeout:.1f}s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 10.0) -> None:
        self.wait_until(lambda: publisher.get_subscription_count() >= count, timeout,
                        f"{count} subscriber(s) on {publisher.topic_name}")

    def wait_for_publishers(self, subscription, count: int = 1, timeout: float = 10.0) -> None:
        self.wait_until(lambda: subscription.get_publisher_count() >= count, timeout,
                        f"{count} publisher(s) on {subscription.topic_name}")

    def wait_for_topic(self, topic: str, publishers: int = 1, timeout: float = 10.0) -> None:
        self.wait_until(lambda: self.node.count_publishers(topic) >= publishers, timeout,
                        f"{publishers} publisher(s) on {topic}")

    def wait_for_service(self, client, timeout: float = 10.0) -> None:
        self.wait_until(client.service_is_ready, timeout, f"service {client.srv_name}")

    def call(self, client, request, timeout: float = 10.0, attempts: int = 1,
             log: Callable[[str], None] | None = None):
        """Call and wait up to `timeout` for the response; an idempotent call may ask again
        (`attempts` > 1) on the same client.

        Why: rmw_fastrtps drops a response when the server has not yet matched the client's
        response reader 100 ms after the request ("failed to send response (timeout): client
        will not receive response"); a new client on a loaded machine can hit that although
        service_is_ready() is already true on the client's side."""
        self.wait_for_service(client, timeout)
        for attempt in range(1, attempts + 1):
            future = client.call_async(request)
            try:
                self.wait_until(future.done, timeout, f"response from {client.srv_name}")
                return future.result()
            except TimeoutError:
                client.remove_pending_request(future)
                if attempt == attempts:
                    raise
                if log is not None:
                    log(f"{client.srv_name}: no response within {timeout:.0f} s; asking again")

    def collect(self, msg_type, topic: str, qos=100) -> list:
        """Subscribe and append every message to the returned list (filled while spinning)."""
        received = Received()
        received.subscription = self.node.create_subscription(
            msg_type, topic, received.append, qos)
        self._subscriptions.append(received.subscription)
        return received

    def wait_matched(self, received: Received, publishers: int = 1,
                     timeout: float = 10.0) -> None:
        """Wait until our subscription has matched the node's publisher: DDS drops what a
        volatile writer publishes before matching (discovery can take ~2.5 s here)."""
        self.wait_for_publishers(received.subscription, publishers, timeout)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> GraphProbe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ParameterClient:
    """A node's parameter services (rcl_interfaces), as `ros2 param` uses them."""

    def __init__(self, probe: GraphProbe, node: str):
        from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters

        self.probe = probe
        self._list = probe.node.create_client(ListParameters, f"{node}/list_parameters")
        self._describe = probe.node.create_client(DescribeParameters,
                                                  f"{node}/describe_parameters")
        self._set = probe.node.create_client(SetParameters, f"{node}/set_parameters")

    def names(self) -> list[str]:
        from rcl_interfaces.srv import ListParameters

        return list(self.probe.call(self._list, ListParameters.Request(), attempts=3)
                    .result.names)

    def describe(self, names: list[str]) -> dict:
        from rcl_interfaces.srv import DescribeParameters

        res = self.probe.call(self._describe, DescribeParameters.Request(names=names),
                              attempts=3)
        return {d.name: d for d in res.descriptors}

    def set(self, name: str, value):
        """SetParametersResult of setting one parameter (not idempotent: asked once)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.probe.call(self._set, req, timeout=10.0).results[0]

