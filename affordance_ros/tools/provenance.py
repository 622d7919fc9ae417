"""Where a measured figure comes from: the commit and the time it was measured at, stored in
every benchmark's JSON so the generated docs/results.md can name them."""

from __future__ import annotations

import shlex
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def commit(repo: Path = REPO) -> str:
    """Short hash of HEAD, "+changes" when tracked files differ from it; "unknown" outside a
    git checkout."""
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10, check=True)
        dirty = subprocess.run(["git", "-C", str(repo), "diff", "--quiet", "HEAD", "--"],
                               capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head.stdout.strip() + ("+changes" if dirty.returncode else "")


def provenance() -> dict:
    """{"commit", "measured", "command"}: what a benchmark writes beside its figures (the
    command as it was run, arguments included)."""
    argv = [Path(sys.argv[0]).name if sys.argv[0].endswith(".py") else sys.argv[0],
            *sys.argv[1:]]
    return {"commit": commit(), "measured": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "command": shlex.join(argv)}
