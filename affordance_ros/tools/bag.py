"""A small command line for recorded sessions (`python -m affordance_ros.tools.bag
info|recover|echo`); the rclpy helpers it uses live in affordance_ros.nodes.bag_io."""

from __future__ import annotations

import argparse
import sys

from affordance_ros.core.recording import BagError, open_bag, recover_bag
from affordance_ros.nodes.bag_io import MessageTypeError, deserialized


# -- command line ------------------------------------------------------------------------------
def _info(path: str) -> int:
    bag = open_bag(path)
    counts: dict[str, int] = {}
    first = last = None
    for m in bag:
        counts[m.topic] = counts.get(m.topic, 0) + 1
        first = m.log_time_ns if first is None else min(first, m.log_time_ns)
        last = m.log_time_ns if last is None else max(last, m.log_time_ns)
    print(f"bag:      {bag.path}")
    print(f"files:    {', '.join(f.name for f in bag.files)}")
    if first is not None:
        print(f"duration: {(last - first) * 1e-9:.3f} s, {sum(counts.values())} messages")
    for name, info in sorted(bag.topics.items()):
        latched = " (latched)" if info.latched else ""
        print(f"  {name:40s} {counts.get(name, 0):8d}  {info.type}{latched}")
    for cut in bag.truncated:
        print(f"truncated: {cut.path.name} readable up to byte {cut.readable_bytes} of "
              f"{cut.size} (run `recover` to rewrite it)")
    return 0


def _echo(path: str, topic: str, count: int) -> int:
    for i, (_, msg) in enumerate(deserialized(path, [topic])):
        if i >= count:
            break
        print(msg)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m affordance_ros.tools.bag",
                                     description="Inspect or repair a recorded session.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("info", help="topics, types, counts").add_argument("path")
    sub.add_parser("recover", help="rewrite files cut by a crash; write metadata.yaml"
                   ).add_argument("path")
    echo = sub.add_parser("echo", help="print deserialized messages of one topic")
    echo.add_argument("path")
    echo.add_argument("topic")
    echo.add_argument("-n", "--count", type=int, default=10)
    args = parser.parse_args(argv)
    try:
        if args.command == "info":
            return _info(args.path)
        if args.command == "recover":
            metadata, cut = recover_bag(args.path)
            for c in cut:
                print(f"{c.path.name}: kept {c.readable_bytes} of {c.size} bytes")
            print(f"metadata.yaml written: {metadata.message_count} messages in "
                  f"{len(metadata.files)} file(s)")
            return 0
        return _echo(args.path, args.topic, args.count)
    except (BagError, MessageTypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
