"""Speed of the analytic depth backend against pybullet's rayTestBatch and TinyRenderer.

All three render the same random room (16 x 12 x 3 m, floor, ceiling, 4 walls, yawed boxes, upright
cylinders) from the same random camera poses (1.5 m high, any yaw, roll/pitch within 0.1 rad), in one
process, interleaved pose by pose. Each frame's time includes producing a z-depth image in metres:

* ``raycast``: :meth:`falter_gym.envs.raycast.RayCaster.depth` (backend "auto"; "numpy" also shown when
  numba is the default);
* ``rayTestBatch``: pybullet, ``numThreads=1``, batches of 8192 rays, hit fraction -> z-depth;
* ``TinyRenderer``: ``getCameraImage(renderer=ER_TINY_RENDERER, flags=ER_NO_SEGMENTATION_MASK, shadow=0)``
  with the Kinect frustum, depth buffer -> z-depth.

Usage::

    PYTHONPATH=. python benchmarks/raycast_speed.py [--frames 200] [--frames-vga 10] [--seed 0]

Prints median and inter-quartile range [ms per frame] per method and resolution, each method's median as
a multiple of the raycast median, and (a sanity check that all render the same scene) the share of
pixels where both hit whose depth is within 1 cm of the raycast's.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
import pybullet as p

from falter_gym.envs.raycast import HAVE_NUMBA, RayCaster, beam_directions
from falter_gym.envs.sensor import SensorConfig, TinyRendererBackend

MAX_RANGE = 7.0  # [m]
NEAR = 0.05  # [m] TinyRenderer near plane
HFOV, VFOV = 57.0, 43.0  # [deg]
RAY_BATCH = 8192  # pybullet caps a batch below 16384 rays


def random_room(rng: np.random.Generator, n_boxes: int = 60, n_cylinders: int = 10) -> tuple[np.ndarray, ...]:
    """Boxes (N,7) and cylinders (M,5) of a 16 x 12 x 3 m room; ``n_boxes`` includes the 6 shell boxes."""
    length, width, height = 16.0, 12.0, 3.0
    boxes = [
        [length / 2, width / 2, -0.05, length / 2, width / 2, 0.05, 0.0],
        [length / 2, width / 2, height + 0.05, length / 2, width / 2, 0.05, 0.0],
        [length / 2, -0.05, height / 2, length / 2, 0.05, height / 2, 0.0],
        [length / 2, width + 0.05, height / 2, length / 2, 0.05, height / 2, 0.0],
        [-0.05, width / 2, height / 2, 0.05, width / 2, height / 2, 0.0],
        [length + 0.05, width / 2, height / 2, 0.05, width / 2, height / 2, 0.0],
    ]
    for _ in range(n_boxes - 6):
        half = rng.uniform(0.1, 0.8, 3)
        boxes.append([rng.uniform(0, length), rng.uniform(0, width), rng.uniform(0, height), *half, rng.uniform(-3, 3)])
    cyls = [
        [
            rng.uniform(0, length),
            rng.uniform(0, width),
            rng.uniform(0.5, 2.5),
            rng.uniform(0.05, 0.4),
            rng.uniform(0.2, 1.5),
        ]
        for _ in range(n_cylinders)
    ]
    return np.array(boxes), np.array(cyls)


def bullet_room(boxes: np.ndarray, cyls: np.ndarray) -> int:
    """A DIRECT client with the room as static bodies with collision and visual shapes."""
    cid = p.connect(p.DIRECT)
    for b in boxes:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=b[3:6].tolist(), physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=b[3:6].tolist(), physicsClientId=cid)
        quat = p.getQuaternionFromEuler([0.0, 0.0, b[6]])
        p.createMultiBody(0, col, vis, basePosition=b[:3].tolist(), baseOrientation=quat, physicsClientId=cid)
    for c in cyls:
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=c[3], height=2 * c[4], physicsClientId=cid)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=c[3], length=2 * c[4], physicsClientId=cid)
        p.createMultiBody(0, col, vis, basePosition=c[:3].tolist(), physicsClientId=cid)
    return cid


def rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Camera-to-world rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` [rad]."""
    return np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler([roll, pitch, yaw]))).reshape(3, 3)


