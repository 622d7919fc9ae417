import pytest

from affordance_ros.core.common.pacing import Pacer
from affordance_ros.core.sim.lockstep import StreamSchedule


def test_schedule_counts_publish_times_without_drift():
    sched = StreamSchedule({"joints": 240.0, "camera": 2.0, "off": 0.0})
    dt = 1 / 240
    counts = {"joints": 0, "camera": 0}
    for k in range(1, 240 * 10 + 1):  # 10 s of physics
        for name in sched.due(k * dt):
            counts[name] += 1
    # every stream publishes on the first step, then at k / rate: camera at 0, 0.5, ..., 10 s
    assert counts == {"joints": 2400, "camera": 21}
    assert "off" not in sched.rates


def test_stream_faster_than_physics_publishes_once_per_step():
    sched = StreamSchedule({"fast": 1000.0})
    dt = 1 / 240
    assert sum(len(sched.due(k * dt)) for k in range(1, 241)) == 240


def test_schedule_odd_rate():
    sched = StreamSchedule({"cam": 7.0})
    hits = [k for k in range(1, 241) if sched.due(k / 240)]
    assert len(hits) == 8  # t = 0+, 1/7, ..., 7/7 s
    # the second frame is due at 1/7 s = step 34.3 -> published at step 35
    assert hits[:3] == [1, 35, 69]


def test_pacer_waits_in_proportion_to_factor():
    now = [100.0]
    pacer = Pacer(2.0, start=0.0, clock=lambda: now[0])
    assert pacer.wait_time(1.0) == pytest.approx(0.5)  # 1 s of sim at 2x = 0.5 s wall
    now[0] += 0.7
    assert pacer.wait_time(1.0) == 0.0  # behind: no wait
    assert pacer.achieved(1.0) == pytest.approx(1 / 0.7)
    assert Pacer(0.0, clock=lambda: now[0]).wait_time(50.0) == 0.0
    with pytest.raises(ValueError):
        Pacer(-1.0)
