"""Range-image perception on scenes rendered by the simulated cell (noise on, seeded).

Ground truth comes from SimCell.object_ground_truth() (world frame); the camera pose from
SimCell.camera_pose() transforms between the perception's camera frame and the world.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from affordance_ros.core.cell.geometry import (
    matrix_to_quaternion,
    quaternion_to_matrix,
    rot_x,
    rot_z,
)
from affordance_ros.core.perception import (
    FEATURE_LENGTH,
    RangeFeatureExtractor,
    RangeFeaturesConfig,
    debug_image,
    surface_permutations,
)

pytestmark = pytest.mark.sim

SPOT = (0.65, 0.0)  # config/sim_cell.yaml object_spot


CELL_SEED = 21  # of the module's simulated cell (conftest: cell)


@pytest.fixture(scope="module")
def extractor():
    return RangeFeatureExtractor()


def _yaw(deg):
    return matrix_to_quaternion(rot_z(math.radians(deg)))


def _lying(deg):
    return matrix_to_quaternion(rot_z(math.radians(deg)) @ rot_x(math.pi / 2))


def perceive(cell, extractor, objects, noise_seed=0, pose=True):
    """Spawn `objects` = [(shape, dims, (x, y), quaternion)], render one noisy frame (noise
    seeded per scene, so tests do not depend on their order) and process it."""
    cell.remove_objects()
    for shape, dims, xy, orn in objects:
        cell.spawn_object(shape, dims, position=xy, orientation=orn)
    cell.camera.rng = np.random.default_rng(noise_seed)
    img = cell.render_camera(noise=True)
    res = extractor.process(img.depth, img.confidence, img.intrinsics,
                            cell.camera_pose() if pose else None)
    return img, res, cell.object_ground_truth()


def _camera_rotation(cell):
    return quaternion_to_matrix(cell.camera_pose()[1])  # world <- optical


def _match(found, truths):
    """Greedy nearest matching of perceived objects to ground truth -> [(obj, gt, err)]."""
    pairs = sorted(((float(np.linalg.norm(o.position_world - g.position)), i, j)
                    for i, o in enumerate(found) for j, g in enumerate(truths)))
    used_o, used_g, out = set(), set(), []
    for err, i, j in pairs:
        if i not in used_o and j not in used_g:
            used_o.add(i)
            used_g.add(j)
            out.append((found[i], truths[j], err))
    return out


# ----------------------------------------------------------------------------- centres

BOXES = [  # (dims x, y, z [m], yaw [deg], (x, y) on the table)
    ((0.08, 0.08, 0.08), 0, SPOT),
    ((0.10, 0.08, 0.12), 20, (0.80, 0.25)),
    ((0.12, 0.10, 0.08), 30, (0.55, -0.30)),
    ((0.16, 0.12, 0.10), 60, (0.90, -0.20)),
    ((0.20, 0.16, 0.14), 35, SPOT),
    ((0.20, 0.10, 0.20), 80, (0.60, 0.30)),
    ((0.30, 0.25, 0.20), 15, (0.75, 0.10)),
]


@pytest.mark.parametrize("dims, yaw, xy", BOXES)
def test_box_centre_within_2cm(cell, extractor, dims, yaw, xy):
    _, res, gts = perceive(cell, extractor, [("box", dims, xy, _yaw(yaw))])
    assert len(res.objects) == 1
    obj = res.objects[0]
    err = np.linalg.norm(obj.position_world - gts[0].position)
    assert err < 0.02, f"centre off by {100 * err:.1f} cm"
    # the feature vector holds the camera-frame centre
    pos, _ = cell.camera_pose()
    assert np.allclose(_camera_rotation(cell) @ obj.features[1:4] + pos, obj.position_world)
    assert obj.visibility == 1.0 and 1 <= len(obj.surfaces) <= 3


ROUND = [
    ("sphere", (0.08,), SPOT, _yaw(0)),
    ("sphere", (0.14,), (0.85, 0.30), _yaw(0)),
    ("sphere", (0.24,), (0.60, -0.25), _yaw(0)),
    ("cylinder", (0.10, 0.20), (0.90, -0.15), _yaw(0)),
    ("cylinder", (0.20, 0.10), SPOT, _yaw(0)),
    ("cylinder", (0.10, 0.25), (0.70, 0.20), _lying(30)),
    ("cylinder", (0.16, 0.30), (0.60, -0.10), _lying(-70)),
]


@pytest.mark.parametrize("shape, dims, xy, orn", ROUND)
def test_spheres_and_cylinders_centre_within_2cm(cell, extractor, shape, dims, xy, orn):
    _, res, gts = perceive(cell, extractor, [(shape, dims, xy, orn)])
    assert len(res.objects) == 1
    err = np.linalg.norm(res.objects[0].position_world - gts[0].position)
    assert err < 0.02, f"{shape} {dims}: centre off by {100 * err:.1f} cm"


def test_visible_points_centroid_is_biased_towards_the_camera(cell):
    """Why the default centre is not the centroid of the visible points (the issue's note)."""
    ex = RangeFeatureExtractor(RangeFeaturesConfig(centre_method="centroid"))
    _, res, gts = perceive(cell, ex, [("box", (0.2, 0.16, 0.14), SPOT, _yaw(35))])
    cam = cell.camera_pose()[0]
    to_cam = (cam - gts[0].position) / np.linalg.norm(cam - gts[0].position)
    bias = (res.objects[0].position_world - gts[0].position) @ to_cam
    assert bias > 0.03  # several cm: only the near half of the box is seen


# ----------------------------------------------------------------------------- surfaces

THREE_FACE_BOXES = [  # yawed so that the camera sees the top and two sides
    ((0.20, 0.16, 0.14), 35, SPOT),
    ((0.16, 0.128, 0.112), 35, (0.80, 0.25)),
    ((0.30, 0.24, 0.21), 55, (0.55, -0.30)),
]


def _visible_faces(gt, cam_pos, min_cos=0.3):
    """Box faces facing the camera: (outward normal, edge a, length a, edge b, length b)."""
    r = quaternion_to_matrix(gt.orientation)
    faces = []
    for ax in range(3):
        for sign in (1.0, -1.0):
            n = sign * r[:, ax]
            centre = gt.position + n * gt.dimensions[ax] / 2
            to_cam = (cam_pos - centre) / np.linalg.norm(cam_pos - centre)
            if n @ to_cam > min_cos:
                a, b = (k for k in range(3) if k != ax)
                faces.append((n, r[:, a], gt.dimensions[a], r[:, b], gt.dimensions[b]))
    return faces


def _angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(float(np.clip(c, -1.0, 1.0))))


