"""World generation: procedural multi-room floors and cluttered corridors, and custom worlds loaded
from a text map or a PNG floor plan. Every generator takes its RNG as an argument.

Heights used throughout: floor at z = 0, walls and ceiling at ``wall_height`` (3 m by default).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import cv2
import numpy as np

from falter_gym.config import param
from falter_gym.envs.primitives import Kind, Primitives
from falter_gym.envs.world import (
    FloorMap,
    Obstacle,
    World,
    dilate,
    dilate_box,
    fill_polygons,
    footprint_polygons,
    polygon_window,
    rasterize,
)
from falter_gym.planning.grid import disc_kernel

WALL_COLOR = (0.86, 0.85, 0.80, 1.0)
FLOOR_COLOR = (0.45, 0.45, 0.47, 1.0)
CEILING_COLOR = (0.92, 0.92, 0.92, 1.0)
#: Obstacle colours; the first (pure red) is the colour tracked by the colour-detection technique.
OBSTACLE_COLORS: tuple[tuple[float, float, float, float], ...] = (
    (0.9, 0.1, 0.1, 1.0),
    (0.1, 0.3, 0.9, 1.0),
    (0.1, 0.7, 0.2, 1.0),
    (0.95, 0.85, 0.1, 1.0),
    (0.55, 0.35, 0.2, 1.0),
    (0.6, 0.2, 0.7, 1.0),
)
#: Clutter kinds a world can hold, in generation order.
CLUTTER_KINDS: tuple[Kind, ...] = (Kind.PILLAR, Kind.BOX, Kind.TABLE, Kind.HANGING, Kind.LOW)

_T = TypeVar("_T")
#: A generation that runs in short steps: each ``next()`` does one step of it (one clutter candidate,
#: one A* search: well under a millisecond) and the generator returns its result when done. The same
#: code, run to the end by :func:`run_steps`, is the generation function (``generate_rooms`` ...); a
#: process that waits for something can run it a step at a time between polls (see
#: ``FalterEnv.prepare_world_step``), and the result is the same either way.
Steps = Generator[None, None, _T]


def run_steps(steps: Steps[_T]) -> _T:
    """Run a stepwise generation to its end; its result."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


@dataclass(frozen=True)
class ClutterConfig:
    """How much clutter of which kind, and how big. Count ranges are inclusive ``[min, max]``."""

    pillars: tuple[int, int] = param((1, 3), "pillars (full-height cylinders) per world", low=0)
    pillar_radius: tuple[float, float] = param((0.12, 0.3), "pillar radius range [m]", low=0.02)
    boxes: tuple[int, int] = param((3, 6), "boxes (cabinets, crates) per world", low=0)
    box_half_size: tuple[float, float] = param((0.2, 0.5), "box half footprint range [m]", low=0.05)
    box_height: tuple[float, float] = param((0.5, 2.4), "box height range [m]", low=0.05)
    tables: tuple[int, int] = param((0, 2), "tables per world", low=0)
    table_height: tuple[float, float] = param((0.7, 0.8), "table top height range [m]", low=0.2)
    hanging: tuple[int, int] = param((1, 2), "obstacles hanging from the ceiling per world", low=0)
    hanging_bottom: tuple[float, float] = param((1.0, 1.3), "lower edge of hanging obstacles [m]", low=0.5)
    low: tuple[int, int] = param((0, 2), "low obstacles (flown over) per world", low=0)
    low_top: tuple[float, float] = param((1.7, 2.0), "top of low obstacles [m]", low=0.3)
    span_probability: float = param(
        0.5, "probability that a hanging/low obstacle spans the corridor (forces vertical avoidance)", low=0.0, high=1.0
    )
    span_spacing: float = param(
        1.5,
        "clutter-free distance [m] around a corridor-spanning obstacle: room to change height before and "
        "after it (a low obstacle right behind a hanging one leaves no way through)",
        low=0.0,
    )
    clearance: float = param(1.2, "clutter-free radius around start and goal [m]", low=0.0)
    door_clearance: float = param(1.0, "clutter-free radius around door centres [m]", low=0.0)
    vertical_clearance: float = param(0.8, "smallest vertical gap [m] a copter can fly through", low=0.1)


