"""ArmKinematics without the simulator: FK of palm_center, IK accuracy and limits, Jacobian."""

from pathlib import Path

import numpy as np
import pytest

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import (
    frame_from_axes,
    matrix_to_quaternion,
    quaternion_angle,
    quaternion_to_matrix,
)
from affordance_ros.core.cell.hand import ARM_JOINT_NAMES
from affordance_ros.core.cell.kinematics import ArmKinematics
from affordance_ros.core.cell.urdf import cell_urdf
from affordance_ros.core.motion.swing_hand import approach_frame

ROOT = Path(__file__).resolve().parents[2]
PALM_DOWN = matrix_to_quaternion(frame_from_axes([0, 0, -1], [1, 0, 0]))
REST = SimCellConfig().arm.rest_pose


@pytest.fixture(scope="module")
def kin():
    k = ArmKinematics(cell_urdf(SimCellConfig()), rest_pose=REST)
    yield k
    k.close()


def test_loads_text_or_file_with_the_urdf_limits(kin):
    with ArmKinematics(ROOT / "urdf" / "cell.urdf", rest_pose=REST) as from_file:
        q = np.array(REST) + 0.1
        for a, b in zip(kin.forward_kinematics(q), from_file.forward_kinematics(q)):
            np.testing.assert_allclose(a, b, atol=1e-12)
        np.testing.assert_allclose(from_file.lower, kin.lower)
    assert kin.joint_names == ARM_JOINT_NAMES and kin.num_joints == 7
    np.testing.assert_allclose(kin.upper[[0, 1, 3]], np.radians([180, 110, 135]))
    np.testing.assert_allclose(kin.lower, -kin.upper)
    assert np.all(kin.velocity_limits > 2.0)
    with pytest.raises(ValueError, match="lacks link"):
        ArmKinematics(cell_urdf(), tip_link="nope")
    with pytest.raises(FileNotFoundError):
        ArmKinematics("/nonexistent/arm.urdf")


def test_forward_kinematics_of_the_rest_pose_and_palm_axes(kin):
    pos, orn = kin.forward_kinematics(REST)
    np.testing.assert_allclose(pos, [0.55, -0.30, 1.32], atol=0.01)  # config comment
    z = quaternion_to_matrix(orn)[:, 2]
    assert z[2] < -0.95  # palm faces down
    base, _ = kin.forward_kinematics(np.zeros(7), "base_link")
    np.testing.assert_allclose(base, 0, atol=1e-12)
    straight, _ = kin.forward_kinematics(np.zeros(7))
    assert straight[2] > 2.0  # arm straight up


def grid_targets():
    return [(x, y, z) for x in (0.45, 0.6, 0.75, 0.9) for y in (-0.3, 0.0, 0.3)
            for z in (0.8, 1.0, 1.2)]


def test_ik_position_accuracy_over_a_grid(kin):
    errors = []
    for target in grid_targets():
        res = kin.solve(target)
        assert kin.within_limits(res.positions)
        pe, _ = kin.pose_error(res.positions, target)
        assert pe == pytest.approx(res.position_error, abs=1e-9)
        errors.append(pe)
    errors = np.asarray(errors)
    assert errors.max() < 0.01
    assert np.median(errors) < 0.001


@pytest.mark.parametrize("orientation", ["palm_down", "swing"])
def test_ik_with_orientation_over_the_table(kin, orientation):
    orn = PALM_DOWN if orientation == "palm_down" else approach_frame(0.0)[2]
    worst_p, worst_o = 0.0, 0.0
    for x in (0.45, 0.55, 0.65):  # the swing-hand workspace over the table
        for y in (-0.2, 0.0, 0.2):
            for z in (0.805, 0.95):
                res = kin.solve((x, y, z), orn)
                assert kin.within_limits(res.positions)
                pe, oe = kin.pose_error(res.positions, (x, y, z), orn)
                worst_p, worst_o = max(worst_p, pe), max(worst_o, oe)
    assert worst_p < 0.01 and worst_o < 0.05
    assert worst_p < 0.002  # typically sub-millimetre


def test_fk_ik_round_trip(kin):
    rng = np.random.default_rng(4)
    for _ in range(12):
        q = rng.uniform(kin.lower * 0.6, kin.upper * 0.6)
        pos, orn = kin.forward_kinematics(q)
        res = kin.solve(pos, orn, seed_configuration=REST)
        p2, o2 = kin.forward_kinematics(res.positions)
        assert np.linalg.norm(p2 - pos) < 0.002
        assert quaternion_angle(o2, orn) < 0.02
        assert res.ok(0.002, 0.02)


def test_unreachable_target_reports_its_error(kin):
    res = kin.solve((3.0, 0.0, 1.0), restarts=1)
    assert not res.ok() and res.position_error > 1.0
    assert kin.within_limits(res.positions)


def test_jacobian_and_joint_velocities(kin):
    q = np.array(REST) + [0.1, 0.2, -0.1, -0.3, 0.2, 0.1, 0.3]
    jl, ja = kin.jacobian(q)
    eps = 1e-4  # PyBullet link states are single precision
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = eps
        p1, _ = kin.forward_kinematics(q + dq)
        p0, _ = kin.forward_kinematics(q - dq)
        np.testing.assert_allclose((p1 - p0) / (2 * eps), jl[:, k], atol=2e-3)
    v = np.array([0.2, -0.1, 0.05])
    qd = kin.joint_velocities(q, v)
    np.testing.assert_allclose(kin.tip_velocity(q, qd), v, atol=1e-9)
    np.testing.assert_allclose(ja @ qd, 0, atol=1e-9)  # orientation held


def test_track_gives_a_continuous_path(kin):
    orn = approach_frame(0.0)[2]
    start = np.array([0.45, 0.015, 0.805])
    q = kin.solve(start, orn).positions
    path = [q]
    for s in np.linspace(0, 0.2, 41)[1:]:
        res = kin.track(path[-1], start + [s, 0, 0], orn)
        assert res.position_error < 1e-3 and res.orientation_error < 0.01
        path.append(res.positions)
    steps = np.abs(np.diff(path, axis=0)).max()
    assert steps < 0.05  # 5 mm palm steps -> small joint steps, no branch jumps


def test_sim_cell_uses_the_shared_ik():
    from affordance_ros.core.sim.cell import SimCell

    with SimCell(seed=2) as cell:
        assert isinstance(cell.kinematics, ArmKinematics)
        target = np.asarray(cell.config.object_spot_xyz) + [0, 0, 0.1]
        q = cell.inverse_kinematics(target, PALM_DOWN)
        assert cell.ik_error(q, target, PALM_DOWN)[0] < 0.002
        cell.set_arm_configuration(q)
        cell.step(1)
        pos, _ = cell.palm_pose()
        np.testing.assert_allclose(pos, cell.kinematics.forward_kinematics(q)[0], atol=2e-3)
