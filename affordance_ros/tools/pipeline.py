"""The main job: the whole developmental pipeline in simulation, through the node graph.

    python -m affordance_ros.tools.pipeline [--preset quick|default|paper] [--output DIR]

Stages (every node a separate process in one isolated DDS domain, `session_recorder`
recording the session to MCAP from start to end):

1. Phase I through the graph: `explorer` (run=phase1) drives sim_bridge, tactile_preprocessor
   and motion_controller; `primitive_discovery` assembles the executions and discovers the
   primitives (<out>/phase1: primitives.json, Table I, Figure 5).
2. Phase II: the first trials of the Phase II schedule in batch mode (in-process PyBullet
   workers, same core, same trial seeds) for the size of the learning set, then the next ones
   through the graph (`explorer` run=phase2: perceive with range_features, grasp, home,
   perceive, publish /relation_instances) into the same dataset; `affordance_learner` learns
   from it (~/train, with the simulation paused: Algorithm 2 + the effect predictor;
   <out>/phase2 reports and model.npz).
3. Live checks: new objects, /predict_effect, execute the grasp, compare categories.
4. One scene (`explorer` run=scene, core.phase2.scene): 4 objects at once, a prediction for
   each, then the grasp on each nearest first; predicted vs observed per object
   (<out>/explorer/scenes.jsonl, scene_000.png), the table also in the run's final block.
5. The report (<out>/report/report.md and .html) with the run's timings and configuration.

The console shows the work: the batch stages count their trials, the graph stages the trials
the explorer has finished (the records it appends to phase1_trials.jsonl, relations.jsonl and
checks.jsonl), each as a tqdm bar with rate and ETA; the run ends with where to look.

Presets (graph trials take real time: ~9 Phase I executions/min, ~6 Phase II trials/min):
smoke (the test suite's: every stage on the fewest trials, ~5 min here), quick (~12 min),
default (~20 min), paper (the paper's sizes: Phase I 300+100 and Phase II 2000/400/400 in batch
mode, a few graph trials of each; about an hour).
"""

from __future__ import annotations

import argparse
import json
import shutil
import signal
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

from affordance_ros.core.phase1.discovery import load_primitives
from affordance_ros.core.phase2.dataset import DATASET_FORMAT
from affordance_ros.core.phase2.exploration import (
    Phase2Config,
    run_phase2_batch,
    select_primitive,
)
from affordance_ros.core.phase2.scene import match_summary
from affordance_ros.core.recording.jsonl import read_jsonl
from affordance_ros.core.report.scene_figure import demo_scene_figure
from affordance_ros.tools.cell_demo import config_file
from affordance_ros.tools.graph import GraphProbe, NodeProcess, NodeProcessError, isolated_domain
from affordance_ros.tools.phase1_batch import main as phase1_batch_main
from affordance_ros.tools.phase2_batch import SIGNATURE, phase2_config_from_yaml
from affordance_ros.tools.provenance import provenance
from affordance_ros.tools.report import (
    prediction_counts,
    read_scene_records,
    scene_rows,
    write_report,
)

