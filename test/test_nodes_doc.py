"""docs/nodes.md's parameter tables are the nodes' own declarations: the generator constructs
every node of setup.py and the committed file must equal what it writes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from affordance_ros.tools.nodes_doc import BLOCK, COMMAND, node_executables, render

pytestmark = pytest.mark.graph  # constructs the nodes (rclpy, an isolated DDS domain)

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "nodes.md"


def _check(doc: Path):
    return subprocess.run([sys.executable, "-m", "affordance_ros.tools.nodes_doc", "--check",
                           "--doc", str(doc)], capture_output=True, text=True, timeout=120,
                          cwd=REPO)


def test_docs_nodes_md_is_up_to_date():
    r = _check(DOC)
    assert r.returncode == 0, f"{r.stderr[-3000:]}\nrun {COMMAND}"


def test_a_table_that_disagrees_with_the_code_is_found(tmp_path):
    text = DOC.read_text()
    # the tactile filter's threshold: default 0.02 in TactileConfig
    row = next(line for line in text.splitlines() if line.startswith("| `threshold` | double"))
    assert "`0.02`" in row
    stale = tmp_path / "nodes.md"
    stale.write_text(text.replace(row, row.replace("`0.02`", "`0.03`", 1)))
    r = _check(stale)
    assert r.returncode == 1 and "out of date" in r.stderr, r.stdout + r.stderr
    assert stale.read_text() != text  # --check changes nothing


def test_every_node_has_one_table():
    found = [m.group("node") for m in BLOCK.finditer(DOC.read_text())]
    assert sorted(found) == sorted(node_executables())
    tables = {n: "t" for n in node_executables()}
    with pytest.raises(ValueError, match="missing \\['explorer'\\]"):
        render(DOC.read_text().replace("<!-- parameters: explorer -->", "<!-- x -->"), tables)
