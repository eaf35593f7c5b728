"""Ground truth from the simulator's segmentation mask, and the IoU scoring."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import falter_gym  # noqa: F401
from falter_gym.envs.scene import LABEL_NONE, LABEL_WALL
from falter_gym.perception import detect_colour, detect_depth_blobs
from falter_gym.perception.metrics import Counts, iou, match, true_objects
from falter_gym.planning.geometry import camera_to_pixels

# A 12 m x 4 m hall: a red box (B, obstacle 0) 2.5 m ahead of the start, a blue hanging obstacle (H, 1)
# 0.5 m to its left, a low obstacle (L, 2) 5.75 m ahead on the right (seen, but beyond 3 m).
MAP = """
########################
#.......HH.............#
#......................#
#.......BB.............#
#.S.....BB..........G..#
#......................#
#.............L........#
########################
"""
CELL = 0.5
START = (1.25, 1.75, 1.5)


@pytest.fixture(scope="module")
def truth_env():
    env = gym.make(
        "falter_gym/Rooms-v0", scenario="map", map_text=MAP, map_cell_size=CELL, rgb_segmentation=True
    ).unwrapped
    env.reset(seed=0)
    env.place(START, 0.0)
    yield env
    env.close()


def projected_box(env, obstacle_id: int) -> tuple[int, int, int, int]:
    """Pixel box (x, y, w, h) of an obstacle's primitive boxes projected into the ground-truth camera and
    clipped to the image: the pixels whose centres fall inside the projected silhouette's bounding box."""
    prims = env.world.primitives
    rows = prims.boxes[[i for i, oid in enumerate(prims.box_ids) if oid == obstacle_id]]
    corners = []
    for cx, cy, cz, hx, hy, hz, _ in rows:
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    corners.append((cx + sx * hx, cy + sy * hy, cz + sz * hz))
    origin, rot = env.camera_pose()
    cam = (np.array(corners) - origin) @ rot
    w, h, s = env.cfg.rgb_width, env.cfg.rgb_height, env.cfg.sensor
    uv = camera_to_pixels(cam, w, h, s.hfov_deg, s.vfov_deg)
    c0, r0 = (max(0, math.ceil(v)) for v in uv.min(axis=0))
    c1, r1 = min(w - 1, math.floor(uv[:, 0].max())), min(h - 1, math.floor(uv[:, 1].max()))
    return c0, r0, c1 - c0 + 1, r1 - r0 + 1


def test_segmentation_truth_matches_the_obstacles_of_the_text_map(truth_env):
    from falter_gym.perception import metrics

    assert metrics.LABEL_WALL == LABEL_WALL  # perception keeps its own copy (it imports no env code)
    gt = truth_env.ground_truth()
    h, w = truth_env.cfg.rgb_height, truth_env.cfg.rgb_width
    assert gt.rgb.shape == (h, w, 3) and gt.depth_m.shape == gt.labels.shape == (h, w)
    assert set(np.unique(gt.labels).tolist()) == {LABEL_NONE, LABEL_WALL, 0, 1, 2}
    targets, ignored = true_objects(gt.labels, gt.depth_m)
    boxes = {t.label: t.box for t in targets if t.label >= 0}
    assert set(boxes) == {0, 1}  # obstacle 2 stands 5.75 m ahead: beyond the 3 m range
    assert [t.label for t in ignored if t.label >= 0] == [2]
    for oid in (0, 1):
        rows, cols = np.nonzero(gt.labels == oid)
        seen = (int(cols.min()), int(rows.min()), int(np.ptp(cols)) + 1, int(np.ptp(rows)) + 1)
        expected = projected_box(truth_env, oid)
        assert max(abs(a - b) for a, b in zip(seen, expected)) <= 1, (oid, seen, expected)
    # The box shows only its front face, 2.5 m away: all of it is a target. The hanging obstacle's side
    # face reaches from 2.5 to 3.5 m: its target box is the part nearer than 3 m.
    assert max(abs(a - b) for a, b in zip(boxes[0], projected_box(truth_env, 0))) <= 1
    x, y, w, h = boxes[1]
    ex, ey, ew, eh = projected_box(truth_env, 1)
    assert (x, y, h) == (ex, ey, eh) and w < ew
    # The red box is 2.5 m ahead (its front face at x = 4 m, the camera at 1.25 + 0.25 m).
    assert np.median(gt.depth_m[gt.labels == 0]) == pytest.approx(2.5, abs=0.02)
    # Colours: obstacle 0 has the tracked red, obstacle 1 does not.
    assert [o.color for o in truth_env.world.obstacles][:2] == [(0.9, 0.1, 0.1, 1.0), (0.1, 0.3, 0.9, 1.0)]
    red = detect_colour(gt.rgb)
    assert len(red) == 1 and red[0].box == boxes[0] and red[0].area == int((gt.labels == 0).sum())


