"""The README's recipes work as written: every block marked `<!-- runnable: KIND -->` runs on
the smoke run's output (the README's `output/default` replaced by it), each in its own process
as a user would paste it. KIND: `node` starts a node that must keep running until SIGINT and
then exit cleanly; `client` runs while the nodes started before it are up; `command` must
exit 0 and print something."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.sim]

ROOT = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"<!-- runnable: (node|client|command) -->\n```(bash|python)\n(.*?)```",
                   re.DOTALL)


def runnable_blocks(text: str) -> list[tuple[str, str, str]]:
    return BLOCK.findall(text)


def test_the_readme_marks_its_recipes():
    kinds = [kind for kind, _, _ in runnable_blocks((ROOT / "README.md").read_text())]
    assert kinds.count("node") >= 2 and "client" in kinds and kinds.count("command") >= 2


def _argv(lang: str, code: str) -> list[str]:
    return ["bash", "-c", code] if lang == "bash" else [sys.executable, "-c", code]


def test_readme_recipes_run_on_the_main_runs_output(smoke_pipeline, ros_domain, tmp_path):
    assert smoke_pipeline.returncode == 0, smoke_pipeline.log[-6000:]
    text = (ROOT / "README.md").read_text().replace("output/default", str(smoke_pipeline.out))
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}
    nodes = []
    try:
        for k, (kind, lang, code) in enumerate(runnable_blocks(text)):
            log = tmp_path / f"block{k}.log"
            if kind == "node":
                out = open(log, "w+")
                proc = subprocess.Popen(_argv(lang, code), cwd=ROOT, env=env, stdout=out,
                                        stderr=subprocess.STDOUT, start_new_session=True)
                nodes.append((proc, out, log, code))
                time.sleep(3.0)  # a node process starts in ~0.5 s; this one must stay up
                assert proc.poll() is None, f"README block exited:\n{code}\n{log.read_text()}"
                continue
            res = subprocess.run(_argv(lang, code), cwd=ROOT, env=env, capture_output=True,
                                 text=True, timeout=120)
            assert res.returncode == 0 and res.stdout.strip(), \
                f"README block failed ({res.returncode}):\n{code}\n{res.stdout}\n{res.stderr}"
            assert "Traceback" not in res.stderr, res.stderr
    finally:
        for proc, out, _log, _code in nodes:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            out.close()
    for proc, _out, log, code in nodes:
        assert proc.returncode == 0, f"README node block exited {proc.returncode}:\n{code}\n" \
                                     f"{log.read_text()}"
        assert "Traceback" not in log.read_text(), log.read_text()
