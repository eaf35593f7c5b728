"""Ground-truth objects from a segmentation mask, and detection scores at an IoU threshold.

Truth (per frame): every clutter obstacle (its id in the label image) and every connected wall region
whose pixels within the planning range (depth below ``far_m``, 3.0 m: what the binary depth image and
the planner of ch. 6 see) cover at least ``min_area`` pixels is a *target*, boxed by those pixels.
Obstacles and wall regions seen only beyond the range (or too small) are *ignored*: a detection
matching one is neither a true nor a false positive, so an RGB technique is not punished for seeing
farther than the depth range. Floor, ceiling and empty space are background.

Scoring: detections and targets are matched one-to-one, greedily by descending IoU, where IoU >=
``iou_threshold`` (0.5); matched = true positive, unmatched target = false negative, unmatched detection
not matching an ignored object = false positive.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from falter_gym.perception.detection import check_positive
from falter_gym.planning.depth import FAR_EPS_M, FAR_M

Box = tuple[int, int, int, int]
#: Label of wall pixels (``falter_gym.envs.scene.LABEL_WALL``); clutter obstacles are >= 0.
LABEL_WALL = -1
#: IoU a detection needs with a true box to count (the PASCAL VOC criterion).
DEFAULT_IOU_THRESHOLD = 0.5
#: Smallest true object [px] (in-range pixels): about 0.2 % of a 320x240 frame, a 12 x 12 px patch.
DEFAULT_MIN_TRUE_AREA = 150


@dataclass(frozen=True)
class TrueObject:
    """A ground-truth object: bounding box ``(x, y, w, h)`` [px], pixel count [px], label (obstacle id
    or :data:`LABEL_WALL`)."""

    box: Box
    area: int
    label: int


def _box_of(mask: np.ndarray) -> Box:
    rows, cols = np.nonzero(mask)
    r0, c0 = int(rows.min()), int(cols.min())
    return c0, r0, int(cols.max()) - c0 + 1, int(rows.max()) - r0 + 1


def true_objects(
    labels: np.ndarray, depth_m: np.ndarray, far_m: float = FAR_M, min_area: int = DEFAULT_MIN_TRUE_AREA
) -> tuple[list[TrueObject], list[TrueObject]]:
    """``(targets, ignored)`` of one frame from its label image (obstacle ids, :data:`LABEL_WALL`, other
    negatives = background) and depth [m] (same ``(H, W)``); see the module notes."""
    labels = np.asarray(labels)
    depth = np.asarray(depth_m, dtype=float)
    if labels.shape != depth.shape or labels.ndim != 2:
        raise ValueError(f"labels and depth_m must be (H, W) of one shape, got {labels.shape} and {depth.shape}")
    check_positive(min_area, "min_area", 1)
    near = depth < far_m - FAR_EPS_M
    targets: list[TrueObject] = []
    ignored: list[TrueObject] = []
    for label in np.unique(labels[labels >= 0]).tolist():
        seen = labels == label
        close = seen & near
        n_close, n_seen = int(close.sum()), int(seen.sum())
        if n_close >= min_area:
            targets.append(TrueObject(_box_of(close), n_close, int(label)))
        elif n_seen >= min_area:
            ignored.append(TrueObject(_box_of(seen), n_seen, int(label)))
    wall = labels == LABEL_WALL
    for part, out in ((wall & near, targets), (wall & ~near, ignored)):
        n, _, stats, _ = cv2.connectedComponentsWithStats(part.astype(np.uint8), connectivity=8)
        for x, y, w, h, area in stats[1:].tolist():
            if area >= min_area:
                out.append(TrueObject((x, y, w, h), area, LABEL_WALL))
            elif out is targets:
                ignored.append(TrueObject((x, y, w, h), area, LABEL_WALL))
    return targets, ignored


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two ``(x, y, w, h)`` boxes [px]."""
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    iw = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    ih = max(0, min(ay + ah, by + bh) - max(ay, by))
    inter = iw * ih
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def coverage(inner: Box, outer: Box) -> float:
    """Share of ``inner``'s area [px] that lies inside ``outer`` (boxes ``(x, y, w, h)``)."""
    ix, iy, iw, ih = inner
    ox, oy, ow, oh = outer
    w = max(0, min(ix + iw, ox + ow) - max(ix, ox))
    h = max(0, min(iy + ih, oy + oh) - max(iy, oy))
    return w * h / (iw * ih) if iw * ih > 0 else 0.0


