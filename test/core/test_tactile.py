"""Touch perception pinned to hand-computed values of the paper's formula."""

import math
import re

import numpy as np
import pytest

from affordance_ros.core.cell.hand import TACTILE_ZONES
from affordance_ros.core.perception import tactile_scenarios as sc
from affordance_ros.core.perception.tactile import (
    TactileConfig,
    TactileInputError,
    TouchPerception,
    TouchState,
    convolve_causal,
    half_gaussian_window,
    process_series,
    raw_touch,
    touch_segments,
)

# w_i = exp(-(i - M)^2 / (2 sigma N)), N = 50, sigma = 0.5, M = 24.5, i = 0..24 (first half).
W24 = math.exp(-(0.5**2) / 50)  # 0.9950124792 (nearest the centre: weights the newest sample)
W23 = math.exp(-(1.5**2) / 50)  # 0.9559974818
W0 = math.exp(-(24.5**2) / 50)  # 6.1136e-06 (oldest sample)
SUM = 6.266567245298114  # sum of the 25 weights


def test_half_window_values():
    k = half_gaussian_window(50, 0.5, normalize=False)
    assert k.shape == (25,)
    assert k[0] == pytest.approx(0.9950124792, abs=1e-10)
    assert k[1] == pytest.approx(0.9559974818, abs=1e-10)
    assert k[-1] == pytest.approx(6.113568e-06, rel=1e-6)
    assert k.sum() == pytest.approx(SUM, rel=1e-12)
    assert np.all(np.diff(k) < 0)  # decays into the past
    kn = half_gaussian_window(50, 0.5, normalize=True)
    assert kn.sum() == pytest.approx(1.0)
    assert kn[0] == pytest.approx(W24 / SUM)


def test_odd_window_includes_centre():
    # N = 5: M = 2, first half is i = 0, 1, 2 -> weights exp(-4/5), exp(-1/5), exp(0)
    k = half_gaussian_window(5, 0.5, normalize=False)
    assert k == pytest.approx([1.0, math.exp(-1 / 5), math.exp(-4 / 5)])


def test_raw_is_normalised_active_count():
    c = np.zeros((3, 16), bool)
    c[1, :4] = True
    c[2, :] = True
    assert raw_touch(c) == pytest.approx([0.0, 0.25, 1.0])


def test_convolution_and_threshold_hand_computed():
    # One zone switches on at sample 0: raw = 1/16 from then on.
    raw = np.full(4, 1 / 16)
    conv = convolve_causal(raw, half_gaussian_window())
    expected = [1 / 16 * W24 / SUM, 1 / 16 * (W24 + W23) / SUM]
    assert conv[:2] == pytest.approx(expected, rel=1e-12)
    assert conv[0] == pytest.approx(0.0099238191, abs=1e-9)
    assert conv[1] == pytest.approx(0.0194585198, abs=1e-9)
    assert conv[2] == pytest.approx(0.0282601578, abs=1e-9)
    # threshold 0.02: a single zone needs three samples to count as touch
    assert (conv > 0.02).tolist() == [False, False, True, True]


def test_unnormalised_window_matches_formula_directly():
    rng = np.random.default_rng(3)
    raw = rng.integers(0, 17, size=80) / 16
    conv = convolve_causal(raw, half_gaussian_window(50, 0.5, normalize=False))
    t = 60
    direct = sum(raw[t - (24 - i)] * math.exp(-((i - 24.5) ** 2) / 50) for i in range(25))
    assert conv[t] == pytest.approx(direct, rel=1e-12)


def test_segments_classify_on_off_onf():
    stamps = np.arange(20) * 0.01
    binary = np.array([0] * 3 + [1] * 3 + [0] * 4 + [1] * 8 + [0] * 2, bool)
    segs = touch_segments(binary, stamps, onf_duration=0.05)
    assert [s.state for s in segs] == [TouchState.OFF, TouchState.ONF, TouchState.OFF,
                                       TouchState.ON, TouchState.OFF]
    assert segs[1].start == pytest.approx(0.03) and segs[1].end == pytest.approx(0.06)
    assert segs[3].start_index == 10 and segs[3].end_index == 18
    assert segs[-1].end is None


def _stream(perception, scenario):
    samples = [perception.process(t, c) for t, c in zip(scenario.stamps, scenario.contacts)]
    transitions = [tr for s in samples for tr in s.transitions]
    return samples, transitions


