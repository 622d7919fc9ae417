"""GraphProbe.call asks an idempotent service again when a response does not come (as when
rmw_fastrtps drops the response to a client the server has not matched yet)."""

from __future__ import annotations

import threading
import time

import pytest

pytestmark = pytest.mark.graph


@pytest.fixture
def slow_first_server(ros_domain):
    """A std_srvs/Trigger server on its own context whose first answer takes 3 s."""
    import rclpy
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.executors import MultiThreadedExecutor
    from std_srvs.srv import Trigger

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = rclpy.create_node("slow_first", context=context)
    calls, answered = [], []

    def on_call(request, response):
        calls.append(time.monotonic())
        if len(calls) == 1:
            time.sleep(3.0)
        response.success, response.message = True, f"answer {len(calls)}"
        answered.append(response.message)
        return response

    node.create_service(Trigger, "/slow_first", on_call, callback_group=ReentrantCallbackGroup())
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield calls
    end = time.monotonic() + 5.0  # let the slow first answer finish before shutting down
    while len(answered) < len(calls) and time.monotonic() < end:
        time.sleep(0.05)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    thread.join(timeout=5.0)


def test_call_asks_again_after_a_missing_response(probe, slow_first_server):
    from std_srvs.srv import Trigger

    client = probe.node.create_client(Trigger, "/slow_first")
    logged = []
    res = probe.call(client, Trigger.Request(), timeout=1.5, attempts=3, log=logged.append)
    assert res.message == "answer 2"
    assert len(slow_first_server) == 2
    assert logged == ["/slow_first: no response within 2 s; asking again"]


def test_call_without_attempts_left_raises(probe, slow_first_server):
    from std_srvs.srv import Trigger

    client = probe.node.create_client(Trigger, "/slow_first")
    with pytest.raises(TimeoutError, match="response from /slow_first"):
        probe.call(client, Trigger.Request(), timeout=1.0)
    assert len(slow_first_server) == 1