@pytest.mark.parametrize("dims, yaw, xy", THREE_FACE_BOXES)
def test_box_seen_on_three_faces_gives_three_true_surfaces(cell, extractor, dims, yaw, xy):
    _, res, gts = perceive(cell, extractor, [("box", dims, xy, _yaw(yaw))])
    assert len(res.objects) == 1
    obj, gt = res.objects[0], gts[0]
    cam_pos = cell.camera_pose()[0]
    r_wc = _camera_rotation(cell)
    faces = _visible_faces(gt, cam_pos)
    assert len(faces) == 3 and len(obj.surfaces) == 3
    assert any(f[0][2] > 0.99 for f in faces)  # the top is one of them
    used = set()
    for n_w, edge_a, len_a, edge_b, len_b in faces:
        n_c = r_wc.T @ n_w  # true face normal in the camera frame
        k = int(np.argmax([s.normal_mean @ n_c for s in obj.surfaces]))
        assert k not in used
        used.add(k)
        s = obj.surfaces[k]
        assert _angle_deg(s.normal_mean, n_c) < 10.0
        # w is measured along the in-plane axis closest to the camera's x axis
        x = np.array([1.0, 0.0, 0.0])
        e_w = x - (x @ n_c) * n_c
        e_w /= np.linalg.norm(e_w)
        a_c, b_c = r_wc.T @ edge_a, r_wc.T @ edge_b
        w_true, h_true = (len_a, len_b) if abs(a_c @ e_w) >= abs(b_c @ e_w) else (len_b, len_a)
        assert abs(s.w - w_true) < 0.02, f"w {s.w:.3f} vs {w_true:.3f}"
        assert abs(s.h - h_true) < 0.02, f"h {s.h:.3f} vs {h_true:.3f}"
    # surfaces are ordered by pixel count, and the feature vector holds them in that order
    areas = [s.a for s in obj.surfaces]
    assert areas == sorted(areas, reverse=True)
    for k, s in enumerate(obj.surfaces):
        block = obj.features[4 + 9 * k:13 + 9 * k]
        assert block[0] == s.a and np.allclose(block[3:6], s.normal_mean)
        assert np.linalg.norm(block[3:6]) == pytest.approx(1.0)
    perms = surface_permutations(obj.features)
    assert perms.shape == (6, FEATURE_LENGTH)


def test_box_seen_on_two_faces_gives_two_surfaces(cell, extractor):
    """Front-on (yaw 0) only the top and the front face are seen; the band of normals blended
    across their edge must not become a third surface."""
    _, res, gts = perceive(cell, extractor, [("box", (0.2, 0.16, 0.14), SPOT, _yaw(0))])
    obj = res.objects[0]
    faces = _visible_faces(gts[0], cell.camera_pose()[0])
    assert len(faces) == 2 and len(obj.surfaces) == 2
    r_wc = _camera_rotation(cell)
    for n_w, *_ in faces:
        assert min(_angle_deg(s.normal_mean, r_wc.T @ n_w) for s in obj.surfaces) < 10.0
    assert np.all(obj.features[4 + 18:] == 0.0)
    assert surface_permutations(obj.features).shape == (2, FEATURE_LENGTH)


def _spread(surface):
    return float(np.linalg.norm(surface.normal_std))


