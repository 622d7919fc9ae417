"""The motion controller's goal rules without DDS: validation reasons and the plan each
request gets, on the real kinematic model of the cell."""

import math

import numpy as np
import pytest

from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.motion import MotionConfig
from affordance_ros.core.motion.goals import (
    BehaviorRequest,
    GoalError,
    plan_request,
    validate_request,
)
from affordance_ros.core.phase1.discovery import Primitive

GRASP = Primitive("open_off_on_reflex_towards_object", "open", "off", "on", True,
                  "towards_object", (0.0, 0.02), (0.08, 0.16), 50, 50, "grasp", (0.12, 0.2),
                  0.17)
CARRY = Primitive("open_on_on_reflex_towards_self", "open", "on", "on", True, "towards_self",
                  (0.0, 0.05), (0.0, 0.05), 50, 50, "carry", (0.08, 0.14), 0.11)
PRIMITIVES = {p.name: p for p in (GRASP, CARRY)}
CFG = MotionConfig()


@pytest.mark.parametrize("request_, reason", [
    (BehaviorRequest("juggle"), "unknown behaviour 'juggle' (known: swing_hand, home, open_"),
    (BehaviorRequest("swing_hand", (1.5, 0.0)), "speed V must be in [0, 0.7] m/s, got 1.5"),
    (BehaviorRequest("swing_hand", (-0.1,)), "speed V must be in"),
    (BehaviorRequest("swing_hand"), "swing_hand takes parameters [V (m/s), alpha (rad)], got 0"),
    (BehaviorRequest("swing_hand", (0.1, math.nan)), "parameters must be finite"),
    (BehaviorRequest("home", (0.1,)), "home takes no parameters"),
    (BehaviorRequest(GRASP.name, (0.1, 0.2, 0.3)), "takes parameters [alpha (rad)] or"),
    (BehaviorRequest(GRASP.name, (0.1, 0.9)), "speed V must be in"),
    (BehaviorRequest("swing_hand", (0.1, 0.0), target=(0.6, math.inf, 0.8)),
     "target must be finite"),
    (BehaviorRequest("swing_hand", (0.1, 0.0), disable_reflex=True,
                     reflex_disable_fraction=1.5), "reflex_disable_fraction must be in [0, 1]"),
    (BehaviorRequest(GRASP.name, (0.1,), disable_reflex=True, reflex_disable_fraction=0.5),
     "applies to swing_hand only"),
    (BehaviorRequest("swing_hand", (0.1, 0.0), disable_reflex=True, reflex_disable_time=-1.0),
     "reflex_disable_time must be >= 0"),
])
def test_invalid_requests_are_refused_with_the_reason(request_, reason):
    with pytest.raises(GoalError) as err:
        validate_request(request_, PRIMITIVES, CFG)
    assert reason in str(err.value)


def test_valid_requests_pass():
    for req in (BehaviorRequest("swing_hand", (0.1, 0.3)), BehaviorRequest("home"),
                BehaviorRequest(GRASP.name, (0.2,)), BehaviorRequest(CARRY.name, (0.0, 0.1)),
                BehaviorRequest("swing_hand", (0.7,), disable_reflex=True,
                                reflex_disable_fraction=0.5)):
        validate_request(req, PRIMITIVES, CFG)


@pytest.fixture(scope="module")
def kinematics():
    with ArmKinematics.from_sim_config() as kin:
        yield kin


def test_dispatch_plans_each_kind_of_behaviour(kinematics):
    q_arm, open_hand = np.asarray(CFG.rest_pose), np.zeros(16)
    swing, holding = plan_request(BehaviorRequest("swing_hand", (0.2, 0.1), disable_reflex=True,
                                                  reflex_disable_fraction=0.5),
                                  PRIMITIVES, kinematics, CFG, q_arm, open_hand)
    assert swing.behavior == "swing_hand" and holding is None
    reach, withdraw = swing.phase("reach"), swing.phase("withdraw")
    assert swing.reflex_disable_time == pytest.approx(0.5 * (reach.start + withdraw.end))
    grasp, _ = plan_request(BehaviorRequest(GRASP.name, (0.1,)), PRIMITIVES, kinematics, CFG,
                            q_arm, open_hand)
    assert grasp.behavior == GRASP.name and grasp.stop_touch_state >= 0  # stops on touch
    closed = np.full(16, 1.2)
    carry, holding = plan_request(BehaviorRequest(CARRY.name, (0.0,)), PRIMITIVES, kinematics,
                                  CFG, q_arm, closed)
    assert holding is not None and np.allclose(holding, closed)  # the reflex keeps the grip
    home, holding = plan_request(BehaviorRequest("home"), PRIMITIVES, kinematics, CFG,
                                 swing.start_configuration, open_hand)
    assert home.phases[-1].name == "hold" and holding is None
    with pytest.raises(GoalError):
        plan_request(BehaviorRequest("juggle"), PRIMITIVES, kinematics, CFG, q_arm, open_hand)
