"""docs/nodes.md's parameter tables, generated from the nodes' own parameter declarations.

    python -m affordance_ros.tools.nodes_doc            # rewrite the tables in docs/nodes.md
    python -m affordance_ros.tools.nodes_doc --check    # exit 1 if docs/nodes.md is out of date

Every node executable of setup.py is constructed here, in this process (an isolated DDS domain,
a temporary working directory, no parameter file, logging off), and every parameter it declares
is recorded as rclpy declares it: name, type, default, descriptor (description, range,
read-only). So the tables show what `ros2 param describe` shows, with the code's defaults and
the values `config/<node>.yaml` sets beside them. The prose around the tables is hand-written;
each table sits between the markers `<!-- parameters: NODE -->` and `<!-- /parameters: NODE -->`
in that node's section.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import inspect
import os
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "nodes.md"
BUILT_IN = {"use_sim_time", "start_type_description_service"}  # rclpy's own, on every node
COMMAND = "python -m affordance_ros.tools.nodes_doc"


@dataclass(frozen=True)
class Declared:
    name: str
    type: str  # "double", "string[]", ...
    default: object
    description: str
    range: str  # "0 .. 1", ">= 0", "" (none)
    live: bool  # not read-only: `ros2 param set` changes it in a running node


def node_executables(setup_py: Path = REPO / "setup.py") -> dict[str, str]:
    """{executable: "module:function"}: the NODES mapping of setup.py (read, not run)."""
    tree = ast.parse(setup_py.read_text())
    for stmt in tree.body:
        if isinstance(stmt, ast.Assign) and any(getattr(t, "id", None) == "NODES"
                                                for t in stmt.targets):
            return ast.literal_eval(stmt.value)
    raise ValueError(f"{setup_py} has no NODES mapping")


def node_class(module_name: str):
    """The rclpy Node subclass the module defines (one per node module)."""
    from rclpy.node import Node

    module = importlib.import_module(module_name)
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, Node) and c is not Node and c.__module__ == module.__name__]
    if len(found) != 1:
        raise ValueError(f"{module_name} defines {len(found)} Node classes, expected 1")
    return found[0]


def declared_parameters(cls) -> list[Declared]:
    """Construct `cls` (rclpy must be initialised) and record what it declares, in order. A
    node that refuses to start without an argument (session_player without a bag) has
    declared its parameters before it says so."""
    from rclpy.parameter import Parameter

    from affordance_ros.nodes.common import SetupError

    seen: list[tuple] = []

    class Recording(cls):
        def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
            param = super().declare_parameter(name, value, descriptor, ignore_override)
            seen.append((name, value, param, descriptor))
            return param

    try:
        node = Recording()
    except SetupError:
        node = None
    if node is not None:
        if hasattr(node, "close"):
            node.close()
        node.destroy_node()
    out = []
    for name, value, param, descriptor in seen:
        if name in BUILT_IN:
            continue
        ptype = value if isinstance(value, Parameter.Type) else param.type_
        default = param.value
        if default is None and ptype.name.endswith("_ARRAY"):
            default = []  # declared by type: an empty list has none
        out.append(Declared(name, _type_name(ptype), default,
                            descriptor.description if descriptor else "",
                            _range(descriptor), not (descriptor and descriptor.read_only)))
    return out


@contextlib.contextmanager
def ros_for_construction():
    """rclpy initialised in a DDS domain of its own, logging off, in a temporary working
    directory (nodes create their default output folders relative to it)."""
    import rclpy

    from affordance_ros.tools.graph import isolated_domain

    cwd = os.getcwd()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    with isolated_domain() as domain, tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("ROS_LOG_DIR", os.path.join(tmp, "ros-log"))
        rclpy.init(args=["--ros-args", "--disable-stdout-logs", "--disable-rosout-logs",
                         "--disable-external-lib-logs"], domain_id=domain)
        os.chdir(tmp)
        try:
            yield
        finally:
            os.chdir(cwd)
            rclpy.try_shutdown()


def all_parameters() -> dict[str, list[Declared]]:
    nodes = node_executables()
    with ros_for_construction():
        return {exe: declared_parameters(node_class(target.split(":")[0]))
                for exe, target in nodes.items()}


def config_values(executable: str) -> dict:
    """The ros__parameters of config/<executable>.yaml, nested groups as dotted names."""
    from affordance_ros.core.common.config import node_parameters

    path = REPO / "config" / f"{executable}.yaml"
    if not path.exists():
        return {}

    def flat(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                yield from flat(v, f"{prefix}{k}.")
            else:
                yield f"{prefix}{k}", v

    return dict(flat(node_parameters(path, executable)))


def table(executable: str, params: list[Declared]) -> str:
    config = config_values(executable)
    cfg = f"`config/{executable}.yaml`" if (REPO / "config" / f"{executable}.yaml").exists() \
        else ""
    lines = [f"Parameters of `{executable}` ({len(params)}, besides rclpy's `use_sim_time`): "
             f"the code's defaults{', what ' + cfg + ' sets where it differs' if cfg else ''}, "
             "and whether a running node takes a change (live) or reads it at start. "
             f"Generated from the node's declarations by `{COMMAND}`.", "",
             f"| parameter | type | default |{' ' + cfg + ' |' if cfg else ''} range | live | "
             "description |",
             "|---|---|---|" + ("---|" if cfg else "") + "---|---|---|"]
    for p in params:
        row = [f"`{p.name}`", p.type, _value(p.default)]
        if cfg:  # only where the file differs from the code
            row.append(_value(config[p.name]) if p.name in config
                       and _value(config[p.name]) != _value(p.default) else "")
        row += [p.range, "live" if p.live else "", p.description]
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return "\n".join(lines)


BLOCK = re.compile(r"<!-- parameters: (?P<node>[a-z_]+) -->\n.*?<!-- /parameters: (?P=node) -->",
                   re.S)


def render(text: str, tables: dict[str, str]) -> str:
    """`text` with every marked block replaced by its node's table; every node must have
    exactly one block and every block must name a node."""
    found = [m.group("node") for m in BLOCK.finditer(text)]
    missing = sorted(set(tables) - set(found))
    unknown = sorted(set(found) - set(tables))
    twice = sorted({n for n in found if found.count(n) > 1})
    if missing or unknown or twice:
        raise ValueError(f"parameter blocks in docs/nodes.md: missing {missing}, for no node "
                         f"{unknown}, repeated {twice}")
    return BLOCK.sub(lambda m: f"<!-- parameters: {m.group('node')} -->\n"
                     f"{tables[m.group('node')]}\n<!-- /parameters: {m.group('node')} -->",
                     text)


def generate(doc: Path = DOC) -> str:
    params = all_parameters()
    return render(doc.read_text(), {exe: table(exe, p) for exe, p in params.items()})


def _type_name(ptype) -> str:
    name = ptype.name.lower()
    names = {"bool": "bool", "integer": "int", "double": "double", "string": "string",
             "byte": "byte"}
    if name.endswith("_array"):
        return names.get(name[:-6], name[:-6]) + "[]"
    return names.get(name, name)


def _range(descriptor) -> str:
    if descriptor is None:
        return ""
    for r in list(descriptor.floating_point_range) + list(descriptor.integer_range):
        return f"{r.from_value:g} .. {r.to_value:g}"
    return descriptor.additional_constraints


def _value(v) -> str:
    if isinstance(v, bool):
        return "`true`" if v else "`false`"
    if isinstance(v, str):
        return f"`{v}`" if v else "`''`"
    if isinstance(v, (list, tuple)) or hasattr(v, "tolist"):
        v = list(v.tolist() if hasattr(v, "tolist") else v)
        return "`[" + ", ".join(_value(x).strip("`") for x in v) + "]`"
    return f"`{v!r}`" if isinstance(v, float) else f"`{v}`"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="exit 1 (and change nothing) when the file is out of date")
    ap.add_argument("--doc", type=Path, default=DOC, help="default: docs/nodes.md")
    args = ap.parse_args(argv)
    new = generate(args.doc)
    if args.check:
        if new != args.doc.read_text():
            print(f"{args.doc} is out of date with the nodes' parameter declarations: run "
                  f"{COMMAND}", file=sys.stderr)
            return 1
        print(f"{args.doc}: parameter tables up to date")
        return 0
    args.doc.write_text(new)
    print(f"wrote {args.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
