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


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook turns the markers into groups
def pytest_collection_modifyitems(config, items):
    # With pytest-xdist (`-n 2 --dist loadgroup`) the tests of one shared session artefact (the
    # smoke pipeline run, the Phase I batch) go to one worker, so it is made once, not once
    # per worker.
    # The first of them makes the run inside its own setup, so pytest-timeout's limit (which
    # covers setup) must leave room for it.
    for item in items:
        fixtures = getattr(item, "fixturenames", ())
        if "smoke_pipeline" in fixtures:
            item.add_marker(pytest.mark.xdist_group("smoke_pipeline"))
            item.add_marker(pytest.mark.timeout(SMOKE_TIMEOUT + 300))
        elif "phase1_batch_run" in fixtures:
            item.add_marker(pytest.mark.xdist_group("phase1_batch"))
            item.add_marker(pytest.mark.slow)
            # about 70 s on an idle machine; over 300 s beside the smoke pipeline and a
            # loaded CPU
            item.add_marker(pytest.mark.timeout(PHASE1_BATCH_TIMEOUT))
        elif _uses_module_fixture(item):  # e.g. a learning run several tests check
            item.add_marker(pytest.mark.xdist_group(item.path.name))


def _uses_module_fixture(item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(
        defs and defs[-1].scope == "module" for defs in info.name2fixturedefs.values())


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
def standin_cell(launch, share_dir, tmp_path):
    """Factory: standin_cell(primitives_file, model_file) launches the hardware-side graph on
    the stand-in driver (camera at 5 Hz): tactile, perception, motion, discovery serving the
    given primitives, and the learner with the given model."""

    def _start(primitives_file, model_file) -> None:
        config = share_dir / "config"
        launch("standin_driver", params_files=[config / "standin_driver.yaml"],
               parameters={"camera_rate": 5.0})
        launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"])
        launch("range_features", params_files=[config / "range_features.yaml"])
        launch("motion_controller", params_files=[config / "motion_controller.yaml"])
        launch("primitive_discovery", params_files=[config / "primitive_discovery.yaml"],
               parameters={"output_dir": str(tmp_path / "phase1"),
                           "primitives_file": str(primitives_file)})
        launch("affordance_learner", params_files=[config / "affordance_learner.yaml"],
               parameters={"model_path": str(model_file)})

    return _start


@pytest.fixture
def swing_loop(launch, share_dir):
    """Factory: swing_loop(real_time_factor) starts the loop a motion goal runs in, each node
    with its installed config file: sim_bridge (no camera frames, no status), and
    tactile_preprocessor and motion_controller on its sim time. Returns motion_controller."""
    config = share_dir / "config"
    sim_time = {"use_sim_time": True}

    def start(real_time_factor: float):
        launch("sim_bridge", params_files=[config / "sim_bridge.yaml"],
               parameters={"real_time_factor": real_time_factor, "camera_rate": 0.0,
                           "status_period": 0.0})
        launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"],
               parameters=sim_time)
        return launch("motion_controller", params_files=[config / "motion_controller.yaml"],
                      parameters=sim_time)

    return start


class PerceptionStreams:
    """range_features' output as a probe receives it: /perception/objects and the latched
    /camera/pose."""

    def __init__(self, probe):
        from geometry_msgs.msg import PoseStamped

        from affordance_interfaces.msg import ObjectArray
        from affordance_ros.nodes.common import latched_qos, stream_qos

        self.probe = probe
        self.objects = probe.collect(ObjectArray, "/perception/objects", stream_qos(100))
        self.pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())

    def next_frames(self, with_objects: bool, timeout: float, what: str):
        """Wait for two more /perception/objects frames, the last with (or without) objects;
        returns it."""
        n = len(self.objects)
        self.probe.wait_until(lambda: len(self.objects) > n + 1 and
                              bool(self.objects[-1].objects) == with_objects, timeout, what)
        return self.objects[-1]

    def camera_pose(self):
        self.probe.wait_until(lambda: len(self.pose) == 1, 10.0, "/camera/pose")
        return self.pose[0]

    def in_world(self, obj):
        """A perceived object's centre (camera frame) in the frame of /camera/pose."""
        import numpy as np

        from affordance_ros.core.perception.stages import quaternion_matrix

        msg = self.camera_pose()
        p, q = msg.pose.position, msg.pose.orientation
        centre = [obj.position.x, obj.position.y, obj.position.z]
        return quaternion_matrix([q.x, q.y, q.z, q.w]) @ centre + np.array([p.x, p.y, p.z])


@pytest.fixture
def perception(probe):
    return PerceptionStreams(probe)


@pytest.fixture(scope="module")
def cell(request):
    """One simulated cell for the tests of a module, seeded by the module's CELL_SEED."""
    from affordance_ros.core.sim.cell import SimCell

    with SimCell(seed=request.module.CELL_SEED) as c:
        yield c


@pytest.fixture
def share_dir():
    from affordance_ros.tools.ros2run import package_prefix

    return package_prefix("affordance_ros") / "share" / "affordance_ros"


# The main command's smallest preset, run once per test session and shared by the tests that
# check what it produced (end to end, Phase I graph vs batch, offline Phase I from its
# recording, the hardware swap with its primitives and model): one real-time Phase I through
# the graph instead of one per test.
SMOKE_SEED = 551
PHASE1_BATCH_TIMEOUT = 900  # [s] the session's Phase I batch, made in the first user's setup
SMOKE_TIMEOUT = 1200  # [s] the run takes about 5 minutes here, twice that on a loaded machine


@pytest.fixture(scope="session")
def smoke_pipeline(tmp_path_factory):
    """`python -m affordance_ros.tools.pipeline --preset smoke --seed 551`, every node a real
    process. Returns (output folder, exit code, console log); each user asserts the exit code
    so a failed run shows its log in every test that depends on it."""
    import subprocess
    import sys
    from types import SimpleNamespace

    out = tmp_path_factory.mktemp("pipeline") / "smoke"
    log_file = out.parent / "pipeline.log"
    with open(log_file, "w+") as log:
        proc = subprocess.Popen([sys.executable, "-m", "affordance_ros.tools.pipeline",
                                 "--preset", "smoke", "--seed", str(SMOKE_SEED), "--output",
                                 str(out)], env=dict(os.environ), stdout=log,
                                stderr=subprocess.STDOUT)
        try:
            proc.wait(timeout=SMOKE_TIMEOUT)
        except subprocess.TimeoutExpired:  # SIGTERM: the pipeline stops its nodes first
            proc.terminate()
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return SimpleNamespace(out=out, returncode=proc.returncode, log=log_file.read_text(),
                           seed=SMOKE_SEED)


@pytest.fixture(scope="session")
def phase1_batch_run(tmp_path_factory):
    """A Phase I batch on the PyBullet cell, once per session, as `python -m
    affordance_ros.tools.phase1_batch` writes it (executions.jsonl, primitives.json, Table I,
    Figure 5): seed 1, 80 open + 30 clenched swings, the reflex disabled in 40 % of them (a
    smaller run than the paper's 300 + 100, so release stays frequent enough)."""
    from affordance_ros.tools.phase1_batch import main

    out = tmp_path_factory.mktemp("phase1_batch")
    assert main(["--output", str(out), "--seed", "1", "--open-trials", "80",
                 "--clenched-trials", "30", "--reflex-disable-probability", "0.4",
                 "--workers", "2", "--no-progress"]) == 0
    return out