#: A missed target counts as *merged* when one larger detection covers this share of it, and as *split*
#: when two or more detections lie this much inside it.
DEFAULT_COVER_SHARE = 0.8


def miss_kind(target: Box, detections: Sequence[Box], cover_share: float = DEFAULT_COVER_SHARE) -> str | None:
    """Why a target no detection matched was missed: ``"merged"`` (inside one larger detection, e.g. a
    blob of touching obstacles), ``"split"`` (several detections inside it, e.g. broken edges, ch. 5.4)
    or None (neither)."""
    area = target[2] * target[3]
    if any(d[2] * d[3] > area and coverage(target, d) >= cover_share for d in detections):
        return "merged"
    if sum(coverage(d, target) >= cover_share for d in detections) >= 2:
        return "split"
    return None


def iou_matrix(a: Sequence[Box], b: Sequence[Box]) -> np.ndarray:
    """``(len(a), len(b))`` IoUs."""
    return np.array([[iou(p, q) for q in b] for p in a], dtype=float).reshape(len(a), len(b))


@dataclass(frozen=True)
class Counts:
    """Detection counts over one or more frames: true positives, false positives, false negatives."""

    tp: int = 0
    fp: int = 0
    fn: int = 0

    def __add__(self, other: Counts) -> Counts:
        return Counts(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn)

    @property
    def precision(self) -> float:
        """``tp / (tp + fp)``; 0 where nothing was detected."""
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 0.0

    @property
    def recall(self) -> float:
        """``tp / (tp + fn)``; 0 where there was nothing to find."""
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 0.0

    @property
    def f1(self) -> float:
        """Harmonic mean of precision and recall, ``2 tp / (2 tp + fp + fn)``."""
        return 2 * self.tp / (2 * self.tp + self.fp + self.fn) if self.tp + self.fp + self.fn else 0.0


def match(
    detections: Sequence[Box],
    targets: Sequence[Box],
    ignored: Sequence[Box] = (),
    iou_threshold: float = DEFAULT_IOU_THRESHOLD,
) -> Counts:
    """Counts of one frame: greedy one-to-one matching by descending IoU >= ``iou_threshold``; an unmatched
    detection with IoU >= ``iou_threshold`` against an ``ignored`` box is not counted."""
    return assign(detections, targets, ignored, iou_threshold)[0]


def assign(
    detections: Sequence[Box],
    targets: Sequence[Box],
    ignored: Sequence[Box] = (),
    iou_threshold: float = DEFAULT_IOU_THRESHOLD,
) -> tuple[Counts, list[bool]]:
    """:func:`match`'s counts and, per target, whether a detection matched it."""
    if not 0.0 < iou_threshold <= 1.0:
        raise ValueError(f"iou_threshold must be in (0, 1], got {iou_threshold}")
    m = iou_matrix(detections, targets)
    free_d, free_t = set(range(len(detections))), set(range(len(targets)))
    tp = 0
    for flat in np.argsort(-m, axis=None, kind="stable").tolist():
        i, j = divmod(flat, len(targets))
        if m[i, j] < iou_threshold:
            break
        if i in free_d and j in free_t:
            free_d.discard(i)
            free_t.discard(j)
            tp += 1
    fp = 0
    if free_d:
        rest = [detections[i] for i in sorted(free_d)]
        near_ignored = iou_matrix(rest, ignored)
        fp = int((~(near_ignored >= iou_threshold).any(axis=1)).sum()) if len(ignored) else len(rest)
    return Counts(tp, fp, len(free_t)), [j not in free_t for j in range(len(targets))]
