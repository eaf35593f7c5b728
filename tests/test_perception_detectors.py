"""Each ch. 5 detector on hand-made synthetic images with known objects, and the printed kernels."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from falter_gym.perception import (
    TRACKED_RED,
    Detection,
    HsvRange,
    detect_colour,
    detect_contours,
    detect_depth_blobs,
    detect_edges,
    detect_haar,
    remove_small_blobs,
)
from falter_gym.perception.edges import GAUSSIAN_NORMALISER, canny_edges, gaussian_kernel, sobel_kernels
from falter_gym.perception.haar import DEFAULT_CASCADE, bundled_cascades, load_cascade
from falter_gym.perception.metrics import iou

H, W = 120, 160
RED, BLUE, BROWN, GREY = (230, 25, 25), (25, 75, 230), (140, 90, 51), (120, 120, 115)
# Two known rectangles (x, y, w, h) [px], well apart.
BOX_A, BOX_B = (15, 20, 40, 30), (90, 60, 45, 35)


def paint(image: np.ndarray, box: tuple[int, int, int, int], value: object) -> None:
    x, y, w, h = box
    image[y : y + h, x : x + w] = value


def test_gaussian_and_sobel_equal_the_printed_kernels():
    printed = np.array(
        [[2, 4, 5, 4, 2], [4, 9, 12, 9, 4], [5, 12, 15, 12, 5], [4, 9, 12, 9, 4], [2, 4, 5, 4, 2]]
    )  # eq. 5.1, times 159
    assert printed.sum() == GAUSSIAN_NORMALISER
    g = gaussian_kernel()
    np.testing.assert_array_equal(np.rint(g * GAUSSIAN_NORMALISER), printed)
    assert np.abs(g - printed / GAUSSIAN_NORMALISER).max() < 0.5 / GAUSSIAN_NORMALISER
    gx, gy = sobel_kernels()
    np.testing.assert_array_equal(gx, [[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]])  # eq. 5.4
    np.testing.assert_array_equal(gy, [[-1, -2, -1], [0, 0, 0], [1, 2, 1]])  # eq. 5.5
    # Orientation as OpenCV applies it: Gx responds positively to brightness growing to the right.
    ramp = np.tile(np.arange(8, dtype=np.float32), (8, 1))
    assert cv2.filter2D(ramp, -1, gx.astype(np.float32))[4, 4] > 0


def test_colour_finds_only_the_tracked_red_with_its_depth():
    img = np.full((H, W, 3), GREY, np.uint8)
    paint(img, BOX_A, RED)
    paint(img, BOX_B, BLUE)
    paint(img, (60, 5, 20, 20), BROWN)  # close in hue to red, must stay out
    paint(img, (140, 5, 3, 3), RED)  # a speck below min_area
    depth = np.full((H, W), 3.0)
    paint(depth, BOX_A, 1.7)
    dets = detect_colour(img, depth_m=depth)
    assert dets == [Detection(BOX_A, BOX_A[2] * BOX_A[3], pytest.approx(1.7))]
    blue = HsvRange((110, 100, 50), (130, 255, 255))
    assert [d.box for d in detect_colour(img, blue)] == [BOX_B]
    # A shaded (darker) red face still counts.
    paint(img, BOX_B, (150, 16, 16))
    assert sorted(d.box for d in detect_colour(img)) == [BOX_A, BOX_B]


def test_blobs_on_binary_depth_box_each_obstacle_within_range():
    depth = np.full((H, W), 3.0)
    paint(depth, BOX_A, 1.2)
    paint(depth, BOX_B, 2.4)
    paint(depth, (150, 110, 2, 2), 1.0)  # dropout speck
    dets = detect_depth_blobs(depth)
    assert [d.box for d in dets] == [BOX_A, BOX_B]
    assert [d.median_depth_m for d in dets] == pytest.approx([1.2, 2.4])
    assert [d.area for d in dets] == [BOX_A[2] * BOX_A[3], BOX_B[2] * BOX_B[3]]
    assert detect_depth_blobs(depth, far_m=2.0)[0].box == BOX_A and len(detect_depth_blobs(depth, far_m=2.0)) == 1
    binary = np.where(depth < 3.0, 255, 0).astype(np.uint8)
    assert remove_small_blobs(binary, 10).sum() == 255 * (BOX_A[2] * BOX_A[3] + BOX_B[2] * BOX_B[3])


@pytest.mark.parametrize("detect", [detect_edges, detect_contours])
@pytest.mark.parametrize("as_rgb", [False, True])
def test_edges_and_contours_outline_the_known_rectangles(detect, as_rgb):
    gray = np.full((H, W), 40, np.uint8)
    paint(gray, BOX_A, 200)
    paint(gray, BOX_B, 140)
    image = np.repeat(gray[..., None], 3, axis=2) if as_rgb else gray
    dets = detect(image)
    assert len(dets) == 2
    for det, box in zip(sorted(dets, key=lambda d: d.box), [BOX_A, BOX_B]):
        assert iou(det.box, box) > 0.9, (det.box, box)


def test_canny_threshold_100_drops_weak_edges():
    gray = np.full((H, W), 100, np.uint8)
    paint(gray, BOX_A, 112)  # weak step: gradient far below the threshold of 100 after smoothing
    paint(gray, BOX_B, 250)
    assert canny_edges(gray)[BOX_A[1] : BOX_A[1] + BOX_A[3], BOX_A[0] : BOX_A[0] + BOX_A[2]].max() == 0
    assert len(detect_edges(gray)) == 1
    assert len(detect_edges(gray, threshold=5.0)) == 2


ONE_FEATURE_CASCADE = """<?xml version="1.0"?>
<opencv_storage>
<cascade>
  <stageType>BOOST</stageType>
  <featureType>HAAR</featureType>
  <height>24</height>
  <width>24</width>
  <stageParams><boostType>GAB</boostType><minHitRate>0.995</minHitRate><maxFalseAlarm>0.5</maxFalseAlarm>
    <weightTrimRate>0.95</weightTrimRate><maxDepth>1</maxDepth><maxWeakCount>1</maxWeakCount></stageParams>
  <featureParams><maxCatCount>0</maxCatCount><featSize>1</featSize><mode>BASIC</mode></featureParams>
  <stageNum>1</stageNum>
  <stages><_><maxWeakCount>1</maxWeakCount><stageThreshold>0.</stageThreshold>
    <weakClassifiers><_><internalNodes>0 -1 0 0.3</internalNodes><leafValues>-1. 1.</leafValues></_>
    </weakClassifiers></_></stages>
  <features><_><rects><_>0 0 24 24 -1.</_><_>2 2 20 20 1.44</_></rects></_></features>
