#!/usr/bin/env python3
"""Exploration throughput in batch mode (in-process PyBullet, no DDS): Phase I swing-hand
executions/min (core.phase1.exploration.run_phase1_batch) and Phase II grasp trials/min
(core.phase2.exploration.run_phase2_batch), each with 1 and 2 local worker processes and with
Ray on 2 workers (a local Ray started once before the runs, its start-up reported apart;
skipped without the extra, requirements-cluster.txt), median over --runs.

Every run starts a fresh dataset; run k uses seed k, and both worker counts execute the same
trials. Phase II needs the discovered grasp primitive: from --primitives, else discovered
from this benchmark's Phase I datasets (plus an extra 40-trial Phase I run if they hold no
grasp). Phase II also prints its physics floor: how long pybullet.stepSimulation takes in
the 1-worker runs (in-process), i.e. trials/min if nothing but physics cost time, the median
physics steps of a trial, and the projected wall time of the paper's 2800 trials.

    source scripts/env.sh && flock /tmp/affordance_cpu.lock \
        python scripts/benchmark_exploration.py [--runs 3] [--phase1-trials 20] [--phase2-trials 12]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from affordance_ros.core.phase1.discovery import discover_primitives, load_primitives  # noqa: E402
from affordance_ros.core.phase1.exploration import (  # noqa: E402
    Phase1Config,
    load_phase1_dataset,
    run_phase1_batch,
)
from affordance_ros.tools.benchmark import write_figures  # noqa: E402

GRASP_SIGNATURE = "open off->on reflex towards_object"


def setups(workers: list[int], ray: bool) -> list[tuple[str, str, int]]:
    """(figure key, backend, workers): every local worker count, then Ray on the largest."""
    out = [(str(w), "local", w) for w in workers]
    return out + ([(f"ray_{max(workers)}", "ray", max(workers))] if ray else [])


def phase1_runs(trials: int, runs: int, runs_on: list, tmp: Path) -> tuple[dict, list]:
    rates = {key: [] for key, _, _ in runs_on}
    datasets = []
    n_open = trials - trials // 4
    for k in range(runs):
        cfg = Phase1Config(seed=k, open_trials=n_open, clenched_trials=trials - n_open)
        for key, backend, w in runs_on:
            ds = tmp / f"p1_seed{k}_{key}.jsonl"
            res = run_phase1_batch(cfg, ds, workers=w, backend=backend)
            rates[key].append(res.executions_per_minute)
            print(f"  Phase I run {k + 1}, {w} worker(s) {backend}: {res.executed} executions "
                  f"in {res.wall_time:.1f} s = {res.executions_per_minute:.0f}/min", flush=True)
        datasets.append(ds)
    return rates, datasets


def find_grasp(primitives_file: str | None, datasets: list[Path], tmp: Path):
    from affordance_ros.core.phase2.exploration import select_primitive

    if primitives_file:
        return select_primitive(load_primitives(primitives_file), GRASP_SIGNATURE)
    executions = [ex for ds in datasets for ex in load_phase1_dataset(ds).executions()]
    try:
        return select_primitive(discover_primitives(executions), GRASP_SIGNATURE)
    except ValueError:
        ds = tmp / "p1_discovery.jsonl"
        run_phase1_batch(Phase1Config(seed=100, open_trials=40, clenched_trials=0), ds,
                         workers=2)
        executions += load_phase1_dataset(ds).executions()
        return select_primitive(discover_primitives(executions), GRASP_SIGNATURE)


@contextlib.contextmanager
def timed_physics():
    """Times every pybullet.stepSimulation in this process: yields [seconds, steps]."""
    import pybullet

    step = pybullet.stepSimulation
    spent = [0.0, 0]

    def timed_step(*a, **k):
        t0 = time.perf_counter()
        out = step(*a, **k)
        spent[0] += time.perf_counter() - t0
        spent[1] += 1
        return out

    pybullet.stepSimulation = timed_step  # SimCell looks it up on the module at every step
    try:
        yield spent
    finally:
        pybullet.stepSimulation = step


def phase2_runs(grasp, trials: int, runs: int, runs_on: list, tmp: Path
                ) -> tuple[dict, dict | None]:
    """trials/min per worker count, and the physics floor: the stepSimulation time of the
    1-worker runs (in this process), i.e. trials/min if planning, tactile, reflex, rendering,
    perception and world setup were free (None without a 1-worker run)."""
    from affordance_ros.core.phase2.dataset import read_relation_records
    from affordance_ros.core.phase2.exploration import Phase2Config, run_phase2_batch
    from affordance_ros.core.sim import SimCellConfig

    rates = {key: [] for key, _, _ in runs_on}
    physics, steps, wall, executed, sim_times = 0.0, 0, 0.0, 0, []
    for k in range(runs):
        cfg = Phase2Config(seed=k)
        for key, backend, w in runs_on:
            ds = tmp / f"p2_seed{k}_{key}.jsonl"
            with timed_physics() as spent:
                res = run_phase2_batch(cfg, grasp, ds, workers=w, limit=trials,
                                       backend=backend)
            rates[key].append(res.trials_per_minute)
            if key == "1":
                physics, steps = physics + spent[0], steps + spent[1]
                wall, executed = wall + res.wall_time, executed + res.executed
                sim_times += [r["sim_time"] for r in read_relation_records(ds)]
            print(f"  Phase II run {k + 1}, {w} worker(s) {backend}: {res.executed} trials "
                  f"({res.planning_failures} unplannable) in {res.wall_time:.1f} s = "
                  f"{res.trials_per_minute:.0f}/min", flush=True)
    if not executed or physics <= 0:
        return rates, None
    timestep = SimCellConfig().physics.timestep
    return rates, {"trials": executed, "steps_per_trial": steps / executed,
                   "median_steps_per_trial": statistics.median(sim_times) / timestep,
                   "physics_s_per_trial": physics / executed,
                   "wall_s_per_trial": wall / executed, "physics_share": physics / wall,
                   "floor_trials_per_min_1_worker": 60.0 * executed / physics}


def label(key: str) -> str:
    return f"Ray, {key[4:]} workers" if key.startswith("ray_") else f"{key} local worker(s)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--phase1-trials", type=int, default=20, help="per run (3/4 open hand)")
    ap.add_argument("--phase2-trials", type=int, default=12, help="per run (0: skip Phase II)")
    ap.add_argument("--primitives", help="primitives.json holding the grasp (default: "
                                         "discovered from this benchmark's Phase I runs)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray runs")
    ap.add_argument("--json", help="write the figures here (machine-readable)")
    args = ap.parse_args()
    ray = not args.no_ray
    if ray:
        try:
            import ray as _  # noqa: F401
        except ImportError:
            print("Ray runs skipped: Ray is not installed (pip install -r "
                  "requirements-cluster.txt)")
            ray = False
    runs_on = setups(args.workers, ray)
    figures: dict = {"phase1": {}, "phase2": {}}
    if ray:  # started once, as a cluster is: its start-up is not a run's throughput
        import ray as ray_module

        t0 = time.perf_counter()
        ray_module.init(num_cpus=max(args.workers), include_dashboard=False,
                        log_to_driver=False, configure_logging=False)
        figures["ray_startup_s"] = time.perf_counter() - t0
        print(f"local Ray with {max(args.workers)} CPUs started in "
              f"{figures['ray_startup_s']:.1f} s (not counted in the runs below)")

    with tempfile.TemporaryDirectory(prefix="bench-explore-") as tmp:
        tmp = Path(tmp)
        print(f"Phase I batch: {args.phase1_trials} swing-hand executions per run, "
              f"{args.runs} run(s)")
        p1, datasets = phase1_runs(args.phase1_trials, args.runs, runs_on, tmp)
        for key, r in p1.items():
            figures["phase1"][key] = r
            print(f"Phase I: {label(key)}: median {statistics.median(r):.0f} executions/min "
                  f"= {400 / statistics.median(r):.1f} min for the paper's 300 + 100")
        if args.phase2_trials > 0:
            try:
                grasp = find_grasp(args.primitives, datasets, tmp)
            except (ImportError, ValueError) as exc:
                print(f"Phase II: not measured ({exc})")
                figures["phase2"] = {"error": str(exc)}
            else:
                print(f"Phase II batch: {args.phase2_trials} grasp trials per run "
                      f"(grasp {grasp.name}, V {grasp.parent_speed_median:.3f} m/s)")
                p2, floor = phase2_runs(grasp, args.phase2_trials, args.runs, runs_on, tmp)
                for key, r in p2.items():
                    figures["phase2"][key] = r
                    print(f"Phase II: {label(key)}: median {statistics.median(r):.0f} "
                          f"trials/min = {2800 / statistics.median(r):.1f} min for the "
                          f"paper's 2800")
                if floor is not None:
                    figures["phase2_physics_floor"] = floor
                    rate = floor["floor_trials_per_min_1_worker"]
                    print(f"Phase II physics floor (1-worker runs): "
                          f"{floor['steps_per_trial']:.0f} physics steps a trial (median "
                          f"{floor['median_steps_per_trial']:.0f}) take "
                          f"{floor['physics_s_per_trial']:.2f} s of its "
                          f"{floor['wall_s_per_trial']:.2f} s ({floor['physics_share']:.0%}): "
                          f"at most {rate:.0f} trials/min a worker if nothing but physics "
                          f"cost time = {2800 / (2 * rate):.1f} min for 2800 with 2 ideal "
                          f"workers")
    if ray:
        ray_module.shutdown()
    write_figures(args.json, figures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
