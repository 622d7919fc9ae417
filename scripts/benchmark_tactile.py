#!/usr/bin/env python3
"""Tactile throughput: samples/s through core.perception.tactile.TouchPerception (in-process)
and through the tactile_preprocessor node over DDS.

Core: the scripted contact streams (slow grasp, fast hit, no contact, glitch) cycled for
--samples samples per run, with the 16 forces and zone names the node passes; median over
--runs. Node: the real process, fed /tactile/contacts paced at each --rates value for
--seconds from this process (which also receives every /tactile/signal); per rate, the median
fraction of samples answered and the signals/s that came back. The sim publishes 240 Hz.

    source scripts/env.sh && flock /tmp/affordance_cpu.lock python scripts/benchmark_tactile.py
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from affordance_ros.core.cell.hand import TACTILE_ZONES  # noqa: E402
from affordance_ros.core.perception import tactile_scenarios as sc  # noqa: E402
from affordance_ros.core.perception.tactile import TouchPerception  # noqa: E402
from affordance_ros.tools.benchmark import write_figures  # noqa: E402


def contact_cycle() -> np.ndarray:
    return np.vstack([f().contacts for f in sc.ALL_SCENARIOS])


def core_rate(samples: int) -> float:
    contacts = contact_cycle()
    forces = np.zeros(len(TACTILE_ZONES))
    names = list(TACTILE_ZONES)
    tp = TouchPerception()
    t0 = time.perf_counter()
    for k in range(samples):
        tp.process(k / 240.0, contacts[k % len(contacts)], forces, names)
    return samples / (time.perf_counter() - t0)


def node_runs(rates: list[float], seconds: float, runs: int) -> dict[float, list[tuple]]:
    from affordance_interfaces.msg import TactileContacts, TouchSignal
    from affordance_ros.nodes.common import sec_to_stamp, stream_qos
    from affordance_ros.tools.graph import GraphProbe, NodeProcess, isolated_domain

    contacts = contact_cycle()
    msgs = [TactileContacts(zone_names=list(TACTILE_ZONES), contact=[bool(v) for v in c],
                            force=[0.0] * len(TACTILE_ZONES)) for c in contacts]
    out: dict[float, list[tuple]] = {r: [] for r in rates}
    with isolated_domain() as domain, GraphProbe(domain, "tactile_benchmark") as probe, \
            NodeProcess("tactile_preprocessor", domain_id=domain,
                        parameters={"qos_depth": 10000}) as node:
        qos = stream_qos(10000)
        pub = probe.node.create_publisher(TactileContacts, "/tactile/contacts", qos)
        signals = probe.collect(TouchSignal, "/tactile/signal", qos)
        probe.wait_for_subscribers(pub, timeout=30.0)
        probe.wait_matched(signals, timeout=30.0)
        stamp = 1.0
        deadline = time.monotonic() + 30.0
        while not signals:  # prime the loop end to end (first samples after matching drop)
            if time.monotonic() > deadline:
                raise TimeoutError("no /tactile/signal while priming")
            msgs[0].header.stamp = sec_to_stamp(stamp)
            pub.publish(msgs[0])
            stamp += 0.001
            probe.spin_for(0.05)
        for rate in rates:
            for _ in range(runs):
                probe.spin_for(0.5)
                signals.clear()
                count = int(rate * seconds)
                start = time.monotonic()
                for k in range(count):
                    m = msgs[k % len(msgs)]
                    m.header.stamp = sec_to_stamp(stamp)
                    stamp += 1.0 / rate
                    pub.publish(m)
                    due = start + (k + 1) / rate
                    while True:  # receive while waiting for the next slot
                        left = due - time.monotonic()
                        if left <= 0:
                            break
                        probe.executor.spin_once(timeout_sec=left)
                sent_rate = count / (time.monotonic() - start)
                probe.spin_for(1.0)  # drain
                got = len(signals)
                out[rate].append((got / count, sent_rate, got / (count / sent_rate)))
        node.assert_alive()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=50000, help="core samples per run")
    ap.add_argument("--runs", type=int, default=5, help="core runs (node: --node-runs)")
    ap.add_argument("--node-runs", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=3.0, help="[s] per node run")
    ap.add_argument("--rates", type=float, nargs="+", default=[1000.0, 2000.0, 4000.0])
    ap.add_argument("--skip-node", action="store_true")
    ap.add_argument("--json", help="write the figures here (machine-readable)")
    args = ap.parse_args()

    core = [core_rate(args.samples) for _ in range(args.runs)]
    print(f"TouchPerception.process (core, in-process): median {statistics.median(core):.0f} "
          f"samples/s (runs: {', '.join(f'{r:.0f}' for r in core)}; {args.samples} samples "
          f"each)")
    result = {"core_samples_per_s": {"median": statistics.median(core), "runs": core}}
    if not args.skip_node:
        print(f"tactile_preprocessor over DDS ({args.node_runs} runs x {args.seconds:g} s "
              f"per rate; this process publishes and receives):")
        node = node_runs(args.rates, args.seconds, args.node_runs)
        per_rate = {}
        for rate, runs in node.items():
            answered = [a for a, _, _ in runs]
            back = [b for _, _, b in runs]
            per_rate[str(rate)] = {"answered": answered, "signals_per_s": back,
                                   "input_per_s": [s for _, s, _ in runs]}
            print(f"  {rate:6.0f} samples/s asked ({statistics.median(s for _, s, _ in runs):6.0f}"
                  f" sent): {100 * statistics.median(answered):5.1f}% answered, "
                  f"{statistics.median(back):6.0f} signals/s back (runs: "
                  f"{', '.join(f'{100 * a:.1f}%' for a in answered)})")
        lossless = [r for r, runs in node.items()
                    if statistics.median(a for a, _, _ in runs) >= 0.999]
        best = max(node, key=lambda r: statistics.median(b for _, _, b in node[r]))
        result["node"] = {"per_rate": per_rate,
                          "max_lossless_rate": max(lossless) if lossless else None,
                          "best_signals_per_s": statistics.median(b for _, _, b in node[best]),
                          "best_signals_per_s_runs": [b for _, _, b in node[best]]}
        print(f"  highest rate answered >= 99.9%: "
              f"{max(lossless) if lossless else 'none'} samples/s")
    write_figures(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
