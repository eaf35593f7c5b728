"""The static part of a pybullet scene: bodies built from a world's primitives (boxes, cylinders),
and the contact test of the copter against them.

Bodies. A world's primitives are packed into compound shapes of at most :data:`MAX_CHILDREN` children
each (pybullet's limit for ``createCollisionShapeArray`` / ``createVisualShapeArray``; it silently
drops collision children beyond it and crashes on more visual ones), one static rigid body per compound
(``useMaximalCoordinates=True``). A 40-primitive room is three ``createMultiBody`` calls instead of
forty (each costs ~0.1 ms whatever its size: pybullet serialises every new body), and a 240 Hz
``stepSimulation`` costs ~1 us instead of ~10 us with forty static multibodies.

Contacts. With one body per primitive, Bullet reports a contact (``getContactPoints``) as soon as the
copter comes within the pair's contact-breaking threshold, ``0.02 * min(d_copter, d_primitive)`` where
``d`` is a shape's angular-motion disc (the half-diagonal of its bounding box): ~1.1 cm for the copter,
less for table legs. A compound culls its children by exact bounding-box overlap first, so it would
report contacts only once the shapes touch. :meth:`Scene.touching` keeps the per-primitive semantics:
before each physics step it asks pybullet for the closest points between the copter and every primitive
that :class:`~falter_gym.envs.proximity.ProximityFilter` cannot rule out, within that pair's threshold,
which is what Bullet's narrow phase does at the start of the step. In free flight no primitive is near
enough and no query runs.

Memory. pybullet never frees a collision shape once a body has used it, not even after ``removeBody``
(``removeCollisionShape`` refuses: "it is used"), so removing and re-creating bodies every episode
leaks ~4 KB per primitive. The env clears the whole simulation with ``resetSimulation`` before building
a new world (see ``FalterEnv._build_world``) and then calls :meth:`Scene.forget`.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb

from falter_gym.envs.generation import CEILING_COLOR, FLOOR_COLOR, WALL_COLOR
from falter_gym.envs.primitives import Kind
from falter_gym.envs.proximity import ProximityFilter
from falter_gym.envs.world import World

_STRUCTURE_COLORS = {Kind.WALL: WALL_COLOR, Kind.FLOOR: FLOOR_COLOR, Kind.CEILING: CEILING_COLOR}
#: Segmentation labels of :attr:`Scene.body_labels` besides clutter obstacle ids (which are >= 0).
LABEL_WALL = -1
#: Floor, ceiling, the copter and empty space.
LABEL_NONE = -2
#: Most children pybullet accepts in one collision / visual shape array.
MAX_CHILDREN = 16
#: Bullet's ``gContactBreakingThreshold``; with the collision dispatcher's relative threshold (its
#: default) a pair keeps contact points up to ``this * min(angular motion disc of both shapes)``.
BULLET_CONTACT_BREAKING = 0.02
#: Added to the pre-filter's reach [m] so that rounding never rules out a primitive in contact.
_FILTER_SLACK = 1e-3


def contact_threshold_box(half_extents: np.ndarray) -> np.ndarray:
    """Bullet's contact-breaking threshold [m] of box shapes ``(..., 3)`` half extents."""
    return BULLET_CONTACT_BREAKING * np.linalg.norm(half_extents, axis=-1)


def contact_threshold_cylinder(radius: np.ndarray, half_height: np.ndarray) -> np.ndarray:
    """Bullet's contact-breaking threshold [m] of upright (z) cylinder shapes."""
    return BULLET_CONTACT_BREAKING * np.sqrt(2.0 * np.square(radius) + np.square(half_height))


