"""SR-4000-like range camera: intrinsics, metric z-depth, NaN for no return, confidence."""

import math

import numpy as np
import pybullet as p
import pytest

from affordance_ros.core.cell.config import CameraConfig
from affordance_ros.core.cell.geometry import look_at_optical, matrix_to_quaternion
from affordance_ros.core.sim.camera import (
    CameraIntrinsics,
    RangeCamera,
    depth_confidence,
    project_points,
)

pytestmark = pytest.mark.sim


@pytest.fixture
def wall_client():
    """Bare world: a 4 x 4 m wall whose front face is the plane x = 0."""
    cid = p.connect(p.DIRECT)
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.05, 2, 2], physicsClientId=cid)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.05, 2, 2], physicsClientId=cid)
    p.createMultiBody(0, col, vis, [-0.05, 0, 0], physicsClientId=cid)
    yield cid
    p.disconnect(cid)


CELL_SEED = 7  # of the module's simulated cell (conftest: cell)


def facing(position, target):
    return np.asarray(position, float), matrix_to_quaternion(look_at_optical(position, target))


def test_intrinsics_match_sr4000():
    k = CameraIntrinsics.from_config(CameraConfig())
    assert (k.width, k.height) == (176, 144)
    assert k.fx == k.fy
    assert math.degrees(k.hfov) == pytest.approx(176 * 0.23)
    assert math.degrees(k.vfov) == pytest.approx(144 * 0.23, abs=0.6)
    # Angular size of the centre pixel ~ 0.23 deg (0.23 is the mean over the FOV).
    assert math.degrees(2 * math.atan(0.5 / k.fx)) == pytest.approx(0.23, rel=0.05)
    assert (k.cx, k.cy) == (88.0, 71.0)  # TinyRenderer's principal point (see camera.py)


def test_plane_depth_is_metric(wall_client):
    cam = RangeCamera(CameraConfig(), np.random.default_rng(0))
    pos, orn = facing([1.5, 0, 0], [0, 0, 0])  # looking at the wall head-on from 1.5 m
    img = cam.render(wall_client, pos, orn, stamp=3.25)
    assert img.depth.shape == (144, 176) and img.depth.dtype == np.float32
    assert img.confidence.dtype == np.float32 and img.stamp == 3.25
    assert not np.any(np.isnan(img.depth))
    err = img.depth - 1.5  # z-depth of a fronto-parallel plane is constant
    assert abs(float(np.mean(err))) < 0.005
    assert 0.008 < float(np.std(err)) < 0.013  # sigma = 1 cm (x a little for conf < 1)
    clean = cam.render(wall_client, pos, orn, noise=False)
    assert float(np.max(np.abs(clean.depth - 1.5))) < 0.002
    assert float(np.min(clean.confidence)) > 0.8


def test_tilted_plane_back_projects_onto_the_plane(wall_client):
    cam = RangeCamera(CameraConfig())
    pos, orn = facing([1.2, 0.4, 0.3], [0, -0.1, 0])  # oblique view
    img = cam.render(wall_client, pos, orn, noise=False)
    pts = img.points_world()
    valid = ~np.isnan(img.depth)
    assert valid.mean() > 0.95
    assert float(np.max(np.abs(pts[valid][:, 0]))) < 0.0005  # every point on x = 0


def test_no_return_is_nan(wall_client):
    cam = RangeCamera(CameraConfig())
    pos, orn = facing([1.5, 0, 0], [3, 0, 0])  # looking away from the wall: nothing
    assert np.all(np.isnan(cam.render(wall_client, pos, orn).depth))
    near = RangeCamera(CameraConfig(max_range=1.0))
    pos, orn = facing([1.5, 0, 0], [0, 0, 0])  # wall 1.5 m away, beyond max range
    img = near.render(wall_client, pos, orn)
    assert np.all(np.isnan(img.depth)) and np.all(img.confidence == 0)


