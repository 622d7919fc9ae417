"""Message-definition text for any installed ROS 2 type, in rosbag2's `ros2msg` schema format.

rosbag2 stores one MCAP schema per type: the type's own `.msg` text first, then every type it
depends on (recursively, each once, depth-first in field order), each after the delimiter

    ================================================================================
    MSG: pkg/msg/Type

The text comes from the interface files colcon installs beside the generated code
(`<prefix>/share/<pkg>/msg/<Type>.msg`, found through the ament index of AMENT_PREFIX_PATH), so
custom packages such as affordance_interfaces work like the standard ones. Action and service
parts (`pkg/action/X_Feedback`, `pkg/action/X_FeedbackMessage`, `pkg/srv/X_Request`, ...) are
cut from the `.action` / `.srv` files, since no `.msg` file exists for them.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

DELIMITER = "=" * 80
PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"})
_TYPE_NAME = re.compile(r"^([A-Za-z][\w]*)/(msg|srv|action)/([A-Za-z]\w*)$")
# .action / .srv parts that are messages of their own
_ACTION_PARTS = {"_Goal": 0, "_Result": 1, "_Feedback": 2}
_SRV_PARTS = {"_Request": 0, "_Response": 1}
_PART_SUFFIXES = (*_ACTION_PARTS, *_SRV_PARTS, "_FeedbackMessage")


class MessageDefinitionError(LookupError):
    """The definition of a type (or of one of its dependencies) is not installed."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """'pkg/msg/Type' -> ('pkg', 'msg', 'Type'); 'pkg/Type' is read as 'pkg/msg/Type'."""
    parts = type_name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    match = _TYPE_NAME.match("/".join(parts))
    if not match:
        raise MessageDefinitionError(
            f"'{type_name}' is not a ROS 2 type name (expected pkg/msg/Type)")
    return match.group(1), match.group(2), match.group(3)


def ament_prefixes(prefixes: Sequence[str | os.PathLike] | None = None) -> tuple[Path, ...]:
    if prefixes is None:
        prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return tuple(Path(p) for p in prefixes)


def _package_share(package: str, prefixes: tuple[Path, ...]) -> Path | None:
    # The ament rule: the first prefix whose index registers the package holds its share dir.
    for prefix in prefixes:
        if (prefix / "share/ament_index/resource_index/packages" / package).exists():
            return prefix / "share" / package
    for prefix in prefixes:  # an install without the index marker (e.g. hand-made test trees)
        if (prefix / "share" / package).is_dir():
            return prefix / "share" / package
    return None


def _interface_sections(path: Path) -> list[str]:
    """The '---'-separated parts of a .srv / .action file, verbatim."""
    sections, current = [], []
    for line in path.read_text().splitlines(keepends=True):
        if line.strip() == "---":
            sections.append("".join(current))
            current = []
        else:
            current.append(line)
    sections.append("".join(current))
    return sections


def own_definition(type_name: str, prefixes: Sequence[str | os.PathLike] | None = None) -> str:
    """The `.msg` text of one type (without its dependencies)."""
    return _own_definition(split_type_name(type_name), ament_prefixes(prefixes))


@lru_cache(maxsize=512)
def _own_definition(name: tuple[str, str, str], prefixes: tuple[Path, ...]) -> str:
    package, kind, type_ = name
    share = _package_share(package, prefixes)
    full = "/".join(name)
    if share is None:
        searched = ", ".join(str(p) for p in prefixes) or "(AMENT_PREFIX_PATH is empty)"
        raise MessageDefinitionError(
            f"cannot find the definition of {full}: package '{package}' is not installed "
            f"in any ament prefix ({searched})")
    direct = share / kind / f"{type_}.msg"
    if direct.is_file():
        return direct.read_text()
    if kind == "action":
        if type_.endswith("_FeedbackMessage"):
            base = type_[: -len("_FeedbackMessage")]
            if (share / "action" / f"{base}.action").is_file():
                # what rosidl generates for the action's feedback topic
                return (f"unique_identifier_msgs/UUID goal_id\n"
                        f"{base}_Feedback feedback\n")
        for suffix, index in _ACTION_PARTS.items():
            base = type_[: -len(suffix)]
            if type_.endswith(suffix) and (share / "action" / f"{base}.action").is_file():
                return _interface_sections(share / "action" / f"{base}.action")[index]
    if kind == "srv":
        for suffix, index in _SRV_PARTS.items():
            base = type_[: -len(suffix)]
            if type_.endswith(suffix) and (share / "srv" / f"{base}.srv").is_file():
                return _interface_sections(share / "srv" / f"{base}.srv")[index]
    raise MessageDefinitionError(f"cannot find the definition of {full}: no {direct}")


def field_types(text: str, package: str, kind: str = "msg") -> list[str]:
    """Nested (non-primitive) field types of a .msg text, as 'pkg/msg/Type', in field order."""
    found: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        token = line.split()[0]
        if "=" in token:  # a constant written without spaces around '='
            continue
        base = token.split("[", 1)[0]
        if base.split("<=", 1)[0] in PRIMITIVES:
            continue
        parts = base.split("/")
        if len(parts) == 1:
            # a bare name is in the same package: its msg/ folder, except the parts of an
            # action or service, which reference each other (X_Feedback in X_FeedbackMessage)
            is_part = kind != "msg" and parts[0].endswith(_PART_SUFFIXES)
            name = f"{package}/{kind if is_part else 'msg'}/{parts[0]}"
        elif len(parts) == 2:
            name = f"{parts[0]}/msg/{parts[1]}"
        else:
            name = base
        if name not in found:
            found.append(name)
    return found


def message_definition(type_name: str,
                       prefixes: Sequence[str | os.PathLike] | None = None) -> str:
    """Full `ros2msg` definition (own text + dependencies) of an installed type.

    Raises MessageDefinitionError naming the missing type (the type itself or a dependency)."""
    return _full_definition(split_type_name(type_name), ament_prefixes(prefixes))


@lru_cache(maxsize=256)
def _full_definition(name: tuple[str, str, str], prefixes: tuple[Path, ...]) -> str:
    root = _own_definition(name, prefixes)
    seen = {"/".join(name)}
    out = [root]

    def append_deps(text: str, package: str, kind: str) -> None:
        for dep in field_types(text, package, kind):
            if dep in seen:
                continue
            seen.add(dep)
            dep_name = split_type_name(dep)
            try:
                dep_text = _own_definition(dep_name, prefixes)
            except MessageDefinitionError as exc:
                raise MessageDefinitionError(
                    f"{'/'.join(name)} depends on {dep}, which is not installed: {exc}") from None
            out.append(f"\n{DELIMITER}\nMSG: {dep}\n{dep_text}")
            append_deps(dep_text, dep_name[0], dep_name[1])

    append_deps(root, name[0], name[1])
    return "".join(out)
