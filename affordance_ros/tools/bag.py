"""rclpy side of the recording core: message classes by type name, deserialization, QoS
conversion, and a small command line (`python -m affordance_ros.tools.bag info|recover|echo`).

    from affordance_ros.core.recording import open_bag
    from affordance_ros.tools.bag import deserialize

    for m in open_bag("sessions/run1").messages(["/tactile/signal"]):
        signal = deserialize(m)                # affordance_interfaces.msg.TouchSignal
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Iterable, Iterator

from affordance_ros.core.recording import (
    BagError,
    MessageDefinitionError,
    QosProfile,
    RecordedMessage,
    open_bag,
    recover_bag,
)
from affordance_ros.core.recording.msgdefs import split_type_name

_PARTS = {"action": {"_FeedbackMessage": ("Impl", "FeedbackMessage"), "_Goal": ("Goal",),
                     "_Result": ("Result",), "_Feedback": ("Feedback",)},
          "srv": {"_Request": ("Request",), "_Response": ("Response",), "_Event": ("Event",)}}


class MessageTypeError(LookupError):
    """A type name whose Python message class is not installed."""


def message_class(type_name: str):
    """'pkg/msg/Type' -> the generated Python class (also action / service parts)."""
    try:
        package, kind, name = split_type_name(type_name)
    except MessageDefinitionError as exc:
        raise MessageTypeError(str(exc)) from None
    attrs: tuple[str, ...] = (name,)
    for suffix, path in _PARTS.get(kind, {}).items():
        if name.endswith(suffix):
            attrs = (name[: -len(suffix)], *path)
            break
    try:
        obj = importlib.import_module(f"{package}.{kind}")
        for attr in attrs:
            obj = getattr(obj, attr)
    except (ImportError, AttributeError) as exc:
        raise MessageTypeError(f"message type {type_name} is not installed here "
                               f"({type(exc).__name__}: {exc})") from None
    return obj


def deserialize(message: RecordedMessage):
    """The ROS message object for a RecordedMessage (rclpy's CDR deserializer)."""
    from rclpy.serialization import deserialize_message

    return deserialize_message(message.data, message_class(message.type))


def deserialized(path, topics: Iterable[str] | None = None,
                 exclude: Iterable[str] = ()) -> Iterator[tuple[RecordedMessage, object]]:
    for m in open_bag(path).messages(topics, exclude):
        yield m, deserialize(m)


# -- QoS: rclpy <-> the core's rosbag2 representation ------------------------------------------
def _duration_pair(duration) -> tuple[int, int]:
    ns = int(duration.nanoseconds)
    return divmod(ns, 1_000_000_000)


def qos_from_rclpy(profile) -> QosProfile:
    """rclpy QoSProfile (e.g. TopicEndpointInfo.qos_profile) -> QosProfile."""
    from affordance_ros.core.recording.qos import DURABILITY, HISTORY, LIVELINESS, RELIABILITY

    return QosProfile(
        history=HISTORY.get(int(profile.history), "unknown"), depth=int(profile.depth),
        reliability=RELIABILITY.get(int(profile.reliability), "unknown"),
        durability=DURABILITY.get(int(profile.durability), "unknown"),
        deadline=_duration_pair(profile.deadline), lifespan=_duration_pair(profile.lifespan),
        liveliness=LIVELINESS.get(int(profile.liveliness), "unknown"),
        liveliness_lease_duration=_duration_pair(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def qos_request(reliability: str, durability: str, depth: int):
    """An rclpy keep-last QoSProfile with the given policies (names as in QosProfile)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=int(depth),
        reliability=(ReliabilityPolicy.RELIABLE if reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))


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
