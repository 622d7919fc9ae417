"""SimCell: config, determinism, objects and their status, joint control, tactile, grasping."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import frame_from_axes, matrix_to_quaternion
from affordance_ros.core.cell.hand import FIST, HAND_JOINT_NAMES, TACTILE_ZONES, hand_vector
from affordance_ros.core.sim.cell import SimCell

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
PALM_UP = matrix_to_quaternion(frame_from_axes([0, 0, 1], [1, 0, 0]))
PALM_DOWN = matrix_to_quaternion(frame_from_axes([0, 0, -1], [1, 0, 0]))


CELL_SEED = 11  # of the module's simulated cell (conftest: cell)


@pytest.fixture
def fresh(cell):
    cell.reset()
    cell.step(5)
    return cell


def test_yaml_equals_defaults_and_rejects_unknown_keys():
    assert SimCellConfig.from_yaml(ROOT / "config" / "sim_cell.yaml") == SimCellConfig()
    cfg = SimCellConfig.from_dict({"table": {"height": 0.7}, "object_spot": [0.6, 0.1]})
    assert cfg.table.height == 0.7 and cfg.table.width_y == 1.0
    assert cfg.object_spot_xyz == (0.6, 0.1, 0.7)
    with pytest.raises(ValueError, match="unknown TableConfig setting.*heigth"):
        SimCellConfig.from_dict({"table": {"heigth": 0.7}})
    with pytest.raises(ValueError, match="expected 2 values"):
        SimCellConfig.from_dict({"object_spot": [1, 2, 3]})
    assert SimCellConfig.from_dict(SimCellConfig().to_dict()) == SimCellConfig()


def test_a_palm_skin_on_a_link_the_robot_lacks_is_refused():
    cfg = SimCellConfig.from_dict({"tactile": {"palm_skin_links": ["arm_link_7", "wrist_cam"]}})
    with pytest.raises(ValueError, match=r"palm_skin_links.*wrist_cam"):
        SimCell(cfg)


def snapshot(c):
    return [(o.shape, o.dimensions, o.position.round(9).tolist(), o.status)
            for o in c.object_ground_truth()]


def test_deterministic_for_a_seed():
    runs = []
    for seed in (3, 3, 4):
        with SimCell(seed=seed) as c:
            c.spawn_random_object()
            c.spawn_random_object()
            c.step(200)
            runs.append(snapshot(c))
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_cells_do_not_interfere():
    with SimCell(seed=1) as a, SimCell(seed=1) as b:
        a.spawn_object("box", (0.1, 0.1, 0.1))
        b.spawn_object("box", (0.1, 0.1, 0.1))
        a.set_joint_targets(["arm_joint_1"], [0.3])
        a.step(100)
        assert b.time == 0.0 and a.time == pytest.approx(100 / 240)
        assert abs(b.joint_state().positions[0] - b.config.arm.rest_pose[0]) < 1e-9
        assert abs(a.joint_state().positions[0] - 0.3) < 0.05


def test_random_sizes_and_shapes(fresh):
    shapes = set()
    for _ in range(40):
        body = fresh.spawn_random_object()
        gt = fresh.object_ground_truth()[-1]
        assert gt.id == body
        assert all(0.08 <= d <= 0.40 for d in gt.dimensions)
        assert len(gt.dimensions) == {"box": 3, "cylinder": 2, "sphere": 1}[gt.shape]
        shapes.add(gt.shape)
        fresh.remove_objects()
    assert shapes == {"box", "cylinder", "sphere"}
    with pytest.raises(ValueError):
        fresh.spawn_object("cone")
    with pytest.raises(ValueError):
        fresh.spawn_object("box", (0.1, 0.1))


@pytest.mark.parametrize("shape, dims", [("box", (0.1, 0.2, 0.15)), ("cylinder", (0.1, 0.3)),
                                         ("sphere", (0.12,))])
def test_objects_rest_on_the_table(fresh, shape, dims):
    fresh.spawn_object(shape, dims)
    fresh.step(240)
    (gt,) = fresh.object_ground_truth()
    assert gt.status == "on_table" and gt.touching_table
    spot = fresh.config.object_spot
    assert np.linalg.norm(gt.position[:2] - spot) < 0.02
    assert gt.position[2] > fresh.config.table.height + 0.03
    assert np.linalg.norm(gt.linear_velocity) < 0.02


def test_fallen_object_and_reset(fresh):
    fresh.spawn_object("box", (0.1, 0.1, 0.1), position=(0.3, -0.8, 0.2))
    fresh.spawn_object("sphere", (0.1,))
    fresh.step(240)
    status = [o.status for o in fresh.object_ground_truth()]
    assert status == ["fallen", "on_table"]
    t = fresh.time
    fresh.set_arm_configuration(np.zeros(7))
    fresh.reset()
    assert fresh.object_ground_truth() == [] and fresh.time == t
    np.testing.assert_allclose(fresh.joint_state().positions[:7], fresh.config.arm.rest_pose)


def test_joint_targets_are_followed(fresh):
    target = np.asarray(fresh.config.arm.rest_pose) + [0.3, -0.2, 0.2, -0.3, 0.3, 0.2, -0.5]
    hand = np.linspace(0.2, 1.0, 16)
    fresh.set_joint_targets(fresh.arm_joint_names, target)
    fresh.set_hand_targets(hand)
    fresh.step(480)
    js = fresh.joint_state()
    assert js.names == fresh.joint_names and len(js.positions) == 23
    np.testing.assert_allclose(js.positions[:7], target, atol=0.01)
    np.testing.assert_allclose(js.positions[7:], hand, atol=0.01)
    assert np.all(np.abs(js.velocities) < 0.05)
    assert np.any(np.abs(js.efforts[:7]) > 1.0)  # holding the arm against gravity


def test_hand_closing_speed_is_the_max_velocity(fresh):
    fresh.set_hand_targets(hand_vector(FIST), max_velocities=0.5)
    fresh.step(120)  # 0.5 s at 0.5 rad/s -> 0.25 rad
    q = fresh.joint_state().positions[7:]
    i = HAND_JOINT_NAMES.index("index_joint_1")
    # The cell ramps hand setpoints at the commanded speed: PyBullet's own maxVelocity is a
    # soft cap (gravity acts outside the motor; closing was 10-50 % too fast without the ramp).
    assert q[i] == pytest.approx(0.25, abs=0.015)
    fresh.set_hand_targets(hand_vector(FIST))  # default omega = 1 rad/s
    fresh.step(120)
    assert fresh.joint_state().positions[7 + i] == pytest.approx(0.75, abs=0.015)


def test_validate_joint_command(fresh):
    ok = fresh.validate_joint_command(["arm_joint_1", "index_joint_2"], [0.1, 0.5])
    assert ok is None
    assert "unknown" in fresh.validate_joint_command(["elbow"], [0.0])
    assert "non-finite" in fresh.validate_joint_command(["arm_joint_1"], [float("nan")])
    assert "outside" in fresh.validate_joint_command(["arm_joint_2"], [3.0])
    assert "outside" in fresh.validate_joint_command(["index_joint_1"], [-0.5])
    assert "positions" in fresh.validate_joint_command(["arm_joint_1"], [0.0, 1.0])
    assert "max_velocities" in fresh.validate_joint_command(["arm_joint_1"], [0.0], None, [0])
    with pytest.raises(ValueError, match="outside"):
        fresh.set_joint_targets(["arm_joint_2"], [3.0])
    with pytest.raises(ValueError, match="16 hand targets"):
        fresh.set_hand_targets([0.0] * 15)


def test_trajectory_tracking_and_hand_velocity(fresh):
    q0 = np.asarray(fresh.config.arm.rest_pose)
    q1 = q0 + [0.4, 0.2, 0.0, -0.3, 0.0, 0.2, 0.0]
    fresh.follow_trajectory(fresh.arm_joint_names, [(q1, 1.0), (q0, 2.0)])
    fresh.step(120)
    pos_a = fresh.palm_pose()[0]
    v = fresh.hand_velocity()
    fresh.step(1)
    pos_b = fresh.palm_pose()[0]
    np.testing.assert_allclose(v, (pos_b - pos_a) / fresh.timestep, atol=0.02)
    assert np.linalg.norm(v) > 0.1
    js = fresh.joint_state().positions[:7]
    np.testing.assert_allclose(js, q0 + (q1 - q0) * (121 / 240), atol=0.02)  # lag < 0.02 rad
    fresh.step(400)
    assert not fresh.trajectory_active
    np.testing.assert_allclose(fresh.joint_state().positions[:7], q0, atol=0.005)
    with pytest.raises(ValueError, match="outside"):
        fresh.follow_trajectory(["arm_joint_2"], [([5.0], 1.0)])


def hold_palm_up(c, where=(0.45, -0.45, 1.0)):
    q = c.inverse_kinematics(where, PALM_UP)
    assert c.ik_error(q, where, PALM_UP)[0] < 0.005
    c.set_arm_configuration(q)
    c.step(10)


def test_tactile_zones(fresh):
    hold_palm_up(fresh)
    tr = fresh.tactile()
    assert tr.zone_names == TACTILE_ZONES
    assert not tr.contact.any() and np.all(tr.force == 0)
    # A 0.2 kg box resting on the palm: only the palm feels it, with its weight.
    pos, _ = fresh.palm_pose()
    fresh.spawn_object("box", (0.06, 0.06, 0.04), position=pos + [0, 0, 0.021],
                       orientation=[0, 0, 0, 1], mass=0.2)
    fresh.step(60)
    tr = fresh.tactile()
    assert [z for z, on in zip(tr.zone_names, tr.contact) if on] == ["palm"]
    assert tr.force[-1] == pytest.approx(0.2 * 9.81, rel=0.1)
    fresh.remove_objects()
    fresh.step(5)
    assert not fresh.tactile().contact.any()
    # A small weight on the middle fingertip only.
    tip, orn = fresh.link_pose("middle_link_3")
    top = tip + [0, 0, fresh.config.hand.finger_thickness / 2 + 0.0076]
    tip_len = fresh.config.hand.finger_lengths[1][2]
    fresh.spawn_object("box", (0.015, 0.015, 0.015), position=top + [tip_len / 2, 0, 0],
                       orientation=[0, 0, 0, 1], mass=0.05)
    fresh.step(30)
    tr = fresh.tactile()
    assert [z for z, on in zip(tr.zone_names, tr.contact) if on] == ["middle_link_3"]
    assert tr.force[TACTILE_ZONES.index("middle_link_3")] == pytest.approx(0.05 * 9.81, rel=0.2)


def test_contacts_are_read_once_a_step_and_fresh_after_objects_change(fresh):
    """step() and tactile() share one contact query a step; removing or spawning an object
    invalidates it, so a removed box is not felt from a stale query."""
    hold_palm_up(fresh)
    pos, _ = fresh.palm_pose()
    fresh.spawn_object("box", (0.06, 0.06, 0.04), position=pos + [0, 0, 0.021],
                       orientation=[0, 0, 0, 1], mass=0.2)
    fresh.step(30)
    first, again = fresh.tactile(), fresh.tactile()
    assert first.force[-1] == pytest.approx(0.2 * 9.81, rel=0.1)
    assert np.array_equal(first.force, again.force)
    first.force[-1] = -1.0  # a caller's copy: changing it must not reach the next read
    assert fresh.tactile().force[-1] > 0
    fresh.remove_objects()
    assert fresh.tactile().force[-1] == 0  # same step, new object set: queried again


def test_palm_motion_and_hand_positions_match_the_single_queries(fresh):
    hold_palm_up(fresh)
    fresh.set_hand_targets(hand_vector(FIST), max_velocities=1.0)
    fresh.step(20)  # fingers moving
    pos, vel = fresh.palm_motion()
    assert np.array_equal(pos, fresh.palm_pose()[0])
    assert np.array_equal(vel, fresh.hand_velocity())
    q = fresh.hand_positions()
    assert q.shape == (len(HAND_JOINT_NAMES),) and np.any(q > 0.01)
    assert np.array_equal(q, fresh.joint_state().positions[7:])


def test_tactile_hold_time(fresh):
    """A zone stays on for tactile.hold_time after its last contact (a skin relaxing after a
    tap), so a one-step bounce is still seen by the 240 Hz touch pipeline."""
    hold_palm_up(fresh)
    pos, _ = fresh.palm_pose()
    fresh.spawn_object("box", (0.06, 0.06, 0.04), position=pos + [0, 0, 0.021],
                       orientation=[0, 0, 0, 1], mass=0.2)
    fresh.step(30)
    assert fresh.tactile().contact[-1]
    fresh.remove_objects()
    held = int(np.ceil(fresh.config.tactile.hold_time / fresh.timestep)) - 1  # 4 steps
    on = []
    for _ in range(held + 3):
        fresh.step()
        tr = fresh.tactile()
        on.append(bool(tr.contact[-1]))
        assert tr.force[-1] == 0
    assert held >= 3 and on == [True] * held + [False] * 3


def test_fingers_hold_a_box_upside_down(fresh):
    hold_palm_up(fresh)
    pos, _ = fresh.palm_pose()
    fresh.spawn_object("box", (0.06, 0.06, 0.06), position=pos + [0, 0, 0.031],
                       orientation=[0, 0, 0, 1], mass=0.2)
    fresh.step(60)
    fresh.set_hand_targets(hand_vector(FIST), max_velocities=1.0)
    fresh.step(480)
    q = fresh.joint_state().positions[:7].copy()
    q[6] += np.pi if q[6] < 0 else -np.pi  # roll the palm to face down
    fresh.follow_trajectory(fresh.arm_joint_names, [(q, 2.0)])
    fresh.step(600)
    (gt,) = fresh.object_ground_truth()
    assert gt.status == "in_hand" and len(gt.hand_zones) >= 2
    assert gt.position[2] < fresh.palm_pose()[0][2]  # hanging below the palm


def _fist_on_a_wide_face(contact_stop: bool) -> float:
    """Displacement [m] of a 30 cm wide box when the hand, its palm 4 mm off the box's near
    face, closes to a fist."""
    cfg = SimCellConfig()
    cfg = dataclasses.replace(cfg, hand=dataclasses.replace(cfg.hand, contact_stop=contact_stop))
    palm_forward = matrix_to_quaternion(frame_from_axes([1, 0, 0], [0, -1, 0]))
    with SimCell(cfg) as cell:
        cell.spawn_object("box", (0.2, 0.3, 0.2), mass=0.5, orientation=[0, 0, 0, 1])
        cell.step(60)
        (start,) = cell.object_ground_truth()
        cell.set_arm_configuration(cell.inverse_kinematics(
            start.position - [0.104, 0, 0], palm_forward))
        cell.step(30)
        cell.set_hand_targets(hand_vector(FIST), max_velocities=0.8)
        cell.step(600)
        (end,) = cell.object_ground_truth()
    return float(np.linalg.norm(end.position - start.position))


def test_compliant_fingers_rest_on_a_face_too_wide_to_wrap():
    rigid, compliant = _fist_on_a_wide_face(False), _fist_on_a_wide_face(True)
    assert rigid > 0.08  # position-controlled fingers curl into the face and shove the box
    assert compliant < rigid / 2  # fingers that stop on it push it far less


def test_grasp_8cm_box_from_the_table(fresh):
    size = 0.08
    fresh.spawn_object("box", (size,) * 3, mass=0.2, orientation=[0, 0, 0, 1])
    fresh.step(60)
    above = np.asarray(fresh.config.object_spot_xyz) + [0, 0, size + 0.003]
    q_pre = fresh.inverse_kinematics(above + [0, 0, 0.1], PALM_DOWN)
    q_at = fresh.inverse_kinematics(above, PALM_DOWN, seed_configuration=q_pre)
    q_up = fresh.inverse_kinematics(above + [0, 0, 0.15], PALM_DOWN, seed_configuration=q_at)
    fresh.set_arm_configuration(q_pre)
    fresh.follow_trajectory(fresh.arm_joint_names, [(q_at, 1.0)])
    fresh.step(300)
    fresh.set_hand_targets(hand_vector(FIST), max_velocities=1.0)
    fresh.step(480)
    fresh.follow_trajectory(fresh.arm_joint_names, [(q_up, 1.5)])
    fresh.step(600)
    (gt,) = fresh.object_ground_truth()
    assert gt.status == "in_hand"
    assert gt.position[2] > fresh.config.table.height + size / 2 + 0.12  # lifted ~15 cm


def test_a_shared_arm_model_answers_each_cell_as_a_fresh_one_would():
    """SimCell(kinematics=...) (the Phase II batch's cell per trial): the shared model is reset
    and reseeded, so IK with random restarts (an unreachable target uses them all) and FK give
    what the cell's own model gives, whatever the previous cell left in it; closing the cell
    leaves the shared model open."""
    from affordance_ros.core.cell.kinematics import ArmKinematics

    config = SimCellConfig()
    shared = ArmKinematics.from_sim_config(config)
    try:
        far = [1.6, 0.4, 0.9]
        answers = []
        for kin in (None, shared, shared):
            with SimCell(config, seed=4, kinematics=kin) as c:
                q = c.inverse_kinematics(far, PALM_DOWN)
                answers.append((q, c.forward_kinematics(q)[0]))
                c.kinematics.solve([0.5, -0.3, 1.0], PALM_UP)  # leaves the model elsewhere
        for q, pos in answers[1:]:
            np.testing.assert_array_equal(q, answers[0][0])
            np.testing.assert_array_equal(pos, answers[0][1])
        assert shared.forward_kinematics(np.zeros(7))[0].shape == (3,)  # still open
    finally:
        shared.close()
