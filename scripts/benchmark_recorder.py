#!/usr/bin/env python3
"""session_recorder sustained throughput: a synthetic publisher process sends the camera at
30 Hz (176x144 32FC1 depth + confidence + camera_info) and tactile contacts + joint states at
1 kHz each for --duration seconds; the recorder (a real process) records them. Prints messages/s
and MB/s recorded and whether anything was dropped (published vs recorded counts), per run and
the median over --runs.

    source scripts/env.sh && flock /tmp/affordance_cpu.lock python scripts/benchmark_recorder.py
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

STREAMS = {  # topic -> rate [Hz]
    "/camera/depth/image": 30.0, "/camera/confidence": 30.0, "/camera/camera_info": 30.0,
    "/tactile/contacts": 1000.0, "/joint_states": 1000.0,
}


def publisher_main(duration: float) -> int:
    """The synthetic sensor process: pre-serialized messages published raw, on a schedule."""
    import numpy as np
    import rclpy
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from affordance_interfaces.msg import TactileContacts
    from affordance_ros.core.cell.hand import JOINT_NAMES, TACTILE_ZONES
    from affordance_ros.nodes.common import stream_qos
    from affordance_ros.nodes.conversions import array_to_image

    rclpy.init()
    node = rclpy.create_node("synthetic_sensors")
    rng = np.random.default_rng(0)
    depth = array_to_image(rng.uniform(0.5, 2.0, (144, 176)).astype(np.float32), Time(), "cam")
    conf = array_to_image(rng.uniform(0, 1, (144, 176)).astype(np.float32), Time(), "cam")
    info = CameraInfo(width=176, height=144, k=[238.7, 0, 88, 0, 238.7, 72, 0, 0, 1])
    contacts = TactileContacts(zone_names=list(TACTILE_ZONES), contact=[False] * 16,
                               force=[0.0] * 16)
    joints = JointState(name=list(JOINT_NAMES), position=[0.1] * 23, velocity=[0.0] * 23,
                        effort=[0.0] * 23)
    messages = {"/camera/depth/image": (Image, depth), "/camera/confidence": (Image, conf),
                "/camera/camera_info": (CameraInfo, info),
                "/tactile/contacts": (TactileContacts, contacts),
                "/joint_states": (JointState, joints)}
    pubs = {t: node.create_publisher(cls, t, stream_qos(100)) for t, (cls, _) in messages.items()}
    data = {t: serialize_message(msg) for t, (_, msg) in messages.items()}
    end = time.monotonic() + 30.0
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        if time.monotonic() > end:
            print("no recorder subscribed", flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(0.5)  # let every writer finish matching its reader
    print("START", flush=True)
    sent = dict.fromkeys(STREAMS, 0)
    start = time.monotonic()
    next_due = dict.fromkeys(STREAMS, start)
    while True:
        topic = min(next_due, key=next_due.get)
        due = next_due[topic]
        if due - start >= duration:
            break
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        pubs[topic].publish(data[topic])
        sent[topic] += 1
        next_due[topic] = start + sent[topic] / STREAMS[topic]
    elapsed = time.monotonic() - start
    for p in pubs.values():
        p.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
    print("SENT " + json.dumps({"sent": sent, "elapsed": elapsed}), flush=True)
    while rclpy.ok():  # stay until the benchmark stops us (the recorder drains meanwhile)
        time.sleep(0.1)
    return 0


def cpu_seconds(pid: int) -> float:
    """user + system CPU time of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_run(duration: float, compression: str, out_dir: Path, index: int) -> dict:
    from affordance_ros.core.recording import open_bag
    from affordance_ros.tools.graph import NodeProcess, isolated_domain

    with isolated_domain() as domain:
        recorder = NodeProcess("session_recorder", domain_id=domain, parameters={
            "output_dir": str(out_dir), "bag_name": f"run{index}", "topics": list(STREAMS),
            "compression": compression, "status_period": 0.0}).start()
        publisher = NodeProcess("synthetic_sensors", domain_id=domain, command=[
            sys.executable, __file__, "--publisher", "--duration", str(duration)]).start()
        try:
            deadline = time.monotonic() + duration + 60
            while "START" not in publisher.output():
                if time.monotonic() > deadline or not publisher.alive():
                    raise RuntimeError(f"publisher failed:\n{publisher.output()}")
                time.sleep(0.01)
            cpu0, wall0 = cpu_seconds(recorder.proc.pid), time.monotonic()
            while "SENT " not in publisher.output():
                if time.monotonic() > deadline or not publisher.alive():
                    raise RuntimeError(f"publisher failed:\n{publisher.output()}")
                time.sleep(0.1)
            cpu = (cpu_seconds(recorder.proc.pid) - cpu0) / (time.monotonic() - wall0)
            time.sleep(1.0)  # the recorder drains its queues
        finally:
            recorder.stop()
            publisher.stop(check=False)
        report = json.loads(publisher.output().split("SENT ", 1)[1].splitlines()[0])
    bag = open_bag(out_dir / f"run{index}")
    recorded = dict.fromkeys(STREAMS, 0)
    size = 0
    for m in bag:
        recorded[m.topic] += 1
        size += len(m.data)
    elapsed = report["elapsed"]
    return {"sent": report["sent"], "recorded": recorded, "elapsed": elapsed, "cpu": cpu,
            "msgs_per_s": sum(recorded.values()) / elapsed, "mb_per_s": size / elapsed / 1e6,
            "dropped": {t: report["sent"][t] - recorded[t] for t in STREAMS
                        if report["sent"][t] != recorded[t]}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="[s] per run")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    parser.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--json", help="write the figures here (machine-readable)")
    args, _ = parser.parse_known_args()  # the publisher process also gets --ros-args
    if args.publisher:
        return publisher_main(args.duration)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-recorder-") as tmp:
        for i in range(args.runs):
            r = one_run(args.duration, args.compression, Path(tmp), i)
            results.append(r)
            print(f"run {i + 1}: {r['msgs_per_s']:.0f} msgs/s, {r['mb_per_s']:.2f} MB/s, "
                  f"{sum(r['recorded'].values())}/{sum(r['sent'].values())} recorded, "
                  f"recorder CPU {r['cpu'] * 100:.0f} % of a core, "
                  f"dropped: {r['dropped'] or 'none'}", flush=True)
    print(f"median over {len(results)} runs ({args.duration:g} s each, {args.compression}): "
          f"{statistics.median(r['msgs_per_s'] for r in results):.0f} msgs/s, "
          f"{statistics.median(r['mb_per_s'] for r in results):.2f} MB/s, recorder CPU "
          f"{statistics.median(r['cpu'] for r in results) * 100:.0f} % of a core; "
          f"runs with drops: {sum(1 for r in results if r['dropped'])}/{len(results)}")
    from affordance_ros.tools.benchmark import write_figures

    write_figures(args.json, {"runs": results, "duration": args.duration,
                              "compression": args.compression})
    return 0


if __name__ == "__main__":
    sys.exit(main())
