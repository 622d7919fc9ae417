"""Session recording: rosbag2-compatible MCAP bags without ROS (writer, reader, definitions).

    from affordance_ros.core.recording import BagWriter, open_bag

    with BagWriter("sessions/run1") as bag:
        bag.add_topic("/tactile/signal", "affordance_interfaces/msg/TouchSignal")
        bag.write("/tactile/signal", cdr_bytes, log_time_ns)

    for msg in open_bag("sessions/run1"):       # RecordedMessage(topic, type, log_time_ns,
        ...                                     #   publish_time_ns, data)

Deserializing into ROS message objects: affordance_ros.tools.bag.deserialize (rclpy).
"""

from affordance_ros.core.recording.metadata import BagError, BagMetadata, FileInfo, TopicInfo
from affordance_ros.core.recording.msgdefs import MessageDefinitionError, message_definition
from affordance_ros.core.recording.qos import QosProfile, adapt_to_offers
from affordance_ros.core.recording.reader import (
    Bag,
    RecordedMessage,
    TruncatedFile,
    open_bag,
    read_messages,
    recover_bag,
)
from affordance_ros.core.recording.topics import TopicFilter, is_hidden_topic
from affordance_ros.core.recording.writer import BagWriter, TopicTypeError

__all__ = [
    "Bag", "BagError", "BagMetadata", "BagWriter", "FileInfo", "MessageDefinitionError",
    "QosProfile", "RecordedMessage", "TopicFilter", "TopicInfo", "TopicTypeError",
    "TruncatedFile", "adapt_to_offers", "is_hidden_topic", "message_definition", "open_bag",
    "read_messages", "recover_bag",
]
