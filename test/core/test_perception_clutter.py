"""Perception of cluttered tables: several objects in one frame, some hiding others.

Scenes come from core.sim.scenes (seeded; exact rest poses, so no physics runs), rendered by
the cell's own camera with noise; ground truth from the scene (segmentation render).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from affordance_ros.core.perception import RangeFeatureExtractor
from affordance_ros.core.perception import stages as st
from affordance_ros.core.sim.scenes import cluttered_scene, scene_truth, score_scene

CELL_SEED = 24  # of the module's simulated cell (conftest: cell)
SCENES = 80


@pytest.fixture(scope="module")
def extractor():
    return RangeFeatureExtractor()


def _perceive(extractor, scene):
    img = scene.image
    return extractor.process(img.depth, img.confidence, img.intrinsics,
                             (img.position, img.orientation))


# ----------------------------------------------------------------------------- stages


def test_split_separates_two_cores_joined_by_a_strip_and_keeps_single_objects():
    mask = np.zeros((30, 40), bool)
    mask[5:20, 2:15] = True  # object A
    mask[5:20, 22:38] = True  # object B
    mask[12:14, 15:22] = True  # the table strip between them, classified above the table
    core = mask.copy()
    core[:, 15:22] = False  # the strip is not clearly above the table
    labels, stats = st.label_components(mask, 10)
    assert len(stats) == 1
    lab, sts = st.split_bridged_components(labels, stats, core, 10)
    assert len(sts) == 2 and list(sts[:, 4]) == sorted(sts[:, 4], reverse=True)
    assert lab[10, 5] != lab[10, 30] and lab[10, 5] > 0 and lab[10, 30] > 0
    assert (lab > 0).sum() == mask.sum()  # every pixel kept, none invented
    assert sts[:, 4].sum() == mask.sum()
    # one object with a speckled core (noise below min_pixels) is left exactly as it was
    one = np.zeros((30, 40), bool)
    one[5:25, 5:30] = True
    speck = one.copy()
    speck[6, 6] = speck[6, 7] = False
    speck[20:25, 5:30] = False  # its lower band (near the table) is not core
    speck[22, 10:14] = True  # a 4-pixel piece of noise
    labels, stats = st.label_components(one, 10)
    lab, sts = st.split_bridged_components(labels, stats, speck, 10)
    assert np.array_equal(lab, labels) and np.array_equal(sts, stats)


def test_occluded_border_finds_the_pixels_a_nearer_object_hides():
    depth = np.full((20, 20), 1.6, np.float32)
    obj = np.zeros((20, 20), bool)
    obj[2:10, 4:16] = True
    occluder = np.zeros((20, 20), bool)
    occluder[12:18, 4:16] = True  # below the object in the image, 2 px of gap
    depth[occluder] = 1.4  # 20 cm nearer
    occ = st.occluded_border(obj, depth, occluder, reach_px=3, min_step=0.03)
    assert occ[9, 8] and not occ[2, 8] and not (occ & ~obj).any()
    depth[occluder] = 1.8  # behind: it hides nothing
    assert not st.occluded_border(obj, depth, occluder, 3, 0.03).any()


# ----------------------------------------------------------------------------- scenes


@pytest.fixture(scope="module")
def scored(cell, extractor):
    out = []
    for k in range(SCENES):
        scene = cluttered_scene(cell, np.random.default_rng([24, k]))
        out.append((scene, _perceive(extractor, scene), None))
    return [(sc, res, score_scene(sc, res)) for sc, res, _ in out]


def test_generated_scenes_keep_their_promises(scored):
    for scene, _, _ in scored:
        n = len(scene.objects)
        assert 2 <= n <= 5
        off = ~np.eye(n, dtype=bool)
        assert scene.gaps[off].min() >= 0.03 - 1e-3
        for i, o in enumerate(scene.objects):
            assert all(0.08 <= d <= 0.25 for d in o.dimensions)
            assert o.visible_pixels == int((scene.segmentation == i).sum())
            if o.shape == "box":
                assert sum(f.pixels for f in o.faces) <= o.visible_pixels
                to_cam = scene.image.position - o.position
                assert all(f.normal_world @ to_cam > 0 for f in o.faces)
    near = [scene.gaps[~np.eye(len(scene.objects), dtype=bool)].min() for scene, _, _ in scored]
    assert np.mean(np.array(near) < 0.06) > 0.5  # most scenes have a close pair


def test_every_well_seen_object_is_found_once_and_none_are_merged(scored):
    big = found = 0
    for scene, _, score in scored:
        assert score.merged == []
        for i, o in enumerate(scene.objects):
            if o.visible_pixels >= 150:
                big += 1
                found += score.matched[i] is not None
    assert big > 80 and found == big


def test_centres_of_cluttered_objects(scored):
    """p90 within 1 cm; the tail (objects seen in pieces around an occluder, tops partly
    hidden) is what `occlusion_limited` flags: unflagged centres stay within 2.5 cm."""
    rows = [(score.centre_errors[i], score.occlusion_limited[i]) for scene, _, score in scored
            for i, o in enumerate(scene.objects)
            if o.visible_pixels >= 150 and score.matched[i] is not None]
    err = np.array([e for e, _ in rows])
    free = np.array([e for e, limited in rows if not limited])
    assert np.percentile(err, 90) <= 0.01, f"p90 {100 * np.percentile(err, 90):.2f} cm"
    assert len(free) > 0.8 * len(err) and free.max() <= 0.025, f"{100 * free.max():.2f} cm"


def test_box_face_normals_in_clutter(scored):
    err = np.array([e for _, _, score in scored for e in score.face_errors_deg])
    assert len(err) > 100 and not np.isnan(err).any()
    assert np.median(err) <= 3.0
    big = np.array([e for sc, res, _ in scored for e in score_scene(sc, res, 150).face_errors_deg])
    assert np.percentile(big, 90) <= 5.0, f"p90 {np.percentile(big, 90):.1f} deg"


def test_occluded_lower_part_still_rests_on_the_table(cell, extractor):
    """A tall box close behind another (from the camera): its lower part is hidden, so its
    lowest visible point is high above the table; it is still perceived as resting there."""
    upright = np.array([0.0, 0.0, 0.0, 1.0])
    recs = [("box", (0.12, 0.24, 0.22), np.array([0.80, 0.0, 0.86]), upright),
            ("cylinder", (0.14, 0.24), np.array([0.63, 0.0, 0.87]), upright)]
    cell.remove_objects()
    bodies = [cell.spawn_object(shape, dims, position=pos, orientation=orn)
              for shape, dims, pos, orn in recs]
    cell.camera.rng = np.random.default_rng(3)
    img = cell.render_camera(noise=True, segmentation=True)
    scene = scene_truth(img, bodies, recs, cell.client)
    hidden = scene.objects[1]
    res = _perceive(extractor, scene)
    score = score_scene(scene, res)
    assert len(res.objects) == 2 and score.merged == []
    assert score.centre_errors[1] < 0.02, f"{100 * score.centre_errors[1]:.1f} cm"
    assert score.occlusion_limited[1] and not score.occlusion_limited[0]
    # without the occluder test the hidden support reads as a lifted object
    plain = RangeFeatureExtractor(dataclasses.replace(extractor.config, occluder_step=0.0))
    e_plain = score_scene(scene, _perceive(plain, scene)).centre_errors[1]
    assert e_plain > 0.04 and hidden.visible_pixels >= 150
    assert math.isfinite(e_plain)
