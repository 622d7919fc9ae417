"""Recording core: definitions, writer, reader, splits, truncation, recovery, playback timing.

Messages are serialized with rosbags (an independent CDR implementation) from definitions in a
hand-made ament prefix, and read back with our reader, rosbags and mcap_ros2."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from affordance_ros.core.common.pacing import Pacer
from affordance_ros.core.recording import (
    BagError,
    BagWriter,
    MessageDefinitionError,
    QosProfile,
    TopicFilter,
    TopicTypeError,
    adapt_to_offers,
    message_definition,
    open_bag,
    recover_bag,
)
from affordance_ros.core.recording.msgdefs import DELIMITER, field_types
from affordance_ros.core.recording.playback import playback_events
from affordance_ros.core.recording.qos import dump_qos_profiles, parse_qos_profiles
from affordance_ros.core.recording.reader import RecordedMessage, is_finished_mcap

TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
SAMPLE = ("# a test message\nuint8 KIND=3\nstd_msgs/Header header\nuint32 seq\n"
          "Part[] parts   # nested, same package\nstring<=8 tag\nfloat64[3] xyz\n")
PART = "float64 value\nbuiltin_interfaces/Time when\n"


@pytest.fixture
def prefix(tmp_path):
    """An ament prefix with builtin_interfaces, std_msgs and a custom package 'testpkg'."""
    root = tmp_path / "prefix"
    files = {"builtin_interfaces/msg/Time.msg": TIME, "std_msgs/msg/Header.msg": HEADER,
             "testpkg/msg/Sample.msg": SAMPLE, "testpkg/msg/Part.msg": PART,
             "testpkg/action/Move.action": "float64 goal\n---\nbool ok\n---\nfloat64 progress\n",
             "unique_identifier_msgs/msg/UUID.msg": "uint8[16] uuid\n"}
    for rel, text in files.items():
        path = root / "share" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        marker = root / "share/ament_index/resource_index/packages" / rel.split("/")[0]
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    return root


@pytest.fixture
def typestore(prefix):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    for name, text in (("builtin_interfaces/msg/Time", TIME), ("std_msgs/msg/Header", HEADER),
                       ("testpkg/msg/Part", PART), ("testpkg/msg/Sample", SAMPLE)):
        store.register(get_types_from_msg(text, name))
    return store


def make_sample(store, seq: int, n_parts: int = 2):
    Sample = store.types["testpkg/msg/Sample"]
    Part = store.types["testpkg/msg/Part"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Header = store.types["std_msgs/msg/Header"]
    import numpy as np

    return Sample(header=Header(stamp=Time(sec=seq, nanosec=7), frame_id="cam"), seq=seq,
                  parts=[Part(value=seq + 0.5 * i, when=Time(sec=i, nanosec=0))
                         for i in range(n_parts)],
                  tag="t", xyz=np.array([1.0, 2.0, float(seq)]))


def cdr(store, msg) -> bytes:
    return bytes(store.serialize_cdr(msg, "testpkg/msg/Sample"))


def writer(path, prefix, **kwargs) -> BagWriter:
    return BagWriter(path, definition_source=lambda t: message_definition(t, [prefix]), **kwargs)


# -- definitions ----------------------------------------------------------------------------
def test_definition_has_dependencies_depth_first_in_rosbag2_format(prefix):
    text = message_definition("testpkg/msg/Sample", [prefix])
    sections = text.split(f"\n{DELIMITER}\n")
    assert sections[0] == SAMPLE
    # Header, its Time, then Part (Time already given): each dependency once
    assert sections[1:] == [f"MSG: std_msgs/msg/Header\n{HEADER}",
                            f"MSG: builtin_interfaces/msg/Time\n{TIME}",
                            f"MSG: testpkg/msg/Part\n{PART}"]
    assert message_definition("testpkg/Sample", [prefix]) == text  # ROS-1 style name


def test_action_feedback_message_definition(prefix):
    text = message_definition("testpkg/action/Move_FeedbackMessage", [prefix])
    assert text.startswith("unique_identifier_msgs/UUID goal_id\nMove_Feedback feedback\n")
    assert f"{DELIMITER}\nMSG: testpkg/action/Move_Feedback\nfloat64 progress\n" in text
    assert message_definition("testpkg/action/Move_Result", [prefix]) == "bool ok\n"


def test_field_types_skip_primitives_and_constants():
    text = "uint8 A=1\nstring<=5 s\nint32[<=3] b\nfoo/Bar[] c\nBaz d # Qux e\nfoo/msg/Q q\n"
    assert field_types(text, "pkg") == ["foo/msg/Bar", "pkg/msg/Baz", "foo/msg/Q"]


def test_missing_definitions_name_what_is_missing(prefix):
    with pytest.raises(MessageDefinitionError, match="package 'nopkg' is not installed"):
        message_definition("nopkg/msg/Thing", [prefix])
    with pytest.raises(MessageDefinitionError, match="not a ROS 2 type name"):
        message_definition("no slashes", [prefix])
    (prefix / "share/testpkg/msg/Broken.msg").write_text("testpkg/Missing m\n")
    with pytest.raises(MessageDefinitionError,
                       match="testpkg/msg/Broken depends on testpkg/msg/Missing"):
        message_definition("testpkg/msg/Broken", [prefix])


def test_installed_custom_type_definitions():
    if not os.environ.get("AMENT_PREFIX_PATH"):
        pytest.skip("needs the ROS environment (scripts/env.sh)")
    text = message_definition("affordance_interfaces/msg/ObjectArray")
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert names == ["std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                     "affordance_interfaces/msg/ObjectFeatures", "geometry_msgs/msg/Point",
                     "affordance_interfaces/msg/SurfaceFeatures", "geometry_msgs/msg/Vector3"]


# -- QoS and topic selection ------------------------------------------------------------------
def test_qos_round_trip_and_rosbags_agrees():
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.rosbag2.metadata import parse_qos

    offers = [QosProfile(depth=5, durability="transient_local"),
              QosProfile(reliability="best_effort")]
    text = dump_qos_profiles(offers)
    assert parse_qos_profiles(text) == offers
    theirs = parse_qos(text)
    assert theirs[0].durability == QosDurability.TRANSIENT_LOCAL and theirs[0].depth == 5
    assert theirs[1].reliability == QosReliability.BEST_EFFORT
    # integer codes of version <= 8 bags
    old = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n"
    assert parse_qos_profiles(old)[0].durability == "transient_local"
    assert dump_qos_profiles([]) == ""


def test_adapt_to_offers():
    latched, stream, lossy = (QosProfile(durability="transient_local"), QosProfile(),
                              QosProfile(reliability="best_effort"))
    assert adapt_to_offers([latched]) == ("reliable", "transient_local")
    assert adapt_to_offers([latched, stream]) == ("reliable", "volatile")
    assert adapt_to_offers([stream, lossy]) == ("best_effort", "volatile")


def test_topic_filter():
    f = TopicFilter.create(exclude=["^/camera/", "debug"])
    assert f.accepts("/joint_states") and not f.accepts("/camera/depth/image")
    assert not f.accepts("/perception/debug_image")
    g = TopicFilter.create(topics=["/a"], regex="^/tactile/")
    assert g.accepts("/a") and g.accepts("/tactile/signal") and not g.accepts("/b")
    with pytest.raises(ValueError, match="invalid topic pattern"):
        TopicFilter.create(exclude=["("])


# -- writing and reading ----------------------------------------------------------------------
def test_round_trip_with_our_reader_rosbags_and_mcap_ros2(tmp_path, prefix, typestore):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    bag_dir = tmp_path / "run1"
    latched = QosProfile(durability="transient_local", depth=1)
    t0 = 1_700_000_000_000_000_000
    with writer(bag_dir, prefix) as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample", [QosProfile()])
        bag.add_topic("/latched", "testpkg/msg/Sample", [latched])
        for i in range(100):
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), t0 + i * 1000,
                      t0 + i * 1000 - 5)
        bag.write("/latched", cdr(typestore, make_sample(typestore, 999, 0)), t0 + 50)
    assert sorted(os.listdir(bag_dir)) == ["metadata.yaml", "run1_0.mcap"]

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 101 and info["relative_file_paths"] == ["run1_0.mcap"]
    assert info["starting_time"]["nanoseconds_since_epoch"] == t0
    assert info["duration"]["nanoseconds"] == 99_000
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == {"/samples": 100, "/latched": 1}
    assert info["files"][0]["message_count"] == 101

    ours = list(open_bag(bag_dir))
    assert [m.topic for m in ours].count("/samples") == 100
    first = ours[0]
    assert (first.type, first.log_time_ns, first.publish_time_ns) == (
        "testpkg/msg/Sample", t0, t0 - 5)
    assert open_bag(bag_dir).topics["/latched"].latched

    with AnyReader([bag_dir]) as reader:
        decoded = [(c.topic, reader.deserialize(raw, c.msgtype))
                   for c, _, raw in reader.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    assert [m.seq for t, m in decoded if t == "/samples"] == list(range(100))
    third = next(m for t, m in decoded if t == "/samples" and m.seq == 3)
    assert third.parts[1].value == 3.5 and third.header.frame_id == "cam"
    assert qos["/latched"][0].durability.name == "TRANSIENT_LOCAL"

    with open(bag_dir / "run1_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        channel = next(c for c in summary.channels.values() if c.topic == "/latched")
        assert parse_qos_profiles(channel.metadata["offered_qos_profiles"]) == [latched]
        seqs = [m.seq for _, c, _, m in reader.iter_decoded_messages() if c.topic == "/samples"]
        assert seqs == list(range(100))
        meta = list(reader.iter_metadata())
        assert meta[0].name == "rosbag2" and "serialized_metadata" in meta[0].metadata


def test_size_split_gives_consecutive_complete_files(tmp_path, prefix, typestore):
    from mcap_ros2.reader import read_ros2_messages

    bag_dir = tmp_path / "split"
    with writer(bag_dir, prefix, max_file_size=20_000, chunk_size=4096,
                compression="none") as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for i in range(1000):
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), 1000 + i)
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: int(p.stem.split("_")[-1]))
    assert len(files) >= 5
    assert [p.name for p in files] == [f"split_{i}.mcap" for i in range(len(files))]
    assert all(is_finished_mcap(p) for p in files)
    assert all(p.stat().st_size < 20_000 + 4096 + 2000 for p in files[:-1])
    seqs = []
    for p in files:  # each file on its own: schemas and channels repeated
        seqs += [m.ros_msg.seq for m in read_ros2_messages(str(p))]
    assert seqs == list(range(1000))
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [p.name for p in files]
    assert sum(f["message_count"] for f in meta["files"]) == 1000


def test_duration_split(tmp_path, prefix, typestore):
    with writer(tmp_path / "d", prefix, max_file_duration=1.0) as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for i in range(35):  # 0.1 s apart: 3.4 s -> files of 10, 10, 10, 5
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), i * 100_000_000)
    assert [f.message_count for f in bag.metadata.files] == [10, 10, 10, 5]
    assert [m.log_time_ns for m in open_bag(tmp_path / "d")] == [
        i * 100_000_000 for i in range(35)]


def test_truncated_file_yields_a_prefix_and_recovers(tmp_path, prefix, typestore):
    from rosbags.highlevel import AnyReader

    bag_dir = tmp_path / "cut"
    with writer(bag_dir, prefix, chunk_size=2000, compression="zstd") as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for i in range(400):
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), 1000 + i)
    data = (bag_dir / "cut_0.mcap").read_bytes()
    previous = -1
    for size in range(20, len(data), max(1, len(data) // 37)):
        path = tmp_path / "one.mcap"
        path.write_bytes(data[:size])
        bag = open_bag(path)
        seqs = [typestore.deserialize_cdr(m.data, m.type).seq for m in bag]
        assert bag.truncated and bag.truncated[0].size == size
        assert seqs == list(range(len(seqs)))  # a prefix, nothing skipped
        assert len(seqs) >= previous  # a longer prefix never yields fewer messages
        previous = len(seqs)
    assert previous >= 300  # cuts near the end lose at most the last chunks (or only the index)

    # a crash: the file lost its end and metadata.yaml is gone
    (bag_dir / "metadata.yaml").unlink()
    (bag_dir / "cut_0.mcap").write_bytes(data[: len(data) * 2 // 3])
    kept = len(list(open_bag(bag_dir)))
    assert kept > 100
    metadata, cut = recover_bag(bag_dir)
    assert len(cut) == 1 and metadata.message_count == kept
    assert is_finished_mcap(bag_dir / "cut_0.mcap")
    with AnyReader([bag_dir]) as reader:
        seqs = [reader.deserialize(raw, c.msgtype).seq for c, _, raw in reader.messages()]
    assert seqs == list(range(kept))


def test_bad_input_gives_clear_errors(tmp_path, prefix, typestore):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not a bag" * 10)
    with pytest.raises(BagError, match="not an MCAP file"):
        open_bag(garbage)
    with pytest.raises(BagError, match="no bag at"):
        open_bag(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml and no .mcap"):
        open_bag(tmp_path / "empty")

    bag_dir = tmp_path / "good"
    with writer(bag_dir, prefix, chunk_size=1000, compression="none") as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for i in range(100):
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), i)
        with pytest.raises(TopicTypeError, match="recorded as testpkg/msg/Sample"):
            bag.add_topic("/samples", "testpkg/msg/Part")
        with pytest.raises(BagError, match="add_topic first"):
            bag.write("/other", b"", 0)
    # flip bytes in the middle of a chunk: its CRC no longer matches
    corrupt = tmp_path / "corrupt"
    shutil.copytree(bag_dir, corrupt)
    path = corrupt / "good_0.mcap"
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 8] = b"\xff" * 8
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match="corrupt MCAP data"):
        list(open_bag(corrupt))
    # metadata lists a file that is not there
    (corrupt / "good_0.mcap").rename(corrupt / "moved.mcap")
    with pytest.raises(BagError, match="lists files that are missing: good_0.mcap"):
        open_bag(corrupt)
    (corrupt / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2]")
    with pytest.raises(BagError, match="not a valid rosbag2 metadata file"):
        open_bag(corrupt)

    # the writer refuses to overwrite, and names an unwritable place
    with pytest.raises(BagError, match="already holds a recording"):
        writer(bag_dir, prefix)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(BagError, match="cannot create bag directory .*a_file/bag"):
        writer(blocker / "bag", prefix)
    with pytest.raises(MessageDefinitionError):
        writer(tmp_path / "nodef", prefix).add_topic("/x", "nopkg/msg/X")


# -- playback schedule ------------------------------------------------------------------------
def _msg(t: int) -> RecordedMessage:
    return RecordedMessage("/t", "pkg/msg/T", t, t, b"")


def test_playback_events_timing_rate_and_clock():
    msgs = [_msg(10_000_000_000 + k * 100_000_000) for k in range(5)]  # 0.1 s apart
    events = list(playback_events(msgs, rate=2.0))
    assert [round(e.offset, 6) for e in events] == [0.0, 0.05, 0.1, 0.15, 0.2]
    with_clock = list(playback_events(msgs, rate=1.0, clock_period_ns=40_000_000))
    ticks = [e.bag_time_ns for e in with_clock if e.message is None]
    assert ticks == [10_000_000_000 + k * 40_000_000 for k in range(11)]
    offsets = [e.offset for e in with_clock]
    assert offsets == sorted(offsets)
    skipped = list(playback_events(msgs, start_offset_ns=250_000_000, wall_offset=3.0))
    assert [round(e.offset, 6) for e in skipped] == [3.0 + 0.05, 3.0 + 0.15]
    with pytest.raises(ValueError):
        list(playback_events(msgs, rate=0))


def test_pacer_waits_and_stops():
    now = [0.0]
    stop = [False]
    pacer = Pacer(should_stop=lambda: stop[0], clock=lambda: now[0],
                  sleep=lambda s: now.__setitem__(0, now[0] + s))
    assert pacer.wait(0.3) and now[0] == pytest.approx(0.3)
    stop[0] = True
    assert not pacer.wait(5.0)


def test_rewriting_a_bag_keeps_every_byte(tmp_path, prefix, typestore):
    src = tmp_path / "src"
    with writer(src, prefix) as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for i in range(20):
            bag.write("/samples", cdr(typestore, make_sample(typestore, i)), i)
    with writer(tmp_path / "copy", prefix) as bag:
        bag.add_topic("/samples", "testpkg/msg/Sample")
        for m in open_bag(src):
            bag.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    assert [m.data for m in open_bag(tmp_path / "copy")] == [m.data for m in open_bag(src)]
    assert Path(tmp_path / "copy" / "copy_0.mcap").exists()
