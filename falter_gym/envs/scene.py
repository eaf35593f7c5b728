"""The static part of a pybullet scene: bodies built from a world's primitives (boxes, cylinders).

Shapes are cached by size, so rebuilding a scene for a new world reuses collision and visual shapes
and never reconnects pybullet or loads a file.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from falter_gym.envs.generation import CEILING_COLOR, FLOOR_COLOR, WALL_COLOR
from falter_gym.envs.primitives import Kind
from falter_gym.envs.world import World

_STRUCTURE_COLORS = {Kind.WALL: WALL_COLOR, Kind.FLOOR: FLOOR_COLOR, Kind.CEILING: CEILING_COLOR}


class Scene:
    """Static bodies of the current world in one pybullet client.

    Attributes:
        body_ids: pybullet body id of every primitive (boxes first, then cylinders).
        obstacle_of_body: body id -> obstacle id (-1 for walls, floor, ceiling).
    """

    def __init__(self, client: int) -> None:
        self.client = client
        self.body_ids: list[int] = []
        self.obstacle_of_body: dict[int, int] = {}
        self.world: World | None = None

    def clear(self) -> None:
        for body in self.body_ids:
            pb.removeBody(body, physicsClientId=self.client)
        self.body_ids = []
        self.obstacle_of_body = {}
        self.world = None

    def build(self, world: World) -> None:
        """Replace the static bodies by those of ``world``."""
        self.clear()
        c = self.client
        prims = world.primitives
        colors = {o.obstacle_id: o.color for o in world.obstacles}
        for row, kind, oid in zip(prims.boxes, prims.box_kinds, prims.box_ids):
            half = row[3:6].tolist()
            rgba = _STRUCTURE_COLORS.get(kind, colors.get(oid, WALL_COLOR))
            col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=c)
            orn = pb.getQuaternionFromEuler([0.0, 0.0, float(row[6])])
            body = pb.createMultiBody(0.0, col, vis, row[:3].tolist(), orn, physicsClientId=c)
            self.body_ids.append(body)
            self.obstacle_of_body[body] = oid
        for row, oid in zip(prims.cylinders, prims.cylinder_ids):
            r, hz = float(row[3]), float(row[4])
            rgba = colors.get(oid, WALL_COLOR)
            col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=2 * hz, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=r, length=2 * hz, rgbaColor=rgba, physicsClientId=c)
            body = pb.createMultiBody(0.0, col, vis, row[:3].tolist(), physicsClientId=c)
            self.body_ids.append(body)
            self.obstacle_of_body[body] = oid
        self.world = world

    def ray_depth(
        self, origin: np.ndarray, rotation: np.ndarray, directions: np.ndarray, max_range: float
    ) -> np.ndarray:
        """z-depth [m] of pybullet ``rayTestBatch`` casts along camera-frame ``directions`` (H, W, 3) whose
        forward component is 1; ``inf`` where nothing is hit within ``max_range``. Slow: for tests."""
        h, w, _ = directions.shape
        dirs = directions.reshape(-1, 3) @ rotation.T
        ends = origin + dirs * max_range
        starts = np.repeat(origin[None], len(ends), axis=0)
        out = np.full(len(ends), np.inf)
        for lo in range(0, len(ends), 8192):
            hits = pb.rayTestBatch(
                starts[lo : lo + 8192].tolist(), ends[lo : lo + 8192].tolist(), physicsClientId=self.client
            )
            for i, hit in enumerate(hits):
                if hit[0] >= 0:
                    out[lo + i] = hit[2] * max_range
        return out.reshape(h, w)
