"""Exact analytic depth for the simulated Kinect: rays against yawed boxes and upright cylinders.

This replaces pybullet's ``getCameraImage`` / ``rayTestBatch`` for the depth sensor. Every static body of a
world is a primitive (see :mod:`falter_gym.envs.primitives`), so each beam can be intersected exactly:

* boxes (rotated about world z) with the slab method in the box's own frame,
* upright cylinders with the quadratic for the mantle plus the slab ``|z - cz| <= hz`` for the caps.

Frames and units
----------------
Camera frame: x forward (optical axis), y left, z up. ``rotation`` maps camera-frame vectors to the
world frame (``v_world = rotation @ v_cam``). All lengths in metres.

A beam is ``origin + t * (rotation @ d)`` with ``d`` its camera-frame direction. :func:`beam_directions`
returns directions whose forward component is exactly 1, so the ray parameter ``t`` *is* the z-depth
(the perpendicular distance along the optical axis, DESIGN.md "Frames and units"). For arbitrary
directions with a positive forward component ``d_x`` the reported depth is ``t * d_x``.

Semantics of :meth:`RayCaster.depth`
------------------------------------
* The z-depth of the nearest intersection with ``t > 0`` (primitives are closed solids).
* A ray whose origin lies inside (or on the surface of, pointing inward) a primitive reports ``0.0``.
* ``np.inf`` where nothing is hit, or where the nearest hit is farther than ``max_range`` in z-depth.
* Rays that only graze an edge or run exactly inside a face plane are measure-zero cases and may go
  either way.

Speed
-----
Before any per-ray work every primitive is culled against the view volume: its 8 corners (a cylinder's
bounding box) are moved into the camera frame, the solid is clipped to ``near <= x <= max_range``, and
the clipped solid's projected bounding rectangle ``[u, v] = [y/x, z/x]`` selects the only beams that can
hit it (exact: a beam hitting the solid at a z-depth in that range passes through the clipped solid).
For the usual pinhole grid (``y/x`` depends only on the column, ``z/x`` only on the row) the rectangle
is a row range times a column range; other direction arrays fall back to a per-pixel rectangle test.
The numba backend also visits primitives front to back and skips beams that already hit something
nearer than the primitive's nearest point.

Two backends compute the same thing: ``"numba"`` (a compiled loop, ``cache=True``, so the ~2 s compile
happens once per installation and later processes load it in ~0.3 s; used when numba is importable)
and ``"numpy"`` (vectorised over (beam, primitive) pairs; the fallback). Measured on one core with a
16 x 12 m room of 60 boxes and 10 cylinders (``benchmarks/raycast_speed.py``): numba ~0.12 ms per
64x48 frame and ~9 ms per 640x480 frame; numpy ~1.2 ms and ~130 ms.

Usage: one ``RayCaster`` per world (construction is cheap, O(primitives)); ``depth`` is pure
and re-entrant (the numba kernel releases the GIL).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

try:  # numba is optional: the numpy backend computes the same depths, only slower.
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "RayCaster", "beam_directions"]

Backend = Literal["auto", "numba", "numpy"]

#: Near clipping distance [m] used only for culling (a ray hitting a solid closer than this still
#: passes through the clipped solid unless the solid is thinner than this).
_NEAR = 1e-6
#: Relative widening of the culling rectangle [tangent units, ~1e-5 rad], so that rounding and a rotation
#: that is orthonormal only to ``_ORTHO_TOL`` never cull a beam that hits.
_RECT_MARGIN = 1e-5
#: How far ``rotation.T @ rotation`` may be from the identity (the culling relies on ``rotation.T`` being
#: its inverse).
_ORTHO_TOL = 1e-6

# Corner k of a box has local offset (+-hx, +-hy, +-hz) with the signs from bits 0, 1, 2 of k.
_CORNER_SIGNS = np.array([[(k & 1) * 2 - 1, (k >> 1 & 1) * 2 - 1, (k >> 2 & 1) * 2 - 1] for k in range(8)], float)
# The 12 edges: corners differing in exactly one bit.
_EDGES = np.array([(k, k | b) for k in range(8) for b in (1, 2, 4) if not k & b], dtype=np.int64)


def beam_directions(width: int, height: int, hfov_deg: float = 57.0, vfov_deg: float = 43.0) -> np.ndarray:
    """Camera-frame beam directions of a ``width`` x ``height`` pinhole depth camera.

    Returns an array ``(height, width, 3)``: pixel (row ``i``, column ``j``), row 0 at the top and
    column 0 at the left, looks along ``[1, -tan(hfov/2) * ((2j+1)/W - 1), tan(vfov/2) * (1 - (2i+1)/H)]``
    (x forward, y left, z up). The forward component is exactly 1, so a ray parameter equals z-depth.
    ``hfov_deg`` / ``vfov_deg`` are the full horizontal / vertical fields of view [deg].
    """
    if width < 1 or height < 1:
        raise ValueError(f"width and height must be >= 1, got {width}x{height}")
    if not (0.0 < hfov_deg < 180.0 and 0.0 < vfov_deg < 180.0):
        raise ValueError(f"fields of view must be in (0, 180) deg, got {hfov_deg}, {vfov_deg}")
    ty = np.tan(np.radians(hfov_deg) / 2.0)
    tz = np.tan(np.radians(vfov_deg) / 2.0)
    # Same as the formula above, written with an exact integer numerator so that the grid is exactly
    # symmetric about the optical axis (and an odd grid has a beam exactly on it).
    cols = ty * ((width - 1.0 - 2.0 * np.arange(width)) / width)
    rows = tz * ((height - 1.0 - 2.0 * np.arange(height)) / height)
    out = np.empty((height, width, 3))
    out[..., 0] = 1.0
    out[..., 1] = cols[None, :]
    out[..., 2] = rows[:, None]
    return out


# ----------------------------------------------------------------------------------------------------
# numba backend: plain scalar loops, compiled when numba is available.
# ----------------------------------------------------------------------------------------------------


def _jit(fn):  # type: ignore[no-untyped-def]
    """Compile ``fn`` with numba (cached on disk) when available, else return it unchanged."""
    return _njit(cache=True, fastmath=False, nogil=True)(fn) if HAVE_NUMBA else fn


@_jit
def _nb_clip_rect(cam: np.ndarray, near: float, far: float, rect: np.ndarray) -> float:
    """Projected bounds of a box (corners ``cam`` (8,3), camera frame) clipped to ``near<=x<=far``.

    Writes ``[umin, umax, vmin, vmax]`` of ``(y/x, z/x)`` into ``rect`` and returns the smallest ``x``
    [m] of the clipped solid (``inf`` if nothing is left).
    """
    umin = np.inf
    umax = -np.inf
    vmin = np.inf
    vmax = -np.inf
    xmin = np.inf
    for k in range(8):
        x = cam[k, 0]
        if near <= x <= far:
            u = cam[k, 1] / x
            v = cam[k, 2] / x
            umin = min(umin, u)
            umax = max(umax, u)
            vmin = min(vmin, v)
            vmax = max(vmax, v)
            xmin = min(xmin, x)
    for k in range(8):
        for b in range(3):
            bit = 1 << b
            if k & bit:
                continue
            m = k | bit
            xa = cam[k, 0]
            xb = cam[m, 0]
            for plane in range(2):
                c = near if plane == 0 else far
                if (xa - c) * (xb - c) < 0.0:
                    s = (c - xa) / (xb - xa)
                    u = (cam[k, 1] + s * (cam[m, 1] - cam[k, 1])) / c
                    v = (cam[k, 2] + s * (cam[m, 2] - cam[k, 2])) / c
                    umin = min(umin, u)
                    umax = max(umax, u)
                    vmin = min(vmin, v)
                    vmax = max(vmax, v)
                    xmin = min(xmin, c)
    rect[0] = umin - _RECT_MARGIN * (1.0 + abs(umin))
    rect[1] = umax + _RECT_MARGIN * (1.0 + abs(umax))
    rect[2] = vmin - _RECT_MARGIN * (1.0 + abs(vmin))
    rect[3] = vmax + _RECT_MARGIN * (1.0 + abs(vmax))
    return xmin


@_jit
def _nb_slab(o: float, d: float, h: float, tmin: float, tmax: float) -> tuple[float, float]:
    """Intersect the parameter interval ``[tmin, tmax]`` with the slab ``|o + t d| <= h``."""
    if d != 0.0:
        inv = 1.0 / d
        t1 = (-h - o) * inv
        t2 = (h - o) * inv
        if t1 > t2:
            t1, t2 = t2, t1
        tmin = max(tmin, t1)
        tmax = min(tmax, t2)
    elif o < -h or o > h:
        tmax = -np.inf
    return tmin, tmax


@_jit
def _nb_hit(kind: int, o: np.ndarray, ext: np.ndarray, dx: float, dy: float, dz: float) -> float:
    """Ray parameter of the first point of a primitive on ``o + t d``, ``t >= 0`` (``inf``: miss).

    ``o`` is the ray origin in the primitive's frame; ``kind`` 0: box with half extents ``ext``;
    ``kind`` 1: upright cylinder with ``ext = [radius, radius, hz]``.
    """
    if kind == 0:
        tmin, tmax = _nb_slab(o[0], dx, ext[0], -np.inf, np.inf)
        tmin, tmax = _nb_slab(o[1], dy, ext[1], tmin, tmax)
    else:
        a = dx * dx + dy * dy
        cc = o[0] * o[0] + o[1] * o[1] - ext[0] * ext[0]
        if a == 0.0:
            if cc > 0.0:
                return np.inf
            tmin = -np.inf
            tmax = np.inf
        else:
            b = o[0] * dx + o[1] * dy
            disc = b * b - a * cc
            if disc < 0.0:
                return np.inf
            sq = np.sqrt(disc)
            tmin = (-b - sq) / a
            tmax = (-b + sq) / a
    tmin, tmax = _nb_slab(o[2], dz, ext[2], tmin, tmax)
    if tmin > tmax or tmax <= 0.0:
        return np.inf
    return max(tmin, 0.0)


@_jit
def _nb_render(
    origin: np.ndarray,
    rot: np.ndarray,
    dirs: np.ndarray,
    max_range: float,
    boxes: np.ndarray,
    box_trig: np.ndarray,
    box_corners: np.ndarray,
    cyls: np.ndarray,
    cyl_corners: np.ndarray,
    out: np.ndarray,
) -> int:
    """Write the z-depth [m] of every beam of ``dirs`` (H,W,3, camera frame) into ``out`` (H,W).

    Returns 0, or -1 if a beam has a non-positive forward component (``out`` is then undefined).
    """
    height, width = out.shape
    # A beam is used as (1, u, v) = d / d_x, so that its ray parameter is the z-depth.
    u_col = np.empty(width)
    v_row = np.empty(height)
    for j in range(width):
        u_col[j] = dirs[0, j, 1] / dirs[0, j, 0]
    for i in range(height):
        v_row[i] = dirs[i, 0, 2] / dirs[i, 0, 0]
    separable = True
    for i in range(height):
        for j in range(width):
            dx = dirs[i, j, 0]
            if not dx > 0.0:
                return -1
            if dx == 1.0:
                separable &= dirs[i, j, 1] == u_col[j] and dirs[i, j, 2] == v_row[i]
            else:
                separable &= dirs[i, j, 1] / dx == u_col[j] and dirs[i, j, 2] / dx == v_row[i]
            out[i, j] = np.inf
    if separable:
        u_pix = np.empty((1, 1))
        v_pix = np.empty((1, 1))
    else:
        u_pix = np.empty((height, width))
        v_pix = np.empty((height, width))
        for i in range(height):
            for j in range(width):
                u_pix[i, j] = dirs[i, j, 1] / dirs[i, j, 0]
                v_pix[i, j] = dirs[i, j, 2] / dirs[i, j, 0]

    # Pass 1: cull, and per visible primitive its culling rectangle and nearest possible z-depth.
    nb = boxes.shape[0]
    n = nb + cyls.shape[0]
    rects = np.empty((n, 4))
    zmins = np.full(n, np.inf)
    locs = np.empty((n, 3))  # origin in the primitive's frame
    cam = np.empty((8, 3))
    rect = np.empty(4)
    for k in range(n):
        if k < nb:
            c = box_trig[k, 0]
            s = box_trig[k, 1]
            px = origin[0] - boxes[k, 0]
            py = origin[1] - boxes[k, 1]
            locs[k, 0] = c * px + s * py
            locs[k, 1] = -s * px + c * py
            locs[k, 2] = origin[2] - boxes[k, 2]
            inside = (
                abs(locs[k, 0]) <= boxes[k, 3] and abs(locs[k, 1]) <= boxes[k, 4] and abs(locs[k, 2]) <= boxes[k, 5]
            )
            corners = box_corners[k]
        else:
            m = k - nb
            for r in range(3):
                locs[k, r] = origin[r] - cyls[m, r]
            inside = locs[k, 0] ** 2 + locs[k, 1] ** 2 <= cyls[m, 3] ** 2 and abs(locs[k, 2]) <= cyls[m, 4]
            corners = cyl_corners[m]
        if inside:  # every beam starts inside: no culling, depth 0 everywhere
            rects[k, 0] = -np.inf
            rects[k, 1] = np.inf
            rects[k, 2] = -np.inf
            rects[k, 3] = np.inf
            zmins[k] = 0.0
            continue
        for q in range(8):
            ex = corners[q, 0] - origin[0]
            ey = corners[q, 1] - origin[1]
            ez = corners[q, 2] - origin[2]
            for r in range(3):  # camera = rot^T (world - origin)
                cam[q, r] = rot[0, r] * ex + rot[1, r] * ey + rot[2, r] * ez
        zmin = _nb_clip_rect(cam, _NEAR, max_range, rect)
        if zmin <= max_range:
            rects[k, :] = rect
            zmins[k] = zmin

    # Pass 2: front to back, so that beams already nearer than a primitive's nearest point skip it.
    order = np.argsort(zmins)
    o = np.empty(3)
    ext = np.empty(3)
    r0 = np.empty(3)
    r1 = np.empty(3)
    r2 = np.empty(3)
    for k in order:
        zmin = zmins[k]
        if zmin == np.inf:
            break
        if k < nb:
            kind = 0
            c = box_trig[k, 0]
            s = box_trig[k, 1]
            for r in range(3):
                ext[r] = boxes[k, 3 + r]
        else:
            kind = 1
            c = 1.0
            s = 0.0
            ext[0] = cyls[k - nb, 3]
            ext[1] = cyls[k - nb, 3]
            ext[2] = cyls[k - nb, 4]
        o[:] = locs[k]
        # Camera axes in the primitive's frame: beam (1, u, v) has direction r0 + u r1 + v r2 there.
        for a, col in ((r0, 0), (r1, 1), (r2, 2)):
            a[0] = c * rot[0, col] + s * rot[1, col]
            a[1] = -s * rot[0, col] + c * rot[1, col]
            a[2] = rot[2, col]
        umin = rects[k, 0]
        umax = rects[k, 1]
        vmin = rects[k, 2]
        vmax = rects[k, 3]
        for i in range(height):
            if separable:
                v = v_row[i]
                if v < vmin or v > vmax:
                    continue
            for j in range(width):
                if out[i, j] <= zmin:
                    continue
                if separable:
                    u = u_col[j]
                    if u < umin or u > umax:
                        continue
                else:
                    u = u_pix[i, j]
                    v = v_pix[i, j]
                    if u < umin or u > umax or v < vmin or v > vmax:
                        continue
                z = _nb_hit(
                    kind,
                    o,
                    ext,
                    r0[0] + u * r1[0] + v * r2[0],
                    r0[1] + u * r1[1] + v * r2[1],
                    r0[2] + u * r1[2] + v * r2[2],
                )
                if z <= max_range and z < out[i, j]:
                    out[i, j] = z
    return 0


# ----------------------------------------------------------------------------------------------------
# numpy backend: the same algorithm, vectorised over (beam, primitive) candidate pairs.
# ----------------------------------------------------------------------------------------------------


def _np_rects(cam: np.ndarray, near: float, far: float) -> tuple[np.ndarray, np.ndarray]:
    """Culling rectangles of K solids with corners ``cam`` (K,8,3) in the camera frame.

    Returns ``(found (K,), rect (K,4))`` with rect ``[umin, umax, vmin, vmax]`` of the solids clipped to
    ``near <= x <= far``, widened by the rounding margin.
    """
    a = cam[:, _EDGES[:, 0]]  # (K,12,3)
    b = cam[:, _EDGES[:, 1]]
    pts = [cam]
    valid = [(cam[..., 0] >= near) & (cam[..., 0] <= far)]
    with np.errstate(divide="ignore", invalid="ignore"):
        for plane in (near, far):
            cross = (a[..., 0] - plane) * (b[..., 0] - plane) < 0.0
            s = (plane - a[..., 0]) / (b[..., 0] - a[..., 0])
            p = a + s[..., None] * (b - a)
            p[..., 0] = plane
            pts.append(p)
            valid.append(cross)
        allp = np.concatenate(pts, axis=1)  # (K,32,3)
        ok = np.concatenate(valid, axis=1)
        u = np.where(ok, allp[..., 1] / allp[..., 0], np.nan)
        v = np.where(ok, allp[..., 2] / allp[..., 0], np.nan)
    found = ok.any(axis=1)
    rect = np.full((cam.shape[0], 4), np.nan)
    if found.any():
        rect[found, 0] = np.nanmin(u[found], axis=1)
        rect[found, 1] = np.nanmax(u[found], axis=1)
        rect[found, 2] = np.nanmin(v[found], axis=1)
        rect[found, 3] = np.nanmax(v[found], axis=1)
    rect[:, [0, 2]] -= _RECT_MARGIN * (1.0 + np.abs(rect[:, [0, 2]]))
    rect[:, [1, 3]] += _RECT_MARGIN * (1.0 + np.abs(rect[:, [1, 3]]))
    return found, rect


def _np_slab(o: np.ndarray, d: np.ndarray, h: np.ndarray, tmin: np.ndarray, tmax: np.ndarray) -> None:
    """In place: intersect ``[tmin, tmax]`` with the slabs ``|o + t d| <= h`` (all arrays (P,))."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-h - o) * inv
        t2 = (h - o) * inv
    par = d == 0.0
    if par.any():  # parallel to the slab: no constraint inside it, a miss outside it
        inside = np.abs(o[par]) <= h[par]
        t1[par] = np.where(inside, -np.inf, np.inf)
        t2[par] = np.where(inside, np.inf, -np.inf)
    np.maximum(tmin, np.minimum(t1, t2), out=tmin)
    np.minimum(tmax, np.maximum(t1, t2), out=tmax)