@pytest.mark.parametrize("make", sc.ALL_SCENARIOS, ids=lambda f: f.__name__)
def test_streaming_matches_batch_and_expectation(make):
    scenario = make()
    samples, transitions = _stream(TouchPerception(), scenario)
    batch = process_series(scenario.stamps, scenario.contacts)
    assert np.allclose([s.convolved for s in samples], batch["convolved"], atol=1e-12)
    assert [s.binary for s in samples] == batch["binary"].tolist()
    assert tuple(tr.state.name for tr in transitions) == scenario.expected_states
    closed = [s for s in batch["segments"] if s.end is not None and s.state != TouchState.OFF]
    assert [s.state.name for s in closed] == [
        tr.state.name for tr in transitions if tr.state != TouchState.OFF]


def test_on_is_decided_after_onf_duration_and_onf_when_short():
    p = TouchPerception(TactileConfig(onf_duration=0.1))
    c_on, c_off, c_one = np.ones(16, bool), np.zeros(16, bool), np.eye(16, dtype=bool)[0]
    states = []
    for i in range(60):  # 10 ms steps: 20 all zones, 20 none, 3 one zone, 17 none
        c = c_on if i < 20 else (c_one if 40 <= i < 43 else c_off)
        s = p.process(i * 0.01, c)
        states += [(round(tr.decided_at, 3), tr.state.name, tr.previous_state.name)
                   for tr in s.transitions]
    assert states[0] == (0.1, "ON", "OFF")  # decided exactly onf_duration after the rise
    assert [x[1] for x in states] == ["ON", "OFF", "ONF", "OFF"]
    assert states[2][2] == "OFF" and states[3][2] == "ONF"


def test_pending_state_while_undecided():
    p = TouchPerception()
    s = p.process(0.0, np.ones(16, bool))
    assert s.binary and s.touch_state == TouchState.PENDING and s.transitions == ()


def test_palm_contact_by_zone_name():
    p = TouchPerception()
    c = np.zeros(16, bool)
    c[TACTILE_ZONES.index("palm")] = True
    assert p.process(0.0, c, zone_names=TACTILE_ZONES).palm_contact
    # same contacts with the palm listed first: index 15 is now a fingertip
    names = ("palm",) + TACTILE_ZONES[:-1]
    assert not p.process(0.01, c, zone_names=names).palm_contact


def test_zone_names_checked_again_when_they_change():
    """validate() skips the palm lookup for the very tuple it checked last, nothing else."""
    p = TouchPerception()
    c = np.zeros(16, bool)
    c[TACTILE_ZONES.index("palm")] = True
    for k in range(3):
        assert p.process(0.01 * k, c, zone_names=TACTILE_ZONES).palm_contact
    with pytest.raises(TactileInputError, match="lack the palm zone"):
        p.process(0.05, c, zone_names=("a",) * 16)
    assert not p.process(0.06, c, zone_names=("palm",) + TACTILE_ZONES[:-1]).palm_contact
    assert p.process(0.07, c, zone_names=TACTILE_ZONES).palm_contact


@pytest.mark.parametrize("kwargs, message", [
    ({"contacts": np.zeros(15, bool)}, "expected 16 contact zones, got 15"),
    ({"forces": [float("nan")] + [0.0] * 15}, "non-finite force in zone(s) [0]"),
    ({"forces": [0.0] * 3}, "expected 16 zone forces, got 3"),
    ({"forces": [-1.0] + [0.0] * 15}, "negative force"),
    ({"zone_names": ["a"] * 16}, "lack the palm zone"),
    ({"zone_names": ["a"] * 3}, "expected 16 zone names"),
    ({"stamp": 0.5}, "stamp went backwards"),
    ({"stamp": float("nan")}, "non-finite stamp"),
])
def test_bad_samples_rejected_without_state_change(kwargs, message):
    p = TouchPerception()
    p.process(1.0, np.ones(16, bool))
    before = p.process(1.01, np.ones(16, bool))
    args = {"stamp": 1.02, "contacts": np.ones(16, bool), "forces": None, "zone_names": None}
    args.update(kwargs)
    with pytest.raises(TactileInputError, match=re.escape(message)):
        p.process(args["stamp"], args["contacts"], args["forces"], args["zone_names"])
    after = p.process(1.03, np.ones(16, bool))  # the stream goes on where it was
    assert after.convolved > before.convolved


def test_config_validation():
    with pytest.raises(ValueError, match="onf_duration"):
        TactileConfig(onf_duration=0)
    with pytest.raises(ValueError, match="unknown TactileConfig setting"):
        TactileConfig.from_dict({"windowsize": 3})
