"""Compiled inner loops of the expert's mapping planner, each beside its numpy reference.

``map_frame_points`` places a frame's obstacle pixels (camera frame -> tilt -> yaw rotation, height
window) and counts them into their cells and bands (:meth:`ObstacleMap.add_points`) in one pass, leaving
out min-depth pixels whose ray crosses a known wall first (``rays_meet_known_reference``, the expert's
``map_skip_near``); its reference :func:`map_frame_points_reference` does the same with numpy.

The expert marks, every frame, the floor cells that each sub-sampled camera ray looked through in each
height band (tens of thousands of sample points): ``mark_band_rays``. The numpy reference computes each
ray's stretch inside each band and builds every sample point; the numba loop walks the same samples with
the same floating-point operations in the same order, so both mark *identical* cells
(``tests/test_expert_kernels.py``). Without numba the references are used.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import numpy as np

from falter_gym.jit import HAVE_NUMBA
from falter_gym.jit import jit as _jit
from falter_gym.planning.obstacle_map import ObstacleMap, rotate_z


def mark_ray_stretches_reference(
    seen: np.ndarray,
    origin: np.ndarray,
    offset: np.ndarray,
    rays_xy: np.ndarray,
    t_lo: np.ndarray,
    t_hi: np.ndarray,
    steps: np.ndarray,
    yaw: float,
    resolution: float,
) -> None:
    """Mark ``seen[b]`` cells along each ray's stretch ``t_lo[b, r] <= t <= t_hi[b, r]``.

    Args:
        seen: ``(bands, n, n)`` bool, updated in place; cell ``(row, col)`` covers
            ``floor(y / resolution) + n // 2``, ``floor(x / resolution) + n // 2`` (as ``ObstacleMap``).
        origin: ``(2,)`` copter position in the map frame [m].
        offset: ``(2,)`` camera position relative to the copter, yaw frame [m].
        rays_xy: ``(R, 2)`` horizontal components of the rays (yaw frame) per metre of range.
        t_lo, t_hi: ``(bands, R)`` range [m] of the stretch of each ray inside each band.
        steps: ``(S,)`` ascending sample ranges [m].
        yaw: heading [rad] from the yaw frame to the map frame.
        resolution: cell edge [m].
    """
    inside = (steps >= t_lo[..., None]) & (steps <= t_hi[..., None])  # (bands, rays, steps)
    bi, ri, si = np.nonzero(inside)
    if len(ri) == 0:
        return
    x = rays_xy[ri, 0] * steps[si] + offset[0]
    y = rays_xy[ri, 1] * steps[si] + offset[1]
    c, s = math.cos(yaw), math.sin(yaw)
    wx, wy = origin[0] + (c * x - s * y), origin[1] + (s * x + c * y)
    half = seen.shape[1] // 2
    row = np.floor(wy / resolution).astype(np.int64) + half
    col = np.floor(wx / resolution).astype(np.int64) + half
    n = seen.shape[1]
    ok = (row >= 0) & (col >= 0) & (row < n) & (col < n)
    seen[bi[ok], row[ok], col[ok]] = True


def count_body_points_reference(
    omap: ObstacleMap, body: np.ndarray, origin: np.ndarray, yaw: float, height: float, z_lo: float, z_hi: float
) -> None:
    """Count ``(N, 3)`` obstacle points in the (tilt-corrected) yaw frame [m], relative to the copter at
    odometry ``origin`` (2,) [m] and ``height`` [m], heading ``yaw`` [rad], into ``omap``; points whose
    height is not strictly between ``z_lo`` and ``z_hi`` [m] (floor, ceiling) are left out."""
    xy = np.asarray(origin, float) + rotate_z(body[:, :2], yaw)
    z = height + body[:, 2]
    keep = (z > z_lo) & (z < z_hi)
    omap.add_points(np.column_stack([xy[keep], z[keep]]))


def rays_meet_known_reference(
    points: np.ndarray,
    offset: np.ndarray,
    tilt: np.ndarray,
    origin: np.ndarray,
    yaw: float,
    known: np.ndarray,
    resolution: float,
    n_samples: int,
) -> np.ndarray:
    """Which camera rays meet a known cell before their point: ``(N,)`` bool.

    Args:
        points: ``(N, 3)`` points in the camera frame [m] (each pixel's ray up to its reading).
        offset: ``(3,)`` camera position in the copter's body frame [m].
        tilt: ``(3, 3)`` body-to-yaw-frame rotation (roll, pitch).
        origin: ``(2,)`` copter position in the map frame [m]; ``yaw`` [rad] its heading.
        known: ``(n, n)`` bool floor-map cells, cell ``(row, col)`` as in ``ObstacleMap``; samples off the
            map are clipped to its edge.
        resolution: cell edge [m].
        n_samples: samples per ray at ``k / n_samples`` of the point, ``k = 1..n_samples``.
    """
    fractions = np.arange(1, n_samples + 1) / n_samples
    ray = (points[:, None, :] * fractions[None, :, None] + offset) @ tilt.T  # (N, S, 3)
    xy = np.asarray(origin, float) + rotate_z(ray[..., :2], yaw)
    n = known.shape[0]
    cells = np.clip(np.floor(xy[..., ::-1] / resolution).astype(np.int64) + n // 2, 0, n - 1)
    return known[cells[..., 0], cells[..., 1]].any(axis=1)


@_jit
def _nb_ray_meets(p0, p1, p2, offset, tilt, ox, oy, c, s, known, resolution, n_samples):  # type: ignore[no-untyped-def]
    """Whether the camera-frame ray to ``(p0, p1, p2)`` meets a known cell: one ray of
    :func:`rays_meet_known_reference` (the tilt product summed in index order), stopping at its first."""
    n = known.shape[0]
    half = n // 2
    for k in range(1, n_samples + 1):
        f = k / n_samples
        q0 = p0 * f + offset[0]
        q1 = p1 * f + offset[1]
        q2 = p2 * f + offset[2]
        x = q0 * tilt[0, 0] + q1 * tilt[0, 1] + q2 * tilt[0, 2]
        y = q0 * tilt[1, 0] + q1 * tilt[1, 1] + q2 * tilt[1, 2]
        wx = ox + (c * x - s * y)
        wy = oy + (s * x + c * y)
        row = min(max(int(np.floor(wy / resolution)) + half, 0), n - 1)
        col = min(max(int(np.floor(wx / resolution)) + half, 0), n - 1)
        if known[row, col]:
            return True
    return False


@_jit
def _nb_rays_meet(points, offset, tilt, ox, oy, c, s, known, resolution, n_samples):  # type: ignore[no-untyped-def]
    out = np.zeros(points.shape[0], np.bool_)
    for i in range(points.shape[0]):
        p0, p1, p2 = points[i, 0], points[i, 1], points[i, 2]
        out[i] = _nb_ray_meets(p0, p1, p2, offset, tilt, ox, oy, c, s, known, resolution, n_samples)
    return out


def rays_meet_known(
    points: np.ndarray,
    offset: np.ndarray,
    tilt: np.ndarray,
    origin: np.ndarray,
    yaw: float,
    known: np.ndarray,
    resolution: float,
    n_samples: int,
) -> np.ndarray:
    """:func:`rays_meet_known_reference` compiled, one ray at a time (tested equal to the reference)."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return rays_meet_known_reference(points, offset, tilt, origin, yaw, known, resolution, n_samples)
    return _nb_rays_meet(
        np.ascontiguousarray(points, dtype=float).reshape(-1, 3),
        np.asarray(offset, float),
        np.ascontiguousarray(tilt, dtype=float),
        float(origin[0]),
        float(origin[1]),
        math.cos(yaw),
        math.sin(yaw),
        np.ascontiguousarray(known, dtype=np.bool_),
        float(resolution),
        int(n_samples),
    )


def band_stretches(
    rays_z: np.ndarray, reach: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float
) -> tuple[np.ndarray, np.ndarray]:
    """The range ``[t_lo, t_hi]`` [m] of each ray inside each height band, ``(bands, R)`` each.

    Args:
        rays_z: ``(R,)`` vertical component of each ray per metre of range.
        reach: ``(R,)`` each ray's reading [m]; a stretch ends ``margin`` [m] before it.
        lo, hi: ``(bands, 1)`` band bottoms and tops relative to the camera's height [m].
    A level ray (``|rays_z| < 1e-9``) stays inside the band it starts in, and outside the others."""
    s = rays_z[None, :]
    flat = np.abs(s) < 1e-9
    level = (lo <= 0) & (hi >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = lo / s, hi / s
    t_lo = np.where(flat, np.where(level, 0.0, np.inf), np.minimum(t1, t2))
    t_hi = np.where(flat, np.where(level, np.inf, -np.inf), np.maximum(t1, t2))
    return np.maximum(t_lo, 0.0), np.minimum(t_hi, reach[None, :] - margin)


def mark_band_rays_reference(
    seen: np.ndarray,
    origin: np.ndarray,
    offset: np.ndarray,
    rays: np.ndarray,
    reach: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    margin: float,
    steps: np.ndarray,
    yaw: float,
    resolution: float,
) -> None:
    """:func:`band_stretches` of ``rays`` ``(R, 3)`` (yaw frame, per metre), then
    :func:`mark_ray_stretches_reference` along them."""
    t_lo, t_hi = band_stretches(rays[:, 2], reach, lo, hi, margin)
    mark_ray_stretches_reference(seen, origin, offset, rays[:, :2], t_lo, t_hi, steps, yaw, resolution)


@_jit
def _nb_mark_bands(seen, ox, oy, fx, fy, rays, t_end, lo, hi, steps, c, s, resolution):  # type: ignore[no-untyped-def]
    n = seen.shape[1]
    half = n // 2
    for b in range(lo.shape[0]):
        level = lo[b] <= 0 and hi[b] >= 0
        for r in range(rays.shape[0]):
            rz = rays[r, 2]
            if abs(rz) < 1e-9:
                t_lo, t_hi = (0.0, np.inf) if level else (np.inf, -np.inf)
            else:
                t1, t2 = lo[b] / rz, hi[b] / rz
                t_lo, t_hi = min(t1, t2), max(t1, t2)
            t_lo = max(t_lo, 0.0)
            t_hi = min(t_hi, t_end[r])
            rx, ry = rays[r, 0], rays[r, 1]
            # The steps in [t_lo, t_hi] by bisection (steps ascend): the same samples as scanning all
            # steps and skipping those outside, without visiting them.
            for i in range(np.searchsorted(steps, t_lo), np.searchsorted(steps, t_hi, side="right")):
                t = steps[i]
                x = rx * t + fx
                y = ry * t + fy
                wx = ox + (c * x - s * y)
                wy = oy + (s * x + c * y)
                row = int(np.floor(wy / resolution)) + half
                col = int(np.floor(wx / resolution)) + half
                if 0 <= row < n and 0 <= col < n:
                    seen[b, row, col] = True


def mark_band_rays(
    seen: np.ndarray,
    origin: np.ndarray,
    offset: np.ndarray,
    rays: np.ndarray,
    reach: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    margin: float,
    steps: np.ndarray,
    yaw: float,
    resolution: float,
) -> None:
    """Exactly :func:`mark_band_rays_reference` (same cells), the stretches and the marking in one
    compiled loop; ``steps`` must ascend. One ``reach`` per ray, else ValueError (the compiled loop does not
    check its indices)."""
    if len(reach) != len(rays):
        raise ValueError(f"mark_band_rays: {len(rays)} rays but {len(reach)} reach values; one per ray")
    if not HAVE_NUMBA:  # pragma: no cover
        mark_band_rays_reference(seen, origin, offset, rays, reach, lo, hi, margin, steps, yaw, resolution)
        return
    _nb_mark_bands(
        seen,
        float(origin[0]),
        float(origin[1]),
        float(offset[0]),
        float(offset[1]),
        np.ascontiguousarray(rays, dtype=float),
        np.ascontiguousarray(reach - margin, dtype=float),  # in reach's dtype, as the reference
        np.ascontiguousarray(np.ravel(lo), dtype=float),
        np.ascontiguousarray(np.ravel(hi), dtype=float),
        np.ascontiguousarray(steps, dtype=float),
        math.cos(yaw),
        math.sin(yaw),
        float(resolution),
    )


def map_frame_points_reference(
    omap: ObstacleMap,
    rays: np.ndarray,
    depth: np.ndarray,
    mask: np.ndarray,
    offset: np.ndarray,
    tilt: np.ndarray,
    origin: np.ndarray,
    yaw: float,
    height: float,
    z_lo: float,
    z_hi: float,
    skip_near: float | None,
    n_samples: int,
) -> np.ndarray:
    """One frame's obstacle points into ``omap``; returns them in the camera frame ``(N, 3)`` [m].

    Args:
        rays: ``(..., 3)`` camera-frame rays per metre of z-depth, one per pixel; ``depth`` the pixels'
            readings [m] and ``mask`` the obstacle pixels, both of the rays' leading shape.
        offset, tilt: camera position in the body frame [m] and the body-to-yaw-frame rotation.
        origin, yaw, height: the copter in the map frame [m], [rad], [m].
        z_lo, z_hi: points not strictly between these heights [m] (floor, ceiling) are not counted.
        skip_near: with a known floor map, a pixel reading at most this [m] (the clamped minimum) is not
            counted when its ray meets a known cell first (:func:`rays_meet_known_reference`); ``None``: no test.
        n_samples: samples per ray of that test.
    """
    pts = rays[mask] * depth[mask][:, None]
    if len(pts) == 0:
        return pts
    body = (pts + offset) @ tilt.T
    if skip_near is not None and omap.known is not None:
        near = np.flatnonzero(depth[mask] <= skip_near)
        if len(near):
            walls = rays_meet_known_reference(
                pts[near], offset, tilt, origin, yaw, omap.known, omap.resolution, n_samples
            )
            if walls.any():
                body = np.delete(body, near[walls], axis=0)
    count_body_points_reference(omap, body, origin, yaw, height, z_lo, z_hi)
    return pts


@_jit
def _nb_frame_points(  # type: ignore[no-untyped-def]
    rays, depth, mask, offset, tilt, skip, near_depth, known, n_samples,
    counts, ox, oy, c, s, height, z_lo, z_hi, resolution, centres, band_half,
):  # fmt: skip
    n_pts = 0
    for i in range(depth.shape[0]):
        if mask[i]:
            n_pts += 1
    pts = np.empty((n_pts, 3))
    n = counts.shape[1]
    half = n // 2
    k = 0
    for i in range(depth.shape[0]):
        if not mask[i]:
            continue
        d = depth[i]
        p0, p1, p2 = rays[i, 0] * d, rays[i, 1] * d, rays[i, 2] * d
        pts[k, 0], pts[k, 1], pts[k, 2] = p0, p1, p2
        k += 1
        if skip and d <= near_depth:
            if _nb_ray_meets(p0, p1, p2, offset, tilt, ox, oy, c, s, known, resolution, n_samples):
                continue
        q0, q1, q2 = p0 + offset[0], p1 + offset[1], p2 + offset[2]
        x = q0 * tilt[0, 0] + q1 * tilt[0, 1] + q2 * tilt[0, 2]
        y = q0 * tilt[1, 0] + q1 * tilt[1, 1] + q2 * tilt[1, 2]
        z = height + (q0 * tilt[2, 0] + q1 * tilt[2, 1] + q2 * tilt[2, 2])
        if not (z > z_lo and z < z_hi):
            continue
        wx = ox + (c * x - s * y)
        wy = oy + (s * x + c * y)
        r = int(np.floor(wy / resolution)) + half
        col = int(np.floor(wx / resolution)) + half
        if r < 0 or col < 0 or r >= n or col >= n:
            continue
        for b in range(centres.shape[0]):
            if abs(z - centres[b]) <= band_half:
                counts[b, r, col] += 1
    return pts


def map_frame_points(
    omap: ObstacleMap,
    rays: np.ndarray,
    depth: np.ndarray,
    mask: np.ndarray,
    offset: np.ndarray,
    tilt: np.ndarray,
    origin: np.ndarray,
    yaw: float,
    height: float,
    z_lo: float,
    z_hi: float,
    skip_near: float | None,
    n_samples: int,
) -> np.ndarray:
    """:func:`map_frame_points_reference` in one compiled pass over the pixels (the tilt product summed in
    index order; tested equal to the reference)."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return map_frame_points_reference(
            omap, rays, depth, mask, offset, tilt, origin, yaw, height, z_lo, z_hi, skip_near, n_samples
        )
    skip = skip_near is not None and omap.known is not None
    known = omap.known if skip else np.zeros((1, 1), np.bool_)
    return _nb_frame_points(
        np.ascontiguousarray(rays, dtype=float).reshape(-1, 3),
        np.ascontiguousarray(depth).reshape(-1),
        np.ascontiguousarray(mask, dtype=np.bool_).reshape(-1),
        np.asarray(offset, float),
        np.ascontiguousarray(tilt, dtype=float),
        skip,
        float(depth.dtype.type(skip_near)) if skip else 0.0,  # compared in depth's dtype, as the reference
        known,
        int(n_samples),
        omap.counts,
        float(origin[0]),
        float(origin[1]),
        math.cos(yaw),
        math.sin(yaw),
        float(height),
        float(z_lo),
        float(z_hi),
        float(omap.resolution),
        np.asarray(omap.band_centres, float),
        float(omap.band_half),
    )


@_jit
def _nb_in_cone(out, flat, bearing, yaw, limit):  # type: ignore[no-untyped-def]
    two_pi = 2.0 * np.pi
    for i in range(flat.shape[0]):
        x = bearing[i] - yaw + np.pi
        # x % two_pi without the fmod call where one period's shift gives it exactly: fmod is exact, and
        # on [two_pi, 2 two_pi) it is x - two_pi, which is exact too (Sterbenz); on [-two_pi, 0) it is x,
        # to which the sign rule adds two_pi (one rounding, the same addition numpy makes).
        if 0.0 <= x < two_pi:
            r = x
        elif two_pi <= x < 2.0 * two_pi:
            r = x - two_pi
        elif -two_pi <= x < 0.0:
            r = x + two_pi
        else:
            r = x % two_pi
        out[flat[i]] = abs(r - np.pi) < limit


def in_cone_reference(bearing: np.ndarray, yaw: float, limit: float) -> np.ndarray:
    """Whether each ``bearing`` [rad] lies within ``limit`` [rad] of ``yaw`` [rad] (wrapped to [-pi, pi))."""
    return np.abs((bearing - yaw + np.pi) % (2 * np.pi) - np.pi) < limit


def mark_in_cone_reference(out: np.ndarray, flat: np.ndarray, bearing: np.ndarray, yaw: float, limit: float) -> None:
    """``out[flat] = in_cone_reference(bearing, yaw, limit)``."""
    out[flat] = in_cone_reference(bearing, yaw, limit)


def mark_in_cone(out: np.ndarray, flat: np.ndarray, bearing: np.ndarray, yaw: float, limit: float) -> None:
    """``out[flat] = in_cone_reference(bearing, yaw, limit)`` in one compiled loop, bit for bit: numba's
    float ``%`` is Python's, which is numpy's ``remainder`` (fmod, then the divisor's sign), and within a
    period of the range it is computed without fmod, exactly as fmod gives it."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        mark_in_cone_reference(out, flat, bearing, yaw, limit)
        return
    _nb_in_cone(out, flat, np.ascontiguousarray(bearing, dtype=float), float(yaw), float(limit))


@_jit
def _nb_mark_points(seen, band, ox, oy, offsets, resolution):  # type: ignore[no-untyped-def]
    n = seen.shape[1]
    half = n // 2
    for i in range(offsets.shape[0]):
        row = int(np.floor((oy + offsets[i, 1]) / resolution)) + half
        col = int(np.floor((ox + offsets[i, 0]) / resolution)) + half
        if 0 <= row < n and 0 <= col < n:
            seen[band, row, col] = True


def mark_points_seen_reference(omap: ObstacleMap, origin: np.ndarray, offsets: np.ndarray, band: int) -> None:
    """:meth:`ObstacleMap.mark_seen` of the points ``origin + offsets`` [m] in ``band``."""
    omap.mark_seen(np.asarray(origin, float) + offsets, band)


def mark_points_seen(omap: ObstacleMap, origin: np.ndarray, offsets: np.ndarray, band: int) -> None:
    """Exactly ``omap.mark_seen(origin + offsets, band)`` (:meth:`ObstacleMap.mark_seen`: the same cells,
    off-map points left out): the cells of the ``(N, 2)`` points ``origin + offsets`` [m] observed in
    ``band``, in one compiled loop (the expert's own disc, every frame)."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        mark_points_seen_reference(omap, origin, offsets, band)
        return
    assert omap.seen is not None
    _nb_mark_points(
        omap.seen,
        int(band),
        float(origin[0]),
        float(origin[1]),
        np.ascontiguousarray(offsets, dtype=float).reshape(-1, 2),
        float(omap.resolution),
    )


@_jit
def _nb_band_window(counts, band, known, seen, r_lo, c_lo, size, min_hits, use_known, use_seen):  # type: ignore[no-untyped-def]
    n = counts.shape[1]
    out = np.ones((size, size), np.bool_)
    for i in range(size):
        r = r_lo + i
        if r < 0 or r >= n:
            continue
        for j in range(size):
            col = c_lo + j
            if col < 0 or col >= n:
                continue
            occupied = counts[band, r, col] >= min_hits
            if use_known and known[r, col]:
                occupied = True
            if use_seen and not seen[band, r, col]:
                occupied = True
            out[i, j] = occupied
    return out


def band_window(
    omap: ObstacleMap, band: int, centre_xy: np.ndarray, half_cells: int, min_hits: int, unseen_blocks: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Exactly :meth:`ObstacleMap.window` (the same cells), in one compiled pass over the window."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return omap.window(band, centre_xy, half_cells, min_hits, unseen_blocks)
    lo = omap.to_cell(centre_xy) - half_cells
    use_known = omap.known is not None
    use_seen = unseen_blocks and omap.seen is not None
    dummy = np.zeros((1, 1), np.bool_)
    out = _nb_band_window(
        omap.counts,
        int(band),
        omap.known if use_known else dummy,
        omap.seen if use_seen else dummy[None],
        int(lo[0]),
        int(lo[1]),
        2 * int(half_cells) + 1,
        int(min_hits),
        use_known,
        use_seen,
    )
    return out, lo


@_jit
def _nb_nearest_free(grid, r0, c0):  # type: ignore[no-untyped-def]
    best, br, bc = -1, -1, -1
    for r in range(grid.shape[0]):
        dr = r - r0
        for c in range(grid.shape[1]):
            if not grid[r, c]:
                dc = c - c0
                d2 = dr * dr + dc * dc
                if best < 0 or d2 < best:
                    best, br, bc = d2, r, c
    return br, bc


def nearest_free_reference(grid: np.ndarray, cell: tuple[int, int]) -> tuple[int, int] | None:
    """The free cell of ``grid`` nearest to ``cell`` (squared cell distance; the first in row-major order
    among equals), or None when every cell is occupied."""
    free = np.argwhere(~grid)
    if len(free) == 0:
        return None
    j = int(np.argmin(((free - np.asarray(cell)) ** 2).sum(axis=1)))
    return int(free[j, 0]), int(free[j, 1])


def nearest_free(grid: np.ndarray, cell: tuple[int, int]) -> tuple[int, int] | None:
    """Exactly :func:`nearest_free_reference`, compiled (no list of all free cells)."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return nearest_free_reference(grid, cell)
    r, c = _nb_nearest_free(np.ascontiguousarray(grid, dtype=np.bool_), int(cell[0]), int(cell[1]))
    return None if r < 0 else (int(r), int(c))


@_jit
def _nb_tube_first_hit(points, s0, s1, s2, u, horiz, vert, rw, rh, length):  # type: ignore[no-untyped-def]
    best = length
    for i in range(points.shape[0]):
        p0, p1, p2 = points[i, 0] - s0, points[i, 1] - s1, points[i, 2] - s2
        a = p0 * u[0] + p1 * u[1] + p2 * u[2]
        if not (a > 0.0 and a < length):
            continue
        l0, l1, l2 = p0 - a * u[0], p1 - a * u[1], p2 - a * u[2]
        h = (l0 * horiz[0] + l1 * horiz[1] + l2 * horiz[2]) / rw
        v = (l0 * vert[0] + l1 * vert[1] + l2 * vert[2]) / rh
        if h * h + v * v < 1.0 and a < best:
            best = a
    return best


def tube_first_hit(
    points: np.ndarray,
    start: np.ndarray,
    u: np.ndarray,
    horiz: np.ndarray,
    vert: np.ndarray,
    rw: float,
    rh: float,
    length: float,
) -> float:
    """The least distance [m] along the unit ``u`` from ``start`` of the ``(N, 3)`` ``points`` [m] inside the
    elliptic tube (half axes ``rw`` along ``horiz``, ``rh`` along ``vert`` [m]) between 0 and ``length``;
    ``length`` if none (the expert's swept-tube check)."""
    if not HAVE_NUMBA:  # pragma: no cover - numba is a dependency
        return tube_first_hit_reference(points, start, u, horiz, vert, rw, rh, length)
    s = np.asarray(start, float)
    return float(_nb_tube_first_hit(points, float(s[0]), float(s[1]), float(s[2]), u, horiz, vert, rw, rh, length))


def tube_first_hit_reference(
    points: np.ndarray,
    start: np.ndarray,
    u: np.ndarray,
    horiz: np.ndarray,
    vert: np.ndarray,
    rw: float,
    rh: float,
    length: float,
) -> float:
    """:func:`tube_first_hit` with numpy (the products summed in index order, as the compiled loop)."""
    p = np.asarray(points, float) - np.asarray(start, float)
    along = p[:, 0] * u[0] + p[:, 1] * u[1] + p[:, 2] * u[2]
    lat = p - along[:, None] * u
    h = (lat[:, 0] * horiz[0] + lat[:, 1] * horiz[1] + lat[:, 2] * horiz[2]) / rw
    v = (lat[:, 0] * vert[0] + lat[:, 1] * vert[1] + lat[:, 2] * vert[2]) / rh
    hits = along[(h * h + v * v < 1.0) & (along > 0.0) & (along < length)]
    return float(hits.min()) if len(hits) else float(length)


@contextlib.contextmanager
def numpy_references() -> Iterator[None]:
    """Within this context the expert (:mod:`falter_gym.baselines.expert`) runs the numpy reference of each
    of its compiled loops instead: the same cells and actions (``tests/test_expert_kernels.py``), at about
    twice the time (``benchmarks/planner_speed.py``)."""
    from falter_gym.baselines import expert  # (imports this module)

    swaps = {
        "band_window": ObstacleMap.window,
        "nearest_free": nearest_free_reference,
        "tube_first_hit": tube_first_hit_reference,
        "mark_band_rays": mark_band_rays_reference,
        "map_frame_points": map_frame_points_reference,
        "rays_meet_known": rays_meet_known_reference,
        "mark_points_seen": mark_points_seen_reference,
        "mark_in_cone": mark_in_cone_reference,
    }
    saved = {name: getattr(expert, name) for name in swaps}
    try:
        for name, reference in swaps.items():
            setattr(expert, name, reference)
        yield
    finally:
        for name, compiled in saved.items():
            setattr(expert, name, compiled)