PRESETS = {
    # phase1 graph trials (open, clenched), phase1 batch trials (open, clenched),
    # phase2 schedule preset, phase2 batch trials, phase2 graph trials, live checks, and
    # affordance_learner settings that differ from config/affordance_learner.yaml
    # (smoke: every stage and node on the fewest trials that still give a grasp and two
    # predictable categories, for the test suite; its categories are not the paper's. With
    # --seed 551 its 12 open swings hold 6 slow grasps and 5 fast hits; from its 151 trials
    # two channel clusters at most (k_max 2) and a lower predictability bar (0.7) give two
    # categories, touched or not, predicted at ~0.86; k_max 5 split the touch into five
    # levels that no predictor told apart on 25 test instances)
    # scene_objects: the objects of the one scene (smoke: 2, the fewest that make it a scene)
    "smoke": dict(p1_graph=(12, 3), p1_batch=(0, 0), p2_preset="default", p2_batch=150,
                  p2_graph=1, checks=1, scene_objects=2,
                  learning={"accuracy_threshold": 0.7, "k_max": 2, "resplits": 0,
                            "perfect_baseline": False, "learning_curve": [100]}),
    # (quick: Algorithm 2 finds two categories from ~400 trials on with the slow grasp,
    # V 0.09 m/s, that seed 0's graph executions give; 350 left one. 17 open swings hold 4
    # clean slow grasps: with 10 the grasp group had 2 plus a raced V 0.31 swing, and the
    # noise filter (3 executions) dropped it whenever that swing hit instead)
    "quick": dict(p1_graph=(17, 3), p1_batch=(0, 0), p2_preset="default", p2_batch=450,
                  p2_graph=2, checks=2, scene_objects=4),
    # (default, paper: 20 live checks on new objects, so their match rate means something;
    # Phase II graph trials show the graph's trials join the batch's dataset: one is enough
    # for the default's time, whose checks and scene run the same trial through the graph)
    "default": dict(p1_graph=(24, 8), p1_batch=(0, 0), p2_preset="default", p2_batch=600,
                    p2_graph=1, checks=20, scene_objects=4),
    "paper": dict(p1_graph=(8, 3), p1_batch=(300, 100), p2_preset="paper", p2_batch=2797,
                  p2_graph=3, checks=20, scene_objects=4),
}
SIM_TIME = {"use_sim_time": True}
SCENE_SEED = 3000  # + the run's seed: the scene's objects, places and approach directions
# Not recorded: the camera streams (~40 MB a minute; camera_info alone replays nothing, and a
# subscriber to it would make sim_bridge render during Phase I), parameter events, rosout.
EXCLUDE_TOPICS = ["^/perception/debug_image$", "^/parameter_events$", "^/camera/depth/image$",
                  "^/camera/confidence$", "^/camera/camera_info$", "^/rosout$"]


def log(msg: str) -> None:
    print(f"[pipeline {time.strftime('%H:%M:%S')}] {msg}", flush=True)


class Stage:
    def __init__(self, name: str, timings: dict):
        self.name, self.timings = name, timings

    def __enter__(self):
        log(f"=== {self.name} ===")
        self.t0 = time.monotonic()
        return self

    def __exit__(self, *exc):
        self.timings[self.name] = round(time.monotonic() - self.t0, 1)
        log(f"=== {self.name}: {self.timings[self.name]:.0f} s ===")


