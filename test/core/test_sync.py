import pytest

from affordance_ros.core.perception.sync import StampSynchronizer


def test_complete_sets_are_returned_in_any_arrival_order():
    sync = StampSynchronizer(("depth", "conf", "info"))
    assert sync.add("conf", 1.0, "c1") is None
    assert sync.add("depth", 1.0, "d1") is None
    assert sync.add("info", 1.0, "i1") == {"depth": "d1", "conf": "c1", "info": "i1"}
    assert sync.add("info", 2.0, "i2") is None


def test_older_incomplete_stamps_are_dropped_when_a_newer_one_completes():
    sync = StampSynchronizer(("a", "b"))
    sync.add("a", 1, "a1")  # its b never comes
    sync.add("a", 2, "a2")
    assert sync.add("b", 2, "b2") == {"a": "a2", "b": "b2"}
    assert sync.dropped == 1
    assert sync.add("b", 1, "late") is None  # a late part starts a new pending set


def test_queue_is_bounded_and_drops_are_reported():
    drops = []
    sync = StampSynchronizer(("a", "b"), queue_size=3, on_drop=lambda s, m: drops.append((s, m)))
    for t in range(10):
        sync.add("a", t, t)
    assert sync.dropped == 7
    assert drops[0] == (0, ("b",)) and len(drops) == 7
    assert sync.add("b", 9, "b") == {"a": 9, "b": "b"}
    with pytest.raises(KeyError):
        sync.add("c", 0, None)
