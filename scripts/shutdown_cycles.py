#!/usr/bin/env python3
"""Start the full simulated graph, let it run, stop it with SIGINT, N times: every node must
exit with code 0 and print no traceback, no log after its context is gone ("publisher's
context is invalid") and no unretrieved exception ("was never retrieved").

    python scripts/shutdown_cycles.py [--cycles 20] [--run-time 3] [--output DIR]

The graph is the one `sim_cell.launch.py` starts with the explorer idle: sim_bridge,
tactile_preprocessor, range_features, motion_controller, primitive_discovery,
affordance_learner, explorer (run: idle) and session_recorder, each a real process on its own
DDS domain, all with their YAML files and sim time. Prints one line per cycle and a summary;
exits 1 if any cycle was unclean (each node's output is kept in DIR/cycle_<k>/).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from rcl_interfaces.srv import ListParameters

from affordance_ros.tools.cell_demo import config_file
from affordance_ros.tools.graph import (
    GraphProbe,
    NodeProcess,
    NodeProcessError,
    isolated_domain,
    unclean_shutdown_lines,
)

SIM_TIME = {"use_sim_time": True}


def graph(out: Path) -> list[tuple[str, dict]]:
    return [
        ("sim_bridge", {"status_period": 0.0}),
        ("tactile_preprocessor", SIM_TIME),
        ("range_features", SIM_TIME),
        ("motion_controller", SIM_TIME),
        ("primitive_discovery", {**SIM_TIME, "output_dir": str(out / "phase1")}),
        ("affordance_learner", SIM_TIME),
        ("explorer", {**SIM_TIME, "run": "idle", "output_dir": str(out / "explorer")}),
        ("session_recorder", {**SIM_TIME, "output_dir": str(out), "bag_name": "session",
                              "overwrite": True}),
    ]


def cycle(k: int, out: Path, run_time: float) -> list[str]:
    """One start / run / SIGINT cycle; the problems found (empty = clean)."""
    problems = []
    with isolated_domain() as domain:
        nodes = []
        try:
            for exe, params in graph(out):
                nodes.append(NodeProcess(exe, domain_id=domain, params_files=[config_file(exe)],
                                         parameters=params, log_dir=out / exe).start())
            with GraphProbe(domain, name="shutdown_cycles") as probe:
                # every node up (its parameter services exist once its constructor ran)
                for exe, _ in graph(out):
                    client = probe.node.create_client(ListParameters,
                                                      f"/{exe}/list_parameters")
                    probe.wait_for_service(client, timeout=60.0)
                probe.wait_for_topic("/perception/objects", timeout=30.0)
                probe.spin_for(run_time)
            for n in nodes:
                n.assert_alive()
        except (NodeProcessError, TimeoutError) as exc:
            problems.append(str(exc).splitlines()[0])
        finally:  # no node outlives its cycle (its domain is reused by the next one)
            for n in reversed(nodes):
                try:
                    code = n.stop(timeout=15.0, check=False)
                except Exception as exc:  # report every node
                    problems.append(f"{n.name}: {exc}")
                    continue
                lines = unclean_shutdown_lines(n.output())
                if code != 0 or lines:
                    problems.append(f"{n.name}: exit code {code}; {lines[:2]}")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--run-time", type=float, default=3.0,
                    help="[s] the graph runs this long (after perception is up) before SIGINT")
    ap.add_argument("--output", type=Path, default=None)
    args = ap.parse_args(argv)
    root = args.output or Path(tempfile.mkdtemp(prefix="shutdown-cycles-"))
    unclean, t0 = 0, time.monotonic()
    for k in range(1, args.cycles + 1):
        t = time.monotonic()
        problems = cycle(k, root / f"cycle_{k}", args.run_time)
        unclean += bool(problems)
        print(f"[cycle {k}/{args.cycles}] {'clean' if not problems else 'UNCLEAN'} "
              f"({time.monotonic() - t:.1f} s)" + "".join(f"\n    {p}" for p in problems),
              flush=True)
    print(f"{args.cycles - unclean}/{args.cycles} cycles clean in "
          f"{time.monotonic() - t0:.0f} s (node outputs in {root})")
    return 1 if unclean else 0


if __name__ == "__main__":
    sys.exit(main())
