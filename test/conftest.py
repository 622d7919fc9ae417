"""Shared fixtures: DDS isolation per test process and per graph test, node processes."""

from __future__ import annotations

import os
import signal
import tempfile

import pytest

_session_domain = None


def pytest_configure(config):
    # Before anything imports rclpy: localhost-only discovery, a domain no other process holds,
    # and rcl logs in a temporary folder instead of ~/.ros/log.
    global _session_domain
    # Started as a background job of a non-interactive shell (`scripts/test.sh &`), pytest
    # inherits SIGINT ignored, and so would every node it starts: the nodes' shutdown would
    # then not be the one a terminal or CI sees. Give the children Python's default back.
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="affordance-ros-log-"))
    try:
        from affordance_ros.tools.graph import isolated_domain
    except ImportError:  # pure-core runs without the ROS environment
        return
    _session_domain = isolated_domain()
    os.environ["ROS_DOMAIN_ID"] = str(_session_domain.__enter__())


def pytest_unconfigure(config):
    if _session_domain is not None:
        _session_domain.__exit__(None, None, None)


@pytest.fixture
def ros_domain():
    """A fresh ROS_DOMAIN_ID for one graph test (the node processes and the probe share it)."""
    from affordance_ros.tools.graph import isolated_domain

    with isolated_domain() as domain:
        yield domain


@pytest.fixture
def probe(ros_domain):
    from affordance_ros.tools.graph import GraphProbe

    with GraphProbe(ros_domain) as p:
        yield p


@pytest.fixture
def launch(ros_domain, tmp_path):
    """Factory: launch("exe", params_files=[...], parameters={...}) starts a real node process.

    At teardown every node gets SIGINT; a node that crashed or did not exit cleanly fails the
    test."""
    from affordance_ros.tools.graph import NodeProcess

    started: list[NodeProcess] = []

    def _launch(executable: str, **kwargs) -> NodeProcess:
        kwargs.setdefault("log_dir", tmp_path / f"{executable}-{len(started)}")
        node = NodeProcess(executable, domain_id=ros_domain, **kwargs).start()
        started.append(node)
        return node

    yield _launch
    errors = []
    for node in reversed(started):
        try:
            node.stop()
        except Exception as exc:  # report every node, not only the first failure
            errors.append(str(exc))
    if errors:
        pytest.fail("node shutdown problems:\n" + "\n".join(errors))


@pytest.fixture
def share_dir():
    from affordance_ros.tools.ros2run import package_prefix

    return package_prefix("affordance_ros") / "share" / "affordance_ros"
