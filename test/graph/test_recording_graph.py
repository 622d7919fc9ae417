"""session_recorder and session_player as real processes over DDS.

Counts are compared on a window of header stamps: the probe and the recorder both have to be
receiving before the window opens and after it closes (checked afterwards: both hold stamps on
either side of it), and every stream is reliable, so inside the window each of them must hold
exactly what the publishers sent."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.graph

BRIDGE = {"real_time_factor": 1.0, "camera_rate": 5.0, "status_period": 0.0}
STREAMS = {  # topic -> message type (module, name)
    "/clock": ("rosgraph_msgs.msg", "Clock"),
    "/joint_states": ("sensor_msgs.msg", "JointState"),
    "/tactile/contacts": ("affordance_interfaces.msg", "TactileContacts"),
    "/tactile/signal": ("affordance_interfaces.msg", "TouchSignal"),
    "/camera/depth/image": ("sensor_msgs.msg", "Image"),
    "/camera/confidence": ("sensor_msgs.msg", "Image"),
    "/camera/camera_info": ("sensor_msgs.msg", "CameraInfo"),
    "/perception/objects": ("affordance_interfaces.msg", "ObjectArray"),
}


def msg_class(module: str, name: str):
    import importlib

    return getattr(importlib.import_module(module), name)


def stamp_ns(msg) -> int:
    """Header stamp (or the Clock's time) of any of the STREAMS / rosbags / mcap_ros2 objects."""
    t = msg.clock if hasattr(msg, "clock") else msg.header.stamp
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def recorder(launch, out_dir: Path, name: str, **params):
    parameters = {"output_dir": str(out_dir), "bag_name": name, "status_period": 0.0}
    parameters.update(params)
    return launch("session_recorder", parameters=parameters)


def wait_recording(probe, node, topics, timeout=20.0):
    """The recorder logged a subscription for every topic (the stamps prove it later)."""
    probe.wait_until(lambda: all(f"recording {t} (" in node.output() for t in topics), timeout,
                     f"session_recorder subscribed to {', '.join(topics)}")


def spawn_box(probe):
    from affordance_interfaces.srv import SpawnObject

    spawn = probe.node.create_client(SpawnObject, "/sim_bridge/spawn_object")
    res = probe.call(spawn, SpawnObject.Request(shape="box", dimensions=[0.12, 0.1, 0.15]),
                     timeout=20.0)
    assert res.success, res.message


def read_with_rosbags(bag_dir: Path) -> dict[str, list]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([bag_dir]) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(
                reader.deserialize(raw, connection.msgtype))
    return out


def read_with_mcap_ros2(bag_dir: Path) -> dict[str, list]:
    from mcap_ros2.reader import read_ros2_messages

    out: dict[str, list] = {}
    for path in sorted(bag_dir.glob("*.mcap")):
        for m in read_ros2_messages(str(path)):
            out.setdefault(m.channel.topic, []).append(m.ros_msg)
    return out


@pytest.mark.sim
def test_recording_of_a_live_sim_session_matches_the_wire(launch, probe, share_dir, tmp_path):
    from geometry_msgs.msg import PoseStamped

    from affordance_ros.nodes.common import latched_qos, stream_qos

    config = share_dir / "config"
    launch("sim_bridge", params_files=[config / "sim_bridge.yaml"], parameters=BRIDGE)
    launch("tactile_preprocessor", params_files=[config / "tactile_preprocessor.yaml"])
    launch("range_features", params_files=[config / "range_features.yaml"])
    received = {t: probe.collect(msg_class(*spec), t, stream_qos(10000))
                for t, spec in STREAMS.items()}
    pose = probe.collect(PoseStamped, "/camera/pose", latched_qos())
    for r in received.values():
        probe.wait_matched(r, timeout=30.0)
    spawn_box(probe)

    topics = [*STREAMS, "/camera/pose", "/tactile/touch_state"]
    before = {t: probe.node.count_subscribers(t) for t in STREAMS}
    rec = recorder(launch, tmp_path, "live", topics=topics)
    wait_recording(probe, rec, topics)
    # A logged subscription is not yet a discovered one: on a loaded machine the first /clock
    # reached the recorder after the window had opened.
    probe.wait_until(lambda: all(probe.node.count_subscribers(t) > before[t] for t in STREAMS),
                     20.0, "the recorder's subscriptions discovered")
    clock = received["/clock"]
    probe.wait_until(lambda: len(clock) > 0, 10.0, "/clock")
    t0 = stamp_ns(clock[-1]) + 300_000_000      # window opens 0.3 s of sim time from now
    # ~3 s of sim time, however slowly a loaded machine runs the simulation
    probe.wait_until(lambda: stamp_ns(clock[-1]) >= t0 + 3_300_000_000, 60.0,
                     "3.3 s of sim time")
    t1 = stamp_ns(clock[-1]) - 300_000_000      # ... and closes 0.3 s before the latest tick
    probe.spin_for(1.0)
    rec.stop()  # SIGINT while everything still publishes
    assert "recorded " in rec.output() and (tmp_path / "live" / "metadata.yaml").exists()

    def window(msgs):
        return [m for m in msgs if t0 <= stamp_ns(m) <= t1]

    wire = {t: window(msgs) for t, msgs in received.items()}
    assert all(len(wire[t]) > 0 for t in STREAMS), {t: len(v) for t, v in wire.items()}
    assert len(wire["/joint_states"]) > 500 and len(wire["/perception/objects"]) >= 10

    for reader in (read_with_rosbags, read_with_mcap_ros2):
        bag = reader(tmp_path / "live")
        for topic in STREAMS:
            stamps = [stamp_ns(m) for m in bag[topic]]
            # subscribed before the window opened and still after it closed
            assert min(stamps) < t0 and max(stamps) > t1, (reader.__name__, topic)
            recorded = [stamp_ns(m) for m in window(bag[topic])]
            # Everything the probe heard was recorded, in order. On a loaded machine the probe
            # can hear less than the recorder (seen: 856 of 918 joint states): a slow reader
            # loses samples once the writer's keep-last history wraps.
            heard = [stamp_ns(m) for m in wire[topic]]
            assert set(heard) <= set(recorded), (reader.__name__, topic)
            assert recorded == sorted(recorded), (reader.__name__, topic)
            assert len(recorded) >= len(heard) > 0, (reader.__name__, topic)
        # custom types decoded field by field, matched by stamp
        sent_by_stamp = {stamp_ns(m): m for m in wire["/tactile/signal"]}
        compared = 0
        for got in window(bag["/tactile/signal"]):
            sent = sent_by_stamp.get(stamp_ns(got))
            if sent is not None:
                compared += 1
                assert (got.raw, got.convolved, got.binary, got.touch_state) == (
                    sent.raw, sent.convolved, sent.binary, sent.touch_state)
        assert compared == len(sent_by_stamp) > 0
        got, sent = window(bag["/perception/objects"])[-1], wire["/perception/objects"][-1]
        assert len(got.objects) == len(sent.objects) == 1
        assert np.array_equal(np.asarray(got.objects[0].features), sent.objects[0].features)
        assert got.objects[0].surfaces[0].pixel_count == sent.objects[0].surfaces[0].pixel_count
        contacts = window(bag["/tactile/contacts"])[0]
        assert list(contacts.zone_names) == list(wire["/tactile/contacts"][0].zone_names)
        # the latched pose: once, with its value
        assert len(bag["/camera/pose"]) == 1
        assert bag["/camera/pose"][0].pose.position.x == pose[0].pose.position.x

    from affordance_ros.core.recording import open_bag

    bag = open_bag(tmp_path / "live")
    assert bag.topics["/camera/pose"].latched and not bag.topics["/joint_states"].latched
    assert bag.metadata.message_counts["/tactile/touch_state"] == 0  # nothing touched


def test_sigkill_leaves_a_readable_prefix(launch, probe, tmp_path):
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import UInt32

    from affordance_ros.core.recording import BagError, open_bag, recover_bag
    from affordance_ros.nodes.common import stream_qos

    rec = recorder(launch, tmp_path, "killed", topics=["/counter"], chunk_interval=0.25)
    pub = probe.node.create_publisher(UInt32, "/counter", stream_qos(1000))
    probe.wait_for_subscribers(pub, timeout=20.0)  # matched: from now on nothing is lost
    rate = 500.0
    start = time.monotonic()
    sent = 0
    while time.monotonic() - start < 3.0:
        pub.publish(UInt32(data=sent))
        sent += 1
        time.sleep(max(0.0, start + sent / rate - time.monotonic()))
    os.killpg(rec.proc.pid, signal.SIGKILL)  # while messages are still coming
    rec.stop(check=False)
    assert rec.returncode == -signal.SIGKILL

    bag_dir = tmp_path / "killed"
    assert not (bag_dir / "metadata.yaml").exists()  # no clean shutdown happened
    bag = open_bag(bag_dir)
    values = [int.from_bytes(m.data[4:8], "little") for m in bag]  # CDR: 4-byte header + uint32
    assert bag.truncated and bag.truncated[0].path.name == "killed_0.mcap"
    assert values == list(range(len(values)))  # a prefix: nothing skipped
    # at most the last chunk interval (+ scheduling slack) is lost
    assert len(values) >= sent - rate * (0.25 + 0.75), (len(values), sent)
    with pytest.raises(Exception):  # noqa: B017 - rosbags needs metadata.yaml and an index
        with AnyReader([bag_dir]):
            pass
    metadata, cut = recover_bag(bag_dir)
    assert metadata.message_counts["/counter"] == len(values) and len(cut) == 1
    with AnyReader([bag_dir]) as reader:
        recovered = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert recovered == values
    with pytest.raises(BagError):
        open_bag(tmp_path / "nothing_here")


def test_size_split_gives_consecutive_files_and_loses_nothing(launch, probe, tmp_path):
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import String

    from affordance_ros.core.recording.reader import is_finished_mcap
    from affordance_ros.nodes.common import stream_qos

    rec = recorder(launch, tmp_path, "split", topics=["/payload"], max_file_size=150_000,
                   chunk_size=16384, compression="none")
    pub = probe.node.create_publisher(String, "/payload", stream_qos(1000))
    probe.wait_for_subscribers(pub, timeout=20.0)
    n = 1000
    for i in range(n):  # ~1 MB at ~1 kHz
        pub.publish(String(data=f"{i:06d}" + "x" * 1000))
        time.sleep(0.001)
    probe.spin_for(1.0)
    rec.stop()

    bag_dir = tmp_path / "split"
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    assert len(files) >= 5
    assert [p.name for p in files] == [f"split_{i}.mcap" for i in range(len(files))]
    assert all(is_finished_mcap(p) for p in files)
    per_file = [[int(m.ros_msg.data[:6]) for m in read_ros2_messages(str(p))] for p in files]
    assert all(per_file)
    assert sum(per_file, []) == list(range(n))  # consecutive across every split
    with AnyReader([bag_dir]) as reader:
        assert reader.message_count == n
        seqs = [int(reader.deserialize(raw, c.msgtype).data[:6]) for c, _, raw in
                reader.messages()]
    assert seqs == list(range(n))


@pytest.mark.sim
def test_playback_into_range_features_reproduces_the_objects(launch, probe, share_dir,
                                                             tmp_path):
    from affordance_interfaces.msg import ObjectArray
    from affordance_ros.nodes.bag_io import deserialized
    from affordance_ros.nodes.common import stream_qos

    config = share_dir / "config"
    bridge = launch("sim_bridge", params_files=[config / "sim_bridge.yaml"], parameters=BRIDGE)
    features = launch("range_features", params_files=[config / "range_features.yaml"])
    live = probe.collect(ObjectArray, "/perception/objects", stream_qos(1000))
    probe.wait_matched(live, timeout=30.0)
    spawn_box(probe)
    topics = ["/camera/depth/image", "/camera/confidence", "/camera/camera_info",
              "/camera/pose", "/perception/objects"]
    rec = recorder(launch, tmp_path, "camera", topics=topics)
    wait_recording(probe, rec, topics)
    before = len(live)
    # 16 frames, so that >= 10 complete ones survive a loaded machine's startup losses
    probe.wait_until(lambda: len(live) >= before + 16, 30.0, "16 frames while recording")
    rec.stop()
    features.stop()
    bridge.stop()

    recorded: dict[str, dict[int, object]] = {}
    for m, msg in deserialized(tmp_path / "camera"):
        if m.topic != "/camera/pose":
            recorded.setdefault(m.topic, {})[stamp_ns(msg)] = msg
    complete = set(recorded["/camera/depth/image"]) & set(recorded["/camera/confidence"]) \
        & set(recorded["/camera/camera_info"])
    # the first frame may come before range_features has the latched camera pose
    expected = sorted(complete & set(recorded["/perception/objects"]))[1:]
    assert len(expected) >= 10

    replay_features = launch("range_features", params_files=[config / "range_features.yaml"],
                             name="range_features_replay")
    replayed = probe.collect(ObjectArray, "/perception/objects", stream_qos(1000))
    # the replayed objects are volatile: the probe must hear range_features_replay before the
    # first frame is played (the delay covers the publisher's side of that match)
    probe.wait_matched(replayed, timeout=30.0)
    player = launch("session_player", extra_args=[
        str(tmp_path / "camera"), "--exclude", "^/perception/objects$",
        "--wait-for-subscribers", "20", "--delay", "1.0"])
    probe.wait_until(lambda: not player.alive(), 60.0, "the player to finish")
    try:
        probe.wait_until(lambda: {stamp_ns(m) for m in replayed} >= set(expected), 10.0,
                         "every recorded frame perceived again")
    except TimeoutError:
        missing = sorted(set(expected) - {stamp_ns(m) for m in replayed})
        replay_features.stop(check=False)  # its last log line counts what it published
        pytest.fail(f"frames {[t / 1e9 for t in missing]} of {len(expected)} not perceived "
                    f"again\n{player.output()}\n{replay_features.output()}")
    player.stop(check=False)  # it finished on its own
    assert player.returncode == 0, player.output()
    assert "playing /perception/objects" not in player.output()
    by_stamp = {stamp_ns(m): m for m in replayed}
    for t in expected:
        old, new = recorded["/perception/objects"][t], by_stamp[t]
        assert len(new.objects) == len(old.objects) == 1
        assert np.allclose(new.objects[0].features, old.objects[0].features, rtol=0,
                           atol=1e-9), t
    replay_features.assert_alive()


def test_bad_input_gives_clear_errors(launch, probe, ros_domain, tmp_path):
    from std_msgs.msg import String

    from affordance_interfaces.msg import TouchSignal
    from affordance_ros.core.recording import open_bag
    from affordance_ros.nodes.common import stream_qos
    from affordance_ros.tools.graph import NodeProcess

    # a recorder that cannot import affordance_interfaces: that topic is refused, others go on
    node = NodeProcess("session_recorder", domain_id=ros_domain, log_dir=tmp_path / "logs",
                       parameters={"output_dir": str(tmp_path / "out"), "bag_name": "typeless",
                                   "topics": ["/tactile/signal", "/chatter"]})
    node.env["PYTHONPATH"] = os.pathsep.join(
        p for p in node.env["PYTHONPATH"].split(os.pathsep) if "affordance_interfaces" not in p)
    node.start()
    try:
        signal_pub = probe.node.create_publisher(TouchSignal, "/tactile/signal", 10)
        chatter = probe.node.create_publisher(String, "/chatter", stream_qos(100))
        probe.wait_for_subscribers(chatter, timeout=20.0)
        probe.wait_until(lambda: "cannot record /tactile/signal" in node.output(), 10.0,
                         "the unknown-type error")
        for i in range(20):
            signal_pub.publish(TouchSignal(raw=0.5))
            chatter.publish(String(data=f"m{i}"))
        probe.spin_for(0.5)
        node.assert_alive()
    finally:
        node.stop()
    out = node.output()
    assert "message type affordance_interfaces/msg/TouchSignal is not installed" in out
    assert open_bag(tmp_path / "out" / "typeless").metadata.message_counts == {"/chatter": 20}

    # an output directory that cannot be made: a clear fatal error and exit code 1
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    bad = recorder(launch, blocker, "x")
    probe.wait_until(lambda: not bad.alive(), 20.0, "the recorder to give up")
    assert bad.proc.returncode == 1
    assert "cannot create bag directory" in bad.output() and "a_file/x" in bad.output()
    bad.stop(check=False)

    # the player on a file that is not a bag, and on a bag with a corrupt chunk
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x00garbage" * 100)
    player = launch("session_player", extra_args=[str(garbage)])
    probe.wait_until(lambda: not player.alive(), 20.0, "the player to give up")
    assert player.proc.returncode == 1 and "is not an MCAP file" in player.output()
    player.stop(check=False)
    player = launch("session_player", extra_args=[str(tmp_path / "out" / "typeless"),
                                                  "--delay", "-1"])
    probe.wait_until(lambda: not player.alive(), 20.0, "the player to refuse the delay")
    assert player.proc.returncode == 1 and "delay must be >= 0 s, not -1.0" in player.output()
    player.stop(check=False)

    bag_dir = tmp_path / "out" / "typeless"
    from mcap.reader import make_reader

    with open(bag_dir / "typeless_0.mcap", "r+b") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
        f.seek(chunk.chunk_start_offset + chunk.chunk_length - 16)  # inside the chunk's data
        f.write(b"\xde\xad\xbe\xef" * 2)
    player = launch("session_player", extra_args=[str(bag_dir)])
    probe.wait_until(lambda: not player.alive(), 20.0, "the player to stop")
    assert player.proc.returncode == 1
    assert "playback stopped" in player.output() and "corrupt MCAP data" in player.output()
    player.stop(check=False)
