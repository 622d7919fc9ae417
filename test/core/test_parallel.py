"""The batch explorations' backends (core.common.parallel): results in the items' order
whatever the worker count, the same records from a local Ray as from the local process pool,
and a batch killed with SIGKILL resumes losing only the trials in flight."""

import json
import operator
import os
import signal
import subprocess
import sys
import time

import pytest

from affordance_ros.core.common.parallel import BackendError, ordered_map
from affordance_ros.core.phase1.exploration import Phase1Config, run_phase1_batch
from affordance_ros.core.recording.jsonl import DatasetError, read_jsonl

PHASE1_FORMAT = "affordance_ros/phase1_executions"


def records(path, fmt=PHASE1_FORMAT):
    return [json.dumps(r, sort_keys=True) for r in read_jsonl(path, fmt).records]


def complete_records(path) -> int:
    """Complete records in a dataset being written (0 before its header is)."""
    try:
        return len(records(path))
    except (FileNotFoundError, DatasetError):
        return 0


def test_results_come_in_the_items_order_for_any_worker_count():
    items = list(range(12))
    assert list(ordered_map(operator.add, items, setup=100)) == [100 + i for i in items]
    assert list(ordered_map(operator.add, items, setup=100, workers=2)) == \
        [100 + i for i in items]


def test_bad_backends_are_refused_by_name():
    with pytest.raises(BackendError, match="unknown backend 'dask'"):
        list(ordered_map(operator.add, [1], backend="dask"))
    with pytest.raises(BackendError, match="workers must be >= 1"):
        list(ordered_map(operator.add, [1], workers=0))


@pytest.mark.sim
def test_a_local_ray_gives_the_records_of_the_local_pool(tmp_path):
    """Phase I and Phase II batches, record for record, from 1 local worker and from Ray
    with 2 workers started for the run."""
    pytest.importorskip("ray", reason="the ray backend's extra (requirements-cluster.txt)")
    from affordance_ros.core.phase1.discovery import Primitive
    from affordance_ros.core.phase2.exploration import Phase2Config, run_phase2_batch

    cfg = Phase1Config(seed=11, open_trials=2, clenched_trials=1)
    run_phase1_batch(cfg, tmp_path / "local.jsonl", workers=1)
    run_phase1_batch(cfg, tmp_path / "ray.jsonl", workers=2, backend="ray")
    assert len(records(tmp_path / "local.jsonl")) == 3
    assert records(tmp_path / "ray.jsonl") == records(tmp_path / "local.jsonl")

    grasp = Primitive("open_off_on_reflex_towards_object", "open", "off", "on", True,
                      "towards_object", (0.0, 0.02), (0.08, 0.16), 50, 50, "grasp",
                      (0.12, 0.2), 0.17)
    p2 = Phase2Config(seed=5)
    run_phase2_batch(p2, grasp, tmp_path / "local2.jsonl", workers=1, limit=2)
    run_phase2_batch(p2, grasp, tmp_path / "ray2.jsonl", workers=2, limit=2, backend="ray")
    fmt = "affordance_ros/relation_instances"
    assert len(records(tmp_path / "local2.jsonl", fmt)) == 2
    assert records(tmp_path / "ray2.jsonl", fmt) == records(tmp_path / "local2.jsonl", fmt)


@pytest.mark.sim
def test_a_sigkilled_batch_resumes_losing_only_the_trials_in_flight(tmp_path):
    """`phase1_batch` with 2 workers, SIGKILLed (with its workers) once its first record is
    written, then run again: it resumes after the complete records and ends with the
    records of an uninterrupted 1-worker run."""
    # enough trials that a loaded machine's slow poll still finds the run unfinished
    cfg = Phase1Config(seed=11, open_trials=8, clenched_trials=2)
    run_phase1_batch(cfg, tmp_path / "reference.jsonl", workers=1)
    out = tmp_path / "killed"
    dataset = out / "executions.jsonl"
    cmd = [sys.executable, "-m", "affordance_ros.tools.phase1_batch", "--output", str(out),
           "--seed", "11", "--open-trials", "8", "--clenched-trials", "2", "--workers", "2",
           "--no-progress"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    try:
        # a complete record, not just a line: a long record can be seen half-written
        while not complete_records(dataset):
            assert proc.poll() is None, "the batch ended before it could be killed"
            assert time.monotonic() < deadline, "no record within 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    kept = records(dataset)
    assert 1 <= len(kept) < 10
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"resumed past {len(kept)}" in done.stdout, done.stdout
    assert sorted(records(dataset)) == sorted(records(tmp_path / "reference.jsonl"))


def test_a_phase2_batch_resumes_only_under_the_physics_that_wrote_it(tmp_path):
    """The dataset's header holds the cell's physics and the motion settings: the same run
    resumes (nothing left to do), a run with other physics is refused, naming the header."""
    import dataclasses

    from affordance_ros.core.cell.config import SimCellConfig
    from affordance_ros.core.phase1.discovery import Primitive
    from affordance_ros.core.phase2.exploration import Phase2Config, run_phase2_batch

    grasp = Primitive("open_off_on_reflex_towards_object", "open", "off", "on", True,
                      "towards_object", (0.0, 0.02), (0.08, 0.16), 50, 50, "grasp",
                      (0.12, 0.2), 0.17)
    p2, path = Phase2Config(seed=5), tmp_path / "relations.jsonl"
    assert run_phase2_batch(p2, grasp, path, limit=1).executed == 1
    assert run_phase2_batch(p2, grasp, path, limit=1, sim_config=SimCellConfig()).executed == 0
    base = SimCellConfig()
    other = dataclasses.replace(base, objects=dataclasses.replace(
        base.objects, sphere_rolling_friction=0.0003))
    with pytest.raises(DatasetError, match="different settings.*cell"):
        run_phase2_batch(p2, grasp, path, limit=1, sim_config=other)
    assert len(records(path, "affordance_ros/relation_instances")) == 1
