#!/usr/bin/env python3
"""/predict_effect round-trip latency over DDS against a bare std_srvs/SetBool round trip in
the same run (target: median within 1 ms of the bare one).

Starts an affordance_learner process with a model trained on the toy world and a bare SetBool
server process, then alternates calls to both from one client node. The client loops
executor.spin_once() until the future is done (rclpy's spin_until_future_complete slows down
call after call in rclpy 7.1.6).

    flock /tmp/affordance_cpu.lock python scripts/benchmark_predict_effect.py [--calls 1000]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from affordance_ros.tools.benchmark import write_figures  # noqa: E402


def serve_setbool() -> int:
    """The bare server: answers SetBool with the request's value, nothing else."""
    import rclpy
    from std_srvs.srv import SetBool

    from affordance_ros.nodes.common import run_node

    def handle(req, res):
        res.success = req.data
        return res

    def make_node():
        node = rclpy.create_node("bare_setbool_server")
        node.create_service(SetBool, "/bare_setbool", handle)
        return node

    return run_node(make_node)

def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--serve-setbool", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="write the figures here (machine-readable)")
    args, _ros_args = ap.parse_known_args()  # the server gets --ros-args from NodeProcess
    if args.serve_setbool:
        return serve_setbool()

    from std_srvs.srv import SetBool

    from affordance_interfaces.srv import PredictEffect
    from affordance_ros.core.phase2.learning import LearningConfig, learn_affordances
    from affordance_ros.core.phase2.synthetic import generate_dataset
    from affordance_ros.tools.graph import GraphProbe, NodeProcess, isolated_domain

    data = generate_dataset(2800, seed=0)  # paper size, the node's default learning settings
    result = learn_affordances(data, LearningConfig(learning_curve=(), perfect_baseline=False))
    tmp = tempfile.TemporaryDirectory(prefix="bench-predict-")
    model_file = result.model.save(Path(tmp.name) / "model.npz")
    print(f"model: {len(result.model.categories)} categories, "
          f"{len(result.model.decision.support_vectors)} support vectors")

    with isolated_domain() as domain, GraphProbe(domain, "bench_client") as probe, \
            NodeProcess("affordance_learner", domain_id=domain,
                        parameters={"model_path": str(model_file)}) as learner, \
            NodeProcess("bare_setbool_server", domain_id=domain,
                        command=[sys.executable, str(Path(__file__).resolve()),
                                 "--serve-setbool"]) as bare:
        predict = probe.node.create_client(PredictEffect, "/predict_effect")
        setbool = probe.node.create_client(SetBool, "/bare_setbool")
        probe.wait_for_service(predict, 20.0)
        probe.wait_for_service(setbool, 20.0)
        rows = np.hstack([data.features_before, data.alpha])
        requests = [PredictEffect.Request(behavior=result.model.behavior,
                                          parameters=[float(v) for v in r[32:]],
                                          features=[float(v) for v in r[:32]])
                    for r in rows[:200]]
        executor = probe.executor

        def call(client, req):
            t = time.perf_counter()
            fut = client.call_async(req)
            while not fut.done():
                executor.spin_once(timeout_sec=0.01)
            dt = time.perf_counter() - t
            if fut.result() is None:
                raise RuntimeError(f"{client.srv_name}: no response")
            return dt, fut.result()

        lat_p, lat_b = [], []
        for i in range(args.warmup + args.calls):
            dp, res = call(predict, requests[i % len(requests)])
            if not res.success:
                raise RuntimeError(res.message)
            db, _ = call(setbool, SetBool.Request(data=True))
            if i >= args.warmup:
                lat_p.append(dp)
                lat_b.append(db)
        learner.assert_alive()
        bare.assert_alive()

    def stats(v):
        v = np.asarray(v) * 1e3
        return np.median(v), np.percentile(v, 99)

    mp, pp = stats(lat_p)
    mb, pb = stats(lat_b)
    print(f"{args.calls} alternating calls each:")
    print(f"  /predict_effect (affordance_learner): median {mp:.3f} ms, p99 {pp:.3f} ms")
    print(f"  bare std_srvs/SetBool:                median {mb:.3f} ms, p99 {pb:.3f} ms")
    print(f"  difference of medians {mp - mb:+.3f} ms (target <= 1 ms)")
    write_figures(args.json, {
        "calls": args.calls, "predict_median_ms": mp, "predict_p99_ms": pp,
        "setbool_median_ms": mb, "setbool_p99_ms": pb})
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
