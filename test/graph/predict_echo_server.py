"""A PredictEffect server in its own process, for the custom-interface round-trip test.

It answers from the request (so the test can tell the answer crossed both ways): category_id =
number of parameters, prototype_effect = parameters doubled, probabilities = features
normalised to sum 1, message names the behaviour.
"""

import sys

import rclpy

from affordance_interfaces.srv import PredictEffect
from affordance_ros.nodes.common import run_node


def handle(request, response):
    response.success = True
    response.message = f"echo for {request.behavior}"
    response.category_id = len(request.parameters)
    response.category_label = request.behavior.upper()
    response.prototype_effect = [2.0 * p for p in request.parameters]
    total = sum(request.features) or 1.0
    response.probabilities = [f / total for f in request.features]
    response.category_labels = [f"c{i}" for i in range(len(request.features))]
    return response


def make_node():
    node = rclpy.create_node("predict_echo_server")
    node.create_service(PredictEffect, "/predict_effect", handle)
    return node


def main():
    return run_node(make_node)

if __name__ == "__main__":
    sys.exit(main())