def run(preset: str, out: Path, seed: int = 0, workers: int = 2) -> int:
    p = PRESETS[preset]
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    timings: dict = {}
    dirs = {k: out / k for k in ("phase1", "phase2", "explorer", "logs")}
    p2cfg, _ = phase2_config_from_yaml(config_file("explorer"))
    p2cfg = replace(Phase2Config.from_dict({**asdict(p2cfg), "preset": p["p2_preset"]}),
                    seed=seed)
    n_p2 = p["p2_batch"] + p["p2_graph"]
    run_config = {"preset": preset, "seed": seed, "workers": workers, **p,
                  "phase2_config": asdict(p2cfg), "provenance": provenance()}
    (out / "run.json").write_text(json.dumps(run_config, indent=2))
    log(f"preset {preset}: output {out}")
    nodes: list[NodeProcess] = []
    t_start = time.monotonic()
    with isolated_domain() as domain:
        def launch(exe, params=None, config=True, log_name=None):
            node = NodeProcess(exe, domain_id=domain,
                               params_files=[config_file(exe)] if config else [],
                               parameters=params or {},
                               log_dir=dirs["logs"] / (log_name or exe)).start()
            nodes.append(node)
            return node

        try:
            with Stage("start the graph", timings):
                # queue_depth: ~20 s of slack at 240 Hz, so a recorder starved by a busy
                # machine catches up instead of dropping samples
                launch("session_recorder", {"output_dir": str(out), "bag_name": "session",
                                            "exclude": EXCLUDE_TOPICS, "queue_depth": 5000})
                launch("sim_bridge", {"real_time_factor": 1.0, "camera_rate": 5.0,
                                      "seed": seed})
                launch("tactile_preprocessor", SIM_TIME)
                launch("motion_controller", SIM_TIME)
                launch("primitive_discovery", {**SIM_TIME, "output_dir": str(dirs["phase1"])})
                launch("affordance_learner", {
                    **SIM_TIME, "dataset_path": str(dirs["explorer"] / "relations.jsonl"),
                    "model_output_path": str(dirs["phase2"] / "model.npz"),
                    "report_dir": str(dirs["phase2"]), "learning.seed": seed,
                    **{f"learning.{k}": v for k, v in p.get("learning", {}).items()}})
                # Phase I's first execution must be in the recording (offline learning
                # replays it): wait until the recorder subscribes to its streams.
                wait_recorded(domain, RECORDED_BEFORE_PHASE1, nodes)

            if sum(p["p1_batch"]):
                with Stage("Phase I batch (paper size)", timings):
                    code = phase1_batch_main([
                        "--output", str(dirs["phase1"] / "batch"), "--seed", str(seed),
                        "--open-trials", str(p["p1_batch"][0]),
                        "--clenched-trials", str(p["p1_batch"][1]), "--workers", str(workers)])
                    if code:
                        raise RuntimeError("Phase I batch failed")

            with Stage("Phase I through the graph", timings):
                explorer = launch("explorer", log_name="explorer-phase1", params={
                    **SIM_TIME, "run": "phase1", "output_dir": str(dirs["explorer"]),
                    "phase1.seed": seed,
                    "phase1.open_trials": p["p1_graph"][0],
                    "phase1.clenched_trials": p["p1_graph"][1]})
                follow_explorer(explorer, dirs["explorer"] / "phase1_trials.jsonl",
                                sum(p["p1_graph"]), "Phase I graph executions", "exec",
                                timeout=3600, then="primitive discovery")
                _explorer_ok(dirs["explorer"])
                timings["phase1_graph_executions"] = sum(p["p1_graph"])
            # The graph's discovery is what motion_controller executes (/behaviors/primitives)
            primitives = load_primitives(dirs["phase1"] / "primitives.json")
            grasp = select_primitive(primitives, SIGNATURE)
            log(f"{len(primitives)} primitives; the grasp is {grasp.name} "
                f"(V {grasp.parent_speed_median:.3f} m/s)")

            with Stage("Phase II batch", timings):
                # Perception starts with Phase II: sim_bridge renders only for subscribers,
                # and a render stalls its physics loop for ~130 steps' time, which delays
                # the reflex's tactile samples and makes Phase I's graph physics differ from
                # the batch mode's.
                launch("range_features", SIM_TIME)
                # The idle graph streams at 240 Hz (~2 cores in Python callbacks): pause the
                # simulation, hence every stream, while the batch workers run.
                pause(domain, True)
                res = run_phase2_batch(p2cfg, grasp, dirs["explorer"] / "relations.jsonl",
                                       workers=workers, limit=p["p2_batch"],
                                       progress=_progress)
                timings["phase2_batch_trials_per_min"] = round(res.trials_per_minute, 1)
                log(f"{res.executed} batch trials, {res.trials_per_minute:.0f} trials/min, "
                    f"{res.planning_failures} unplannable")
                pause(domain, False)

            explorer_p2 = {**SIM_TIME, "output_dir": str(dirs["explorer"]), "trial_limit": n_p2,
                           "phase2.preset": p["p2_preset"], "phase2.seed": seed,
                           "check.count": p["checks"]}
            with Stage("Phase II through the graph", timings):
                relations = dirs["explorer"] / "relations.jsonl"
                explorer = launch("explorer", {"run": "phase2", "train_after_phase2": False,
                                               **explorer_p2}, log_name="explorer-phase2")
                # the explorer runs the first n_p2 trials the dataset does not hold yet
                follow_explorer(explorer, relations, n_p2 - len(_trials_held(relations, n_p2)),
                                "Phase II graph trials", "trial", timeout=7200)
                _explorer_ok(dirs["explorer"])
                timings["phase2_graph_trials"] = p["p2_graph"]
            with Stage("learning (affordance_learner ~/train)", timings):
                # Algorithm 2 + the predictor search need both cores: with the simulation
                # running beside it (240 Hz streams) the same learning took 48-69 s, not 9-25.
                pause(domain, True)
                try:
                    with elapsed_line("learning (~/train reports no progress)"):
                        train(domain)
                finally:
                    pause(domain, False)
            with Stage("live predict_effect checks", timings):
                explorer = launch("explorer", {"run": "check", **explorer_p2},
                                  log_name="explorer-check")
                follow_explorer(explorer, dirs["explorer"] / "checks.jsonl", p["checks"],
                                "live checks", "check", timeout=3600)
                _explorer_ok(dirs["explorer"])
            with Stage(f"scene mode ({p['scene_objects']} objects)", timings):
                explorer = launch("explorer", {
                    "run": "scene", **explorer_p2, "scene.scenes": 1,
                    "scene.objects": p["scene_objects"], "scene.seed": SCENE_SEED + seed},
                    log_name="explorer-scene")
                # one record per detected object (about one per placed object)
                follow_explorer(explorer, dirs["explorer"] / "scenes.jsonl",
                                p["scene_objects"], "scene objects", "object", timeout=1800)
                _explorer_ok(dirs["explorer"])
        except (NodeProcessError, RuntimeError, ValueError, OSError) as exc:
            log(f"FAILED: {exc}")
            _stop(nodes)
            return 1
        except BaseException:  # Ctrl-C, SIGTERM (see main), a timeout: no node left running
            log("interrupted: stopping the graph")
            _stop(nodes)
            raise
        with Stage("stop the graph", timings):
            problems = _stop(nodes)
    timings["total"] = round(time.monotonic() - t_start, 1)
    (out / "timings.json").write_text(json.dumps(timings, indent=2))
    checks = _checks(dirs["explorer"] / "checks.jsonl")
    report, headline = _report(out, dirs, run_config, timings, checks)
    scenes = dirs["explorer"] / "scenes.jsonl"
    print(summary(out, report, headline, timings["total"], problems,
                  scene_summary(read_scene_records(scenes)) if scenes.exists() else ()),
          flush=True)
    if problems:
        log("node shutdown problems:\n" + "\n".join(problems))
        return 1
    return 0


