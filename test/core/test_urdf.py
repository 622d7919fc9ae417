"""Generated URDF: up to date, loads in PyBullet and yourdfpy, Motoman/Gifu proportions, IK."""

import math
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yourdfpy

from affordance_ros.core.cell.config import SimCellConfig
from affordance_ros.core.cell.geometry import (
    frame_from_axes,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from affordance_ros.core.cell.hand import (
    ARM_JOINT_NAMES,
    HAND_JOINT_NAMES,
    PALM_FRAME,
    TACTILE_ZONES,
)
from affordance_ros.core.cell.urdf import cell_urdf, table_urdf

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
CELL = ROOT / "urdf" / "cell.urdf"
TABLE = ROOT / "urdf" / "table.urdf"


@pytest.fixture(scope="module")
def urdf():
    return yourdfpy.URDF.load(str(CELL), load_meshes=False)


CELL_SEED = 0  # of the module's simulated cell (conftest: cell)


def test_committed_files_are_generated_and_deterministic():
    cfg = SimCellConfig.from_yaml(ROOT / "config" / "sim_cell.yaml")
    assert cell_urdf(cfg) == cell_urdf(SimCellConfig()) == CELL.read_text()
    assert table_urdf(cfg) == TABLE.read_text()


def test_pybullet_loads_joints_and_zones():
    cid = p.connect(p.DIRECT)
    try:
        robot = p.loadURDF(str(CELL), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                           physicsClientId=cid)
        table = p.loadURDF(str(TABLE), [0.75, 0, 0.75], useFixedBase=True, physicsClientId=cid)
        infos = [p.getJointInfo(robot, j, physicsClientId=cid)
                 for j in range(p.getNumJoints(robot, physicsClientId=cid))]
        revolute = {i[1].decode() for i in infos if i[2] == p.JOINT_REVOLUTE}
        assert revolute == set(ARM_JOINT_NAMES) | set(HAND_JOINT_NAMES)
        assert len(revolute) == 23
        links = {i[12].decode() for i in infos}
        assert set(TACTILE_ZONES) <= links and len(TACTILE_ZONES) == 16
        assert {PALM_FRAME, "camera_optical_frame", "table_top"} <= links
        for j, info in enumerate(infos):
            mass = p.getDynamicsInfo(robot, j, physicsClientId=cid)[0]
            assert 0 < mass <= 10, info[12]
        lo, hi = p.getAABB(table, -1, physicsClientId=cid)
        assert hi[2] == pytest.approx(0.75, abs=0.002)
        assert hi[0] - lo[0] == pytest.approx(0.70, abs=0.005)  # 70 cm deep (x)
        assert hi[1] - lo[1] == pytest.approx(1.00, abs=0.005)  # 100 cm wide (y)
    finally:
        p.disconnect(cid)


def test_yourdfpy_model(urdf):
    assert set(urdf.actuated_joint_names) == set(ARM_JOINT_NAMES) | set(HAND_JOINT_NAMES)
    assert set(TACTILE_ZONES) <= set(urdf.link_map)
    assert "thumb_base_link" not in TACTILE_ZONES
    for link in urdf.robot.links:
        if link.inertial is None:
            continue
        m, inertia = link.inertial.mass, np.asarray(link.inertial.inertia)
        ev = np.linalg.eigvalsh(inertia)
        assert m > 0 and np.all(ev > 0), link.name
        assert ev[2] <= ev[0] + ev[1] + 1e-12, link.name  # physical (triangle inequality)


def test_joint_limits_are_motoman_like(urdf):
    for name in ARM_JOINT_NAMES:
        j = urdf.joint_map[name]
        lim = math.degrees(j.limit.upper)
        roll = abs(j.axis[2]) == 1
        assert j.limit.lower == pytest.approx(-j.limit.upper)
        assert (170 <= lim <= 180) if roll else (110 <= lim <= 135), name
        assert 2.0 <= j.limit.velocity <= 3.5 and j.limit.effort > 0
    for name in HAND_JOINT_NAMES:
        j = urdf.joint_map[name]
        assert j.limit.lower == 0 and 1.4 <= j.limit.upper <= 1.6 and j.limit.effort > 0


def fingertip(urdf, finger="middle"):
    tf = urdf.get_transform(f"{finger}_link_3", "base_link")
    box = urdf.link_map[f"{finger}_link_3"].collisions[0].geometry.box.size
    return tf[:3, 3] + tf[:3, 2] * box[2]


def test_reach_and_hand_length(urdf):
    urdf.update_cfg(np.zeros(len(urdf.actuated_joint_names)))  # arm straight up, hand open
    shoulder = urdf.get_transform("arm_link_2", "base_link")[:3, 3]
    tip = fingertip(urdf)
    assert np.linalg.norm(tip - shoulder) == pytest.approx(1.23, abs=0.05)
    wrist = urdf.get_transform("palm", "base_link")[:3, 3]
    assert np.linalg.norm(tip - wrist) == pytest.approx(0.23, abs=0.01)
    assert shoulder[2] - 0.75 == pytest.approx(0.5, abs=0.1)  # table height + 0.4..0.6
    # Straight arm is the longest reach: no configuration gets further.
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, len(urdf.actuated_joint_names))
        urdf.update_cfg(q)
        assert np.linalg.norm(fingertip(urdf) - urdf.get_transform("arm_link_2")[:3, 3]) < 1.24


