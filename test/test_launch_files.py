"""The launch files, checked without the `launch` package (not on PyPI): each one's
generate_launch_description() runs against stand-ins for the `launch` and `launch_ros` classes
that keep what they were given.

Every Node(package=..., executable=...) must name an executable setup.py installs, every
parameter file must exist in config/ and hold parameters for that node's name, every
LaunchConfiguration must be declared, and the hardware variant must not start the simulator or
use sim time."""

from __future__ import annotations

import ast
import functools
import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_DIR = ROOT / "launch"
PACKAGE = "affordance_ros"
REQUIRED = ("sim_cell.launch.py", "hardware.launch.py", "record.launch.py")
# the node graph (docs/nodes.md), in sim and on hardware (sim_bridge only in sim)
GRAPH = {"tactile_preprocessor", "range_features", "motion_controller", "primitive_discovery",
         "affordance_learner", "explorer", "session_recorder"}
# what the launch files may import: module -> its classes
LAUNCH_API = {
    "launch": ["LaunchDescription"],
    "launch.actions": ["DeclareLaunchArgument"],
    "launch.conditions": ["IfCondition"],
    "launch.substitutions": ["LaunchConfiguration", "PathJoinSubstitution"],
    "launch_ros": [],
    "launch_ros.actions": ["Node"],
    "launch_ros.parameter_descriptions": ["ParameterValue"],
    "launch_ros.substitutions": ["FindPackageShare"],
}
SUPPORT = "affordance_ros.launch_support"


class Made:
    """A stand-in object: the class it stands for and the arguments it was made with."""

    def __init__(self, kind: str, args: tuple, kwargs: dict):
        self.kind, self.args, self.kwargs = kind, args, kwargs

    def __eq__(self, other):
        return (isinstance(other, Made)
                and (self.kind, self.args, self.kwargs) == (other.kind, other.args, other.kwargs))

    def __repr__(self):
        return f"{self.kind}{self.args}{self.kwargs}"


def make(kind: str, *args, **kwargs) -> Made:
    return Made(kind, args, kwargs)