def _np_render(
    origin: np.ndarray,
    rot: np.ndarray,
    dirs: np.ndarray,
    width: int,
    max_range: float,
    boxes: np.ndarray,
    box_trig: np.ndarray,
    box_corners: np.ndarray,
    cyls: np.ndarray,
    cyl_corners: np.ndarray,
) -> np.ndarray:
    """numpy twin of :func:`_nb_render` for beams ``dirs`` (P,3) in rows of ``width``; z-depths (P,) [m]."""
    npix = dirs.shape[0]
    nb = boxes.shape[0]
    fwd = dirs[:, 0]
    u_pix = dirs[:, 1] / fwd
    v_pix = dirs[:, 2] / fwd
    # A beam is used as (1, u, v) = d / d_x, so that its ray parameter is the z-depth.
    dw = rot[:, 0] + u_pix[:, None] * rot[:, 1] + v_pix[:, None] * rot[:, 2]
    out = np.full(npix, np.inf)
    if nb + cyls.shape[0] == 0:
        return out

    # Origin in each primitive's frame, inside tests, and culling rectangles.
    rel_b = origin - boxes[:, :3]
    c, s = box_trig[:, 0], box_trig[:, 1]
    lo_b = np.stack([c * rel_b[:, 0] + s * rel_b[:, 1], -s * rel_b[:, 0] + c * rel_b[:, 1], rel_b[:, 2]], 1)
    lo_c = origin - cyls[:, :3]
    inside = np.concatenate(
        [
            np.all(np.abs(lo_b) <= boxes[:, 3:6], axis=1),
            (lo_c[:, 0] ** 2 + lo_c[:, 1] ** 2 <= cyls[:, 3] ** 2) & (np.abs(lo_c[:, 2]) <= cyls[:, 4]),
        ]
    )
    corners = np.concatenate([box_corners, cyl_corners], axis=0)
    found, rect = _np_rects((corners - origin) @ rot, _NEAR, max_range)
    found |= inside
    rect[inside] = [-np.inf, np.inf, -np.inf, np.inf]
    keep = np.flatnonzero(found)
    if keep.size == 0:
        return out
    rect = rect[keep]

    # Candidate (beam, primitive) pairs, beam-major.
    u_col = u_pix[:width]
    v_row = v_pix[::width]
    height = npix // width
    if np.array_equal(u_pix.reshape(height, width), np.broadcast_to(u_col, (height, width))) and np.array_equal(
        v_pix.reshape(height, width), np.broadcast_to(v_row[:, None], (height, width))
    ):
        row_ok = (v_row[:, None] >= rect[:, 2]) & (v_row[:, None] <= rect[:, 3])  # (H,K)
        col_ok = (u_col[:, None] >= rect[:, 0]) & (u_col[:, None] <= rect[:, 1])  # (W,K)
        mask = (row_ok[:, None, :] & col_ok[None, :, :]).reshape(npix, keep.size)
    else:
        mask = (
            (u_pix[:, None] >= rect[:, 0])
            & (u_pix[:, None] <= rect[:, 1])
            & (v_pix[:, None] >= rect[:, 2])
            & (v_pix[:, None] <= rect[:, 3])
        )
    ray, prim = np.nonzero(mask)
    if ray.size == 0:
        return out
    prim = keep[prim]
    z = np.full(ray.size, np.inf)

    is_box = prim < nb
    for want_box in (True, False):
        sel = np.flatnonzero(is_box == want_box)
        if sel.size == 0:
            continue
        r = ray[sel]
        d = dw[r]
        tmin = np.full(sel.size, -np.inf)
        tmax = np.full(sel.size, np.inf)
        if want_box:
            k = prim[sel]
            ck, sk = c[k], s[k]
            o = lo_b[k]
            hk = boxes[k, 3:6]
            _np_slab(o[:, 0], ck * d[:, 0] + sk * d[:, 1], hk[:, 0], tmin, tmax)
            _np_slab(o[:, 1], -sk * d[:, 0] + ck * d[:, 1], hk[:, 1], tmin, tmax)
            _np_slab(o[:, 2], d[:, 2], hk[:, 2], tmin, tmax)
        else:
            k = prim[sel] - nb
            o = lo_c[k]
            a = d[:, 0] ** 2 + d[:, 1] ** 2
            bb = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
            cc = o[:, 0] ** 2 + o[:, 1] ** 2 - cyls[k, 3] ** 2
            disc = bb * bb - a * cc
            vertical = a == 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                sq = np.sqrt(np.maximum(disc, 0.0))
                tmin[:] = np.where(vertical, np.where(cc > 0.0, np.inf, -np.inf), (-bb - sq) / a)
                tmax[:] = np.where(vertical, np.where(cc > 0.0, -np.inf, np.inf), (-bb + sq) / a)
            miss = ~vertical & (disc < 0.0)
            tmin[miss] = np.inf
            tmax[miss] = -np.inf
            _np_slab(o[:, 2], d[:, 2], cyls[k, 4], tmin, tmax)
        hit = (tmin <= tmax) & (tmax > 0.0)
        zz = np.maximum(tmin, 0.0)
        z[sel] = np.where(hit & (zz <= max_range), zz, np.inf)

    starts = np.flatnonzero(np.r_[True, ray[1:] != ray[:-1]])
    out[ray[starts]] = np.minimum.reduceat(z, starts)
    return out


