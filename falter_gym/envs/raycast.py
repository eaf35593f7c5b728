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

Two backends compute the same thing: ``"numba"`` (a compiled loop, ``cache=True``; used when numba is
importable) and ``"numpy"`` (vectorised over (beam, primitive) pairs; the fallback).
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
#: Relative widening of the culling rectangle, so that rounding never culls a beam that hits.
_RECT_MARGIN = 1e-7

# Corner k of a box has local offset (+-hx, +-hy, +-hz) with the signs from bits 0, 1, 2 of k.
_CORNER_SIGNS = np.array(
    [[(k & 1) * 2 - 1, (k >> 1 & 1) * 2 - 1, (k >> 2 & 1) * 2 - 1] for k in range(8)], float
)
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
    cols = -ty * ((2.0 * np.arange(width) + 1.0) / width - 1.0)
    rows = tz * (1.0 - (2.0 * np.arange(height) + 1.0) / height)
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
def _nb_clip_rect(cam: np.ndarray, near: float, far: float, rect: np.ndarray) -> bool:
    """Projected bounds of a box (corners ``cam`` (8,3), camera frame) clipped to ``near<=x<=far``.

    Writes ``[umin, umax, vmin, vmax]`` of ``(y/x, z/x)`` into ``rect``; returns False if nothing is left.
    """
    umin = np.inf
    umax = -np.inf
    vmin = np.inf
    vmax = -np.inf
    found = False
    for k in range(8):
        x = cam[k, 0]
        if near <= x <= far:
            u = cam[k, 1] / x
            v = cam[k, 2] / x
            umin = min(umin, u)
            umax = max(umax, u)
            vmin = min(vmin, v)
            vmax = max(vmax, v)
            found = True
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
                    found = True
    rect[0] = umin - _RECT_MARGIN * (1.0 + abs(umin))
    rect[1] = umax + _RECT_MARGIN * (1.0 + abs(umax))
    rect[2] = vmin - _RECT_MARGIN * (1.0 + abs(vmin))
    rect[3] = vmax + _RECT_MARGIN * (1.0 + abs(vmax))
    return found


