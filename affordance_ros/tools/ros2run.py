"""Resolve and run a package executable the way `ros2 run <package> <executable>` does.

The PyPI ROS wheels ship no `ros2` CLI. This walks AMENT_PREFIX_PATH for the first prefix that
registers <package> in the ament index and runs <prefix>/lib/<package>/<executable>.

    python -m affordance_ros.tools.ros2run affordance_ros tactile_preprocessor --ros-args ...
    python -m affordance_ros.tools.ros2run --which affordance_ros tactile_preprocessor
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


class ExecutableNotFound(LookupError):
    pass


def package_prefix(package: str, ament_prefix_path: str | None = None) -> Path:
    """Return the install prefix that registers `package` in the ament resource index."""
    search = ament_prefix_path if ament_prefix_path is not None else os.environ.get(
        "AMENT_PREFIX_PATH", "")
    for prefix in filter(None, search.split(os.pathsep)):
        marker = Path(prefix, "share", "ament_index", "resource_index", "packages", package)
        if marker.is_file():
            return Path(prefix)
    raise ExecutableNotFound(
        f"package '{package}' not found in AMENT_PREFIX_PATH (did you source scripts/env.sh?)")


def resolve_executable(package: str, executable: str,
                       ament_prefix_path: str | None = None) -> Path:
    """Return <prefix>/lib/<package>/<executable>, as `ros2 run` would run it."""
    path = package_prefix(package, ament_prefix_path) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise ExecutableNotFound(f"no executable '{executable}' in {path.parent}")
    return path


def list_executables(package: str, ament_prefix_path: str | None = None) -> list[str]:
    libdir = package_prefix(package, ament_prefix_path) / "lib" / package
    if not libdir.is_dir():
        return []
    return sorted(p.name for p in libdir.iterdir() if p.is_file() and os.access(p, os.X_OK))


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    which = bool(args) and args[0] == "--which"
    if which:
        args = args[1:]
    if len(args) < 2:
        print("usage: ros2run [--which] <package> <executable> [args...]", file=sys.stderr)
        return 2
    try:
        path = resolve_executable(args[0], args[1])
    except ExecutableNotFound as exc:
        print(f"ros2run: {exc}", file=sys.stderr)
        return 1
    if which:
        print(path)
        return 0
    os.execv(str(path), [str(path), *args[2:]])
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
