"""Spiral search for a free copter-sized rectangle in the binary depth image (thesis ch. 6.1, fig. 6.2).

Starting at a pixel, the scan walks a square spiral outward (right, down, left, up with leg lengths
1, 1, 2, 2, 3, 3, ... steps) and stops at the first candidate rectangle whose pixels are all zero
(free, see :func:`falter_gym.planning.depth.binary_depth`). Candidates are rectangles of the copter's
size *centred* on the spiral point; those not entirely inside the image are invalid. The first
``(2r + 1)**2`` spiral points are exactly the square of Chebyshev radius ``r`` steps around the start,
so the result is the free rectangle nearest to the start in the Chebyshev metric (ties broken by spiral
order). Feeding the end point back as the next frame's start keeps the target from jumping (ch. 6.1).

Pixel coordinates are ``x`` = column, ``y`` = row (row 0 at the top). A rectangle of size ``(w, h)``
centred at ``(x, y)`` covers columns ``x - w//2 .. x - w//2 + w - 1`` and the same for rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from falter_gym.jit import HAVE_NUMBA
from falter_gym.jit import jit as _jit

THESIS_RECT_WH = (150, 50)
"""Copter rectangle of the thesis [px] at its 640x480 image (ch. 6.1)."""
THESIS_IMAGE_WH = (640, 480)
"""Image size the thesis's rectangle refers to [px]."""

_DIRECTIONS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))  # right, down, left, up
_RING_SEARCH_MAX = 4096
"""Spiral points tested ring by ring (without numba) before :func:`find_safe_area` switches to the
whole-image search."""
_WALK_MAX = 65536
"""Spiral points walked one by one (compiled) before :func:`find_safe_area` switches to the whole-image
search: a Chebyshev radius of 127 steps, beyond which one pass over the image costs less."""


@dataclass(frozen=True)
class SafeArea:
    """Result of the spiral scan.

    Attributes:
        centre: ``(x, y)`` centre of the free rectangle [px].
        rect: ``(x0, y0, w, h)`` top-left corner and size of the free rectangle [px].
        end: ``(x, y)`` point where the spiral stopped [px]; pass it as the next frame's start (ch. 6.1).
            The scan stops at the first free candidate, so it equals ``centre``.
        n_tested: number of spiral points visited, the start and invalid candidates included.
    """

    centre: tuple[int, int]
    rect: tuple[int, int, int, int]
    end: tuple[int, int]
    n_tested: int


def scaled_rect_wh(
    image_wh: tuple[int, int],
    base_rect_wh: tuple[int, int] = THESIS_RECT_WH,
    base_image_wh: tuple[int, int] = THESIS_IMAGE_WH,
) -> tuple[int, int]:
    """Scale the copter rectangle to another resolution, e.g. 150x50 px at 640x480 -> 15x5 px at 64x48.

    Args:
        image_wh: target image ``(W, H)`` [px].
        base_rect_wh: rectangle ``(w, h)`` at the base resolution [px].
        base_image_wh: base image ``(W, H)`` [px].

    Returns:
        ``(w, h)`` [px], each rounded and at least 1.
    """
    w = max(1, round(base_rect_wh[0] * image_wh[0] / base_image_wh[0]))
    h = max(1, round(base_rect_wh[1] * image_wh[1] / base_image_wh[1]))
    return int(w), int(h)


def centre_start(image_wh: tuple[int, int], rect_wh: tuple[int, int]) -> tuple[int, int]:
    """Spiral start whose rectangle is centred in the image (exact when sizes have equal parity) [px]."""
    (img_w, img_h), (w, h) = image_wh, rect_wh
    return (img_w - w) // 2 + w // 2, (img_h - h) // 2 + h // 2


def spiral_offsets(n: int) -> np.ndarray:
    """First ``n`` points of the square spiral (fig. 6.2) in steps, starting at ``(0, 0)``.

    Legs go right, down, left, up, ... (x right, y down) with lengths 1, 1, 2, 2, 3, 3, ...

    Returns:
        ``(n, 2)`` int64 array of ``(dx, dy)`` offsets [steps].
    """
    if n <= 0:
        return np.zeros((0, 2), dtype=np.int64)
    moves_needed = n - 1
    pairs = math.isqrt(moves_needed) + 1  # legs 1..pairs twice each give pairs*(pairs+1) >= n-1 moves
    lengths = np.repeat(np.arange(1, pairs + 1), 2)
    directions = np.array(_DIRECTIONS, dtype=np.int64)[np.arange(2 * pairs) % 4]
    moves = np.repeat(directions, lengths, axis=0)[:moves_needed]
    return np.vstack([np.zeros((1, 2), dtype=np.int64), np.cumsum(moves, axis=0)])


