#!/usr/bin/env python3
"""How sensitive are grasp outcomes to the timing of the controller's commands?

Replays, in the batch executor (real PyBullet, one fresh world a run), either Phase I trials
(`--trials`), the discovered grasp primitive executed at given speeds on the Phase I box
(`--grasp V ...`, what the Phase I graph test's final check does), or the live
`/predict_effect` checks of a main-command output (`--checks output/default`: the same
objects, approaches, grasp primitive and model, each check's category), with the hand setpoints
reaching the simulated hand late (`--delays`: every setpoint k physics steps late) or in bursts
(`--bursts`: setpoints held back and delivered together every k steps, what a controller process
that falls behind and catches up does), or with the arm's stop-on-touch trajectory arriving
k steps late (`--stop-delays`). `--servo-cap R` caps the hand's servo speed for every setpoint
(sim_bridge's `hand_max_velocity`, 2 rad/s; default: the executor's 6 rad/s joint limit).
Prints each run's touch segments and where the object ended up. Outcomes that change with k
are what the node graph can lose on a loaded machine.

    python scripts/reflex_timing.py --seed 551 --trials 1 3 4 9 10 --bursts 12 24 48
    python scripts/reflex_timing.py --grasp 0.082 0.094 0.104 --servo-cap 1.0
    python scripts/reflex_timing.py --checks output/default --delays --bursts 6 12 --servo-cap 2
"""

from __future__ import annotations

import argparse
from collections import deque
from pathlib import Path

BOX = {"shape": "box", "dimensions": [0.05, 0.05, 0.07], "mass": 0.2}  # the Phase I object


