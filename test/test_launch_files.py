"""The launch files, checked without the `launch` package (not on PyPI): parsed with `ast`.

Every Node(package=..., executable=...) must name an executable setup.py installs, every
parameter file must exist in config/ and hold parameters for that node's name, every
LaunchConfiguration must be declared, and the hardware variant must not start the simulator or
use sim time."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_DIR = ROOT / "launch"
PACKAGE = "affordance_ros"
REQUIRED = ("sim_cell.launch.py", "hardware.launch.py", "record.launch.py")
# the graph of DESIGN.md, in sim and on hardware (sim_bridge only in sim)
GRAPH = {"tactile_preprocessor", "range_features", "motion_controller", "primitive_discovery",
         "affordance_learner", "explorer", "session_recorder"}


def setup_nodes() -> set[str]:
    """Keys of NODES = {...} in setup.py (the console scripts colcon installs)."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "NODES" for t in node.targets):
            return {k.value for k in node.value.keys}
    raise AssertionError("setup.py has no NODES dict")


def _name(func: ast.expr) -> str:
    return func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")


def _package(expr: ast.expr, tree: ast.AST):
    """A literal, or a module-level NAME = "literal"."""
    if isinstance(expr, ast.Constant):
        return expr.value
    if isinstance(expr, ast.Name):
        for node in tree.body:
            if isinstance(node, ast.Assign) and any(
                    isinstance(t, ast.Name) and t.id == expr.id for t in node.targets):
                return getattr(node.value, "value", None)
    return None


def _kw(call: ast.Call, key: str):
    return next((k.value for k in call.keywords if k.arg == key), None)


def _yaml_names(tree: ast.AST) -> list[str]:
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str)
            and n.value.endswith(".yaml")]


def _str_args(tree: ast.AST, func: str) -> list[str]:
    return [c.args[0].value for c in ast.walk(tree)
            if isinstance(c, ast.Call) and _name(c.func) == func and c.args
            and isinstance(c.args[0], ast.Constant)]


class LaunchFile:
    def __init__(self, path: Path):
        self.path = path
        self.tree = ast.parse(path.read_text(), filename=str(path))
        self.nodes = []  # (executable, name, [params files], Node call)
        for call in ast.walk(self.tree):
            if not (isinstance(call, ast.Call) and _name(call.func) == "Node"):
                continue
            pkg, exe = _package(_kw(call, "package"), self.tree), _kw(call, "executable")
            assert isinstance(exe, ast.Constant), f"{path.name}: executable must be a literal"
            name = _kw(call, "name")
            params = _kw(call, "parameters")
            files = []
            if isinstance(params, ast.List):  # files = calls in the list, dicts are values
                for el in params.elts:
                    if isinstance(el, ast.Call):
                        files += _yaml_names(el)
            self.nodes.append((pkg, exe.value, name.value if name else exe.value, files, call))

    def executables(self) -> list[str]:
        return [exe for _, exe, _, _, _ in self.nodes]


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
    missing = sorted({f for f in _yaml_names(lf.tree) if not (ROOT / "config" / f).is_file()})
    assert not missing, f"{path.name} names config file(s) that do not exist: {missing}"
    for _, exe, name, files, _ in lf.nodes:
        assert f"{exe}.yaml" in files, f"{path.name}: {exe} does not load config/{exe}.yaml"
        for f in files:
            params = yaml.safe_load((ROOT / "config" / f).read_text())
            assert name in params or "/**" in params, (
                f"config/{f} has no section for node '{name}' (keys {sorted(params)})")
            assert "ros__parameters" in params.get(name, params.get("/**"))


@pytest.mark.parametrize("path", launch_files(), ids=lambda p: p.name)
def test_launch_arguments_are_declared(path):
    lf = LaunchFile(path)
    declared = set(_str_args(lf.tree, "DeclareLaunchArgument"))
    used = set(_str_args(lf.tree, "LaunchConfiguration"))
    assert used <= declared, f"{path.name}: undeclared launch arguments {used - declared}"
    undescribed = [c.args[0].value for c in ast.walk(lf.tree)
                   if isinstance(c, ast.Call) and _name(c.func) == "DeclareLaunchArgument"
                   and not _kw(c, "description")]
    assert not undescribed, f"{path.name}: launch arguments without a description {undescribed}"
    # config paths resolve in this package's share directory
    shares = [c.args[0] for c in ast.walk(lf.tree)
              if isinstance(c, ast.Call) and _name(c.func) == "FindPackageShare"]
    assert shares and all(_package(a, lf.tree) == PACKAGE for a in shares)


def _use_sim_time_values(lf: LaunchFile) -> list[ast.expr]:
    out = []
    for d in ast.walk(lf.tree):
        if isinstance(d, ast.Dict):
            out += [v for k, v in zip(d.keys, d.values)
                    if isinstance(k, ast.Constant) and k.value == "use_sim_time"]
    return out


def test_sim_cell_runs_the_whole_graph_on_sim_time():
    lf = LaunchFile(LAUNCH_DIR / "sim_cell.launch.py")
    assert set(lf.executables()) == GRAPH | {"sim_bridge"}
    assert "sim_cell.yaml" in _yaml_names(lf.tree)
    # every node but the clock source gets use_sim_time (through the shared dict)
    for _, exe, _, _, call in lf.nodes:
        text = ast.unparse(_kw(call, "parameters"))
        assert ("sim_time" in text) == (exe != "sim_bridge"), exe
    assert "record" in _str_args(lf.tree, "DeclareLaunchArgument")


def test_hardware_launch_has_no_simulator():
    lf = LaunchFile(LAUNCH_DIR / "hardware.launch.py")
    exes = set(lf.executables())
    assert "sim_bridge" not in exes
    assert GRAPH <= exes and exes - GRAPH <= {"standin_driver"}
    values = _use_sim_time_values(lf)
    assert values and all(isinstance(v, ast.Constant) and v.value is False for v in values)
    for _, exe, _, _, call in lf.nodes:
        if exe != "standin_driver":
            assert "wall_time" in ast.unparse(_kw(call, "parameters")), exe
    explorer = next(call for _, exe, _, _, call in lf.nodes if exe == "explorer")
    assert "operator_mode" in ast.unparse(_kw(explorer, "parameters"))
    assert {"operator_mode", "standin", "record"} <= set(
        _str_args(lf.tree, "DeclareLaunchArgument"))
    # the stand-in only on request
    standin = next(call for _, exe, _, _, call in lf.nodes if exe == "standin_driver")
    assert "IfCondition" in ast.unparse(_kw(standin, "condition"))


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
    args = {c.args[0].value: _kw(c, "default_value") for c in ast.walk(lf.tree)
            if isinstance(c, ast.Call) and _name(c.func) == "DeclareLaunchArgument"}
    explorer_yaml = yaml.safe_load((ROOT / "config" / "explorer.yaml").read_text())
    assert args["explorer_run"].value == explorer_yaml["explorer"]["ros__parameters"]["run"]
    (call,) = [c for _, exe, _, _, c in lf.nodes if exe == "explorer"]
    overrides = [d for d in _kw(call, "parameters").elts if isinstance(d, ast.Dict)]
    runs = [v for d in overrides for k, v in zip(d.keys, d.values)
            if isinstance(k, ast.Constant) and k.value == "run"]
    assert len(runs) == 1 and _str_args(ast.Module(body=[ast.Expr(runs[0])]),
                                        "LaunchConfiguration") == ["explorer_run"]