@_jit
def _nb_candidates(
    rect: np.ndarray,
    separable: bool,
    u_col: np.ndarray,
    v_row: np.ndarray,
    u_pix: np.ndarray,
    v_pix: np.ndarray,
    idx: np.ndarray,
) -> int:
    """Fill ``idx`` with the flat indices of beams whose ``(u, v)`` lies in ``rect``; return their count."""
    n = 0
    h = v_row.shape[0]
    w = u_col.shape[0]
    if separable:
        for i in range(h):
            v = v_row[i]
            if v < rect[2] or v > rect[3]:
                continue
            for j in range(w):
                u = u_col[j]
                if rect[0] <= u <= rect[1]:
                    idx[n] = i * w + j
                    n += 1
    else:
        for p in range(u_pix.shape[0]):
            u = u_pix[p]
            v = v_pix[p]
            if rect[0] <= u <= rect[1] and rect[2] <= v <= rect[3]:
                idx[n] = p
                n += 1
    return n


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
def _nb_render(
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
    out: np.ndarray,
) -> None:
    """Write the z-depth [m] of every beam of ``dirs`` (P,3, camera frame, rows of ``width``) into ``out``."""
    npix = dirs.shape[0]
    # World directions, forward components and projections (u, v) = (y/x, z/x) of every beam.
    dw = np.empty((npix, 3))
    fwd = np.empty(npix)
    u_pix = np.empty(npix)
    v_pix = np.empty(npix)
    for p in range(npix):
        dx = dirs[p, 0]
        dy = dirs[p, 1]
        dz = dirs[p, 2]
        for r in range(3):
            dw[p, r] = rot[r, 0] * dx + rot[r, 1] * dy + rot[r, 2] * dz
        fwd[p] = dx
        u_pix[p] = dy / dx
        v_pix[p] = dz / dx
        out[p] = np.inf
    u_col = u_pix[:width].copy()
    v_row = v_pix[::width].copy()
    separable = True
    for p in range(npix):
        if u_pix[p] != u_col[p % width] or v_pix[p] != v_row[p // width]:
            separable = False
            break

    ox0 = origin[0]
    oy0 = origin[1]
    oz0 = origin[2]
    cam = np.empty((8, 3))
    rect = np.empty(4)
    idx = np.empty(npix, dtype=np.int64)

    for kind in range(2):
        count = boxes.shape[0] if kind == 0 else cyls.shape[0]
        for k in range(count):
            # Origin in the primitive's frame (a cylinder's frame is axis aligned).
            if kind == 0:
                c = box_trig[k, 0]
                s = box_trig[k, 1]
                px = ox0 - boxes[k, 0]
                py = oy0 - boxes[k, 1]
                lox = c * px + s * py
                loy = -s * px + c * py
                loz = oz0 - boxes[k, 2]
                hx = boxes[k, 3]
                hy = boxes[k, 4]
                hz = boxes[k, 5]
                inside = abs(lox) <= hx and abs(loy) <= hy and abs(loz) <= hz
                corners = box_corners[k]
            else:
                c = 1.0
                s = 0.0
                lox = ox0 - cyls[k, 0]
                loy = oy0 - cyls[k, 1]
                loz = oz0 - cyls[k, 2]
                rad = cyls[k, 3]
                hz = cyls[k, 4]
                inside = lox * lox + loy * loy <= rad * rad and abs(loz) <= hz
                corners = cyl_corners[k]
            if inside:  # every beam starts inside: no culling
                rect[0] = -np.inf
                rect[1] = np.inf
                rect[2] = -np.inf
                rect[3] = np.inf
            else:
                for q in range(8):
                    ex = corners[q, 0] - ox0
                    ey = corners[q, 1] - oy0
                    ez = corners[q, 2] - oz0
                    for r in range(3):  # camera = rot^T (world - origin)
                        cam[q, r] = rot[0, r] * ex + rot[1, r] * ey + rot[2, r] * ez
                if not _nb_clip_rect(cam, _NEAR, max_range, rect):
                    continue
            n = _nb_candidates(rect, separable, u_col, v_row, u_pix, v_pix, idx)
            for q in range(n):
                p = idx[q]
                dx = dw[p, 0]
                dy = dw[p, 1]
                dz = dw[p, 2]
                if kind == 0:
                    tmin, tmax = _nb_slab(lox, c * dx + s * dy, hx, -np.inf, np.inf)
                    tmin, tmax = _nb_slab(loy, -s * dx + c * dy, hy, tmin, tmax)
                else:
                    a = dx * dx + dy * dy
                    cc = lox * lox + loy * loy - rad * rad
                    if a == 0.0:
                        if cc > 0.0:
                            continue
                        tmin = -np.inf
                        tmax = np.inf
                    else:
                        b = lox * dx + loy * dy
                        disc = b * b - a * cc
                        if disc < 0.0:
                            continue
                        sq = np.sqrt(disc)
                        tmin = (-b - sq) / a
                        tmax = (-b + sq) / a
                tmin, tmax = _nb_slab(loz, dz, hz, tmin, tmax)
                if tmin > tmax or tmax <= 0.0:
                    continue
                z = max(tmin, 0.0) * fwd[p]
                if z <= max_range and z < out[p]:
                    out[p] = z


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
    """numpy twin of :func:`_nb_render`; returns the z-depths (P,) [m]."""
    npix = dirs.shape[0]
    nb = boxes.shape[0]
    dw = dirs @ rot.T
    fwd = dirs[:, 0]
    u_pix = dirs[:, 1] / fwd
    v_pix = dirs[:, 2] / fwd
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
    if np.array_equal(
        u_pix.reshape(height, width), np.broadcast_to(u_col, (height, width))
    ) and np.array_equal(v_pix.reshape(height, width), np.broadcast_to(v_row[:, None], (height, width))):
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
        zz = np.maximum(tmin, 0.0) * fwd[r]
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

    def __init__(
        self, boxes: np.ndarray, cylinders: np.ndarray | None = None, backend: Backend = "auto"
    ) -> None:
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
        self, origin: np.ndarray, rotation: np.ndarray, directions: np.ndarray, max_range: float = 7.0
    ) -> np.ndarray:
        """Z-depth image [m] seen from ``origin`` along camera-frame ``directions``.

        Args:
            origin: ``(3,)`` camera position in the world frame [m].
            rotation: ``(3, 3)`` camera-to-world rotation matrix (columns: camera x, y, z in the world).
            directions: ``(H, W, 3)`` camera-frame beam directions with a positive forward (x) component,
                e.g. :func:`beam_directions`; any length (with forward component 1, ``t`` is the z-depth).
            max_range: hits with a z-depth beyond this [m] count as no hit.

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
        flat = np.ascontiguousarray(d.reshape(-1, 3))
        if flat.shape[0] == 0:
            return np.zeros((height, width))
        if not np.all(flat[:, 0] > 0.0):
            raise ValueError("every beam direction needs a positive forward (x) component")
        if not (np.all(np.isfinite(origin)) and np.all(np.isfinite(rot))):
            raise ValueError("origin and rotation must be finite")
        args = (origin, rot, flat, width, float(max_range), self.boxes, self._box_trig, self._box_corners)
        if self.backend == "numba":
            out = np.empty(flat.shape[0])
            _nb_render(*args, self.cylinders, self._cyl_corners, out)
        else:
            out = _np_render(*args, self.cylinders, self._cyl_corners)
        return out.reshape(height, width)