def random_pose(rng: np.random.Generator, rc: RayCaster) -> tuple[np.ndarray, np.ndarray]:
    """Camera position [m] at 1.5 m height outside every primitive, and camera-to-world rotation."""
    probe = np.array([[[1.0, 0.0, 0.0]]])
    while True:
        origin = np.array([rng.uniform(1, 15), rng.uniform(1, 11), 1.5])
        rot = rotation(rng.uniform(-np.pi, np.pi), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1))
        if rc.depth(origin, rot, probe)[0, 0] > 0.0:  # 0.0: the camera is inside a primitive
            return origin, rot


def ray_test_depth(cid: int, origin: np.ndarray, rot: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """z-depth (H,W) [m] by rayTestBatch (directions with forward component 1)."""
    to = (origin + MAX_RANGE * dirs.reshape(-1, 3) @ rot.T).tolist()
    start = origin.tolist()
    fractions: list[float] = []
    for i in range(0, len(to), RAY_BATCH):
        chunk = to[i : i + RAY_BATCH]
        hits = p.rayTestBatch([start] * len(chunk), chunk, numThreads=1, physicsClientId=cid)
        fractions.extend(h[2] if h[0] >= 0 else np.inf for h in hits)
    return (np.array(fractions) * MAX_RANGE).reshape(dirs.shape[:2])


def tiny_renderer(cid: int, width: int, height: int) -> TinyRendererBackend:
    """The env's TinyRenderer depth backend (Kinect frustum, pixel centres, ``inf`` beyond MAX_RANGE)."""
    cfg = SensorConfig(width=width, height=height, hfov_deg=HFOV, vfov_deg=VFOV, max_range=MAX_RANGE, near_plane=NEAR)
    return TinyRendererBackend(cid, cfg)


def summarise(times: list[float]) -> tuple[float, float, float]:
    """Median, 25th and 75th percentile [ms]."""
    q25, med, q75 = np.percentile(np.array(times) * 1e3, [25, 50, 75])
    return float(med), float(q25), float(q75)


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=200, help="poses timed at 64x48")
    parser.add_argument("--frames-vga", type=int, default=10, help="poses timed at 640x480")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    boxes, cyls = random_room(rng)
    cid = bullet_room(boxes, cyls)
    casters = {"raycast": RayCaster(boxes, cyls)}
    if HAVE_NUMBA:
        casters["raycast[numpy]"] = RayCaster(boxes, cyls, backend="numpy")
    print(f"room: {len(boxes)} boxes, {len(cyls)} cylinders; raycast backend: {casters['raycast'].backend}")

    for (width, height), n_frames in (((64, 48), args.frames), ((640, 480), args.frames_vga)):
        dirs = beam_directions(width, height, HFOV, VFOV)
        methods: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
            name: (lambda o, r, rc=rc, d=dirs: rc.depth(o, r, d, MAX_RANGE)) for name, rc in casters.items()
        }
        methods["rayTestBatch"] = lambda o, r, d=dirs: ray_test_depth(cid, o, r, d)
        methods["TinyRenderer"] = tiny_renderer(cid, width, height).depth
        times: dict[str, list[float]] = {name: [] for name in methods}
        agree: dict[str, list[float]] = {name: [] for name in methods}
        for k in range(n_frames + 1):
            origin, rot = random_pose(rng, casters["raycast"])
            ref = None
            for name, fn in methods.items():
                t0 = time.perf_counter()
                depth = fn(origin, rot)
                dt = time.perf_counter() - t0
                if k == 0:
                    continue  # warm-up (compilation, caches)
                times[name].append(dt)
                if ref is None:
                    ref = depth
                both = np.isfinite(ref) & np.isfinite(depth)
                agree[name].append(float(np.mean(np.abs(ref[both] - depth[both]) <= 0.01)) if both.any() else 1.0)
        base = summarise(times["raycast"])[0]
        print(f"\n{width}x{height}, {n_frames} frames, ms per frame (IQR = 25th..75th percentile)")
        print(f"{'method':16s} {'median':>9s} {'IQR':>19s} {'x raycast':>10s} {'px within 1 cm':>15s}")
        for name in methods:
            med, q25, q75 = summarise(times[name])
            share = np.mean(agree[name]) * 100
            print(f"{name:16s} {med:9.3f} {q25:9.3f}..{q75:8.3f} {med / base:10.1f} {share:14.1f}%")
    p.disconnect(cid)


if __name__ == "__main__":
    main()
