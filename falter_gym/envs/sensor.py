"""The simulated Kinect depth camera (thesis ch. 4.2, 4.3.5, 7.1; DESIGN.md "The Kinect model").

z-depth (perpendicular distance along the optical axis), nothing beyond ``max_range`` (7 m), then
clamped to ``[min_depth, max_depth]`` = [0.9, 3.0] m, encoded as uint8 linear in clamped metres.
Backends produce the raw z-depth image; this module owns clamping, noise and encoding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pybullet as pb

from falter_gym.config import param
from falter_gym.envs.primitives import Primitives


@dataclass(frozen=True)
class SensorConfig:
    """Kinect depth camera model."""

    width: int = param(64, "image width [px] (3072 beams = 64x48, ch. 7.1)", low=4, high=1280)
    height: int = param(48, "image height [px]", low=3, high=960)
    hfov_deg: float = param(57.0, "horizontal field of view [deg]", low=1.0, high=170.0)
    vfov_deg: float = param(43.0, "vertical field of view [deg]", low=1.0, high=170.0)
    min_depth: float = param(0.9, "nearer readings are clamped up to this [m]", low=0.0)
    max_depth: float = param(3.0, "farther readings (and nothing seen) are clamped to this [m]", low=0.1)
    max_range: float = param(7.0, "nothing beyond this z-depth is seen [m]", low=0.1)
    near_plane: float = param(0.03, "renderer near clipping plane [m]", low=0.001, high=0.5)
    noise: bool = param(False, "add Kinect-v1 style noise (deterministic under the env seed)")
    noise_coefficient: float = param(0.0019, "depth noise std = coefficient * z^2 [1/m]", low=0.0)
    dropout: float = param(0.005, "probability a pixel returns no data (reads min_depth)", low=0.0, high=1.0)

    def __post_init__(self) -> None:
        if not self.min_depth < self.max_depth <= self.max_range:
            raise ValueError(
                f"sensor: need min_depth < max_depth <= max_range, got {self.min_depth}, {self.max_depth}, {self.max_range}"
            )
        if self.near_plane >= self.min_depth:
            raise ValueError(f"sensor.near_plane {self.near_plane} must be below min_depth {self.min_depth}")


def encode_depth(depth_m: np.ndarray, min_depth: float = 0.9, max_depth: float = 3.0) -> np.ndarray:
    """Clamped metres -> uint8, ``round(255 (d - min) / (max - min))``."""
    d = np.clip(depth_m, min_depth, max_depth)
    return np.rint(255.0 * (d - min_depth) / (max_depth - min_depth)).astype(np.uint8)


def depth_to_metres(depth_u8: np.ndarray, min_depth: float = 0.9, max_depth: float = 3.0) -> np.ndarray:
    """uint8 observation -> clamped metres (float32); inverse of :func:`encode_depth` up to rounding
    (at most (max - min) / 510 = 4.1 mm)."""
    return (min_depth + np.asarray(depth_u8, dtype=np.float32) * ((max_depth - min_depth) / 255.0)).astype(np.float32)


def clamp_depth(raw: np.ndarray, cfg: SensorConfig) -> np.ndarray:
    """Raw z-depth [m] (inf or > max_range = nothing seen) -> clamped [min_depth, max_depth] [m]."""
    seen = raw <= cfg.max_range
    return np.where(seen, np.clip(raw, cfg.min_depth, cfg.max_depth), cfg.max_depth)


def add_noise(raw: np.ndarray, cfg: SensorConfig, rng: np.random.Generator) -> np.ndarray:
    """Kinect-v1 style noise on a raw z-depth image: Gaussian with std ~ z^2, plus pixel dropout."""
    finite = np.isfinite(raw)
    z = np.where(finite, raw, 0.0)
    noisy = np.where(finite, z + rng.standard_normal(raw.shape) * cfg.noise_coefficient * z * z, raw)
    drop = rng.random(raw.shape) < cfg.dropout
    return np.where(drop, 0.0, noisy)


try:  # numba fuses clamping and encoding into one pass; without it the numpy functions above run
    from numba import njit as _njit

    @_njit(cache=True, nogil=True)
    def _clamp_encode(raw, min_depth, max_depth, max_range):  # type: ignore[no-untyped-def]
        """:func:`clamp_depth` and :func:`encode_depth` of a raw frame in one pass (same arithmetic)."""
        depth = np.empty(raw.shape)
        u8 = np.empty(raw.shape, dtype=np.uint8)
        flat_raw, flat_d, flat_u = raw.reshape(-1), depth.reshape(-1), u8.reshape(-1)
        for k in range(flat_raw.size):
            z = flat_raw[k]
            d = min(max(z, min_depth), max_depth) if z <= max_range else max_depth
            flat_d[k] = d
            flat_u[k] = np.uint8(
                np.rint(255.0 * (min(max(d, min_depth), max_depth) - min_depth) / (max_depth - min_depth))
            )
        return depth, u8

except ImportError:  # pragma: no cover - exercised only where numba is missing

    def _clamp_encode(raw, min_depth, max_depth, max_range):  # type: ignore[no-untyped-def]
        depth = np.where(raw <= max_range, np.clip(raw, min_depth, max_depth), max_depth)
        return depth, encode_depth(depth, min_depth, max_depth)


def intrinsics(cfg: SensorConfig) -> tuple[float, float]:
    """``(tan(hfov/2), tan(vfov/2))`` of the camera."""
    return math.tan(math.radians(cfg.hfov_deg) / 2.0), math.tan(math.radians(cfg.vfov_deg) / 2.0)


class DepthBackend(Protocol):
    """Produces a raw z-depth image [m] (``inf`` = nothing within ``max_range``)."""

    def depth(self, origin: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """``origin`` (3,) world [m]; ``rotation`` (3, 3) camera-to-world (x forward, y left, z up)."""
        ...


class TinyRendererBackend:
    """pybullet's TinyRenderer (``getCameraImage``), no shadows, no segmentation mask."""

    def __init__(self, client: int, cfg: SensorConfig) -> None:
        self.client = client
        self.cfg = cfg
        tx, ty = intrinsics(cfg)
        n, f = cfg.near_plane, cfg.max_range
        self.near, self.far = n, f
        # TinyRenderer samples pixel (row i, col j) at the frustum's (j / W, (i + 1) / H) corner, not the
        # centre (measured against rayTestBatch). Shift the frustum by half a pixel right and up so every
        # pixel samples its centre ray, as DESIGN.md and the ray-cast backend define it.
        dx, dy = n * tx / cfg.width, n * ty / cfg.height
        self.projection = pb.computeProjectionMatrix(
            -n * tx + dx, n * tx + dx, -n * ty + dy, n * ty + dy, n, f, physicsClientId=client
        )

    def view_matrix(self, origin: np.ndarray, rotation: np.ndarray) -> list[float]:
        fwd, up = rotation[:, 0], rotation[:, 2]
        return pb.computeViewMatrix(origin.tolist(), (origin + fwd).tolist(), up.tolist(), physicsClientId=self.client)

    def depth(self, origin: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        _, _, _, buf, _ = pb.getCameraImage(
            cfg.width,
            cfg.height,
            viewMatrix=self.view_matrix(origin, rotation),
            projectionMatrix=self.projection,
            shadow=0,
            renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        return self.z_depth(buf)

    def z_depth(self, buf: np.ndarray | tuple[float, ...]) -> np.ndarray:
        """``getCameraImage``'s depth buffer (this projection) -> raw z-depth ``(H, W)`` [m], ``inf`` where
        nothing was drawn (beyond ``max_range``)."""
        buf = np.asarray(buf, dtype=np.float64).reshape(self.cfg.height, self.cfg.width)
        n, f = self.near, self.far
        z = f * n / (f - (f - n) * buf)
        return np.where(buf >= 1.0 - 1e-7, np.inf, z)


class RayCastBackend:
    """Exact analytic ray casting of the Kinect beams against the world's boxes and cylinders
    (:mod:`falter_gym.envs.raycast`); call :meth:`set_world` when the world changes."""

    def __init__(self, cfg: SensorConfig) -> None:
        from falter_gym.envs.raycast import beam_directions

        self.cfg = cfg
        self.directions = beam_directions(cfg.width, cfg.height, cfg.hfov_deg, cfg.vfov_deg)
        self.caster = None

    def set_world(self, primitives: Primitives) -> None:
        from falter_gym.envs.raycast import RayCaster

        self.caster = RayCaster.from_primitives(primitives)

    def depth(self, origin: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        if self.caster is None:
            raise RuntimeError("RayCastBackend.set_world() must be called before depth()")
        return self.caster.depth(origin, rotation, self.directions, self.cfg.max_range, check=False)


class DepthSensor:
    """The Kinect: a backend's raw z-depth -> optional noise -> clamping -> uint8.

    ``sensor.depth()`` is the last frame in clamped metres, ``sensor.depth_u8()`` its encoding.
    """

    def __init__(self, cfg: SensorConfig, backend: DepthBackend) -> None:
        self.cfg = cfg
        self.backend = backend
        self._raw = np.full((cfg.height, cfg.width), np.inf)
        self._depth = np.full((cfg.height, cfg.width), cfg.max_depth)
        self._u8 = encode_depth(self._depth, cfg.min_depth, cfg.max_depth)

    def capture(self, origin: np.ndarray, rotation: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Render one frame from camera pose ``origin`` [m], ``rotation`` (camera-to-world)."""
        raw = self.backend.depth(origin, rotation)
        if self.cfg.noise and rng is not None:
            raw = add_noise(raw, self.cfg, rng)
        self._raw = raw
        c = self.cfg
        self._depth, self._u8 = _clamp_encode(
            np.ascontiguousarray(raw, dtype=np.float64), c.min_depth, c.max_depth, c.max_range
        )

    def raw(self) -> np.ndarray:
        """Last unclamped z-depth [m], ``inf`` where nothing is within max_range."""
        return self._raw

    def depth(self) -> np.ndarray:
        """Last clamped depth [m], ``(H, W)``."""
        return self._depth

    def depth_u8(self) -> np.ndarray:
        """Last frame encoded as uint8 ``(H, W)`` (``encode_depth(depth())``; a new array every frame)."""
        return self._u8
