"""Config dataclasses from mappings and YAML files, one way for all of them.

`config_from_dict(cls, data)` converts every value to its field's annotated type (nested
dataclasses, fixed and variable-length tuples, bool / int / float checked strictly, floats
finite) and rejects unknown keys by name, so a typo in a YAML file or a parameter override is
an error, not a silently ignored setting. A class may define `_prepare(values)` to rewrite the
mapping first (e.g. a preset that expands into several fields).

    cfg = config_from_yaml(MotionConfig, "config/motion_controller.yaml",
                           node="motion_controller")
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

import numpy as np
import yaml


class Settings:
    """Base of the config dataclasses: `from_dict`, `from_yaml` and `to_dict` with this
    module's rules (typed values, unknown keys rejected by name)."""

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None = None):
        return config_from_dict(cls, values)

    @classmethod
    def from_yaml(cls, path: str | Path, node: str | None = None):
        return config_from_yaml(cls, path, node)

    def to_dict(self) -> dict[str, Any]:
        return config_to_dict(self)


def setting(default, description: str, *, lo: float | None = None,
            hi: float | None = None, live: bool = False):
    """A config field with its documentation: what it is (with its unit), its bounds (shown
    to ROS users as the parameter's range; the dataclass's own checks still decide), and
    whether a running node applies a change (`live`) or the setting is fixed at start."""
    if isinstance(default, (list, dict, set)):
        raise TypeError("setting defaults must be immutable (use a tuple)")
    return dataclasses.field(default=default, metadata={
        "description": description, "range": None if lo is None and hi is None else (lo, hi),
        "live": live})


def setting_doc(f: dataclasses.Field) -> dict:
    """{description, range (lo, hi) or None, live} of a dataclass field (empty description
    and fixed when the field was not declared with `setting`)."""
    return {"description": f.metadata.get("description", ""),
            "range": f.metadata.get("range"), "live": bool(f.metadata.get("live", False))}


def config_from_dict(cls, data: dict[str, Any] | None, where: str = ""):
    """`cls(**data)` with every value converted to its field's type; ValueError names the
    first bad key (`where` prefixes nested keys)."""
    data = dict(data or {})
    prepare = getattr(cls, "_prepare", None)
    if prepare is not None:
        data = prepare(data)
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ValueError(f"unknown {cls.__name__} setting(s) in '{where or 'root'}': "
                         f"{unknown} (known: {', '.join(names)})")
    return cls(**{key: _convert(hints[key], value, f"{where}.{key}" if where else key)
                  for key, value in data.items()})


def config_to_dict(config) -> dict[str, Any]:
    """Nested plain-Python mapping (tuples become lists), YAML-serialisable."""
    return _to_plain(dataclasses.asdict(config))


def node_parameters(path: str | Path, node: str | None = None) -> dict[str, Any]:
    """The `ros__parameters` of `node` in a ROS 2 parameter file (under `node`, `/node` or
    `/**`; nested groups stay dicts). A plain mapping (no `ros__parameters` anywhere) is
    returned whole. ValueError when the file is unreadable or is a parameter file without a
    section for `node`."""
    try:
        with open(path, encoding="utf-8") as stream:
            data = yaml.safe_load(stream) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read parameter file {path}: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: top level must be a mapping")
    sections = {k: v for k, v in data.items()
                if isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)}
    if not sections:
        return data
    for key in (node, f"/{node}", "/**") if node else ():
        if key in sections:
            return sections[key]["ros__parameters"]
    raise ValueError(f"{path} has no ros__parameters for {node}")


def fields_of(cls, values: dict[str, Any]) -> dict[str, Any]:
    """The entries of `values` that are fields of `cls`: a node's parameter file also holds
    the node's own settings beside its core config."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in values.items() if k in names}


def config_from_yaml(cls, path: str | Path, node: str | None = None,
                     only_fields: bool = False):
    """Load `cls` from a YAML file (see node_parameters); `only_fields` takes just the
    entries that are fields of `cls` (see fields_of), otherwise unknown keys raise."""
    values = node_parameters(path, node)
    return config_from_dict(cls, fields_of(cls, values) if only_fields else values)


def _to_plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_plain(v) for v in value]
    return value


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if dataclasses.is_dataclass(value) and isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ValueError(f"{where}: expected a mapping, got {value!r}")
        return config_from_dict(tp, value, where)
    if origin is tuple:
        args = typing.get_args(tp)
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__len__"):
            raise ValueError(f"{where}: expected a list, got {value!r}")
        value = list(value)  # also array.array (ROS array parameters) and numpy arrays
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ValueError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(typing.get_args(tp)):
            return None
        if len(args) == 1:
            return _convert(args[0], value, where)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where}: expected true/false, got {value!r}")
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not float(value).is_integer():
            raise ValueError(f"{where}: expected an integer, got {value!r}")
        return int(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}: expected a number, got {value!r}")
        out = float(value)
        if not math.isfinite(out):
            raise ValueError(f"{where}: must be finite, got {value!r}")
        return out
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"{where}: expected a string, got {value!r}")
        return value
    return value