def test_sphere_normals_spread_more_than_a_box_face(cell, extractor):
    _, box, _ = perceive(cell, extractor, [("box", (0.24, 0.2, 0.16), SPOT, _yaw(35))])
    _, ball, _ = perceive(cell, extractor, [("sphere", (0.24,), SPOT, _yaw(0))])
    face = box.objects[0].surfaces[0]  # the largest face: the top
    assert face.normal_mean @ (_camera_rotation(cell).T @ [0, 0, 1]) > 0.98
    surfaces = ball.objects[0].surfaces
    sphere = sum(s.a * _spread(s) for s in surfaces) / sum(s.a for s in surfaces)
    # box faces are not 0: 1 cm depth noise and normals blended across the edges (measured
    # |sigma| ~0.22 here, ~0.16 without noise); a 24 cm sphere's three surfaces ~0.30-0.40
    assert len(surfaces) == 3
    assert sphere > 1.3 * _spread(face), ([_spread(s) for s in surfaces], _spread(face))


# ----------------------------------------------------------------------------- scenes


SEVERAL = [
    ("box", (0.12, 0.10, 0.10), (0.55, -0.30), _yaw(20)),
    ("sphere", (0.14,), (0.85, 0.30), _yaw(0)),
    ("cylinder", (0.10, 0.20), (0.90, -0.15), _yaw(0)),
    ("box", (0.20, 0.15, 0.10), (0.55, 0.20), _yaw(45)),
    ("cylinder", (0.10, 0.25), (0.75, 0.05), _lying(60)),
]


@pytest.mark.parametrize("n", [2, 3, 5])
def test_several_objects_are_counted_and_located(cell, extractor, n):
    _, res, gts = perceive(cell, extractor, SEVERAL[:n], noise_seed=n)
    assert len(gts) == n and len(res.objects) == n
    matches = _match(res.objects, gts)
    assert len(matches) == n
    for _obj, gt, err in matches:
        assert err < 0.02, f"{gt.shape} {gt.dimensions}: {100 * err:.1f} cm"
    sizes = [o.pixel_count for o in res.objects]
    assert sizes == sorted(sizes, reverse=True)
    assert [o.id for o in res.objects] == list(range(1, n + 1))
    assert set(np.unique(res.labels)) == set(range(n + 1))
    img = debug_image(res)
    assert img.shape == res.labels.shape + (3,) and img.dtype == np.uint8
    assert len({tuple(img[res.labels == o.id][0]) for o in res.objects}) == n


def test_partly_occluded_object_is_still_separate(cell, extractor):
    front = ("box", (0.12, 0.12, 0.20), (0.74, 0.0), _yaw(0))
    back = ("box", (0.16, 0.20, 0.30), (0.55, 0.05), _yaw(0))  # 5 cm behind it, taller
    _, alone, _ = perceive(cell, extractor, [back])
    _, res, gts = perceive(cell, extractor, [front, back])
    # the occlusion is real: the back box loses a good part of its pixels
    assert len(alone.objects) == 1 and len(res.objects) == 2
    matches = {gt.dimensions: (obj, err) for obj, gt, err in _match(res.objects, gts)}
    back_obj, back_err = matches[back[1]]
    front_obj, front_err = matches[front[1]]
    assert back_obj.pixel_count < 0.85 * alone.objects[0].pixel_count
    assert front_err < 0.02
    assert back_err < 0.02  # its top is still seen whole
    assert np.all(res.labels[res.labels == front_obj.id] != back_obj.id)


def test_empty_table_gives_visibility_zero(cell, extractor):
    _, res, gts = perceive(cell, extractor, [])
    assert gts == [] and res.objects == [] and not res.visible
    assert np.all(res.primary_features() == 0.0)
    assert res.table_mask.sum() > 5000  # the table is there, and classified as table
    assert not res.labels.any()


def test_without_camera_pose_the_fitted_table_gives_the_same_objects(cell, extractor):
    objs = SEVERAL[:3]
    _, with_pose, _ = perceive(cell, extractor, objs, noise_seed=7)
    _, no_pose, _ = perceive(cell, extractor, objs, noise_seed=7, pose=False)
    assert len(no_pose.objects) == len(with_pose.objects) == 3
    for a, b in zip(with_pose.objects, no_pose.objects):
        assert np.linalg.norm(a.position - b.position) < 0.01
        assert abs(a.pixel_count - b.pixel_count) <= 0.05 * a.pixel_count
        # the largest surface is found in both (small ones may differ by a few border
        # pixels, and near-equal ones may swap places)
        assert min(_angle_deg(a.surfaces[0].normal_mean, s.normal_mean)
                   for s in b.surfaces) < 5.0
        assert b.position_world is None


def test_same_frame_same_features(cell, extractor):
    img, res, _ = perceive(cell, extractor, SEVERAL[:2], noise_seed=3)
    again = RangeFeatureExtractor().process(img.depth, img.confidence, img.intrinsics,
                                            cell.camera_pose())
    assert len(res.objects) == len(again.objects) == 2
    for a, b in zip(res.objects, again.objects):
        assert np.array_equal(a.features, b.features)
    _, res2, _ = perceive(cell, extractor, SEVERAL[:2], noise_seed=3)  # same seeded noise
    assert all(np.array_equal(a.features, b.features) for a, b in zip(res.objects,
                                                                      res2.objects))