def test_box_top_face_depth(cell):
    cell.remove_objects()
    size = (0.12, 0.10, 0.15)
    body = cell.spawn_object("box", size, position=(0.75, 0.15), orientation=[0, 0, 0, 1])
    cell.step(120)
    top = cell.config.table.height + size[2]
    img = cell.render_camera(noise=False)
    # Top-face centre, projected: the depth there is the projected z.
    centre = np.array([0.75, 0.15, top])
    u, v, z = project_points([centre], img.position, img.orientation, img.intrinsics)
    assert u[0] > img.intrinsics.cx  # +y is image right for a camera facing the robot
    assert img.depth[int(round(v[0])), int(round(u[0]))] == pytest.approx(z[0], abs=0.003)
    # Every pixel whose ray hits the top face (inner 80 %) reads the face height.
    xs, ys = np.meshgrid(np.linspace(-0.4, 0.4, 9) * size[0], np.linspace(-0.4, 0.4, 9) * size[1])
    face = np.column_stack([0.75 + xs.ravel(), 0.15 + ys.ravel(), np.full(xs.size, top)])
    u, v, _ = project_points(face, img.position, img.orientation, img.intrinsics)
    pts = img.points_world()[np.round(v).astype(int), np.round(u).astype(int)]
    assert float(np.max(np.abs(pts[:, 2] - top))) < 0.004
    # And table pixels back-project onto the table top.
    tbl = np.array([[0.55, -0.25, cell.config.table.height], [0.95, -0.3, 0.75]])
    u, v, z = project_points(tbl, img.position, img.orientation, img.intrinsics)
    np.testing.assert_allclose(img.depth[np.round(v).astype(int), np.round(u).astype(int)], z,
                               atol=0.004)
    p.removeBody(body, physicsClientId=cell.client)
    cell._objects.pop(body)


def test_confidence_drops_at_edges_and_grazing(cell):
    cell.remove_objects()
    cell.spawn_object("box", (0.2, 0.2, 0.2), orientation=[0, 0, 0, 1])
    cell.step(120)
    img = cell.render_camera(noise=False)
    d = img.depth.astype(float)
    jump = np.zeros_like(d)
    jump[:, 1:-1] = np.abs(d[:, 2:] - d[:, :-2])
    jump[1:-1, :] = np.fmax(jump[1:-1, :], np.abs(d[2:, :] - d[:-2, :]))
    edges = jump > 0.1
    flat = (jump < 0.03) & ~np.isnan(d)
    assert edges.sum() > 20 and flat.sum() > 5000
    assert img.confidence[edges].mean() < 0.3 < 0.6 < img.confidence[flat].mean()
    # Same surface seen ever more obliquely -> lower confidence.
    cfg = CameraConfig()
    k = CameraIntrinsics.from_config(cfg)
    xn, yn = k.ray_grid()
    conf = []
    for tilt in (0.0, 1.0, 1.35):  # plane z = 1 + tan(tilt) * y in the optical frame
        z = 1.0 / (1.0 - math.tan(tilt) * yn)
        conf.append(float(np.nanmean(depth_confidence(z, k, cfg)[60:84, 76:100])))
    assert conf[0] > 0.95 and conf[0] > conf[1] > conf[2]


def test_noise_is_seeded(wall_client):
    pos, orn = facing([1.5, 0, 0], [0, 0, 0])
    a = RangeCamera(CameraConfig(), np.random.default_rng(5)).render(wall_client, pos, orn)
    b = RangeCamera(CameraConfig(), np.random.default_rng(5)).render(wall_client, pos, orn)
    c = RangeCamera(CameraConfig(), np.random.default_rng(6)).render(wall_client, pos, orn)
    np.testing.assert_array_equal(a.depth, b.depth)
    assert not np.array_equal(a.depth, c.depth)


def test_camera_pose_and_spot_near_centre(cell):
    pos, orn = cell.camera_pose()
    k = cell.camera.intrinsics
    u, v, z = project_points([cell.config.object_spot_xyz], pos, orn, k)
    assert abs(u[0] - k.cx) < 5 and abs(v[0] - k.cy) < 15 and 1.0 < z[0] < 2.5
    # Looks down at 45-60 deg.
    r = look_at_optical(cell.config.camera.position, cell.config.camera.target)
    assert 40 <= math.degrees(math.asin(-r[2, 2])) <= 60