def test_truth_depth_is_the_sensor_depth_at_the_same_pose(truth_env):
    """The ground-truth render and the env's ray-cast depth frame see the same scene from the same pose."""
    gt = truth_env.ground_truth()
    obs_depth = truth_env.sensor.depth()  # 64 x 48, clamped [m]
    sh, sw = obs_depth.shape
    gh, gw = gt.depth_m.shape
    # The ground-truth pixel at the centre of each sensor pixel (the grids nest: 320 = 5 * 64).
    sample = gt.depth_m[(np.arange(sh) * gh // sh + gh // sh // 2)[:, None], np.arange(sw) * gw // sw + gw // sw // 2]
    assert np.mean(np.abs(sample - obs_depth) < 0.02) > 0.97


def test_ground_truth_needs_the_option():
    env = gym.make("falter_gym/Rooms-v0", scenario="map", map_text=MAP, map_cell_size=CELL).unwrapped
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="rgb_segmentation=True"):
        env.ground_truth()
    env.close()


def test_option_keeps_the_flight_identical():
    """One body per obstacle changes nothing the copter feels: same observations and info."""
    runs = []
    for seg in (False, True):
        env = gym.make("falter_gym/Rooms-v0", rgb_segmentation=seg)
        obs, _ = env.reset(seed=1_000_003)
        for _ in range(20):
            obs, _, term, trunc, info = env.step(np.array([0.8, 0.0, 0.0, 0.2], np.float32))
            if term or trunc:
                break
        runs.append((obs["depth"].copy(), info["position"]))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_blob_detection_finds_both_near_obstacles_of_the_map(truth_env):
    gt = truth_env.ground_truth()
    targets, ignored = true_objects(gt.labels, gt.depth_m)
    dets = detect_depth_blobs(gt.depth_m)
    near = [t.box for t in targets if t.label >= 0]
    assert all(max(iou(d.box, b) for d in dets) >= 0.5 for b in near)
    c = match([d.box for d in dets], [t.box for t in targets], [t.box for t in ignored])
    assert c.tp >= 2


def test_match_is_one_to_one_and_skips_ignored_objects():
    targets = [(0, 0, 10, 10), (20, 0, 10, 10)]
    ignored = [(50, 50, 20, 20)]
    dets = [(0, 0, 10, 10), (1, 0, 10, 10), (52, 50, 20, 20), (80, 80, 5, 5)]
    c = match(dets, targets, ignored)
    assert c == Counts(tp=1, fp=2, fn=1)  # duplicate of target 0 and the stray box are false positives
    assert c.precision == pytest.approx(1 / 3) and c.recall == pytest.approx(0.5)
    assert c.f1 == pytest.approx(2 * (1 / 3) * 0.5 / (1 / 3 + 0.5))
    assert iou((0, 0, 10, 10), (5, 0, 10, 10)) == pytest.approx(50 / 150)
    assert match([(0, 0, 10, 10)], [(5, 0, 10, 10)]) == Counts(0, 1, 1)  # IoU 1/3 < 0.5
    assert Counts().f1 == Counts().precision == 0.0
    with pytest.raises(ValueError, match="iou_threshold"):
        match([], [], iou_threshold=0.0)


def test_true_objects_split_walls_into_regions_and_drop_specks():
    labels = np.full((50, 80), LABEL_NONE, np.int32)
    depth = np.full((50, 80), 3.0)
    labels[:, :10] = LABEL_WALL
    labels[:, 70:] = LABEL_WALL
    depth[:, :10] = depth[:, 70:] = 1.5
    labels[20:40, 30:50] = 4
    depth[20:40, 30:50] = 2.0
    labels[0:3, 30:33] = 5  # 9 px: too small
    depth[0:3, 30:33] = 2.0
    targets, ignored = true_objects(labels, depth)
    assert sorted((t.label, t.box) for t in targets) == [
        (-1, (0, 0, 10, 50)),
        (-1, (70, 0, 10, 50)),
        (4, (30, 20, 20, 20)),
    ]
    assert [t.label for t in ignored] == []
    with pytest.raises(ValueError, match="one shape"):
        true_objects(labels, depth[:10])


@pytest.mark.parametrize(("field", "value"), [("rgb_width", 2), ("rgb_height", 5000), ("rgb_segmentation", "yes")])
def test_ground_truth_options_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        gym.make("falter_gym/Rooms-v0", **{field: value})


def test_misses_are_told_apart_merged_from_split():
    from falter_gym.perception.metrics import coverage, miss_kind

    target = (10, 10, 20, 20)
    assert coverage(target, (0, 0, 60, 60)) == 1.0 and coverage((0, 0, 60, 60), target) == pytest.approx(1 / 9)
    assert miss_kind(target, [(0, 0, 60, 60)]) == "merged"  # one blob holding the target and more
    assert miss_kind(target, [(10, 10, 8, 20), (20, 10, 10, 20)]) == "split"  # two broken pieces inside it
    assert miss_kind(target, [(100, 100, 5, 5)]) is None