# ----------------------------------------------------------------------------------------------------
# Public class
# ----------------------------------------------------------------------------------------------------


def _box_corners(boxes: np.ndarray) -> np.ndarray:
    """World corners (N,8,3) [m] of yawed boxes (N,7), corner order as in ``_CORNER_SIGNS``."""
    local = _CORNER_SIGNS[None, :, :] * boxes[:, None, 3:6]  # (N,8,3)
    c = np.cos(boxes[:, 6])[:, None]
    s = np.sin(boxes[:, 6])[:, None]
    out = np.empty_like(local)
    out[..., 0] = boxes[:, None, 0] + c * local[..., 0] - s * local[..., 1]
    out[..., 1] = boxes[:, None, 1] + s * local[..., 0] + c * local[..., 1]
    out[..., 2] = boxes[:, None, 2] + local[..., 2]
    return out


class RayCaster:
    """Exact depth of pinhole beams against one world's static boxes and cylinders.

    Build once per world; :meth:`depth` is then called once per frame.

    Args:
        boxes: ``(N, 7)`` ``[cx, cy, cz, hx, hy, hz, yaw]`` [m, m, m, m, m, m, rad]; yaw about world z.
        cylinders: ``(M, 5)`` ``[cx, cy, cz, radius, hz]`` [m], upright (axis along world z).
        backend: ``"numba"`` (compiled, needs numba), ``"numpy"``, or ``"auto"`` (numba when importable).
    """

    def __init__(self, boxes: np.ndarray, cylinders: np.ndarray | None = None, backend: Backend = "auto") -> None:
        boxes = np.ascontiguousarray(np.asarray(boxes, dtype=np.float64).reshape(-1, 7))
        cyl = np.zeros((0, 5)) if cylinders is None else np.asarray(cylinders, dtype=np.float64)
        cyl = np.ascontiguousarray(cyl.reshape(-1, 5))
        if np.any(boxes[:, 3:6] <= 0.0) or np.any(cyl[:, 3:5] <= 0.0):
            raise ValueError("box half extents and cylinder radius / half height must be > 0")
        if not (np.all(np.isfinite(boxes)) and np.all(np.isfinite(cyl))):
            raise ValueError("primitives must be finite")
        if backend == "auto":
            backend = "numba" if HAVE_NUMBA else "numpy"
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'auto', 'numba' or 'numpy', got {backend!r}")
        if backend == "numba" and not HAVE_NUMBA:
            raise ImportError("backend='numba' needs the numba package")
        self.backend: str = backend
        self.boxes = boxes
        self.cylinders = cyl
        self._box_trig = np.ascontiguousarray(np.stack([np.cos(boxes[:, 6]), np.sin(boxes[:, 6])], axis=1))
        self._box_corners = np.ascontiguousarray(_box_corners(boxes))
        aabb = np.concatenate([cyl[:, :3], cyl[:, [3, 3, 4]], np.zeros((cyl.shape[0], 1))], axis=1)
        self._cyl_corners = np.ascontiguousarray(_box_corners(aabb))

    @classmethod
    def from_primitives(cls, primitives: object, backend: Backend = "auto") -> RayCaster:
        """Build from a :class:`falter_gym.envs.primitives.Primitives` (its ``boxes`` / ``cylinders``)."""
        return cls(primitives.boxes, primitives.cylinders, backend=backend)  # type: ignore[attr-defined]

    def depth(
        self,
        origin: np.ndarray,
        rotation: np.ndarray,
        directions: np.ndarray,
        max_range: float = 7.0,
        check: bool = True,
    ) -> np.ndarray:
        """Z-depth image [m] seen from ``origin`` along camera-frame ``directions``.

        Args:
            origin: ``(3,)`` camera position in the world frame [m].
            rotation: ``(3, 3)`` camera-to-world rotation matrix (columns: camera x, y, z in the world),
                orthonormal to 1e-6.
            directions: ``(H, W, 3)`` camera-frame beam directions with a positive forward (x) component,
                e.g. :func:`beam_directions`; any length (with forward component 1, ``t`` is the z-depth).
            max_range: hits with a z-depth beyond this [m] count as no hit.
            check: validate ``origin`` and ``rotation`` (finite, orthonormal); callers that build them
                from a simulator's pose every frame (the env's sensor) may skip this.

        Returns:
            ``(H, W)`` float64: z-depth of the nearest hit with ``t > 0``; ``0.0`` for beams starting inside
            a primitive; ``np.inf`` where nothing is hit within ``max_range``.
        """
        origin = np.ascontiguousarray(np.asarray(origin, dtype=np.float64).reshape(3))
        rot = np.ascontiguousarray(np.asarray(rotation, dtype=np.float64).reshape(3, 3))
        d = np.asarray(directions, dtype=np.float64)
        if d.ndim != 3 or d.shape[2] != 3:
            raise ValueError(f"directions must have shape (H, W, 3), got {d.shape}")
        if not max_range > 0.0:
            raise ValueError(f"max_range must be > 0, got {max_range}")
        height, width = d.shape[:2]
        if height * width == 0:
            return np.zeros((height, width))
        if check and not (np.all(np.isfinite(origin)) and np.all(np.isfinite(rot))):
            raise ValueError("origin and rotation must be finite")
        if check and np.abs(rot.T @ rot - np.eye(3)).max() > _ORTHO_TOL:
            raise ValueError("rotation must be orthonormal (a camera-to-world rotation matrix)")
        if self.backend == "numba":
            out = np.empty((height, width))
            status = _nb_render(
                origin,
                rot,
                np.ascontiguousarray(d),
                float(max_range),
                self.boxes,
                self._box_trig,
                self._box_corners,
                self.cylinders,
                self._cyl_corners,
                out,
            )
            if status != 0:
                raise ValueError("every beam direction needs a positive forward (x) component")
            return out
        flat = d.reshape(-1, 3)
        if not np.all(flat[:, 0] > 0.0):
            raise ValueError("every beam direction needs a positive forward (x) component")
        out = _np_render(
            origin,
            rot,
            flat,
            width,
            float(max_range),
            self.boxes,
            self._box_trig,
            self._box_corners,
            self.cylinders,
            self._cyl_corners,
        )
        return out.reshape(height, width)