def summary(out: Path, report: Path, headline: dict, seconds: float,
            problems: list[str], scene_lines=()) -> str:
    """The block that ends a run: the headline figures, the scene's predicted vs observed
    table (scene_summary) and where to look."""
    rule = "=" * 78
    html = report.with_suffix(".html")
    ended = "finished" if not problems else "FINISHED WITH NODE SHUTDOWN PROBLEMS"
    lines = [rule, f" affordance_ros pipeline {ended} in {seconds / 60:.1f} min", ""]
    lines += [f"   {k}: {v}" for k, v in headline.items()]
    if scene_lines:
        lines += [""] + list(scene_lines)
    lines += ["", " Where to look:",
              f"   report     {html}",
              f"              open it in a browser: xdg-open {html}",
              f"              (Markdown beside it: {report})",
              f"   recording  {out / 'session'}  (MCAP; docs/recording.md)",
              f"   results    {out / 'phase1'}, {out / 'phase2'}, {out / 'explorer'}",
              f"   node logs  {out / 'logs'}/<node>/",
              rule]
    return "\n".join(lines)


def scene_summary(records: list[dict]) -> list[str]:
    """The scene mode's predicted vs observed table (scenes.jsonl records, tools.report
    read_scene_records) as console lines, in grasp order, and the match fraction over the
    categorised outcomes."""
    s = match_summary(records)
    lines = [f" Scene mode: {s['objects']} object(s) detected, grasped nearest first "
             f"(predicted -> observed):"]
    for row in scene_rows(records):
        scene, obj, step, truth, centre, alpha, predicted, observed, match = row
        lines.append(f"   {step}. object {obj} {truth} at {centre}, alpha {alpha}: "
                     f"{predicted} -> {observed}  {match.strip('*') or '-'}")
    frac = f" ({100 * s['match_fraction']:.0f} %)" if s["categorised"] else ""
    lines.append(f"   {s['matched']} of {s['categorised']} categorised outcomes matched the "
                 f"prediction{frac}; {prediction_counts(records)}")
    return lines


