#!/usr/bin/env python3
"""How sensitive are Phase I outcomes to the timing of the reflex's hand setpoints?

Replays Phase I trials in the batch executor (real PyBullet, one fresh world a run) with the
hand setpoints reaching the simulated hand either late (`--delays`: every setpoint k physics
steps late) or in bursts (`--bursts`: setpoints held back and delivered together every k
steps, what a controller process that falls behind and catches up does), and prints each
run's touch segments and where the object ended up. Outcomes that change with k are what the
node graph can lose on a loaded machine.

    python scripts/reflex_timing.py --seed 551 --trials 1 3 4 9 10 --bursts 12 24 48
"""

from __future__ import annotations

import argparse
from collections import deque


def run_trial(spec, mode: str, k: int, servo_cap: float | None = None
              ) -> tuple[list[str], str]:
    from affordance_ros.core.phase1 import run_batch_trial
    from affordance_ros.core.sim import SimCell

    with SimCell() as cell:
        apply, step = cell.set_hand_targets, cell.step
        pending: deque = deque()  # (due step, targets, max velocities)
        steps = [0]

        def set_hand_targets(targets, max_velocities=None, forces=None):
            if servo_cap is not None:  # the hand's servo speed, whatever the executor asks
                max_velocities = servo_cap
            if k == 0:
                return apply(targets, max_velocities=max_velocities, forces=forces)
            due = steps[0] + k if mode == "delay" else (steps[0] // k + 1) * k
            pending.append((due, list(targets), max_velocities))

        def stepped(*args, **kwargs):
            out = step(*args, **kwargs)
            steps[0] += 1
            while pending and pending[0][0] <= steps[0]:
                _, targets, maxv = pending.popleft()
                apply(targets, max_velocities=maxv)
            return out

        cell.set_hand_targets, cell.step = set_hand_targets, stepped
        record = run_batch_trial(cell, spec)
    return record["outcome"]["touch_segments"], record["outcome"]["object_status"]


def main() -> int:
    from affordance_ros.core.phase1 import Phase1Config, trial_spec

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=551, help="Phase I run seed")
    ap.add_argument("--hand", choices=["open", "clenched"], default="open")
    ap.add_argument("--trials", type=int, nargs="+", default=[1, 3, 4, 9, 10],
                    help="trial indices of that hand state")
    ap.add_argument("--delays", type=int, nargs="*", default=[2, 8, 16],
                    help="setpoint delays [physics steps of 1/240 s]")
    ap.add_argument("--bursts", type=int, nargs="*", default=[12, 24, 48],
                    help="burst periods [physics steps]")
    ap.add_argument("--servo-cap", type=float, default=None,
                    help="hand servo speed cap [rad/s] for every setpoint (default: what the "
                         "executor passes, the 6 rad/s joint limit; sim_bridge's "
                         "hand_max_velocity)")
    args = ap.parse_args()
    runs = [("delay", 0)] + [("delay", k) for k in args.delays] + \
        [("burst", k) for k in args.bursts]
    changed = 0
    for index in args.trials:
        spec = trial_spec(Phase1Config(seed=args.seed), args.hand, index)
        reflex = (f"disabled at {spec.disable_fraction:.2f} of the swing"
                  if spec.disable_reflex else "on")
        print(f"trial {args.hand} {index}: V {spec.speed:.3f} m/s, reflex {reflex}", flush=True)
        reference = None
        for mode, k in runs:
            segments, status = run_trial(spec, mode, k, args.servo_cap)
            reference = reference or (segments, status)
            differs = (segments, status) != reference
            changed += differs
            label = "as sent" if k == 0 else f"{mode} {k:2d} steps ({k / 240 * 1000:.0f} ms)"
            print(f"  {label:24s} {' '.join(segments):40s} {status}"
                  f"{'   <- differs' if differs else ''}", flush=True)
    print(f"{changed} of {len(args.trials) * (len(runs) - 1)} timing variants changed an outcome")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