class Scene:
    """Static bodies of the current world in one pybullet client.

    Args:
        client: pybullet physics client id.
        visuals: also create visual shapes (needed by the TinyRenderer depth backend and by
            ``render()``; physics and the ray-cast depth backend need none).
        probe_cylinder: ``(radius, height)`` [m] of the upright collision cylinder of the body whose
            contacts :meth:`touching` reports (the copter).
        per_obstacle_bodies: pack each clutter obstacle's primitives (and the walls, and floor plus
            ceiling) into bodies of their own, so that a segmentation mask's body id names the obstacle
            (:attr:`body_labels`); otherwise primitives are packed in order, fewest bodies. Contacts
            (:meth:`touching`) do not depend on the packing.

    Attributes:
        body_ids: pybullet body ids of the compound bodies holding the world's primitives.
        body_labels: body id -> obstacle id (>= 0), :data:`LABEL_WALL` or :data:`LABEL_NONE` (floor and
            ceiling; with ``per_obstacle_bodies=False`` every body reads :data:`LABEL_NONE`).
    """

    def __init__(
        self,
        client: int,
        visuals: bool = True,
        probe_cylinder: tuple[float, float] = (0.38, 0.25),
        per_obstacle_bodies: bool = False,
    ) -> None:
        self.client = client
        self.visuals = visuals
        self.per_obstacle_bodies = per_obstacle_bodies
        radius, height = probe_cylinder
        self.probe_bound = math.hypot(radius, height / 2.0)  # bounding-sphere radius [m]
        self.probe_threshold = float(contact_threshold_cylinder(radius, height / 2.0))
        self.body_ids: list[int] = []
        self.body_labels: dict[int, int] = {}
        self.world: World | None = None
        self._children: list[dict] = []  # per primitive: pybullet shape arguments, pose, contact threshold
        self._filter: ProximityFilter | None = None
        self._query_shapes: dict[int, int] = {}

    def clear(self) -> None:
        """Remove the world's bodies (their shapes stay allocated in pybullet, see the module notes)."""
        for body in self.body_ids:
            pb.removeBody(body, physicsClientId=self.client)
        self.forget()

    def forget(self) -> None:
        """Drop the bodies and shapes without removing anything (after ``pb.resetSimulation``)."""
        self.body_ids = []
        self.body_labels = {}
        self.world = None
        self._children = []
        self._filter = None
        self._query_shapes = {}

    def build(self, world: World) -> None:
        """Replace the static bodies by those of ``world``."""
        self.clear()
        prims = world.primitives
        colors = {o.obstacle_id: o.color for o in world.obstacles}
        box_thr = np.minimum(contact_threshold_box(prims.boxes[:, 3:6]), self.probe_threshold)
        cyl_thr = np.minimum(
            contact_threshold_cylinder(prims.cylinders[:, 3], prims.cylinders[:, 4]), self.probe_threshold
        )
        children: list[dict] = []
        labels: list[int] = []  # per child: its segmentation label
        for row, kind, oid, thr in zip(prims.boxes.tolist(), prims.box_kinds, prims.box_ids, box_thr.tolist()):
            labels.append(oid if oid >= 0 else LABEL_WALL if kind is Kind.WALL else LABEL_NONE)
            children.append(
                {
                    "type": pb.GEOM_BOX,
                    "half_extents": row[3:6],
                    "radius": 0.0,
                    "length": 0.0,
                    "position": row[:3],
                    "orientation": [0.0, 0.0, math.sin(row[6] / 2.0), math.cos(row[6] / 2.0)],
                    "rgba": _STRUCTURE_COLORS.get(kind, colors.get(oid, WALL_COLOR)),
                    "threshold": thr,
                }
            )
        for row, kind, oid, thr in zip(
            prims.cylinders.tolist(), prims.cylinder_kinds, prims.cylinder_ids, cyl_thr.tolist()
        ):
            labels.append(oid if oid >= 0 else LABEL_WALL if kind is Kind.WALL else LABEL_NONE)
            children.append(
                {
                    "type": pb.GEOM_CYLINDER,
                    "half_extents": [0.0, 0.0, 0.0],
                    "radius": row[3],
                    "length": 2.0 * row[4],
                    "position": row[:3],
                    "orientation": [0.0, 0.0, 0.0, 1.0],
                    "rgba": colors.get(oid, WALL_COLOR),
                    "threshold": thr,
                }
            )
        if self.per_obstacle_bodies:
            groups: dict[int, list[dict]] = {}
            for ch, label in zip(children, labels):
                groups.setdefault(label, []).append(ch)
        else:
            groups = {LABEL_NONE: children}
        for label, members in groups.items():
            for lo in range(0, len(members), MAX_CHILDREN):
                body = self._create_body(members[lo : lo + MAX_CHILDREN])
                self.body_ids.append(body)
                self.body_labels[body] = label
        self._children = children
        reach = self.probe_bound + _FILTER_SLACK
        self._filter = ProximityFilter(prims.boxes, prims.cylinders, box_thr + reach, cyl_thr + reach)
        self.world = world

    def _create_body(self, part: list[dict]) -> int:
        """One static compound body of at most :data:`MAX_CHILDREN` children; returns its body id."""
        c = self.client
        shape_args = {
            "shapeTypes": [ch["type"] for ch in part],
            "halfExtents": [ch["half_extents"] for ch in part],
            "radii": [ch["radius"] for ch in part],
            "lengths": [ch["length"] for ch in part],
            "physicsClientId": c,
        }
        col = pb.createCollisionShapeArray(
            collisionFramePositions=[ch["position"] for ch in part],
            collisionFrameOrientations=[ch["orientation"] for ch in part],
            **shape_args,
        )
        vis = -1
        if self.visuals:
            vis = pb.createVisualShapeArray(
                rgbaColors=[ch["rgba"] for ch in part],
                visualFramePositions=[ch["position"] for ch in part],
                visualFrameOrientations=[ch["orientation"] for ch in part],
                **shape_args,
            )
        return pb.createMultiBody(0.0, col, vis, [0.0, 0.0, 0.0], useMaximalCoordinates=True, physicsClientId=c)

    def touching(self, body: int, position: tuple[float, float, float]) -> bool:
        """Whether Bullet would report a contact between ``body`` (the probe cylinder, centred at
        ``position`` [m]) and a primitive at the start of the next ``stepSimulation``, i.e. as
        ``getContactPoints`` would after that step with one body per primitive. Call before the step."""
        if self._filter is None:
            return False
        for k in self._filter.candidates(position):
            child = self._children[int(k)]
            shape = self._query_shapes.get(int(k))
            if shape is None:  # created on first need: queries are rare (only next to an obstacle)
                if child["type"] == pb.GEOM_BOX:
                    size = {"halfExtents": child["half_extents"]}
                else:
                    size = {"radius": child["radius"], "height": child["length"]}
                shape = pb.createCollisionShape(child["type"], physicsClientId=self.client, **size)
                self._query_shapes[int(k)] = shape
            if pb.getClosestPoints(
                body,
                -1,
                child["threshold"],
                collisionShapeB=shape,
                collisionShapePositionB=child["position"],
                collisionShapeOrientationB=child["orientation"],
                physicsClientId=self.client,
            ):
                return True
        return False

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