RECORDED_BEFORE_PHASE1 = ("/tactile/signal", "/hand/state", "/behaviors/events", "/joint_states")


def wait_recorded(domain: int, topics, nodes, timeout: float = 60.0) -> None:
    """Until session_recorder has a subscription on every topic (it subscribes once it sees
    a publisher), checking that no node died meanwhile."""
    with GraphProbe(domain, name="pipeline") as probe:
        def recorded(topic):
            return any(i.node_name == "session_recorder"
                       for i in probe.node.get_subscriptions_info_by_topic(topic))

        def ready():
            for n in nodes:
                n.assert_alive()
            return all(recorded(t) for t in topics)

        probe.wait_until(ready, timeout, f"session_recorder subscribed to {', '.join(topics)}")
        probe.spin_for(0.5)  # its readers match the writers a moment after


def call_service(domain: int, srv_type, name: str, request, timeout: float,
                 attempts: int = 1):
    """One service call from a short-lived probe node; a failed response raises. Idempotent
    calls pass attempts > 1: a new client's first response can be lost to discovery (see
    GraphProbe.call; seen once on sim_bridge ~/pause under load)."""

    with GraphProbe(domain, name="pipeline") as probe:
        client = probe.node.create_client(srv_type, name)
        res = probe.call(client, request, timeout=timeout, attempts=attempts, log=log)
    if not res.success:
        raise RuntimeError(f"{name} failed: {res.message}")
    return res


def pause(domain: int, on: bool) -> None:
    """sim_bridge ~/pause (std_srvs/SetBool; idempotent, so asked up to 3 times)."""
    from std_srvs.srv import SetBool

    res = call_service(domain, SetBool, "/sim_bridge/pause", SetBool.Request(data=on), 10.0,
                       attempts=3)
    log(f"sim_bridge: {res.message}")


def train(domain: int) -> None:
    """affordance_learner ~/train (std_srvs/Trigger) on the collected relation instances."""
    from std_srvs.srv import Trigger

    res = call_service(domain, Trigger, "/affordance_learner/train", Trigger.Request(), 3600.0)
    log(f"affordance_learner: {res.message}")


def _progress(iterable, total):
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc="Phase II batch trials", unit="trial",
                mininterval=5.0, file=sys.stderr)


REFRESH = 5.0  # [s] a bar whose count did not change redraws its elapsed time this often


class RecordCounter:
    """The records in a JSON Lines file that a process appends to (header line first; every
    record one fsynced line, core.recording.jsonl): each look reads only the bytes added
    since the last one. Counts complete lines, so a line being written is not counted."""

    def __init__(self, path: Path):
        self.path, self.offset, self.lines = Path(path), 0, 0

    def count(self) -> int:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                data = f.read()
        except FileNotFoundError:
            return 0
        self.offset += len(data)
        self.lines += data.count(b"\n")
        return max(0, self.lines - 1)


def follow_explorer(explorer: NodeProcess, records: Path, total: int, desc: str, unit: str,
                    timeout: float, then: str = "", poll: float = 0.5,
                    refresh: float = REFRESH) -> int:
    """Wait (bounded) for the explorer to exit, with a bar of the records it appends to
    `records` (one per finished trial) from now on, redrawn (elapsed time) at least every
    `refresh` seconds; `then` names what it does after the last one. Returns how many it
    appended; fails like NodeProcess.wait."""
    from tqdm import tqdm

    counter = RecordCounter(records)
    start = counter.count()
    deadline = time.monotonic() + timeout
    with tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, mininterval=0) as bar:
        drawn = time.monotonic()
        while explorer.alive() and time.monotonic() < deadline:
            done = counter.count() - start
            if done > bar.n:
                if then and done >= total:
                    bar.set_postfix_str(then, refresh=False)
                bar.update(done - bar.n)
                drawn = time.monotonic()
            elif time.monotonic() - drawn >= refresh:
                bar.refresh()
                drawn = time.monotonic()
            time.sleep(poll)
        done = counter.count() - start
        bar.update(max(0, done - bar.n))
    explorer.wait(timeout=max(1.0, deadline - time.monotonic()))
    return done


