#!/usr/bin/env python3
"""Real-time factor of the sim_bridge node over DDS, running as fast as possible.

Starts the real `sim_bridge` process (real_time_factor 0) with joint and tactile streams at
240 Hz and the camera at the given rates; a subscriber in this process receives every stream
(so the camera really renders). Prints, per camera rate, the median over several runs of the
real-time factor (sim seconds per wall second, from /clock) and the fraction of joint/tactile
messages that reached the subscriber.

    source scripts/env.sh && python scripts/benchmark_sim_bridge.py [--runs 3] [--seconds 8]
"""

from __future__ import annotations

import argparse
import statistics
import time

from affordance_ros.nodes.common import stamp_to_sec, stream_qos
from affordance_ros.tools.benchmark import write_figures
from affordance_ros.tools.graph import GraphProbe, NodeProcess, isolated_domain


def one_run(camera_rate: float, seconds: float, all_streams: bool) -> tuple[float, float, int]:
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from affordance_interfaces.msg import TactileContacts

    with isolated_domain() as domain, GraphProbe(domain, "bridge_benchmark") as probe:
        params = {"real_time_factor": 0.0, "camera_rate": camera_rate, "status_period": 0.0}
        with NodeProcess("sim_bridge", domain_id=domain, parameters=params) as bridge:
            qos = stream_qos(100)
            clock = probe.collect(Clock, "/clock", 10)
            joints, tactile = [], []
            if all_streams:
                joints = probe.collect(JointState, "/joint_states", qos)
                tactile = probe.collect(TactileContacts, "/tactile/contacts", qos)
            depth = probe.collect(Image, "/camera/depth/image", stream_qos(10))
            probe.collect(Image, "/camera/confidence", stream_qos(10))
            probe.collect(CameraInfo, "/camera/camera_info", stream_qos(10))
            probe.wait_until(lambda: len(depth) > 0 and (joints or not all_streams), 30.0,
                             "streams")
            probe.spin_for(1.0)  # warm-up
            c0, w0 = stamp_to_sec(clock[-1].clock), time.monotonic()
            n0 = len(joints) + len(tactile)
            probe.spin_for(seconds)
            c1, w1 = stamp_to_sec(clock[-1].clock), time.monotonic()
            n1 = len(joints) + len(tactile)
            frames = len(depth)
            bridge.assert_alive()
            # The figures are in: a publish racing SIGINT's context shutdown at exit (seen at
            # real_time_factor 0) is reported, not fatal.
            if bridge.stop(check=False) != 0:
                print("   (warning: sim_bridge exited with code "
                      f"{bridge.returncode}: {bridge.output().strip().splitlines()[-1]})")
    rtf = (c1 - c0) / (w1 - w0)
    expected = 2 * 240.0 * (c1 - c0)
    return rtf, (min(1.0, (n1 - n0) / expected) if all_streams else float("nan")), frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--camera-rates", type=float, nargs="+", default=[2.0, 10.0])
    parser.add_argument("--json", help="write the figures here (machine-readable)")
    args = parser.parse_args()
    print(f"sim_bridge over DDS, real_time_factor 0, joints + tactile at 240 Hz, "
          f"{args.runs} runs x {args.seconds:g} s")
    figures = {}
    for all_streams in (False, True):
        who = ("one Python subscriber on every stream" if all_streams
               else "subscribers on camera + /clock only (joint/tactile published, unread)")
        print(f"-- {who}")
        for rate in args.camera_rates:
            results = [one_run(rate, args.seconds, all_streams) for _ in range(args.runs)]
            rtfs = [r[0] for r in results]
            figures[f"{'all_streams' if all_streams else 'camera_only'}_{rate:g}hz"] = {
                "rtf": rtfs, "received": [r[1] for r in results] if all_streams else None}
            runs = ", ".join(f"{x:.1f}" for x in rtfs)
            line = (f"   camera {rate:4g} Hz: real-time factor median "
                    f"{statistics.median(rtfs):5.1f}x (runs: {runs})")
            if all_streams:
                received = statistics.median(r[1] for r in results)
                line += f"; joint/tactile messages received: median {100 * received:.0f}%"
            print(line)

    write_figures(args.json, figures)


if __name__ == "__main__":
    main()
