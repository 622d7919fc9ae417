"""What the main command shows while it runs: the graph stages' bars count the records the
explorer appends (here a real process appending to a JSON Lines file as the explorer does),
and the final block says where to look."""

from __future__ import annotations

import os
import sys
import time

from affordance_ros.tools.graph import NodeProcess, NodeProcessError
from affordance_ros.tools.pipeline import RecordCounter, follow_explorer, summary

# Appends a header and then `n` records, one every `period` seconds, fsynced like
# core.recording.jsonl's writer; exits with `code`.
WRITER = """
import json, os, sys, time
path, n, period, code = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
with open(path, "a") as f:
    if f.tell() == 0:
        f.write(json.dumps({"format": "test"}) + "\\n")
    for i in range(n):
        time.sleep(period)
        f.write(json.dumps({"trial": i}) + "\\n"); f.flush(); os.fsync(f.fileno())
sys.exit(code)
"""


def _writer(tmp_path, path, n, period, code=0):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    return NodeProcess("writer", domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")),
                       log_dir=tmp_path / "log",
                       command=[sys.executable, str(script), str(path), str(n), str(period),
                                str(code)]).start()


def test_record_counter_counts_complete_lines_only(tmp_path):
    path = tmp_path / "d.jsonl"
    counter = RecordCounter(path)
    assert counter.count() == 0  # no file yet
    path.write_text('{"format": "x"}\n{"trial": 0}\n{"tri')  # the third line is being written
    assert counter.count() == 1
    with open(path, "a") as f:
        f.write('al": 1}\n{"trial": 2}\n')
    assert counter.count() == 3


def test_follow_explorer_counts_what_the_process_appends(tmp_path, capsys):
    path = tmp_path / "relations.jsonl"
    path.write_text('{"format": "test"}\n{"trial": 0}\n{"trial": 1}\n')  # held before
    proc = _writer(tmp_path, path, 4, 0.6)
    t0 = time.monotonic()
    done = follow_explorer(proc, path, 4, "graph trials", "trial", timeout=60, poll=0.1)
    assert done == 4  # only the records appended while it ran
    assert time.monotonic() - t0 >= 4 * 0.6  # it waited for the process to exit
    err = capsys.readouterr().err
    assert "graph trials" in err and "4/4" in err
    # the bar moved with the file while the process ran, not only at its end
    assert any(f"| {k}/4 [" in err for k in (1, 2, 3)), err


def test_follow_explorer_redraws_while_no_record_comes(tmp_path, capsys):
    path = tmp_path / "phase1_trials.jsonl"
    proc = _writer(tmp_path, path, 1, 2.0)
    assert follow_explorer(proc, path, 1, "executions", "exec", timeout=60, poll=0.1,
                           refresh=0.4) == 1
    err = capsys.readouterr().err
    assert err.count("0/1 [") >= 3, err  # the elapsed time kept moving before the record


def test_follow_explorer_fails_when_the_process_fails(tmp_path):
    path = tmp_path / "checks.jsonl"
    proc = _writer(tmp_path, path, 1, 0.1, code=3)
    try:
        follow_explorer(proc, path, 2, "checks", "check", timeout=60, poll=0.1)
    except NodeProcessError as exc:
        assert "code 3" in str(exc)
    else:
        raise AssertionError("a failed explorer must fail the stage")


def test_summary_says_where_to_look(tmp_path):
    report = tmp_path / "report" / "report.md"
    text = summary(tmp_path, report, {"primitives": 16}, 125.0, [])
    assert f"xdg-open {report.with_suffix('.html')}" in text
    assert str(tmp_path / "session") in text and "primitives: 16" in text
    assert "finished in 2.1 min" in text
    assert "PROBLEMS" in summary(tmp_path, report, {}, 1.0, ["sim_bridge did not exit"])



def test_summary_shows_the_scene_table(tmp_path):
    """The run's final block holds the scene's predicted vs observed rows in grasp order and
    the match fraction over categorised outcomes."""
    from affordance_ros.tools.pipeline import scene_summary

    def rec(k, order, pred, obs):
        return {"scene": 0, "object": k, "order": order, "alpha": 0.1, "grasped": True,
                "truth": {"shape": "box", "dimensions": [0.1, 0.1, 0.1]},
                "centre": [0.5, 0.1 * k, 0.8],
                "predicted": {"id": pred, "label": ["grasped", "pushed"][pred],
                              "probabilities": [0.7, 0.3]},
                "observed": {"id": obs, "label": "" if obs < 0 else ["grasped", "pushed"][obs],
                             "message": ""},
                "match": obs == pred}

    lines = scene_summary([rec(1, 0, 0, 0), rec(0, 1, 1, 0), rec(2, 2, 0, -1)])
    assert lines[0].startswith(" Scene mode: 3 object(s) detected, grasped nearest first")
    assert lines[1] == ("   1. object 1 box 0.10x0.10x0.10 m at (0.50, 0.10), alpha +0.10: "
                        "grasped (0.70) -> grasped  yes")
    assert lines[2].endswith("pushed (0.70) -> grasped  NO")
    assert lines[3].endswith("-> uncategorised  -")
    assert lines[4] == ("   1 of 2 categorised outcomes matched the prediction (50 %); "
                        "Predicted: grasped 2, pushed 1")
    text = summary(tmp_path, tmp_path / "report.md", {}, 60.0, [], lines)
    assert text.index("Scene mode:") < text.index("Where to look:")