</cascade>
</opencv_storage>
"""


def test_haar_cascade_finds_the_known_squares(tmp_path):
    """A hand-written one-feature Haar cascade (bright square, dark surround: the window's inner 20 x 20
    minus its mean) run by cv2.CascadeClassifier finds both squares; the bundled default runs too."""
    path = tmp_path / "square.xml"
    path.write_text(ONE_FEATURE_CASCADE)
    img = np.full((200, 300), 40, np.uint8)
    squares = [(40, 30, 60, 60), (200, 100, 40, 40)]
    for box in squares:
        paint(img, box, 220)
    dets = detect_haar(img, str(path), scale_factor=1.05)
    assert len(dets) == 2
    for det, box in zip(dets, squares):
        assert iou(det.box, box) >= 0.5 and det.area == det.box[2] * det.box[3]
    assert detect_haar(np.full((200, 300), 40, np.uint8), str(path)) == []
    assert DEFAULT_CASCADE in bundled_cascades() and not load_cascade().empty()
    assert detect_haar(np.full((H, W, 3), GREY, np.uint8)) == []


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: detect_colour(np.zeros((H, W), np.uint8)), "rgb must be a uint8 array"),
        (lambda: detect_edges(np.zeros((H, W), np.float32)), "image must be a uint8 array"),
        (lambda: detect_edges(np.zeros((H, W), np.uint8), threshold=-1.0), "threshold must be >= 0"),
        (lambda: detect_haar(np.zeros((H, W), np.uint8), scale_factor=1.0), "scale_factor must be > 1"),
        (lambda: detect_haar(np.zeros((H, W), np.uint8), "nope.xml"), "bundled cascades"),
        (lambda: detect_depth_blobs(np.zeros((H, W, 2))), "depth_m must be a \\(H, W\\)"),
        (lambda: detect_depth_blobs(np.zeros((H, W)), connectivity=6), "connectivity must be one of"),
        (lambda: detect_contours(np.zeros((H, W), np.uint8), depth_m=np.zeros((2, 2))), "depth_m must have"),
        (lambda: HsvRange((200, 0, 0), (10, 255, 255)), "hue must be in"),
        (lambda: HsvRange((0, 200, 0), (10, 100, 255)), "lower saturation"),
    ],
)
def test_bad_input_raises_a_clear_value_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_tracked_red_is_the_first_obstacle_colour():
    from falter_gym.envs.generation import OBSTACLE_COLORS

    def rgb8(c: tuple[float, ...]) -> np.ndarray:
        return np.full((4, 4, 3), [round(255 * v) for v in c[:3]], np.uint8)

    hits = [bool(TRACKED_RED.mask(cv2.cvtColor(rgb8(c), cv2.COLOR_RGB2HSV)).all()) for c in OBSTACLE_COLORS]
    assert hits == [True] + [False] * (len(OBSTACLE_COLORS) - 1)


def test_contours_keep_only_outer_boundaries_where_edges_keep_every_chain():
    """A closed frame with a square inside: two edge chains, but one outer contour (RETR_EXTERNAL)."""
    gray = np.full((H, W), 30, np.uint8)
    outer, inner = (20, 10, 100, 90), (55, 40, 30, 30)
    paint(gray, outer, 220)
    paint(gray, (30, 20, 80, 70), 30)
    paint(gray, inner, 220)
    edge_boxes = [d.box for d in detect_edges(gray)]
    contour_boxes = [d.box for d in detect_contours(gray)]
    assert len(contour_boxes) == 1 and iou(contour_boxes[0], outer) > 0.9
    assert any(iou(b, inner) > 0.8 for b in edge_boxes) and any(iou(b, outer) > 0.9 for b in edge_boxes)
