"""Custom affordance_interfaces types cross process boundaries over real DDS."""

import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph


def test_predict_effect_round_trip_between_processes(launch, probe):
    from affordance_interfaces.srv import PredictEffect

    server = launch("predict_echo_server", command=[
        sys.executable, str(Path(__file__).with_name("predict_echo_server.py"))])
    client = probe.node.create_client(PredictEffect, "/predict_effect")
    for n in (1, 3):
        request = PredictEffect.Request(behavior="grasp", parameters=[0.1 * i for i in range(n)],
                                        features=[1.0, 3.0])
        response = probe.call(client, request, timeout=15.0)
        assert response.success
        assert response.message == "echo for grasp"
        assert response.category_id == n
        assert list(response.prototype_effect) == pytest.approx([0.2 * i for i in range(n)])
        assert list(response.probabilities) == pytest.approx([0.25, 0.75])
        assert list(response.category_labels) == ["c0", "c1"]
    server.assert_alive()


def test_action_and_message_types_import_and_roundtrip_serialisation():
    from rclpy.serialization import deserialize_message, serialize_message

    from affordance_interfaces.action import ExecuteBehavior
    from affordance_interfaces.msg import ObjectArray, ObjectFeatures, SurfaceFeatures

    goal = ExecuteBehavior.Goal(behavior="swing_hand", parameters=[0.3, 0.0],
                                hand_clenched=True, reflex_disable_time=1.5)
    back = deserialize_message(serialize_message(goal), ExecuteBehavior.Goal)
    assert back.behavior == "swing_hand" and back.hand_clenched and back.reflex_disable_time == 1.5
    obj = ObjectFeatures(id=2, visibility=1.0, surfaces=[SurfaceFeatures(pixel_count=40)],
                         features=[1.0] * 31)
    arr = deserialize_message(serialize_message(ObjectArray(objects=[obj])), ObjectArray)
    assert arr.objects[0].surfaces[0].pixel_count == 40 and len(arr.objects[0].features) == 31