class elapsed_line:
    """A step that reports no progress of its own (a service call): its elapsed time,
    redrawn every REFRESH seconds from a thread, and no count."""

    def __init__(self, desc: str):
        self.desc = desc

    def __enter__(self):
        import threading

        from tqdm import tqdm

        self.bar = tqdm(desc=self.desc, bar_format="{desc}: {elapsed} elapsed",
                        file=sys.stderr)
        self.stop = threading.Event()

        def redraw():
            while not self.stop.wait(REFRESH):
                self.bar.refresh()

        self.thread = threading.Thread(target=redraw, daemon=True)
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
        self.bar.close()


def _trials_held(path: Path, limit: int) -> set[int]:
    """The trial indices below `limit` that the relation dataset already holds."""
    if not path.exists():
        return set()
    return {int(r["trial"]) for r in read_jsonl(path, DATASET_FORMAT).records
            if isinstance(r.get("trial"), int) and r["trial"] < limit}


def _explorer_ok(folder: Path) -> None:
    status = json.loads((folder / "explorer_status.json").read_text())
    if not status["ok"]:
        raise RuntimeError(f"explorer ({status['run']}): {status['error']}")


def _stop(nodes) -> list[str]:
    from tqdm import tqdm

    problems = []
    for n in tqdm(list(reversed(nodes)), desc="stopping nodes", unit="node", file=sys.stderr,
                  mininterval=0):
        try:
            n.stop(timeout=20.0)
        except Exception as exc:  # report every node
            problems.append(str(exc)[:2000])
    return problems


def _checks(path: Path) -> list[dict]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines()[1:]:
        c = json.loads(line)
        dims = "x".join(f"{v:.2f}" for v in c["dimensions"])
        out.append({"object": f"{c['shape']} {dims} m, alpha {c['alpha']:+.2f}",
                    "predicted": c["predicted"]["label"],
                    "outcome": c["observed"]["label"] or c["observed"]["message"],
                    "match": c["match"],
                    # False: the outcome fell in a combination discarded as unpredictable, so
                    # no prediction could have matched it
                    "outcome categorised": c["observed"]["id"] >= 0,
                    "p(predicted)": round(max(c["predicted"]["probabilities"] or [0]), 2)})
    return out


def _report(out: Path, dirs: dict, config: dict, timings: dict, checks: list[dict]) -> Path:
    scene = None
    try:  # a range image of a Phase II-like scene with the detected objects and surfaces
        scene = out / "scene.png"
        demo_scene_figure(scene)
    except Exception as exc:  # the report says "not run"
        log(f"scene figure skipped: {exc}")
        scene = None
    bench = Path("output/benchmarks/benchmarks.json")
    rep = write_report(out / "report", phase1_dir=dirs["phase1"], phase2_dir=dirs["phase2"],
                       relations=dirs["explorer"] / "relations.jsonl", scene_png=scene,
                       config=config, timings=timings,
                       benchmarks=bench if bench.exists() else None, predict_checks=checks,
                       scenes=dirs["explorer"] / "scenes.jsonl")
    return rep.markdown, rep.headline


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", choices=sorted(PRESETS), default="default")
    ap.add_argument("--quick", action="store_const", const="quick", dest="preset")
    ap.add_argument("--paper", action="store_const", const="paper", dest="preset")
    ap.add_argument("--output", default=None, help="default: output/<preset>")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.output or f"output/{args.preset}")
    # The nodes run in their own sessions (a terminal's Ctrl-C reaches them through us): a
    # SIGTERM ends the run as Ctrl-C does, stopping them, instead of leaving them running.
    signal.signal(signal.SIGTERM, _terminate)
    try:
        return run(args.preset, out, args.seed, args.workers)
    except KeyboardInterrupt:
        log("stopped")
        return 130


def _terminate(signum, frame):
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