def instrument(cell, mode: str, k: int, servo_cap: float | None) -> None:
    """Route the cell's hand setpoints and later arm trajectories through the timing model."""
    apply, step, follow = cell.set_hand_targets, cell.step, cell.follow_trajectory
    hand: deque = deque()  # (due step, targets, max velocities)
    arm: deque = deque()  # (due step, args, kwargs)
    steps, trajectories = [0], [0]

    def set_hand_targets(targets, max_velocities=None, forces=None):
        if servo_cap is not None:  # the hand's servo speed, whatever the executor asks
            max_velocities = servo_cap
        if k == 0 or mode == "stop":
            return apply(targets, max_velocities=max_velocities, forces=forces)
        due = steps[0] + k if mode == "delay" else (steps[0] // k + 1) * k
        hand.append((due, list(targets), max_velocities))

    def follow_trajectory(*args, **kwargs):
        trajectories[0] += 1
        if mode != "stop" or k == 0 or trajectories[0] == 1:  # the plan itself starts on time
            return follow(*args, **kwargs)
        arm.append((steps[0] + k, args, kwargs))  # keeps its start time: joins late

    def stepped(n: int = 1):
        for _ in range(int(n)):
            step()
            steps[0] += 1
            while hand and hand[0][0] <= steps[0]:
                _, targets, maxv = hand.popleft()
                apply(targets, max_velocities=maxv)
            while arm and arm[0][0] <= steps[0]:
                _, a, kw = arm.popleft()
                follow(*a, **kw)

    cell.set_hand_targets, cell.step, cell.follow_trajectory = (set_hand_targets, stepped,
                                                                follow_trajectory)


def run_trial(spec, mode: str, k: int, servo_cap: float | None = None
              ) -> tuple[list[str], str]:
    from affordance_ros.core.phase1.exploration import run_batch_trial
    from affordance_ros.core.sim import SimCell

    with SimCell() as cell:
        instrument(cell, mode, k, servo_cap)
        record = run_batch_trial(cell, spec)
    return record["outcome"]["touch_segments"], record["outcome"]["object_status"]


def run_grasp(speed: float, mode: str, k: int, servo_cap: float | None = None
              ) -> tuple[list[str], str]:
    """The grasp primitive (open, off->on, reflex, towards the object) at parent speed V,
    alpha 0, on the box at the object spot: stops on touch ON and holds, as motion_controller
    executes it."""
    from affordance_ros.core.motion import GraspReflex, MotionConfig, execute_swing_hand
    from affordance_ros.core.motion.primitives import plan_primitive
    from affordance_ros.core.perception.tactile import TouchPerception
    from affordance_ros.core.phase1.discovery import Primitive
    from affordance_ros.core.sim import SimCell

    grasp = Primitive("grasp", "open", "off", "on", True, "towards_object", (0, 0), (0, 0),
                      5, 5, "", (speed, speed), speed)
    config = MotionConfig()
    with SimCell() as cell:
        cell.spawn_object(BOX["shape"], BOX["dimensions"], mass=BOX["mass"])
        cell.step(120)  # settle
        spot = cell.config.object_spot
        plan = plan_primitive(cell.kinematics, grasp, 0.0, None, config,
                              start_configuration=cell.joint_state().positions[:7],
                              object_position=[spot[0], spot[1],
                                               config.default_object_position[2]],
                              object_half_extent=BOX["dimensions"][0] / 2)
        instrument(cell, mode, k, servo_cap)
        rec = execute_swing_hand(cell, plan, GraspReflex(config), TouchPerception())
        status = cell.object_ground_truth()[0].status
    return [s.state.name for s in rec.touch_segments()], status


def run_checks(out: Path, mode: str, k: int, servo_cap: float | None = None) -> list[str]:
    """The category of each live check of the main command's output `out` (its
    explorer/checks.jsonl, phase1/primitives.json, phase2/model.npz), each re-run in the batch
    cell with the timing model; "discarded" = a combination the learning discards."""
    import numpy as np

    from affordance_ros.core.common.config import node_parameters
    from affordance_ros.core.phase1.discovery import load_primitives
    from affordance_ros.core.phase2.exploration import CheckConfig, check_trials, select_primitive
    from affordance_ros.core.phase2.model import EffectModel
    from affordance_ros.core.phase2.trial import SimTrialCell, phase2_trial, run_sync
    from affordance_ros.tools.batch_args import DEFAULT_PARAMS
    from affordance_ros.tools.phase2_batch import phase2_config_from_yaml

    cfg, signature = phase2_config_from_yaml(DEFAULT_PARAMS)
    grasp = select_primitive(load_primitives(out / "phase1" / "primitives.json"), signature)
    model = EffectModel.load(out / "phase2" / "model.npz")
    checks = read_checks(out)
    check = CheckConfig(**{**node_parameters(DEFAULT_PARAMS, "explorer").get("check", {}),
                           "count": len(checks)})
    labels = []
    for trial, done in zip(check_trials(check, cfg), checks):
        if abs(trial.alpha - done["alpha"]) > 1e-9:
            raise SystemExit(f"{out}: check {trial.index} is not of the schedule "
                             f"{DEFAULT_PARAMS} gives the explorer's checks")
        with SimTrialCell(trial, cfg) as cell:
            instrument(cell.cell, mode, k, servo_cap)
            rec = run_sync(phase2_trial(cell, trial, grasp, cfg))
        effect = np.asarray(rec.features_after) - np.asarray(rec.features_before)
        c = int(model.assign_effects(effect[None])[0])
        labels.append(model.labels[c] if c >= 0 else "discarded")
    return labels


def read_checks(out: Path) -> list[dict]:
    from affordance_ros.core.recording.jsonl import read_jsonl

    return read_jsonl(out / "explorer" / "checks.jsonl", "affordance_ros/predict_checks").records


def main() -> int:
    from affordance_ros.core.phase1.exploration import Phase1Config, trial_spec

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=551, help="Phase I run seed")
    ap.add_argument("--hand", choices=["open", "clenched"], default="open")
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 3, 4, 9, 10],
                    help="Phase I trial indices of that hand state")
    ap.add_argument("--grasp", type=float, nargs="+", default=None, metavar="V",
                    help="replay the grasp primitive at these speeds [m/s] instead of trials")
    ap.add_argument("--checks", type=Path, default=None, metavar="OUTPUT",
                    help="replay the live checks of this main-command output (output/default) "
                         "instead of trials")
    ap.add_argument("--delays", type=int, nargs="*", default=[2, 8, 16],
                    help="setpoint delays [physics steps of 1/240 s]")
    ap.add_argument("--bursts", type=int, nargs="*", default=[12, 24, 48],
                    help="burst periods [physics steps]")
    ap.add_argument("--stop-delays", type=int, nargs="*", default=[],
                    help="delays of the arm's stop-on-touch trajectory [physics steps]")
    ap.add_argument("--servo-cap", type=float, default=None,
                    help="hand servo speed cap [rad/s] for every setpoint (default: what the "
                         "executor passes, the 6 rad/s joint limit; sim_bridge's "
                         "hand_max_velocity)")
    args = ap.parse_args()
    runs = [("delay", 0)] + [("delay", k) for k in args.delays] + \
        [("burst", k) for k in args.bursts] + [("stop", k) for k in args.stop_delays]
    if args.checks:
        return report_checks(args.checks, runs, args.servo_cap)
    if args.grasp:
        cases = [(f"grasp V {v:.3f} m/s on the box", lambda m, k, v=v: run_grasp(
            v, m, k, args.servo_cap)) for v in args.grasp]
    else:
        cases = []
        for index in args.trials:
            spec = trial_spec(Phase1Config(seed=args.seed), args.hand, index)
            reflex = (f"disabled at {spec.disable_fraction:.2f} of the swing"
                      if spec.disable_reflex else "on")
            cases.append((f"trial {args.hand} {index}: V {spec.speed:.3f} m/s, reflex {reflex}",
                          lambda m, k, spec=spec: run_trial(spec, m, k, args.servo_cap)))
    changed = not_on = 0
    for title, run in cases:
        print(title, flush=True)
        reference = None
        for mode, k in runs:
            segments, status = run(mode, k)
            reference = reference or (segments, status)
            differs = (segments, status) != reference
            changed += differs
            not_on += bool(args.grasp) and segments[-1] != "ON"
            label = "as sent" if k == 0 else f"{mode} {k:2d} steps ({k / 240 * 1000:.0f} ms)"
            print(f"  {label:24s} {' '.join(segments):40s} {status}"
                  f"{'   <- differs' if differs else ''}", flush=True)
    variants = len(cases) * (len(runs) - 1)
    cap = f"{args.servo_cap} rad/s" if args.servo_cap is not None else "the joint limit"
    print(f"servo cap {cap}: {changed} of {variants} timing variants changed an outcome")
    if args.grasp:
        print(f"{not_on} of {len(cases) * len(runs)} grasp runs ended without the touch ON")
    return 0


def report_checks(out: Path, runs, servo_cap: float | None) -> int:
    from collections import Counter

    graph = [c["observed"]["label"] or "discarded" for c in read_checks(out)]
    predicted = [c["predicted"]["label"] for c in read_checks(out)]
    print(f"{out}: {len(graph)} live checks; through the graph "
          f"{dict(Counter(graph))}, {sum(map(str.__eq__, graph, predicted))} matched")
    for mode, k in runs:
        labels = run_checks(out, mode, k, servo_cap)
        label = "as sent" if k == 0 else f"{mode} {k:2d} steps ({k / 240 * 1000:.0f} ms)"
        print(f"  {label:24s} {dict(Counter(labels))}, "
              f"{sum(map(str.__eq__, labels, predicted))} of {len(labels)} match the "
              f"prediction, {sum(map(str.__eq__, labels, graph))} the graph's outcome",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
