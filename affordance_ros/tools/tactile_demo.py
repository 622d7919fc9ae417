"""Main job (for now): the tactile pipeline as a real node graph.

Starts the `tactile_preprocessor` executable in its own process, streams scripted contact
sequences (slow grasp, fast hit, no contact, a one-sample glitch) to it over DDS on
/tactile/contacts, and prints the touch states it publishes on /tactile/touch_state.

    python -m affordance_ros.tools.tactile_demo [--rate 240] [--pace 1.0]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from affordance_ros.core.cell.hand import TACTILE_ZONES
from affordance_ros.core.perception.tactile_scenarios import ALL_SCENARIOS, ContactScenario
from affordance_ros.nodes.common import sec_to_stamp, stamp_to_sec, stream_qos
from affordance_ros.tools.graph import GraphProbe, NodeProcess, isolated_domain
from affordance_ros.tools.ros2run import package_prefix

STATE_NAMES = {0: "OFF", 1: "ON", 2: "ONF"}


@dataclass
class ScenarioResult:
    scenario: ContactScenario
    states: list = field(default_factory=list)  # (state name, segment_start, decided_at)
    window: tuple = (0.0, 0.0)  # [s] stamp range the scenario occupied in the stream

    @property
    def state_sequence(self) -> tuple[str, ...]:
        return tuple(s for s, _, _ in self.states)


def config_file() -> Path:
    installed = package_prefix("affordance_ros") / "share/affordance_ros/config"
    return installed / "tactile_preprocessor.yaml"


def stream_scenarios(probe: GraphProbe, scenarios: list[ContactScenario],
                     pace: float = 1.0, gap: float = 0.5, timeout: float = 30.0,
                     node_name: str = "tactile_preprocessor"):
    """Publish scenarios back to back (stamps continue); return ScenarioResults and signals.

    pace: 1.0 publishes at the scenarios' own rate, larger is faster (0 = no pacing).
    """
    from std_srvs.srv import Trigger

    from affordance_interfaces.msg import TactileContacts, TouchSignal, TouchState

    # Deep queues on our side: under CPU load this Python probe falls behind the node, and a
    # depth-100 reader then drops samples (measured: ~4% lost at 1 kHz with both cores busy).
    qos = stream_qos(10000)
    pub = probe.node.create_publisher(TactileContacts, "/tactile/contacts", qos)
    signals = probe.collect(TouchSignal, "/tactile/signal", qos)
    states = probe.collect(TouchState, "/tactile/touch_state", qos)
    # Discovery matching is not symmetric in time: even after both ends report a match, the
    # first samples can be dropped. Prime the loop end to end (contact-free samples until a
    # signal comes back), then reset the node's filter state and start the real stream.
    probe.wait_for_subscribers(pub, timeout=timeout)
    probe.wait_matched(signals, timeout=timeout)
    probe.wait_matched(states, timeout=timeout)
    prime = TactileContacts(zone_names=list(TACTILE_ZONES), contact=[False] * len(TACTILE_ZONES),
                            force=[0.0] * len(TACTILE_ZONES))
    deadline = time.monotonic() + timeout
    while not signals:
        if time.monotonic() > deadline:
            raise TimeoutError(f"no /tactile/signal within {timeout}s of priming")
        pub.publish(prime)
        probe.spin_for(0.05)
    reset = probe.node.create_client(Trigger, f"/{node_name}/reset")
    if not probe.call(reset, Trigger.Request(), timeout=timeout).success:
        raise RuntimeError("tactile_preprocessor reset failed")
    probe.spin_for(0.05)
    signals.clear()
    states.clear()

    results, offset, sent = [], 1.0, 0
    t_wall = time.monotonic()
    for scenario in scenarios:
        result = ScenarioResult(scenario)
        results.append(result)
        first_stamp = offset + scenario.stamps[0]
        for stamp, contact in zip(scenario.stamps, scenario.contacts):
            msg = TactileContacts(zone_names=list(TACTILE_ZONES), contact=contact.tolist(),
                                  force=[1.0 if c else 0.0 for c in contact])
            msg.header.stamp = sec_to_stamp(offset + stamp)
            msg.header.frame_id = "palm"
            pub.publish(msg)
            sent += 1
            if pace > 0:
                due = t_wall + (offset + stamp - 1.0) / pace
                while time.monotonic() < due:
                    probe.executor.spin_once(timeout_sec=max(0.0, due - time.monotonic()))
            else:
                probe.executor.spin_once(timeout_sec=0)
        # half a sample of slack: stamps went through nanosecond rounding on the wire
        slack = 0.5 * (scenario.stamps[1] - scenario.stamps[0])
        result.window = (first_stamp - slack, offset + scenario.stamps[-1] + slack)
        offset += scenario.stamps[-1] - scenario.stamps[0] + gap
    probe.wait_until(lambda: len(signals) >= sent, timeout, f"{sent} /tactile/signal messages")
    probe.spin_for(0.2)  # transitions are published with their signal; drain the last ones
    for msg in states:
        t = stamp_to_sec(msg.header.stamp)
        for result in results:
            if result.window[0] <= t < result.window[1]:
                result.states.append((STATE_NAMES[msg.state], stamp_to_sec(msg.segment_start), t))
    return results, signals, sent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=240.0, help="contact sample rate [Hz]")
    parser.add_argument("--pace", type=float, default=1.0,
                        help="playback speed: 1 = real time, 4 = 4x faster, 0 = unpaced")
    args = parser.parse_args(argv)
    scenarios = [make(rate=args.rate) for make in ALL_SCENARIOS]

    print(f"tactile demo: {len(scenarios)} scripted contact streams at {args.rate:g} Hz "
          f"-> tactile_preprocessor (separate process) over DDS")
    ok = True
    with isolated_domain() as domain, GraphProbe(domain, "tactile_demo") as probe:
        node = NodeProcess("tactile_preprocessor", domain_id=domain, params_files=[config_file()])
        with node:
            t0 = time.monotonic()
            results, signals, sent = stream_scenarios(probe, scenarios, pace=args.pace)
            elapsed = time.monotonic() - t0
        for r in results:
            got = r.state_sequence
            match = got == r.scenario.expected_states
            ok &= match
            print(f"\n== {r.scenario.name}: {r.scenario.description}")
            for state, start, decided in r.states:
                print(f"   touch state -> {state:<3}  segment from t={start - r.window[0]:6.3f} s"
                      f"  (decided at t={decided - r.window[0]:6.3f} s)")
            if not r.states:
                print("   (no touch-state change)")
            print(f"   {'OK' if match else 'MISMATCH'}: expected {list(r.scenario.expected_states)}"
                  f", got {list(got)}")
        print(f"\n{sent} contact samples -> {len(signals)} /tactile/signal messages in "
              f"{elapsed:.1f} s; node exited cleanly")
    print("RESULT:", "all touch-state sequences as expected" if ok else "MISMATCH (see above)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