def test_fist_closes_fingers_towards_palm(urdf):
    names = urdf.actuated_joint_names
    urdf.update_cfg(np.zeros(len(names)))
    palm = urdf.get_transform(PALM_FRAME, "base_link")
    open_tip = np.linalg.inv(palm) @ np.append(fingertip(urdf), 1)
    urdf.update_cfg([1.5 if n in HAND_JOINT_NAMES[4:] else 0.0 for n in names])
    fist_tip = np.linalg.inv(palm) @ np.append(fingertip(urdf), 1)
    assert open_tip[0] > 0.15  # palm_center x points to the fingertips
    assert abs(fist_tip[0]) < 0.08 and 0 < fist_tip[2] < 0.06  # curled in front of the palm


def test_camera_frames_match_the_camera(urdf, cell):
    tf = urdf.get_transform("camera_optical_frame", "base_link")
    pos, orn = cell.camera_pose()
    np.testing.assert_allclose(tf[:3, 3], pos, atol=1e-6)
    np.testing.assert_allclose(tf[:3, :3], quaternion_to_matrix(orn), atol=1e-6)
    # Same frame in PyBullet and yourdfpy for a random arm pose.
    q = np.random.default_rng(1).uniform(-1, 1, 7)
    pb_pos, pb_orn = cell.forward_kinematics(q)
    urdf.update_cfg({n: v for n, v in zip(ARM_JOINT_NAMES, q)})
    tf = urdf.get_transform(PALM_FRAME, "base_link")
    np.testing.assert_allclose(tf[:3, 3], pb_pos, atol=1e-6)
    np.testing.assert_allclose(tf[:3, :3], quaternion_to_matrix(pb_orn), atol=1e-6)


PALM_DOWN = matrix_to_quaternion(frame_from_axes([0, 0, -1], [1, 0, 0]))


@pytest.mark.parametrize(
    "target, orientation",
    [
        ("spot", None),
        ("spot+5cm", PALM_DOWN),  # palm on top of a 5 cm object at the spot
        ((0.55, -0.30, 0.80), None),
        ((0.80, 0.30, 0.85), None),
        ((0.50, 0.25, 0.85), PALM_DOWN),
        ((0.60, 0.0, 0.85), matrix_to_quaternion(frame_from_axes([1, 0, 0], [0, -1, 0]))),
    ],
)
def test_palm_reaches_table_points(cell, target, orientation):
    spot = np.asarray(cell.config.object_spot_xyz)
    if target == "spot":
        target = spot
    elif target == "spot+5cm":
        target = spot + [0, 0, 0.05]
    q = cell.inverse_kinematics(target, orientation)
    pos_err, orn_err = cell.ik_error(q, target, orientation)
    assert pos_err < 0.01 and orn_err < 0.05
    for name, v in zip(ARM_JOINT_NAMES, q):
        lim = cell.joint_limits[name]
        assert lim.lower <= v <= lim.upper