@dataclass(frozen=True)
class RoomsConfig:
    """Multi-room floor: a corridor along x, rooms of varied width on both sides, doors."""

    floor_size: tuple[float, float] = param((16.0, 12.0), "floor extent x, y [m]", low=4.0)
    corridor_width: tuple[float, float] = param((1.8, 2.4), "corridor width range [m]", low=1.2)
    room_width: tuple[float, float] = param((3.5, 6.0), "room width range along the corridor [m]", low=2.0)
    door_width: tuple[float, float] = param((1.2, 1.6), "door opening range [m]", low=1.2)
    connect_probability: float = param(0.4, "probability of a door between neighbouring rooms", low=0.0, high=1.0)


@dataclass(frozen=True)
class CorridorConfig:
    """A single long corridor flown from one end to the other."""

    length: float = param(20.0, "corridor length [m]", low=4.0)
    width: float = param(3.0, "corridor width [m]", low=1.2)


@dataclass(frozen=True)
class WorldConfig:
    """Parameters shared by all world sources."""

    wall_height: float = param(3.0, "wall and ceiling height [m]", low=1.5)
    wall_thickness: float = param(0.1, "wall thickness [m]", low=0.02)
    resolution: float = param(0.1, "floor map / occupancy cell size [m]", low=0.02, high=1.0)
    start_height: float = param(1.5, "start and goal height above the floor [m]", low=0.3)
    start_yaw_jitter_deg: float = param(30.0, "start yaw = route direction +/- this [deg]", low=0.0, high=180.0)
    max_attempts: int = param(50, "regeneration attempts before giving up", low=1)
    route_margins: tuple[float, ...] = param(
        (0.2, 0.1, 0.0), "clearances beyond the copter radius tried in turn for the long-term route [m]", low=0.0
    )
    clutter: ClutterConfig = param(ClutterConfig(), "clutter of each kind")