def spiral_index(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Position of integer offsets ``(dx, dy)`` [steps] in the spiral of :func:`spiral_offsets` (closed form).

    Cycle ``m`` (legs right, down, left, up of lengths ``2m+1, 2m+1, 2m+2, 2m+2``) starts at
    ``(-m, -m)`` after ``4m^2 + 2m`` moves; each offset lies on exactly one leg of one cycle.

    Returns:
        int64 array of spiral positions (``0`` for the start), the broadcast shape of the inputs.
    """
    x, y = np.broadcast_arrays(np.asarray(dx, np.int64), np.asarray(dy, np.int64))
    out = np.zeros(x.shape, np.int64)

    def moves(m: np.ndarray) -> np.ndarray:
        return 4 * m * m + 2 * m

    m = -y  # right leg: y = -m, x in [1 - m, m + 1]
    sel = (y <= 0) & (x >= 1 - m) & (x <= m + 1)
    out[sel] = (moves(m) + x + m)[sel]
    m = x - 1  # down leg: x = m + 1, y in [1 - m, m + 1]
    sel = (x >= 1) & (y >= 1 - m) & (y <= m + 1)
    out[sel] = (moves(m) + (2 * m + 1) + y + m)[sel]
    m = y - 1  # left leg: y = m + 1, x in [-m - 1, m]
    sel = (y >= 1) & (x >= -m - 1) & (x <= m)
    out[sel] = (moves(m) + 2 * (2 * m + 1) + m + 1 - x)[sel]
    m = -x - 1  # up leg: x = -m - 1, y in [-m - 1, m]
    sel = (x <= -1) & (y >= -m - 1) & (y <= m)
    out[sel] = (moves(m) + 2 * (2 * m + 1) + (2 * m + 2) + m + 1 - y)[sel]
    return out


def iter_spiral(start_xy: tuple[int, int], step: int = 1) -> Iterator[tuple[int, int]]:
    """Walk the square spiral point by point forever (the loop of fig. 6.2), yielding ``(x, y)`` [px]."""
    x, y = start_xy
    yield x, y
    leg = 0
    while True:
        dx, dy = _DIRECTIONS[leg % 4]
        for _ in range(leg // 2 + 1):
            x, y = x + dx * step, y + dy * step
            yield x, y
        leg += 1


def _prepare(
    binary: np.ndarray, rect_wh: tuple[int, int], start_xy: tuple[float, float] | None, step: int
) -> tuple[tuple[int, int], tuple[int, int, int, int], int] | None:
    """Shared set-up: clipped start, valid-centre box ``(xmin, xmax, ymin, ymax)`` and spiral length.

    Returns ``None`` when no rectangle of that size fits into the image.
    """
    if binary.ndim != 2:
        raise ValueError(f"binary image must be 2D (H, W), got shape {binary.shape}")
    if step < 1:
        raise ValueError(f"step must be >= 1 px, got {step}")
    img_h, img_w = binary.shape
    w, h = int(rect_wh[0]), int(rect_wh[1])
    if w < 1 or h < 1:
        raise ValueError(f"rectangle size must be positive, got {rect_wh}")
    if w > img_w or h > img_h:
        return None
    if start_xy is None:
        start = centre_start((img_w, img_h), (w, h))
    else:
        sx, sy = float(start_xy[0]), float(start_xy[1])
        if not (math.isfinite(sx) and math.isfinite(sy)):
            raise ValueError(f"start must be finite, got {start_xy}")
        start = (min(max(math.floor(sx + 0.5), 0), img_w - 1), min(max(math.floor(sy + 0.5), 0), img_h - 1))
    box = (w // 2, img_w - w + w // 2, h // 2, img_h - h + h // 2)
    reach = max(abs(start[0] - box[0]), abs(box[1] - start[0]), abs(start[1] - box[2]), abs(box[3] - start[1]))
    radius = -(-reach // step)
    return start, box, (2 * radius + 1) ** 2


def _result(x: int, y: int, rect_wh: tuple[int, int], n_tested: int) -> SafeArea:
    """Build the :class:`SafeArea` of the free candidate centred at ``(x, y)`` [px]."""
    w, h = int(rect_wh[0]), int(rect_wh[1])
    return SafeArea(centre=(x, y), rect=(x - w // 2, y - h // 2, w, h), end=(x, y), n_tested=n_tested)


@_jit
def _nb_spiral_walk(integral, sx, sy, step, w, h, xmin, xmax, ymin, ymax, limit):  # type: ignore[no-untyped-def]
    """The first ``limit`` points of :func:`iter_spiral` from ``(sx, sy)``: ``(x, y, n)`` of the first valid
    candidate whose rectangle's pixel count in ``integral`` is 0 (``n`` its 1-based spiral position), or
    ``(-1, -1, limit)``."""
    x, y, n = sx, sy, 1
    leg, left = 0, 1  # the leg (right, down, left, up, right, ...: lengths 1, 1, 2, 2, ...), its moves left
    while n <= limit:
        if xmin <= x <= xmax and ymin <= y <= ymax:
            x0, y0 = x - w // 2, y - h // 2
            count = integral[y0 + h, x0 + w] - integral[y0, x0 + w] - integral[y0 + h, x0] + integral[y0, x0]
            if count == 0:
                return x, y, n
        if left == 0:
            leg += 1
            left = leg // 2 + 1
        left -= 1
        d = leg % 4
        if d == 0:
            x += step
        elif d == 1:
            y += step
        elif d == 2:
            x -= step
        else:
            y -= step
        n += 1
    return -1, -1, limit


def find_safe_area(
    binary: np.ndarray,
    rect_wh: tuple[int, int],
    start_xy: tuple[float, float] | None = None,
    step: int = 1,
) -> SafeArea | None:
    """Spiral scan for the first all-zero rectangle (fig. 6.2), O(1) per candidate via an integral image.

    Candidates are tested in batches of whole spiral rings (vectorised), so the result is exactly that
    of testing them one by one in spiral order, see :func:`naive_find_safe_area`.

    Args:
        binary: ``(H, W)`` binary depth image, nonzero = obstacle, 0 = free.
        rect_wh: copter rectangle ``(w, h)`` [px].
        start_xy: ``(x, y)`` spiral start = centre of the first candidate [px]; ``None`` = image centre.
            Rounded half up to a pixel and clipped into the image.
        step: spiral step size [px].

    Returns:
        The first free :class:`SafeArea`, or ``None`` once the spiral has covered every valid centre.
    """
    binary = np.asarray(binary)
    prepared = _prepare(binary, rect_wh, start_xy, step)
    if prepared is None:
        return None
    (sx, sy), (xmin, xmax, ymin, ymax), n_total = prepared
    w, h = int(rect_wh[0]), int(rect_wh[1])
    integral = cv2.integral((binary != 0).astype(np.uint8), sdepth=cv2.CV_32S)
    done, radius = 0, 0
    if HAVE_NUMBA:  # near the start (the usual case): the spiral walked point by point, O(1) per candidate
        limit = min(n_total, _WALK_MAX)
        x, y, n = _nb_spiral_walk(integral, sx, sy, step, w, h, xmin, xmax, ymin, ymax, limit)
        if x >= 0:
            return _result(int(x), int(y), rect_wh, int(n))
        done = limit
    # (without numba) whole spiral rings in batches until one holds a free candidate
    while done < min(n_total, _RING_SEARCH_MAX):
        upto = min((2 * radius + 1) ** 2, n_total)
        offsets = spiral_offsets(upto)[done:]
        xs, ys = sx + offsets[:, 0] * step, sy + offsets[:, 1] * step
        valid = (xs >= xmin) & (xs <= xmax) & (ys >= ymin) & (ys <= ymax)
        x0 = np.where(valid, xs - w // 2, 0)
        y0 = np.where(valid, ys - h // 2, 0)
        count = integral[y0 + h, x0 + w] - integral[y0, x0 + w] - integral[y0 + h, x0] + integral[y0, x0]
        free = np.flatnonzero(valid & (count == 0))
        if free.size:
            i = int(free[0])
            return _result(int(xs[i]), int(ys[i]), rect_wh, done + i + 1)
        done, radius = upto, max(1, 2 * radius)
    if done >= n_total:
        return None
    # Further out: every valid candidate of the step lattice at once, the first free one in spiral order
    # by its closed-form spiral position (the same result as walking on, in O(W H) whatever the image).
    kx = np.arange(-((sx - xmin) // step), (xmax - sx) // step + 1)
    ky = np.arange(-((sy - ymin) // step), (ymax - sy) // step + 1)
    x0, y0 = sx + int(kx[0]) * step - w // 2, sy + int(ky[0]) * step - h // 2  # first corner
    cols, rows = slice(x0, x0 + len(kx) * step, step), slice(y0, y0 + len(ky) * step, step)
    cols_w, rows_h = slice(x0 + w, x0 + w + len(kx) * step, step), slice(y0 + h, y0 + h + len(ky) * step, step)
    count = integral[rows_h, cols_w] - integral[rows, cols_w] - integral[rows_h, cols] + integral[rows, cols]
    jy, jx = np.nonzero(count == 0)
    if not jy.size:
        return None
    order = spiral_index(kx[jx], ky[jy])
    i = int(np.argmin(order))
    return _result(int(sx + kx[jx[i]] * step), int(sy + ky[jy[i]] * step), rect_wh, int(order[i]) + 1)


def naive_find_safe_area(
    binary: np.ndarray,
    rect_wh: tuple[int, int],
    start_xy: tuple[float, float] | None = None,
    step: int = 1,
) -> SafeArea | None:
    """Reference spiral scan that checks every candidate's pixels one rectangle at a time (benchmarks).

    Same arguments, semantics and result as :func:`find_safe_area`, O(w h) per candidate.
    """
    binary = np.asarray(binary)
    prepared = _prepare(binary, rect_wh, start_xy, step)
    if prepared is None:
        return None
    start, (xmin, xmax, ymin, ymax), n_total = prepared
    w, h = int(rect_wh[0]), int(rect_wh[1])
    for n, (x, y) in enumerate(iter_spiral(start, step), start=1):
        if n > n_total:
            return None
        if xmin <= x <= xmax and ymin <= y <= ymax:
            x0, y0 = x - w // 2, y - h // 2
            if not binary[y0 : y0 + h, x0 : x0 + w].any():
                return _result(x, y, rect_wh, n)
    return None  # pragma: no cover - iter_spiral is infinite