def setup_nodes() -> set[str]:
    """Keys of NODES = {...} in setup.py (the console scripts colcon installs)."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "NODES" for t in node.targets):
            return {k.value for k in node.value.keys}
    raise AssertionError("setup.py has no NODES dict")


def walk(value):
    """Every stand-in object in value, its arguments included."""
    if isinstance(value, Made):
        yield value
        yield from walk(value.args)
        yield from walk(value.kwargs)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from walk(v)
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from walk(k)
            yield from walk(v)


def evaluate(path: Path) -> Made:
    """generate_launch_description() of the launch file, against the stand-ins (the shared
    module is imported again for each file, so it sees them too)."""
    saved = {name: sys.modules.get(name) for name in [*LAUNCH_API, SUPPORT]}
    try:
        for name, classes in LAUNCH_API.items():
            module = sys.modules[name] = types.ModuleType(name)
            for cls in classes:
                setattr(module, cls, functools.partial(make, cls))
        sys.modules.pop(SUPPORT, None)
        spec = importlib.util.spec_from_file_location(path.name.replace(".", "_"), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.generate_launch_description()
    finally:
        for name, module in saved.items():
            if module is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = module


def config_file(value) -> str | None:
    """name, where value is PathJoinSubstitution([FindPackageShare(<package>), "config", name])."""
    if isinstance(value, Made) and value.kind == "PathJoinSubstitution":
        share, folder, name = value.args[0]
        if share.kind == "FindPackageShare" and folder == "config":
            return name
    return None


class LaunchFile:
    def __init__(self, path: Path):
        self.path = path
        description = evaluate(path)
        assert description.kind == "LaunchDescription"
        (self.entities,) = description.args
        self.nodes = []  # (package, executable, name, [params files], {overrides}, Node)
        for node in self.entities:
            if node.kind != "Node":
                continue
            exe = node.kwargs["executable"]
            assert isinstance(exe, str), f"{path.name}: executable must be a string"
            params = node.kwargs.get("parameters", [])
            files = [f for f in map(config_file, params) if f]  # files first, then values
            overrides = {}
            for p in params:
                if isinstance(p, dict):
                    overrides.update(p)
            self.nodes.append((node.kwargs.get("package"), exe, node.kwargs.get("name", exe),
                               files, overrides, node))
        self.arguments = {a.args[0]: a.kwargs for a in self.entities
                          if a.kind == "DeclareLaunchArgument"}

    def executables(self) -> list[str]:
        return [exe for _, exe, *_ in self.nodes]

    def node(self, executable: str):
        (found,) = [n for n in self.nodes if n[1] == executable]
        return found

    def made(self, kind: str) -> list[Made]:
        return [m for m in walk(self.entities) if m.kind == kind]


def launch_files():
    return sorted(LAUNCH_DIR.glob("*.launch.py"))


def test_required_launch_files_exist():
    assert {p.name for p in launch_files()} >= set(REQUIRED)


@pytest.mark.parametrize("path", launch_files(), ids=lambda p: p.name)
def test_nodes_are_installed_executables(path):
    lf = LaunchFile(path)
    assert lf.nodes, f"{path.name} starts no Node"
    installed = setup_nodes()
    assert all(pkg == PACKAGE for pkg, *_ in lf.nodes)
    missing = sorted({exe for exe in lf.executables() if exe not in installed})
    assert not missing, (f"{path.name} starts executable(s) this package does not install "
                         f"(yet): {', '.join(missing)} -- not in setup.py NODES")


@pytest.mark.parametrize("path", launch_files(), ids=lambda p: p.name)
def test_parameter_files_exist_and_configure_the_node(path):
    lf = LaunchFile(path)
    named = [config_file(p) for p in lf.made("PathJoinSubstitution")]
    assert all(named), f"{path.name}: a path that is not config/<file> of a package"
    missing = sorted({f for f in named if not (ROOT / "config" / f).is_file()})
    assert not missing, f"{path.name} names config file(s) that do not exist: {missing}"
    for _, exe, name, files, _, _ in lf.nodes:
        assert f"{exe}.yaml" in files, f"{path.name}: {exe} does not load config/{exe}.yaml"
        for f in files:
            params = yaml.safe_load((ROOT / "config" / f).read_text())
            assert name in params or "/**" in params, (
                f"config/{f} has no section for node '{name}' (keys {sorted(params)})")
            assert "ros__parameters" in params.get(name, params.get("/**"))


@pytest.mark.parametrize("path", launch_files(), ids=lambda p: p.name)
def test_launch_arguments_are_declared(path):
    lf = LaunchFile(path)
    used = {c.args[0] for c in lf.made("LaunchConfiguration")}
    assert used <= set(lf.arguments), (
        f"{path.name}: undeclared launch arguments {used - set(lf.arguments)}")
    declared = lf.made("DeclareLaunchArgument")
    assert len(declared) == len(lf.arguments), f"{path.name}: an argument declared twice"
    undescribed = [name for name, kw in lf.arguments.items() if not kw.get("description")]
    assert not undescribed, f"{path.name}: launch arguments without a description {undescribed}"
    # config paths resolve in this package's share directory
    shares = lf.made("FindPackageShare")
    assert shares and all(s.args == (PACKAGE,) for s in shares)


def walk_dicts(value):
    """Every dict in value, through lists, tuples, dicts and stand-in arguments."""
    if isinstance(value, dict):
        yield value
        for v in value.values():
            yield from walk_dicts(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from walk_dicts(v)
    elif isinstance(value, Made):
        yield from walk_dicts(value.args)
        yield from walk_dicts(value.kwargs)


def test_sim_cell_runs_the_whole_graph_on_sim_time():
    lf = LaunchFile(LAUNCH_DIR / "sim_cell.launch.py")
    assert set(lf.executables()) == GRAPH | {"sim_bridge"}
    assert "sim_cell.yaml" in [config_file(p) for p in lf.made("PathJoinSubstitution")]
    # every node but the clock source follows the use_sim_time argument
    sim_time = make("ParameterValue", make("LaunchConfiguration", "use_sim_time"),
                    value_type=bool)
    for _, exe, _, _, overrides, _ in lf.nodes:
        if exe == "sim_bridge":
            assert "use_sim_time" not in overrides
        else:
            assert overrides.get("use_sim_time") == sim_time, exe
    assert "record" in lf.arguments


def test_hardware_launch_has_no_simulator():
    lf = LaunchFile(LAUNCH_DIR / "hardware.launch.py")
    exes = set(lf.executables())
    assert "sim_bridge" not in exes
    assert GRAPH <= exes and exes - GRAPH <= {"standin_driver"}
    values = [d["use_sim_time"] for d in walk_dicts(lf.entities) if "use_sim_time" in d]
    assert values and all(v is False for v in values)
    for _, exe, _, _, overrides, _ in lf.nodes:
        if exe != "standin_driver":
            assert overrides.get("use_sim_time") is False, exe
    assert lf.node("explorer")[4]["operator_mode"] == make(
        "ParameterValue", make("LaunchConfiguration", "operator_mode"), value_type=bool)
    assert {"operator_mode", "standin", "record"} <= set(lf.arguments)
    # the stand-in only on request
    standin = lf.node("standin_driver")[5]
    assert standin.kwargs["condition"] == make("IfCondition",
                                               make("LaunchConfiguration", "standin"))


def test_record_launch_is_the_recorder_alone():
    lf = LaunchFile(LAUNCH_DIR / "record.launch.py")
    assert lf.executables() == ["session_recorder"]


def test_launch_files_are_installed(share_dir):
    """colcon installs launch/*.py into share/ (where `ros2 launch` looks); run setup.sh after
    adding one."""
    for path in launch_files():
        assert (share_dir / "launch" / path.name).is_file(), path.name


@pytest.mark.parametrize("name", ["sim_cell.launch.py", "hardware.launch.py"])
def test_the_explorer_can_start_idle(name):
    """explorer_run:=idle brings the cell up without an experiment; the default is the
    explorer's own (config/explorer.yaml: phase1)."""
    lf = LaunchFile(LAUNCH_DIR / name)
    explorer_yaml = yaml.safe_load((ROOT / "config" / "explorer.yaml").read_text())
    default = lf.arguments["explorer_run"]["default_value"]
    assert default == explorer_yaml["explorer"]["ros__parameters"]["run"]
    _, _, _, _, _, call = lf.node("explorer")
    runs = [d["run"] for d in call.kwargs["parameters"] if isinstance(d, dict) and "run" in d]
    assert runs == [make("LaunchConfiguration", "explorer_run")]