# --------------------------------------------------------------------------- building blocks
def _uniform(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _count(rng: np.random.Generator, lo_hi: tuple[int, int]) -> int:
    return int(rng.integers(lo_hi[0], lo_hi[1] + 1))


def add_wall(
    prims: Primitives, a: tuple[float, float], b: tuple[float, float], thickness: float, height: float
) -> None:
    """An axis-aligned wall [m] from ``a`` to ``b`` (its centre line), floor to ``height``."""
    (x0, y0), (x1, y1) = a, b
    hx = max(abs(x1 - x0) / 2.0, thickness / 2.0)
    hy = max(abs(y1 - y0) / 2.0, thickness / 2.0)
    prims.add_box(((x0 + x1) / 2.0, (y0 + y1) / 2.0, height / 2.0), (hx, hy, height / 2.0), Kind.WALL)


def add_wall_with_doors(
    prims: Primitives,
    a: tuple[float, float],
    b: tuple[float, float],
    doors: list[tuple[float, float]],
    thickness: float,
    height: float,
) -> None:
    """An axis-aligned wall with openings; ``doors`` are ``(offset along the wall, width)`` [m]."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    cuts = sorted((c - w / 2.0, c + w / 2.0) for c, w in doors)
    s = 0.0
    for lo, hi in [*cuts, (length, length)]:
        if lo - s > 1e-6:
            add_wall(prims, (a[0] + ux * s, a[1] + uy * s), (a[0] + ux * lo, a[1] + uy * lo), thickness, height)
        s = max(s, hi)


def add_floor_and_ceiling(prims: Primitives, size: tuple[float, float], wall_height: float) -> None:
    """Floor slab under z = 0 and ceiling slab above ``wall_height`` [m]."""
    sx, sy = size
    half = (sx / 2.0 + 0.5, sy / 2.0 + 0.5, 0.05)
    prims.add_box((sx / 2.0, sy / 2.0, -0.05), half, Kind.FLOOR)
    prims.add_box((sx / 2.0, sy / 2.0, wall_height + 0.05), half, Kind.CEILING)


def add_obstacle(
    prims: Primitives, kind: Kind, xy: tuple[float, float], dims: dict[str, float], obstacle_id: int, wall_height: float
) -> None:
    """One clutter obstacle of ``kind`` centred at ``xy`` [m]; ``dims`` as produced by ``_sample_dims``."""
    x, y = xy
    yaw = dims.get("yaw", 0.0)
    if kind is Kind.PILLAR:
        prims.add_cylinder((x, y, wall_height / 2.0), dims["radius"], wall_height / 2.0, kind, obstacle_id)
    elif kind is Kind.BOX:
        h = dims["height"]
        prims.add_box((x, y, h / 2.0), (dims["hx"], dims["hy"], h / 2.0), kind, yaw, obstacle_id)
    elif kind is Kind.TABLE:
        h, hx, hy, top = dims["height"], dims["hx"], dims["hy"], 0.02
        prims.add_box((x, y, h - top), (hx, hy, top), kind, yaw, obstacle_id)
        c, s = math.cos(yaw), math.sin(yaw)
        leg = 0.03
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            lx, ly = sx * (hx - leg), sy * (hy - leg)
            prims.add_box(
                (x + c * lx - s * ly, y + s * lx + c * ly, (h - 2 * top) / 2.0),
                (leg, leg, (h - 2 * top) / 2.0),
                kind,
                yaw,
                obstacle_id,
            )
    elif kind is Kind.HANGING:
        bottom = dims["bottom"]
        hz = (wall_height - bottom) / 2.0
        prims.add_box((x, y, bottom + hz), (dims["hx"], dims["hy"], hz), kind, yaw, obstacle_id)
    elif kind is Kind.LOW:
        top = dims["top"]
        prims.add_box((x, y, top / 2.0), (dims["hx"], dims["hy"], top / 2.0), kind, yaw, obstacle_id)
    else:
        raise ValueError(f"unknown clutter kind {kind!r}; allowed: {', '.join(k.value for k in CLUTTER_KINDS)}")


def _sample_dims(kind: Kind, cfg: ClutterConfig, rng: np.random.Generator) -> dict[str, float]:
    yaw = float(rng.uniform(-math.pi, math.pi))
    if kind is Kind.PILLAR:
        return {"radius": _uniform(rng, cfg.pillar_radius)}
    if kind is Kind.BOX:
        return {
            "hx": _uniform(rng, cfg.box_half_size),
            "hy": _uniform(rng, cfg.box_half_size),
            "height": _uniform(rng, cfg.box_height),
            "yaw": yaw,
        }
    if kind is Kind.TABLE:
        return {
            "hx": float(rng.uniform(0.5, 0.8)),
            "hy": float(rng.uniform(0.3, 0.45)),
            "height": _uniform(rng, cfg.table_height),
            "yaw": yaw,
        }
    if kind is Kind.HANGING:
        return {
            "hx": float(rng.uniform(0.15, 0.6)),
            "hy": float(rng.uniform(0.3, 0.9)),
            "bottom": _uniform(rng, cfg.hanging_bottom),
            "yaw": yaw,
        }
    if kind is Kind.LOW:
        return {
            "hx": float(rng.uniform(0.2, 0.6)),
            "hy": float(rng.uniform(0.3, 0.9)),
            "top": _uniform(rng, cfg.low_top),
            "yaw": yaw,
        }
    raise ValueError(f"unknown clutter kind {kind!r}")


def blocks_2d(prims: Primitives, wall_height: float, vertical_clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of boxes / cylinders that leave no vertical gap >= ``vertical_clearance`` [m].

    Such primitives block the 2D occupancy; the others (tables, hanging and low obstacles) can be
    flown over or under. Floor and ceiling never block.
    """
    b = prims.boxes
    bottom, top = b[:, 2] - b[:, 5], b[:, 2] + b[:, 5]
    gap = np.maximum(bottom, wall_height - top)
    skip = np.array([k in (Kind.FLOOR, Kind.CEILING) for k in prims.box_kinds], dtype=bool)
    box_mask = (gap < vertical_clearance) & ~skip
    c = prims.cylinders
    cgap = np.maximum(c[:, 2] - c[:, 4], wall_height - (c[:, 2] + c[:, 4]))
    return box_mask, cgap < vertical_clearance


def finalize_world_steps(
    prims: Primitives,
    size: tuple[float, float],
    cfg: WorldConfig,
    start: np.ndarray,
    goal: np.ndarray,
    copter_radius: float,
    obstacles: list[Obstacle],
    name: str,
    start_yaw: float | None = None,
    rng: np.random.Generator | None = None,
) -> Steps[World | None]:
    """Compute floor map, occupancy, route and shortest path; None when start and goal are disconnected.
    In :data:`Steps` (an A* search a step; :func:`run_steps` runs them all)."""
    res = cfg.resolution
    shape = (int(math.ceil(size[1] / res)), int(math.ceil(size[0] / res)))
    walls = np.array([k is Kind.WALL for k in prims.box_kinds], dtype=bool)
    wall_cells = rasterize(prims, shape, res, box_mask=walls, cylinder_mask=np.zeros(prims.n_cylinders, bool))
    floor_map = FloorMap(wall_cells, res)
    box_block, cyl_block = blocks_2d(prims, cfg.wall_height, cfg.clutter.vertical_clearance)
    # A raster is the union of its footprints: add the blocking clutter to the walls' cells.
    occupancy = FloorMap(
        wall_cells | rasterize(prims, shape, res, box_mask=box_block & ~walls, cylinder_mask=cyl_block), res
    )
    true_inflated = occupancy.inflated(copter_radius)
    yield
    shortest = true_inflated.path_length_m(start, goal)
    if shortest is None:
        return None
    route = None
    for margin in cfg.route_margins:
        yield
        inflated = floor_map.inflated(copter_radius + margin)
        yield
        route = inflated.shortest_path(start, goal)
        if route is not None:
            break
    if route is None:
        return None
    if start_yaw is None:
        d = route[1] - route[0]
        jitter = math.radians(cfg.start_yaw_jitter_deg)
        start_yaw = math.atan2(d[1], d[0]) + (float(rng.uniform(-jitter, jitter)) if rng is not None else 0.0)
    return World(
        size=size,
        wall_height=cfg.wall_height,
        primitives=prims,
        floor_map=floor_map,
        occupancy=occupancy,
        start=np.asarray(start, float),
        start_yaw=float(start_yaw),
        goal=np.asarray(goal, float),
        route=route,
        shortest_path_length=float(shortest),
        obstacles=obstacles,
        name=name,
    )


def _place_clutter(
    rng: np.random.Generator,
    cfg: WorldConfig,
    base: Primitives,
    size: tuple[float, float],
    regions: list[tuple[float, float, float, float]],
    keep_free: list[tuple[float, float, float]],
    spans: list[tuple[float, float, float, float]],
) -> Steps[tuple[Primitives, list[Obstacle]]]:
    """Sample clutter into ``regions`` (x0, y0, x1, y1) [m] away from walls and ``keep_free`` discs, in
    :data:`Steps` (a clutter candidate a step).

    ``spans`` are corridor rectangles across which hanging/low obstacles may stretch wall to wall.
    """
    cc = cfg.clutter
    res = cfg.resolution
    shape = (int(math.ceil(size[1] / res)), int(math.ceil(size[0] / res)))
    taken = rasterize(base, shape, res, box_mask=np.array([k is Kind.WALL for k in base.box_kinds], bool))
    grow = FloorMap(taken, res).inflated(0.25).occupancy
    # Each candidate is rasterised, tested and inflated only in the window of cells it can touch
    # (the same cells as on the full grid: rasterisation and dilation are local).
    spacing = 0.3 / res  # [cells] clutter-to-clutter inflation
    margin = disc_kernel(spacing).shape[0] // 2
    span_space = cc.span_spacing / res  # [cells] around corridor-spanning obstacles
    span_margin = math.floor(span_space)  # the half side of its disc kernel
    placed = np.zeros(shape, bool)  # the clutter's footprints so far
    areas = np.array([(r[2] - r[0]) * (r[3] - r[1]) for r in regions])
    # rng.choice(len(regions), p=areas / areas.sum()) draws one rng.random() against this CDF.
    region_cdf = (areas / areas.sum()).cumsum()
    region_cdf /= region_cdf[-1]
    clutter = Primitives()
    obstacles: list[Obstacle] = []
    counts = {
        Kind.PILLAR: cc.pillars,
        Kind.BOX: cc.boxes,
        Kind.TABLE: cc.tables,
        Kind.HANGING: cc.hanging,
        Kind.LOW: cc.low,
    }
    for kind in CLUTTER_KINDS:
        for _ in range(_count(rng, counts[kind])):
            oid = len(obstacles)
            color = OBSTACLE_COLORS[int(rng.integers(len(OBSTACLE_COLORS)))]
            dims = _sample_dims(kind, cc, rng)
            for _attempt in range(20):
                yield
                if kind in (Kind.HANGING, Kind.LOW) and spans and rng.random() < cc.span_probability:
                    x0, y0, x1, y1 = spans[int(rng.integers(len(spans)))]
                    along_x = (x1 - x0) >= (y1 - y0)
                    half_w = ((y1 - y0) if along_x else (x1 - x0)) / 2.0 - 0.02
                    t = float(rng.uniform(0.15, 0.35))
                    d = dict(dims, hx=t if along_x else half_w, hy=half_w if along_x else t, yaw=0.0)
                    xy = (
                        (float(rng.uniform(x0 + 1.0, x1 - 1.0)), (y0 + y1) / 2.0)
                        if along_x
                        else ((x0 + x1) / 2.0, float(rng.uniform(y0 + 1.0, y1 - 1.0)))
                    )
                    check = False
                else:
                    x0, y0, x1, y1 = regions[int(np.searchsorted(region_cdf, rng.random(), side="right"))]
                    xy = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
                    d = dims
                    check = True
                if any(math.hypot(xy[0] - fx, xy[1] - fy) < fr for fx, fy, fr in keep_free):
                    continue
                cand = Primitives()
                add_obstacle(cand, kind, xy, d, oid, cfg.wall_height)
                polys = footprint_polygons(cand, res)
                r0, c0, r1, c1 = polygon_window(polys, shape, margin)
                foot = fill_polygons(polys, shape, (r0, c0, r1, c1))
                if check and (foot & grow[r0:r1, c0:c1]).any():
                    continue
                if not check and span_space > 0:  # a span keeps span_spacing from all other clutter
                    q0, p0, q1, p1 = polygon_window(polys, shape, span_margin)
                    wide = dilate_box(fill_polygons(polys, shape, (q0, p0, q1, p1)), span_space)
                    if (wide & placed[q0:q1, p0:p1]).any():
                        continue
                    grow[q0:q1, p0:p1] |= wide  # (and later clutter from it)
                clutter.extend(cand)
                if foot.size:
                    grow[r0:r1, c0:c1] |= dilate(foot, spacing)
                    placed[r0:r1, c0:c1] |= foot
                obstacles.append(Obstacle(oid, kind, color))
                break
    return clutter, obstacles


# --------------------------------------------------------------------------- procedural worlds
def generate_rooms(cfg: WorldConfig, rooms: RoomsConfig, rng: np.random.Generator, copter_radius: float) -> World:
    """A multi-room floor: corridor along x, rooms of varied width on both sides, doors >= 1.2 m.

    Start and goal lie in different rooms; a path of the copter's width between them is guaranteed
    (2D A* on the inflated occupancy; the world is regenerated otherwise).
    """
    return run_steps(generate_rooms_steps(cfg, rooms, rng, copter_radius))


def generate_rooms_steps(
    cfg: WorldConfig, rooms: RoomsConfig, rng: np.random.Generator, copter_radius: float
) -> Steps[World]:
    """:func:`generate_rooms` in :data:`Steps`."""
    sx, sy = rooms.floor_size
    t, h = cfg.wall_thickness, cfg.wall_height
    min_room = rooms.room_width[0]
    if sy < 2 * 2.0 + rooms.corridor_width[1] or sx < min_room:
        raise ValueError(f"rooms.floor_size {rooms.floor_size} too small for rooms of {min_room} m and a corridor")
    for _ in range(cfg.max_attempts):
        cw = _uniform(rng, rooms.corridor_width)
        depth_min = 2.0
        yc = float(rng.uniform(depth_min + cw / 2.0, sy - depth_min - cw / 2.0))
        yc = 0.5 * yc + 0.5 * sy / 2.0
        c_lo, c_hi = yc - cw / 2.0, yc + cw / 2.0
        prims = Primitives()
        add_floor_and_ceiling(prims, (sx, sy), h)
        for a, b in (((0, 0), (sx, 0)), ((0, sy), (sx, sy)), ((0, 0), (0, sy)), ((sx, 0), (sx, sy))):
            add_wall(prims, a, b, t, h)
        room_rects: list[tuple[float, float, float, float]] = []
        door_points: list[tuple[float, float]] = []
        corridor_doors: dict[str, list[tuple[float, float]]] = {"lo": [], "hi": []}
        for side, (ya, yb) in (("lo", (0.0, c_lo)), ("hi", (c_hi, sy))):
            xs = [0.0]
            while sx - xs[-1] > rooms.room_width[1]:
                w = _uniform(rng, rooms.room_width)
                if sx - (xs[-1] + w) < min_room:
                    break
                xs.append(xs[-1] + w)
            xs.append(sx)
            for i in range(len(xs) - 1):
                room_rects.append((xs[i], ya, xs[i + 1], yb))
                dw = _uniform(rng, rooms.door_width)
                margin = dw / 2.0 + 0.3
                dx = float(rng.uniform(xs[i] + margin, xs[i + 1] - margin))
                corridor_doors[side].append((dx, dw))
                door_points.append((dx, c_lo if side == "lo" else c_hi))
            for x in xs[1:-1]:
                doors = []
                if rng.random() < rooms.connect_probability and yb - ya > 2.0:
                    dw = _uniform(rng, rooms.door_width)
                    off = float(rng.uniform(dw / 2.0 + 0.3, (yb - ya) - dw / 2.0 - 0.3))
                    doors.append((off, dw))
                    door_points.append((x, ya + off))
                add_wall_with_doors(prims, (x, ya), (x, yb), doors, t, h)
        for side, y in (("lo", c_lo), ("hi", c_hi)):
            add_wall_with_doors(prims, (0.0, y), (sx, y), corridor_doors[side], t, h)
        # Start and goal in different rooms, away from walls.
        i_start, i_goal = rng.choice(len(room_rects), size=2, replace=False)
        pts = []
        for i in (i_start, i_goal):
            x0, y0, x1, y1 = room_rects[i]
            m = min(0.8, (x1 - x0) / 2.0 - 0.1, (y1 - y0) / 2.0 - 0.1)
            pts.append(np.array([rng.uniform(x0 + m, x1 - m), rng.uniform(y0 + m, y1 - m), cfg.start_height]))
        start, goal = pts
        regions = [(x0 + 0.3, y0 + 0.3, x1 - 0.3, y1 - 0.3) for x0, y0, x1, y1 in room_rects]
        regions.append((0.5, c_lo + 0.3, sx - 0.5, c_hi - 0.3))
        keep = [(start[0], start[1], cfg.clutter.clearance), (goal[0], goal[1], cfg.clutter.clearance)]
        keep += [(x, y, cfg.clutter.door_clearance) for x, y in door_points]
        for _clutter_try in range(5):
            clutter, obstacles = yield from _place_clutter(
                rng, cfg, prims, (sx, sy), regions, keep, spans=[(0.0, c_lo, sx, c_hi)]
            )
            full = Primitives()
            full.extend(prims)
            full.extend(clutter)
            world = yield from finalize_world_steps(
                full, (sx, sy), cfg, start, goal, copter_radius, obstacles, "rooms", rng=rng
            )
            if world is not None:
                world.rooms = room_rects
                return world
    raise RuntimeError(f"no feasible rooms world after {cfg.max_attempts} attempts; loosen the clutter config")


def generate_corridor(
    cfg: WorldConfig, corridor: CorridorConfig, rng: np.random.Generator, copter_radius: float
) -> World:
    """A cluttered corridor along +x; start near x = 0, goal at the far end."""
    return run_steps(generate_corridor_steps(cfg, corridor, rng, copter_radius))


def generate_corridor_steps(
    cfg: WorldConfig, corridor: CorridorConfig, rng: np.random.Generator, copter_radius: float
) -> Steps[World]:
    """:func:`generate_corridor` in :data:`Steps`."""
    length, width = corridor.length, corridor.width
    t, h = cfg.wall_thickness, cfg.wall_height
    for _ in range(cfg.max_attempts):
        prims = Primitives()
        add_floor_and_ceiling(prims, (length, width), h)
        for a, b in (
            ((0, 0), (length, 0)),
            ((0, width), (length, width)),
            ((0, 0), (0, width)),
            ((length, 0), (length, width)),
        ):
            add_wall(prims, a, b, t, h)
        start = np.array([1.0, width / 2.0, cfg.start_height])
        goal = np.array([length - 1.0, width / 2.0, cfg.start_height])
        keep = [(start[0], start[1], cfg.clutter.clearance), (goal[0], goal[1], 0.8)]
        region = [(2.0, 0.3, length - 1.5, width - 0.3)]
        clutter, obstacles = yield from _place_clutter(
            rng, cfg, prims, (length, width), region, keep, spans=[(0.0, 0.0, length, width)]
        )
        prims.extend(clutter)
        jitter = math.radians(min(cfg.start_yaw_jitter_deg, 15.0))
        world = yield from finalize_world_steps(
            prims,
            (length, width),
            cfg,
            start,
            goal,
            copter_radius,
            obstacles,
            "corridor",
            start_yaw=float(rng.uniform(-jitter, jitter)),
        )
        if world is not None:
            return world
    raise RuntimeError(f"no feasible corridor after {cfg.max_attempts} attempts; loosen the clutter config")


# --------------------------------------------------------------------------- custom worlds
#: Text-map legend: character -> meaning.
TEXT_LEGEND: dict[str, str] = {
    "#": "wall (floor to ceiling)",
    ".": "free",
    " ": "free",
    "S": "start (cell centre, at start_height)",
    "G": "goal (cell centre, at start_height)",
    "B": "box, floor to 2.0 m",
    "P": "pillar, cylinder of radius 0.4 cell, floor to ceiling",
    "T": "table, top at 0.75 m",
    "H": "hanging obstacle, ceiling down to 1.1 m",
    "L": "low obstacle, floor up to 1.9 m",
}
_TEXT_DIMS = {"B": 2.0, "T": 0.75, "H": 1.1, "L": 1.9}


def _runs(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Merge True cells into rectangles ``(row0, col0, row1, col1)`` inclusive: row runs, then stacked."""
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    for r in range(mask.shape[0] + 1):
        runs = set()
        if r < mask.shape[0]:
            row = np.concatenate([[False], mask[r], [False]])
            d = np.diff(row.astype(np.int8))
            runs = set(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))
        for key in list(open_runs):
            if key not in runs:
                rects.append((open_runs.pop(key), key[0], r - 1, key[1]))
        for key in runs:
            open_runs.setdefault(key, r)
    return rects


def _cell_rect_xy(rect: tuple[int, int, int, int], n_rows: int, cell: float) -> tuple[float, float, float, float]:
    """World (cx, cy, hx, hy) [m] of an inclusive cell rectangle; text row 0 is the north edge."""
    r0, c0, r1, c1 = rect
    x0, x1 = c0 * cell, (c1 + 1) * cell
    y0, y1 = (n_rows - 1 - r1) * cell, (n_rows - r0) * cell
    return (x0 + x1) / 2.0, (y0 + y1) / 2.0, (x1 - x0) / 2.0, (y1 - y0) / 2.0


def world_from_grid(
    chars: np.ndarray,
    cell_size: float,
    cfg: WorldConfig,
    copter_radius: float,
    name: str = "custom",
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
) -> World:
    """A world from a character grid (``TEXT_LEGEND``), row 0 at the north (max y) edge."""
    n_rows, n_cols = chars.shape
    size = (n_cols * cell_size, n_rows * cell_size)
    h = cfg.wall_height
    prims = Primitives()
    add_floor_and_ceiling(prims, size, h)
    for rect in _runs(chars == "#"):
        cx, cy, hx, hy = _cell_rect_xy(rect, n_rows, cell_size)
        prims.add_box((cx, cy, h / 2.0), (hx, hy, h / 2.0), Kind.WALL)
    obstacles: list[Obstacle] = []
    kinds = {"B": Kind.BOX, "T": Kind.TABLE, "H": Kind.HANGING, "L": Kind.LOW}
    for ch, kind in kinds.items():
        for rect in _runs(chars == ch):
            cx, cy, hx, hy = _cell_rect_xy(rect, n_rows, cell_size)
            oid = len(obstacles)
            dims = {"hx": hx, "hy": hy, "height": _TEXT_DIMS[ch], "bottom": _TEXT_DIMS[ch], "top": _TEXT_DIMS[ch]}
            add_obstacle(prims, kind, (cx, cy), dims, oid, h)
            obstacles.append(Obstacle(oid, kind, OBSTACLE_COLORS[oid % len(OBSTACLE_COLORS)]))
    for r, c in zip(*np.nonzero(chars == "P")):
        cx, cy, _, _ = _cell_rect_xy((r, c, r, c), n_rows, cell_size)
        oid = len(obstacles)
        add_obstacle(prims, Kind.PILLAR, (cx, cy), {"radius": 0.4 * cell_size}, oid, h)
        obstacles.append(Obstacle(oid, Kind.PILLAR, OBSTACLE_COLORS[oid % len(OBSTACLE_COLORS)]))

    def marker(ch: str, given: np.ndarray | None) -> np.ndarray:
        if given is not None:
            return np.asarray(given, dtype=float)
        cells = np.argwhere(chars == ch)
        if len(cells) != 1:
            raise ValueError(f"map {name}: expected exactly one {ch!r} cell ({TEXT_LEGEND[ch]}), found {len(cells)}")
        cx, cy, _, _ = _cell_rect_xy((cells[0][0], cells[0][1], cells[0][0], cells[0][1]), n_rows, cell_size)
        return np.array([cx, cy, cfg.start_height])

    s, g = marker("S", start), marker("G", goal)
    world = run_steps(finalize_world_steps(prims, size, cfg, s, g, copter_radius, obstacles, name))
    if world is None:
        occ = FloorMap(
            rasterize(
                prims,
                (int(math.ceil(size[1] / cfg.resolution)), int(math.ceil(size[0] / cfg.resolution))),
                cfg.resolution,
                box_mask=np.array([k is Kind.WALL for k in prims.box_kinds]),
            ),
            cfg.resolution,
        ).inflated(copter_radius)
        for label, p in (("start", s), ("goal", g)):
            if not occ.is_free(p):
                raise ValueError(
                    f"map {name}: the {label} {p[:2].tolist()} lies within the copter radius "
                    f"{copter_radius} m of a wall or outside the map"
                )
        raise ValueError(
            f"map {name}: the goal cannot be reached from the start by a copter of radius {copter_radius} m"
        )
    return world


def world_from_text(
    text: str, cell_size: float, cfg: WorldConfig, copter_radius: float, name: str = "text-map"
) -> World:
    """A world from a text map, one character a cell (see ``TEXT_LEGEND``), ``cell_size`` [m]."""
    lines = [ln.rstrip("\n") for ln in text.strip("\n").splitlines()]
    width = max(len(ln) for ln in lines)
    bad = sorted({ch for ln in lines for ch in ln} - set(TEXT_LEGEND))
    if bad:
        raise ValueError(f"map {name}: unknown map character {bad[0]!r}; allowed: {''.join(sorted(TEXT_LEGEND))!r}")
    chars = np.array([list(ln.ljust(width, ".")) for ln in lines])
    return world_from_grid(chars, cell_size, cfg, copter_radius, name)


def world_from_png(
    path: str | Path,
    metres_per_pixel: float,
    cfg: WorldConfig,
    copter_radius: float,
    start: np.ndarray | None = None,
    goal: np.ndarray | None = None,
) -> World:
    """A world from a PNG floor plan: dark (< 128 grey) = wall; a pure-green pixel marks the start and
    a pure-red pixel the goal unless ``start`` / ``goal`` (world [m]) are given."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"cannot read floor plan {path}")
    b, g, r = (img[..., i].astype(int) for i in range(3))
    green = (g > 200) & (r < 80) & (b < 80)
    red = (r > 200) & (g < 80) & (b < 80)
    gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    chars = np.where((gray < 128) & ~green & ~red, "#", ".").astype("<U1")
    if start is None:
        ys, xs = np.nonzero(green)
        if len(ys) == 0:
            raise ValueError(f"floor plan {path}: no green start pixel and no start given")
        chars[ys[0], xs[0]] = "S"
    if goal is None:
        ys, xs = np.nonzero(red)
        if len(ys) == 0:
            raise ValueError(f"floor plan {path}: no red goal pixel and no goal given")
        chars[ys[0], xs[0]] = "G"
    return world_from_grid(chars, metres_per_pixel, cfg, copter_radius, Path(path).name, start, goal)
