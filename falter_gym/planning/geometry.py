"""Pixel <-> metric geometry of the depth camera (thesis ch. 4.3.7, eq. 4.1/4.2, fig. 4.5/4.6).

Camera frame: x forward along the optical axis, y left, z up, metres. Image: pixel ``(u, v)`` is
(column, row), row 0 at the top, column 0 at the left. Depth is the z-depth, i.e. the perpendicular
distance along the optical axis x (ch. 7.1), not the length of the ray.

Pixel centre convention: pixel ``(u, v)`` of a ``W x H`` image looks along the ray::

    [1, -tan(hfov/2) * ((2u + 1)/W - 1), tan(vfov/2) * (1 - (2v + 1)/H)]

so the image centre ``((W - 1)/2, (H - 1)/2)`` lies on the optical axis. This is eq. 4.1/4.2 applied to
the pixel-centre offset from the image centre: ``y = -(u + 1/2 - W/2) * pixel_size(d, hfov, W)``.
"""

from __future__ import annotations

import math

import numpy as np

KINECT_HFOV_DEG = 57.0
"""Horizontal field of view of the Kinect depth camera [deg] (ch. 4.2)."""
KINECT_VFOV_DEG = 43.0
"""Vertical field of view of the Kinect depth camera [deg] (ch. 4.2)."""


def pixel_size(depth_m: float | np.ndarray, fov_deg: float, n_pixels: int) -> float | np.ndarray:
    """Metric size of one pixel at a given depth, eq. 4.1/4.2: ``2 d tan(fov/2) / n``.

    Args:
        depth_m: z-depth d [m]; a scalar or an array.
        fov_deg: field of view along the axis, horizontal for widths, vertical for heights [deg].
        n_pixels: image size along that axis [px].

    Returns:
        Pixel width or height [m/px]: a float for a scalar depth, else an array of the depth's shape.
    """
    size = 2.0 * np.asarray(depth_m, dtype=float) * math.tan(math.radians(fov_deg) / 2.0) / n_pixels
    return float(size) if size.ndim == 0 else size


def pixel_ray(
    u: float | np.ndarray,
    v: float | np.ndarray,
    width: int,
    height: int,
    hfov_deg: float = KINECT_HFOV_DEG,
    vfov_deg: float = KINECT_VFOV_DEG,
) -> np.ndarray:
    """Ray direction through pixel ``(u, v)`` in the camera frame, scaled to unit x (unit z-depth).

    Args:
        u: column [px], may be fractional; scalar or array.
        v: row [px], may be fractional; scalar or array broadcastable with ``u``.
        width: image width W [px].
        height: image height H [px].
        hfov_deg: horizontal field of view [deg].
        vfov_deg: vertical field of view [deg].

    Returns:
        ``(..., 3)`` float array ``[1, y/x, z/x]`` [m/m]; ``(3,)`` for scalar ``u``, ``v``.
    """
    uu, vv = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
    tan_h = math.tan(math.radians(hfov_deg) / 2.0)
    tan_v = math.tan(math.radians(vfov_deg) / 2.0)
    y = -tan_h * ((2.0 * uu + 1.0) / width - 1.0)
    z = tan_v * (1.0 - (2.0 * vv + 1.0) / height)
    return np.stack([np.ones_like(y), y, z], axis=-1)


def pixel_to_camera(
    u: float | np.ndarray,
    v: float | np.ndarray,
    depth_m: float | np.ndarray,
    width: int,
    height: int,
    hfov_deg: float = KINECT_HFOV_DEG,
    vfov_deg: float = KINECT_VFOV_DEG,
) -> np.ndarray:
    """3D point in the camera frame seen at pixel ``(u, v)`` with z-depth ``depth_m``.

    Vectorised: ``u``, ``v`` and ``depth_m`` broadcast together (e.g. a whole depth image with
    ``np.meshgrid`` pixel indices gives a point cloud).

    Args:
        u: column [px] (0 = left), scalar or array.
        v: row [px] (0 = top), scalar or array.
        depth_m: perpendicular distance along the optical axis [m], scalar or array.
        width: image width W [px].
        height: image height H [px].
        hfov_deg: horizontal field of view [deg].
        vfov_deg: vertical field of view [deg].

    Returns:
        ``(..., 3)`` array ``[x forward, y left, z up]`` [m]; ``(3,)`` for scalar inputs.
    """
    d = np.asarray(depth_m, dtype=float)
    ray = pixel_ray(u, v, width, height, hfov_deg, vfov_deg)
    ray, d = np.broadcast_arrays(ray, d[..., None])
    return ray * d


def camera_to_pixels(
    points: np.ndarray,
    width: int,
    height: int,
    hfov_deg: float = KINECT_HFOV_DEG,
    vfov_deg: float = KINECT_VFOV_DEG,
) -> np.ndarray:
    """Project camera-frame points into the image (inverse of :func:`pixel_to_camera`).

    Args:
        points: ``(..., 3)`` points ``[x forward, y left, z up]`` [m].
        width: image width W [px].
        height: image height H [px].
        hfov_deg: horizontal field of view [deg].
        vfov_deg: vertical field of view [deg].

    Returns:
        ``(..., 2)`` float array of ``(u, v)`` [px] (fractional; may lie outside the image).
        Points with ``x <= 0`` (on or behind the camera plane) or non-finite coordinates give NaN.
    """
    p = np.asarray(points, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    tan_h = math.tan(math.radians(hfov_deg) / 2.0)
    tan_v = math.tan(math.radians(vfov_deg) / 2.0)
    ahead = np.isfinite(p).all(axis=-1) & (x > 0.0)
    safe_x = np.where(ahead, x, 1.0)
    u = (width * (1.0 - y / (safe_x * tan_h)) - 1.0) / 2.0
    v = (height * (1.0 - z / (safe_x * tan_v)) - 1.0) / 2.0
    uv = np.stack([u, v], axis=-1)
    uv[~ahead] = np.nan
    return uv


def camera_to_pixel(
    point: np.ndarray,
    width: int,
    height: int,
    hfov_deg: float = KINECT_HFOV_DEG,
    vfov_deg: float = KINECT_VFOV_DEG,
) -> tuple[float, float] | None:
    """Project one camera-frame point into the image (inverse of :func:`pixel_to_camera`).

    Args:
        point: ``(3,)`` point ``[x forward, y left, z up]`` [m].
        width: image width W [px].
        height: image height H [px].
        hfov_deg: horizontal field of view [deg].
        vfov_deg: vertical field of view [deg].

    Returns:
        ``(u, v)`` [px] as floats (may lie outside the image), or ``None`` when the point is on or
        behind the camera plane (``x <= 0``) or not finite.
    """
    uv = camera_to_pixels(np.asarray(point, dtype=float).reshape(3), width, height, hfov_deg, vfov_deg)
    if np.isnan(uv).any():
        return None
    return float(uv[0]), float(uv[1])


def in_image(u: float, v: float, width: int, height: int) -> bool:
    """True if the fractional pixel ``(u, v)`` [px] rounds to a pixel inside a ``width x height`` image."""
    if not (math.isfinite(u) and math.isfinite(v)):
        return False
    return -0.5 <= u < width - 0.5 and -0.5 <= v < height - 0.5
