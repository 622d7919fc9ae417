"""Robot self-filter: URDF collision shapes, link frames from the controller's FK, the mask on
hand-built scenes and on frames rendered by the simulated cell (noise on, seeded).

The simulator's segmentation mask (PyBullet body ids per pixel) is the ground truth of which
pixels see the robot; the filter itself never uses it.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml

from affordance_ros.core.cell.config import CameraConfig
from affordance_ros.core.cell.geometry import frame_from_axes, matrix_to_quaternion
from affordance_ros.core.cell.hand import FIST, JOINT_NAMES, hand_vector
from affordance_ros.core.perception import RangeFeatureExtractor, debug_image
from affordance_ros.core.perception.debug import SELF_MASK_COLOR
from affordance_ros.core.perception.robot_self_filter import RobotSelfFilter
from affordance_ros.core.perception.self_filter import (
    SelfFilter,
    SelfFilterConfig,
    URDFGeometryError,
    parse_collision_shapes,
)
from affordance_ros.core.perception.sync import JointStateHistory
from affordance_ros.core.sim.camera import CameraIntrinsics

ROOT = Path(__file__).resolve().parents[2]
CELL_URDF = ROOT / "urdf" / "cell.urdf"
SPOT = (0.65, 0.0)  # config/sim_cell.yaml object_spot
ROI = ((0.40, -0.50, 0.73), (1.10, 0.50, 1.25))  # config/range_features.yaml roi_world_*
BOX = (0.10, 0.08, 0.12)


def pose_matrix(position):
    t = np.eye(4)
    t[:3, 3] = position
    return t


# ----------------------------------------------------------------------------- URDF parsing


def test_cell_urdf_shapes_match_its_collision_elements():
    body = parse_collision_shapes(CELL_URDF)
    assert body.root_link == "base_link" and body.warnings == []
    kinds = [s.kind for s in body.shapes]
    assert kinds.count("cylinder") == 8 and kinds.count("box") == 17  # bar + 7 arm links; hand
    palm = next(s for s in body.shapes if s.link == "palm")
    assert palm.half_extents == pytest.approx((0.015, 0.044, 0.05))
    assert palm.origin[:3, 3] == pytest.approx([0, 0, 0.05])
    # the same from the XML text
    assert len(parse_collision_shapes(CELL_URDF.read_text()).shapes) == 25


def _stl(path: Path, vertices):
    tris = np.asarray(vertices, np.float32).reshape(-1, 3, 3)
    with path.open("wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(tris)))
        for t in tris:
            f.write(struct.pack("<3f", 0, 0, 1) + t.tobytes() + b"\0\0")


def test_spheres_meshes_origins_and_skipped_elements(tmp_path):
    _stl(tmp_path / "part.stl", [[0, 0, 0], [0.2, 0, 0], [0, 0.1, 0.3]])
    (tmp_path / "part.obj").write_text("v -1 -1 -1\nv 1 2 3\nf 1 2 1\n")
    urdf = tmp_path / "r.urdf"
    urdf.write_text("""<robot name="r">
      <link name="a"><collision><origin xyz="0 0 1" rpy="0 0 1.5707963"/>
        <geometry><sphere radius="0.1"/></geometry></collision></link>
      <link name="b"><collision><geometry><mesh filename="part.stl" scale="2 2 2"/></geometry>
        </collision><collision><geometry><mesh filename="package://x/y.stl"/></geometry>
        </collision><collision><geometry><capsule radius="1" length="2"/></geometry>
        </collision></link>
      <link name="c"><collision><geometry><mesh filename="part.obj"/></geometry></collision>
      </link>
      <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="k" type="fixed"><parent link="a"/><child link="c"/></joint>
    </robot>""")
    body = parse_collision_shapes(urdf)
    assert body.root_link == "a" and [s.link for s in body.shapes] == ["a", "b", "c"]
    sphere, stl, obj = body.shapes
    assert sphere.kind == "sphere" and sphere.half_extents == (0.1, 0.1, 0.1)
    assert sphere.origin[:3, 3] == pytest.approx([0, 0, 1])
    assert sphere.origin[:3, 0] == pytest.approx([0, 1, 0], abs=1e-6)  # yaw 90 deg
    # meshes: the box around the scaled vertices, centred on them
    assert stl.kind == "box" and stl.half_extents == pytest.approx((0.2, 0.1, 0.3))
    assert stl.origin[:3, 3] == pytest.approx([0.2, 0.1, 0.3])
    assert obj.half_extents == pytest.approx((1, 1.5, 2)) and obj.origin[:3, 3] == \
        pytest.approx([0, 0.5, 1])
    assert len(body.warnings) == 2
    assert "package://x/y.stl" in body.warnings[0] and "capsule" in body.warnings[1]
    resolved = parse_collision_shapes(urdf, resolve_package=lambda uri: tmp_path / "part.stl")
    assert len(resolved.shapes) == 4 and len(resolved.warnings) == 1


@pytest.mark.parametrize("text, message", [
    ("<robot name='r'><link name='a'/>", "not valid XML"),
    ("<robot name='r'><link name='a'><visual><geometry><box size='1 1 1'/></geometry>"
     "</visual></link></robot>", "no usable collision geometry"),
    ("<robot name='r'><link name='a'><collision><geometry><box size='1 1'/></geometry>"
     "</collision></link></robot>", "box size: needs 3 finite numbers"),
    ("<sdf/>", "not <robot>"),
])
def test_unusable_urdfs_raise_a_specific_error(text, message):
    with pytest.raises(URDFGeometryError, match=message):
        parse_collision_shapes(text)


def test_config_and_yaml_agree():
    with pytest.raises(ValueError, match="padding must be >= 0"):
        SelfFilterConfig(padding=-0.01)
    params = yaml.safe_load((ROOT / "config" / "range_features.yaml").read_text())[
        "range_features"]["ros__parameters"]
    defaults = SelfFilterConfig()
    assert params["self_filter"] is True and params["robot_description"] == ""
    assert params["self_filter_padding"] == defaults.padding
    assert params["self_filter_depth_margin"] == defaults.depth_margin


# ----------------------------------------------------------------------------- hand-built scenes

INTR = CameraIntrinsics.from_config(CameraConfig())


def _plane_scene(depth_m, shape_z, kind="box", half=(0.05, 0.05, 0.05), config=None):
    """Camera at the origin looking along +z (identity pose) at a wall `depth_m` away; one
    shape centred on the optical axis at z = shape_z. Returns (depth image of the wall
    everywhere, the filter's SelfMask)."""
    from affordance_ros.core.perception.self_filter import LinkShape

    shape = LinkShape("link", kind, half, np.eye(4))
    f = SelfFilter([shape], config or SelfFilterConfig(padding=0.01, depth_margin=0.01))
    depth = np.full((INTR.height, INTR.width), depth_m, np.float32)
    frames = {"link": pose_matrix([0, 0, shape_z])}
    return depth, f, frames


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_only_returns_on_the_inflated_shape_are_masked(kind):
    depth, f, frames = _plane_scene(1.5, 1.0, kind)
    pose = (np.zeros(3), np.array([0, 0, 0, 1.0]))
    # the wall 45 cm behind the shape is seen "through" its silhouette: nothing masked
    behind = f.mask(depth, INTR, pose, frames)
    assert behind.silhouette.sum() > 500 and not behind.mask.any()
    # returns at z = 0.95 (the front face at 0.95): masked where the wall, moved back by the
    # depth margin, cuts the shape inflated by the padding (half size 0.06)
    depth[:] = 0.95
    front = f.mask(depth, INTR, pose, frames)
    area = {"box": 0.12 ** 2, "cylinder": np.pi * 0.06 ** 2,  # the cylinder's axis is z
            "sphere": np.pi * (0.06 ** 2 - 0.04 ** 2)}[kind]
    expected = area * (INTR.fx / 0.95) ** 2
    assert 0.85 * expected < front.mask.sum() < 1.15 * expected
    assert not (front.mask & ~front.silhouette).any()
    # in front of the shape by more than padding + depth margin: kept
    depth[:] = 0.92
    assert not f.mask(depth, INTR, pose, frames).mask.any()
    depth[:] = np.nan  # no return stays no return, nothing to mask
    assert not f.mask(depth, INTR, pose, frames).mask.any()


def test_region_culling_and_shapes_behind_the_camera():
    depth, f, frames = _plane_scene(0.95, 1.0)
    pose = (np.zeros(3), np.array([0, 0, 0, 1.0]))
    assert f.mask(depth, INTR, pose, frames, region=([-1, -1, 0], [1, 1, 2])).mask.any()
    assert not f.mask(depth, INTR, pose, frames, region=([-1, -1, 2], [1, 1, 3])).mask.any()
    behind = {"link": pose_matrix([0, 0, -1.0])}
    assert not f.mask(depth, INTR, pose, behind).silhouette.any()
    with pytest.raises(Exception, match="no frame for links"):
        f.mask(depth, INTR, pose, {})


# ----------------------------------------------------------------------------- the cell


CELL_SEED = 31  # of the module's simulated cell (conftest: cell)


@pytest.fixture(scope="module")
def body():
    b = RobotSelfFilter(CELL_URDF)
    yield b
    b.close()


@pytest.mark.sim
def test_link_frames_equal_the_simulated_robot(cell, body):
    rng = np.random.default_rng(4)
    for _ in range(3):
        lo = np.array([cell.joint_limits[n].lower for n in JOINT_NAMES])
        hi = np.array([cell.joint_limits[n].upper for n in JOINT_NAMES])
        q = rng.uniform(lo, hi)
        cell.set_joint_configuration(JOINT_NAMES, q)
        frames = body.link_frames(dict(zip(JOINT_NAMES, q)))
        # the root's frame is the world's (SimCell.link_pose reports its inertial frame)
        assert np.array_equal(frames["base_link"], np.eye(4))
        for link in ("arm_link_3", "palm", "index_link_3", "thumb_link_3"):
            pos, orn = cell.link_pose(link)
            r = p.getMatrixFromQuaternion(orn)
            assert frames[link][:3, 3] == pytest.approx(pos, abs=1e-6), link
            assert frames[link][:3, :3].ravel() == pytest.approx(r, abs=1e-6), link
    # the FK model's palm agrees with the controller's forward_kinematics after link_frames
    arm = q[:7]
    assert body.kinematics.forward_kinematics(arm)[0] == pytest.approx(cell.palm_pose()[0])
    with pytest.raises(ValueError, match="none of the joint names"):
        body.link_frames({"wheel": 1.0})


def _segmentation(cell, img):
    c = cell.camera
    seg = p.getCameraImage(c.config.width, c.config.height,
                           viewMatrix=c.view_matrix(p, img.position, img.orientation),
                           projectionMatrix=c.projection_matrix(p),
                           renderer=p.ER_TINY_RENDERER, shadow=0,
                           physicsClientId=cell.client)[4]
    return np.reshape(np.asarray(seg), (c.config.height, c.config.width)) & ((1 << 24) - 1)


PALM_TOWARDS_Y = matrix_to_quaternion(frame_from_axes([0, -1, 0], [0, 0, -1]))
PALM_DOWN = matrix_to_quaternion(frame_from_axes([0, 0, -1], [1, 0, 0]))


def scene(cell, palm=None, orientation=None, hand=None, obj=True, noise_seed=0):
    """Box at the spot (or none), the arm teleported so that the palm is at `palm`, one noisy
    frame. Returns (image, joint positions by name, segmentation)."""
    cell.reset()
    if obj:
        cell.spawn_object("box", BOX, position=SPOT, orientation=[0, 0, 0, 1])
        cell.step(120)
    if palm is not None:
        q = cell.inverse_kinematics(palm, orientation)
        assert cell.ik_error(q, palm, orientation)[0] < 0.01
        cell.set_arm_configuration(q)
    if hand is not None:
        cell.set_joint_configuration(cell.hand_joint_names, hand)
    cell.camera.rng = np.random.default_rng(noise_seed)
    img = cell.render_camera(noise=True)
    js = cell.joint_state()
    return img, dict(zip(js.names, js.positions)), _segmentation(cell, img)


ARM_POSES = {  # palm positions in the camera's view of the table
    "beside the box": ((0.65, 0.17, 0.95), PALM_TOWARDS_Y, None),
    "above the box, fist": ((0.62, 0.0, 1.02), PALM_DOWN, hand_vector(FIST)),
    "over the table's far half": ((0.85, -0.15, 0.95), PALM_DOWN, None),
}


@pytest.mark.sim
@pytest.mark.parametrize("name", list(ARM_POSES))
def test_mask_covers_the_rendered_robot(cell, body, name):
    palm, orn, hand = ARM_POSES[name]
    img, positions, seg = scene(cell, palm, orn, hand)
    m = body.mask(img.depth, img.intrinsics, (img.position, img.orientation), positions)
    # ground truth: pixels of the robot's body with a return that perception would use
    usable = np.isfinite(img.depth) & (img.confidence >= 0.15)
    robot = (seg == cell.robot) & usable
    masked = m.mask & usable
    iou = (masked & robot).sum() / (masked | robot).sum()
    assert robot.sum() > 500 and iou >= 0.9, (name, iou)
    # not a pixel of the box beside or under the hand; of the table below the fingers (5 cm,
    # noise sigma 1-2 cm) a few at the silhouette's edge
    assert not (m.mask & (seg == cell.object_ids[0])).any()
    assert (masked & (seg != cell.robot)).sum() <= 0.02 * masked.sum()


@pytest.mark.sim
def test_object_behind_the_hand_is_kept_where_seen(cell, body):
    extractor = RangeFeatureExtractor()
    pose_img, _, _ = scene(cell)
    pose = (pose_img.position, pose_img.orientation)
    # the fist 15 cm above the box, between it and the camera: it hides part of the box
    img, positions, seg = scene(cell, (0.66, 0.0, 1.0), PALM_DOWN, hand_vector(FIST))
    m = body.mask(img.depth, img.intrinsics, pose, positions, ROI)
    usable = np.isfinite(img.depth) & (img.confidence >= 0.15)
    box_id = cell.object_ids[0]
    box_px = (seg == box_id) & usable
    assert box_px.sum() > 40
    near_hand = box_px & m.silhouette  # box pixels seen inside the hand's projected hull
    assert near_hand.sum() > 10 and not (m.mask & box_px).any()
    res = extractor.process(img.depth, img.confidence, img.intrinsics, pose, m.mask)
    unfiltered = extractor.process(img.depth, img.confidence, img.intrinsics, pose)
    assert len(unfiltered.objects) == 2  # the fist is an object without the filter
    (obj,) = res.objects
    truth = cell.object_ground_truth()[0].position
    assert abs(obj.position_world[0] - truth[0]) < 0.03 and abs(obj.position_world[1]) < 0.03
    # the debug image shows the masked pixels in their own colour
    dbg = debug_image(res)
    assert (dbg[m.mask] == SELF_MASK_COLOR).all() and not (dbg[~m.mask] ==
                                                            SELF_MASK_COLOR).all(axis=1).any()


@pytest.mark.sim
def test_hand_beside_the_box_leaves_exactly_the_box(cell, body):
    extractor = RangeFeatureExtractor()
    img0, positions0, _ = scene(cell)  # arm at rest, out of the table region
    pose = (img0.position, img0.orientation)
    m0 = body.mask(img0.depth, img0.intrinsics, pose, positions0, ROI)
    (ref,) = extractor.process(img0.depth, img0.confidence, img0.intrinsics, pose,
                               m0.mask).objects
    plain = extractor.process(img0.depth, img0.confidence, img0.intrinsics, pose).objects
    assert np.array_equal(plain[0].features, ref.features)  # nothing masked at rest
    palm, orn, _ = ARM_POSES["beside the box"]
    img, positions, _ = scene(cell, palm, orn)
    m = body.mask(img.depth, img.intrinsics, pose, positions, ROI)
    assert len(extractor.process(img.depth, img.confidence, img.intrinsics, pose).objects) == 2
    (obj,) = extractor.process(img.depth, img.confidence, img.intrinsics, pose, m.mask).objects
    assert np.linalg.norm(obj.position_world - ref.position_world) < 0.01


def test_self_mask_must_match_the_image():
    from affordance_ros.core.perception import PerceptionInputError

    depth = np.ones((10, 12), np.float32)
    with pytest.raises(PerceptionInputError, match="self mask shape"):
        RangeFeatureExtractor().process(depth, depth, (10, 10, 6, 5), None,
                                        np.zeros((5, 5), bool))


# ----------------------------------------------------------------------------- joint states


def test_joint_state_history_nearest_and_bounds():
    h = JointStateHistory(duration=1.0)
    assert h.nearest(1.0) is None and h.newest is None
    for t in (0.0, 0.1, 0.3, 0.2):  # out of order
        h.add(t, ["a", "b"], [t, -t])
    assert h.newest == 0.3 and len(h) == 4
    offset, sample = h.nearest(0.24)
    assert offset == pytest.approx(-0.04) and sample == {"a": 0.2, "b": -0.2}
    assert h.nearest(5.0)[0] == pytest.approx(-4.7)
    h.add(1.25, ["a"], [1.0])  # older than 1 s before the newest are forgotten
    assert len(h) == 2 and h.nearest(0.0)[0] == pytest.approx(0.3)
    with pytest.raises(ValueError, match="2 names but 1 positions"):
        h.add(2.0, ["a", "b"], [1.0])
    with pytest.raises(ValueError, match="non-finite positions for \\['b'\\]"):
        h.add(2.0, ["a", "b"], [1.0, float("nan")])
    with pytest.raises(ValueError, match="names repeat"):
        h.add(2.0, ["a", "a"], [1.0, 2.0])
    assert h.newest == 1.25
    h.add(1.3, ["b"], [5.0])  # a message of some joints: the others carried over
    assert h.nearest(1.3)[1] == {"a": 1.0, "b": 5.0}


def test_joint_state_payloads_are_decoded_on_lookup():
    decoded = []

    def decode(payload):
        decoded.append(payload)
        return payload

    h = JointStateHistory(duration=1.0, decode=decode)
    for k in range(100):
        h.add_raw(k * 0.01, (["a", "b"], [k, -k]))
    h.add_raw(0.995, (["a", "b"], [1.0]))  # unusable: dropped when a lookup meets it
    assert decoded == []
    assert h.nearest(0.5) == (pytest.approx(0.0), {"a": 50.0, "b": -50.0})
    assert len(decoded) <= 3  # the nearest and the one before it, not the 100
    offset, sample = h.nearest(1.0)
    assert sample == {"a": 99.0, "b": -99.0} and offset == pytest.approx(-0.01)
    assert h.errors == ["joint state has 2 names but 1 positions"] and len(h) == 100
    with pytest.raises(ValueError, match="needs a decode"):
        JointStateHistory().add_raw(0.0, b"")


def test_joint_states_are_interpolated_between_close_samples():
    h = JointStateHistory()
    h.add(1.0, ["a", "b"], [0.0, 1.0])
    h.add(1.05, ["a", "b"], [1.0, 0.0])
    h.add(1.5, ["a", "b"], [3.0, 0.0])
    assert h.interpolate(1.04, max_gap=0.1) == pytest.approx({"a": 0.8, "b": 0.2})
    assert h.interpolate(1.0, max_gap=0.1) == {"a": 0.0, "b": 1.0}
    assert h.interpolate(1.2, max_gap=0.1) is None  # 0.45 s apart: use nearest
    assert h.interpolate(0.9, max_gap=1.0) is None and h.interpolate(1.6, max_gap=1.0) is None
    h.add(1.6, ["a"], [3.0])  # different joints on each side
    assert h.interpolate(1.55, max_gap=1.0) is None


def test_standin_scene_with_the_arm_over_the_box_masks_none_of_it(body):
    """The stand-in camera renders no arm: the hand's silhouette covers part of the box, but
    the measured depth there is the box's, 8+ cm from the hand, so nothing is masked."""
    from affordance_ros.core.cell.hand import ARM_JOINT_NAMES
    from affordance_ros.core.drivers.standin import ObjectTable, SyntheticRangeCamera, camera_pose

    cam = SyntheticRangeCamera()
    box = ObjectTable().place("box", (0.12, 0.1, 0.15), position=SPOT)
    depth, _ = cam.render([box], noise=True)
    empty, _ = cam.render([], noise=False)
    sol = body.kinematics.solve([0.65, 0.0, 0.98], [1.0, 0.0, 0.0, 0.0])  # palm down
    assert sol.ok(0.005, 0.05)
    m = body.mask(depth, cam.intrinsics, camera_pose(cam.config),
                  dict(zip(ARM_JOINT_NAMES, sol.positions)))
    box_px = np.abs(depth - empty) > 0.05  # the box, and the table it hides
    assert (m.silhouette & box_px).sum() > 200  # of ~1000 box pixels
    assert not m.mask.any()
