"""The tracked files speak of the product only: no numbered work periods, no build-history
phrases, no dates of runs and no documents outside the repository. A measured figure names the
command that measures it, not when it was measured.

"session" alone is product vocabulary (a recorded MCAP session, session_recorder), and so is
"stop" (stop_on_touch, an emergency stop, the reach's stop on first contact): only
numbered ones and the phrases below count. The patterns are written so that this file's own
source does not match them, so it is checked like every other file.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

UNIT = r"(?:ms|s|sec|min|h|Hz|%|mm|cm|m|rad|N)"
PATTERNS = {
    # a numbered session, stop or work period (also hyphenated, or a list of numbers with
    # slashes); not the word followed by a duration or size (a number, or a range, and a unit)
    "numbered work period": re.compile(
        r"\b(?:sessions?|stops?|work\s+periods?)[\s-]#?\d+(?![.\d])"
        rf"(?!\s*(?:[-\u2013]\s*\d+(?:\.\d+)?\s*)?{UNIT}\b)", re.IGNORECASE),
    "CI-run": re.compile(r"\bCI\s+(?:run|job|of)\b", re.IGNORECASE),  # not "a CI runner"
    "outside design document": re.compile(
        r"DESIGN(?:\.md|\s*\u00a7)|\bthe\s+design(?:'s|\s+doc(?:ument)?s?\b)|[(]design:",
        re.IGNORECASE),
    "outside shared folder": re.compile(r"\.\./shared\b"),
    "helper-session-or-report": re.compile(r"\bhelper\s+(?:session|report)s?\b",
                                           re.IGNORECASE),
    "relative session": re.compile(r"\b(?:earlier|previous|this|last)\s+session\b",
                                   re.IGNORECASE),
    "date": re.compile(r"\b20\d\d-(?:0[1-9]|1[0-2])-(?:0[1-9]|[12]\d|3[01])\b"),
}


def tracked_files() -> list[str]:
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    if not (ROOT / ".git").exists():
        pytest.skip(f"{ROOT} is not a git checkout (no .git)")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, timeout=30)
    if out.returncode != 0:
        pytest.skip(f"git ls-files failed: {out.stderr.decode(errors='replace').strip()}")
    return [p for p in out.stdout.decode().split("\0") if p]


def history_lines(text: str) -> list[tuple[int, str, str]]:
    """(line number, pattern name, line) of every match that narrates development history.
    The whole text is searched, so a phrase broken across two lines is found too."""
    lines = text.split("\n")
    hits = []
    for name, pattern in PATTERNS.items():
        for m in pattern.finditer(text):
            n = text.count("\n", 0, m.start()) + 1
            hits.append((n, name, lines[n - 1].strip()))
    return sorted(hits)


def test_patterns_tell_history_from_product_text():
    s, st = "sess" + "ion", "st" + "op"  # spelled apart so this file passes its own check
    history = [f"a {s} 5 run", f"{s}s 6/7", f"the {s}-6 code", f"{s.title()} 9's clone",
               "(CI" + f" of {st} 14)", "the CI" + " run failed", "see ../" + "shared/notes",
               "DESIGN" + ".md says", "the " + "design's facts", "the " + "design document",
               "helper" + " report", f"in an earlier {s}", f"the previous {s}",
               f"this {s}'s machine", "work" + " period 2", "measured on 2026" + "-03-14"]
    product = ["stop_on_touch", "a touch stop", "an emergency stop", "stops on first contact",
               "session_recorder", "a recording session", "the whole session (MCAP)",
               "the recorded session's Phase I executions",
               f"braking to a {st} 50-100 ms after contact", f"a 0.05 s {st}",
               "a CI runner executes `.ci/run`", "the reach stops 0.05 s after contact",
               "session/metadata.yaml",
               "the paper's 30 miscounts"]
    assert [t for t in history if not history_lines(t)] == []
    assert [(t, history_lines(t)) for t in product if history_lines(t)] == []


# Generated records that state when their figures were measured (with the commit), as a
# results page must: dates are allowed there, nothing else of the history.
DATED_RECORDS = {"docs/results.md"}


def test_tracked_files_have_no_development_history():
    hits = []
    for rel in tracked_files():
        path = ROOT / rel
        try:
            data = path.read_bytes()
        except (FileNotFoundError, IsADirectoryError, PermissionError):
            continue  # deleted in the working tree, a submodule, unreadable
        if b"\0" in data:
            continue  # binary
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            continue  # binary
        hits += [f"{rel}:{n}: [{name}] {line}" for n, name, line in history_lines(text)
                 if not (name == "date" and rel in DATED_RECORDS)]
    assert not hits, ("development history in tracked files (say what the product does and "
                      "which command measures a figure, not when):\n" + "\n".join(hits))
