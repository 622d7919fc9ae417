"""rclpy side of the recording core, shared by the recorder, the player and the tools: message
classes by type name, deserialization, and QoS conversion between rclpy and the core's rosbag2
representation.

    from affordance_ros.core.recording import open_bag
    from affordance_ros.nodes.bag_io import deserialize

    for m in open_bag("sessions/run1").messages(["/tactile/signal"]):
        signal = deserialize(m)                # affordance_interfaces.msg.TouchSignal
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Iterator

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from affordance_ros.core.recording import (
    MessageDefinitionError,
    QosProfile,
    RecordedMessage,
    open_bag,
)
from affordance_ros.core.recording.msgdefs import split_type_name
from affordance_ros.core.recording.qos import DURABILITY, HISTORY, LIVELINESS, RELIABILITY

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
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=int(depth),
        reliability=(ReliabilityPolicy.RELIABLE if reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))
