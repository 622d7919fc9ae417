#!/usr/bin/env python3
"""Sustained input rate of the range_features node without drops.

Renders a few frames of the simulated cell (one box on the table), then publishes them as
depth + confidence + camera_info at increasing rates to the real `range_features` process and
counts the /perception/objects messages that come back. Prints, per rate, the fraction of
frames answered (median over several runs). The SR-4000 delivers at most ~54 frames/s.

    source scripts/env.sh && python scripts/benchmark_range_features.py [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

from affordance_ros.nodes.common import latched_qos, sec_to_stamp, stream_qos
from affordance_ros.tools.benchmark import write_figures
from affordance_ros.tools.graph import GraphProbe, NodeProcess, isolated_domain


def render_frames(n: int = 5):
    from affordance_ros.core.sim import SimCell

    with SimCell(seed=1) as cell:
        cell.spawn_object("box", (0.12, 0.1, 0.15))
        cell.step(120)
        frames = []
        for _ in range(n):
            frames.append(cell.render_camera())
            cell.step(24)
        return frames, cell.camera_pose()


def one_run(probe, pubs, frames, rate: float, seconds: float, t0: float
            ) -> tuple[float, float]:
    """Returns (fraction of frames answered, input rate actually achieved [frames/s])."""
    from affordance_interfaces.msg import ObjectArray
    from affordance_ros.nodes.conversions import array_to_image, intrinsics_to_camera_info

    depth_pub, conf_pub, info_pub = pubs
    received = probe.collect(ObjectArray, "/perception/objects", stream_qos(10000))
    probe.wait_matched(received)
    count = int(rate * seconds)
    start = time.monotonic()
    for k in range(count):
        img = frames[k % len(frames)]
        stamp = sec_to_stamp(t0 + k / rate)
        depth_pub.publish(array_to_image(img.depth, stamp, img.frame_id))
        conf_pub.publish(array_to_image(img.confidence, stamp, img.frame_id))
        info_pub.publish(intrinsics_to_camera_info(img.intrinsics, stamp, img.frame_id))
        due = start + (k + 1) / rate
        while time.monotonic() < due:
            probe.executor.spin_once(timeout_sec=max(0.0, due - time.monotonic()))
    achieved = count / (time.monotonic() - start)
    probe.spin_for(1.0)  # drain
    got = sum(1 for m in received if m.objects)
    probe.node.destroy_subscription(received.subscription)
    return got / count, achieved


def main() -> None:
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CameraInfo, Image

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--rates", type=float, nargs="+", default=[30.0, 54.0, 100.0, 200.0])
    parser.add_argument("--json", help="write the figures here (machine-readable)")
    args = parser.parse_args()
    frames, (position, orientation) = render_frames()
    figures = {}
    print(f"range_features node, {len(frames)} distinct 176x144 frames of one box, "
          f"{args.runs} runs x {args.seconds:g} s per rate")
    with isolated_domain() as domain, GraphProbe(domain, "range_benchmark") as probe:
        with NodeProcess("range_features", domain_id=domain,
                         parameters={"publish_debug_image": False}):
            qos = stream_qos(100)
            pubs = (probe.node.create_publisher(Image, "/camera/depth/image", qos),
                    probe.node.create_publisher(Image, "/camera/confidence", qos),
                    probe.node.create_publisher(CameraInfo, "/camera/camera_info", qos))
            pose_pub = probe.node.create_publisher(PoseStamped, "/camera/pose", latched_qos())
            pose = PoseStamped()
            pose.header.frame_id = "world"
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(
                float, position)
            (pose.pose.orientation.x, pose.pose.orientation.y, pose.pose.orientation.z,
             pose.pose.orientation.w) = map(float, orientation)
            pose_pub.publish(pose)
            for pub in pubs:
                probe.wait_for_subscribers(pub)
            t0 = 1.0
            one_run(probe, pubs, frames, 10.0, 1.0, t0)  # warm-up (and discovery)
            t0 += 10.0
            for rate in args.rates:
                runs = []
                for _ in range(args.runs):
                    runs.append(one_run(probe, pubs, frames, rate, args.seconds, t0))
                    t0 += args.seconds + 10.0
                answered = [a for a, _ in runs]
                figures[f"{rate:g}"] = {"answered": answered, "achieved": [r for _, r in runs]}
                achieved = statistics.median(r for _, r in runs)
                print(f"  {rate:5.0f} frames/s asked ({achieved:5.1f} achieved): "
                      f"{100 * statistics.median(answered):5.1f}% answered "
                      f"(runs: {', '.join(f'{100 * a:.0f}%' for a in answered)})")

    write_figures(args.json, figures)


if __name__ == "__main__":
    main()
