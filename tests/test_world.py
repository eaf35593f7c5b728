"""World generation, floor maps and custom worlds."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from falter_gym.envs.generation import (
    CorridorConfig,
    RoomsConfig,
    WorldConfig,
    generate_corridor,
    generate_rooms,
    world_from_png,
    world_from_text,
)
from falter_gym.envs.primitives import Kind, Primitives
from falter_gym.envs.world import FloorMap
from falter_gym.planning import astar

RADIUS = 0.38
CFG = WorldConfig()


def _rooms(seed: int):
    return generate_rooms(CFG, RoomsConfig(), np.random.default_rng(seed), RADIUS)


def test_same_rng_seed_same_world():
    a, b = _rooms(4), _rooms(4)
    assert np.array_equal(a.primitives.boxes, b.primitives.boxes)
    assert np.array_equal(a.primitives.cylinders, b.primitives.cylinders)
    assert np.array_equal(a.start, b.start) and np.array_equal(a.goal, b.goal)


@pytest.mark.parametrize("seed", range(8))
def test_rooms_world_properties(seed):
    w = _rooms(seed)
    # Walls 3 m high.
    walls = w.primitives.boxes[[k is Kind.WALL for k in w.primitives.box_kinds]]
    assert np.allclose(walls[:, 2] + walls[:, 5], 3.0)
    # A feasible path exists on the copter-inflated true occupancy, and it is no shorter than the line.
    inflated = w.occupancy.inflated(RADIUS)
    assert astar(inflated.occupancy, inflated.world_to_grid(w.start), inflated.world_to_grid(w.goal)) is not None
    assert w.shortest_path_length >= np.linalg.norm(w.goal[:2] - w.start[:2]) - 0.2
    # The floor map holds walls only, the occupancy walls plus blocking clutter.
    assert (w.occupancy.occupancy >= w.floor_map.occupancy).all()
    # Start and goal are in different rooms.
    assert w.room_of(w.start) is not None and w.room_of(w.goal) is not None
    assert w.room_of(w.start) != w.room_of(w.goal)
    # The route starts and ends at start and goal.
    assert np.allclose(w.route[0], w.start[:2]) and np.allclose(w.route[-1], w.goal[:2])


def test_clutter_of_every_kind_appears_over_seeds():
    kinds = set()
    for seed in range(12):
        w = _rooms(seed)
        kinds |= {o.kind for o in w.obstacles}
    assert {Kind.PILLAR, Kind.BOX, Kind.TABLE, Kind.HANGING, Kind.LOW} <= kinds


def test_hanging_and_low_obstacles_need_vertical_avoidance():
    for seed in range(12):
        w = _rooms(seed)
        b = w.primitives.boxes
        for row, kind in zip(b, w.primitives.box_kinds):
            bottom, top = row[2] - row[5], row[2] + row[5]
            if kind is Kind.HANGING:
                assert top == pytest.approx(3.0) and 0.9 <= bottom < CFG.start_height - 0.125
            if kind is Kind.LOW:
                assert bottom == pytest.approx(0.0) and CFG.start_height + 0.125 < top <= 2.2


def test_doors_are_at_least_1_2_m_wide():
    w = _rooms(2)
    occ = w.floor_map.occupancy
    # Along every corridor wall row, gaps between wall cells are either 0 or >= 1.2 m (minus one cell per
    # side for the conservative rasterisation).
    res = w.floor_map.resolution
    rows = np.flatnonzero(occ.mean(axis=1) > 0.6)
    for r in rows:
        line = occ[r]
        gaps = np.diff(np.flatnonzero(np.diff(line.astype(int)) != 0))[1::2] if line.any() else []
        for g in gaps:
            assert g * res >= 1.2 - 2 * res


def test_grid_world_round_trip():
    fm = FloorMap(np.zeros((30, 40), bool), 0.1, origin=(-1.0, 2.0))
    for cell in [(0, 0), (5, 7), (29, 39)]:
        assert fm.world_to_grid(fm.grid_to_world(cell)) == cell
    assert fm.world_to_grid((-1.0 + 0.05, 2.0 + 0.15)) == (1, 0)
    assert np.allclose(fm.cells_to_world([(1, 2)]), fm.grid_to_world((1, 2)))


def test_corridor_world():
    w = generate_corridor(CFG, CorridorConfig(length=16.0), np.random.default_rng(0), RADIUS)
    assert w.size == (16.0, 3.0)
    assert w.goal[0] > w.start[0] + 12.0
    assert w.shortest_path_length >= 13.0


TEXT = """
##########
#S.......#
#........#
#...P....#
#......HG#
##########
"""


def test_text_map_builds_the_exact_scene():
    w = world_from_text(TEXT, 1.0, CFG, RADIUS)
    assert w.size == (10.0, 6.0)
    assert np.allclose(w.start, [1.5, 4.5, 1.5]) and np.allclose(w.goal, [8.5, 1.5, 1.5])
    pillars = w.primitives.cylinders
    assert len(pillars) == 1 and np.allclose(pillars[0, :2], [4.5, 2.5]) and pillars[0, 3] == pytest.approx(0.4)
    hanging = [row for row, k in zip(w.primitives.boxes, w.primitives.box_kinds) if k is Kind.HANGING]
    assert len(hanging) == 1 and np.allclose(hanging[0][:2], [7.5, 1.5])
    assert hanging[0][2] - hanging[0][5] == pytest.approx(1.1)
    # The pillar blocks the occupancy but not the floor map; the hanging obstacle blocks neither.
    assert not w.floor_map.is_free((0.5, 0.5)) and w.floor_map.is_free((4.5, 2.5))
    assert not w.occupancy.is_free((4.5, 2.5)) and w.occupancy.is_free((7.5, 1.5))


def test_text_map_errors_are_clear():
    with pytest.raises(ValueError, match="unknown map character 'X'"):
        world_from_text("#####\n#SXG#\n#####", 1.0, CFG, RADIUS)
    with pytest.raises(ValueError, match="exactly one 'G'"):
        world_from_text("#####\n#S..#\n#####", 1.0, CFG, RADIUS)
    with pytest.raises(ValueError, match="cannot be reached"):
        world_from_text("#######\n#S.#.G#\n#..#..#\n#######", 1.0, CFG, RADIUS)


def test_png_floor_plan(tmp_path):
    img = np.full((60, 100, 3), 255, np.uint8)
    img[:2], img[-2:], img[:, :2], img[:, -2:] = 0, 0, 0, 0
    img[:40, 50:52] = 0  # a wall with a gap at the bottom
    img[10, 10] = (0, 255, 0)  # start (BGR green)
    img[10, 90] = (0, 0, 255)  # goal (BGR red)
    path = tmp_path / "plan.png"
    cv2.imwrite(str(path), img)
    w = world_from_png(path, 0.1, CFG, RADIUS)
    assert w.size == pytest.approx((10.0, 6.0))
    assert np.allclose(w.start[:2], [1.05, 4.95]) and np.allclose(w.goal[:2], [9.05, 4.95])
    # The route must go around the wall's end (below y = 2 m).
    assert w.route[:, 1].min() < 2.0
    # At least start -> below the wall end (5.0, 2.0 - radius) -> goal.
    assert w.shortest_path_length > 2 * np.hypot(4.0, 4.95 - (2.0 - RADIUS)) - 0.05


def test_corridor_spanning_obstacles_keep_their_spacing_from_other_clutter():
    """With every hanging/low obstacle spanning a corridor, no other clutter comes within span_spacing of
    one (footprint to footprint, up to a cell): room to change height before and after it."""
    from dataclasses import replace

    from falter_gym.envs.world import dilate, rasterize

    clutter = replace(CFG.clutter, span_probability=1.0, hanging=(2, 2), low=(2, 2), boxes=(4, 6), pillars=(2, 3))
    cfg = replace(CFG, clutter=clutter)
    res, spans_seen = cfg.resolution, 0
    for seed in range(10):
        w = generate_rooms(cfg, RoomsConfig(), np.random.default_rng(seed), RADIUS)
        p = w.primitives
        shape = w.floor_map.shape
        box_ids, cyl_ids = np.asarray(p.box_ids), np.asarray(p.cylinder_ids)
        feet = {
            o.obstacle_id: rasterize(
                p, shape, res, box_mask=box_ids == o.obstacle_id, cylinder_mask=cyl_ids == o.obstacle_id
            )
            for o in w.obstacles
        }
        for o in w.obstacles:
            if o.kind not in (Kind.HANGING, Kind.LOW):
                continue
            row = p.boxes[box_ids == o.obstacle_id][0]
            if row[6] != 0.0 or max(row[3], row[4]) < 0.85:  # spans are axis-aligned and wall to wall
                continue
            spans_seen += 1
            near = dilate(feet[o.obstacle_id], clutter.span_spacing / res - 1.0)
            for other, foot in feet.items():
                assert other == o.obstacle_id or not (near & foot).any(), (seed, o.obstacle_id, other)
    assert spans_seen >= 10


def test_dilate_box_is_exactly_dilate():
    from falter_gym.envs.world import dilate, dilate_box

    rng = np.random.default_rng(0)
    for _ in range(200):
        grid = np.zeros((int(rng.integers(5, 40)), int(rng.integers(5, 40))), bool)
        r0, c0 = int(rng.integers(0, grid.shape[0])), int(rng.integers(0, grid.shape[1]))
        grid[r0 : r0 + int(rng.integers(1, 12)), c0 : c0 + int(rng.integers(1, 12))] = True
        if rng.random() < 0.3:  # not one rectangle: the general path
            grid[int(rng.integers(0, grid.shape[0])), int(rng.integers(0, grid.shape[1]))] = True
        radius = float(rng.uniform(0.0, 16.0))
        np.testing.assert_array_equal(dilate_box(grid, radius), dilate(grid, radius))


def test_few_primitive_footprints_equal_the_vectorised_ones() -> None:
    """footprint_polygons takes a Python-float path for a few primitives (world generation's candidates)
    and numpy for many: the same fixed-point vertices either way, rotated boxes and cylinders included."""
    from falter_gym.envs.world import _FEW, footprint_polygons

    rng = np.random.default_rng(7)
    many = Primitives()
    for _ in range(300):
        yaw = float(rng.choice([0.0, np.pi / 2, -np.pi / 4, rng.uniform(-3.2, 3.2)]))
        centre = (float(rng.uniform(0.0, 30.0)), float(rng.uniform(0.0, 30.0)), 0.5)
        many.add_box(centre, (float(rng.uniform(0.02, 3.0)), float(rng.uniform(0.02, 3.0)), 0.5), Kind.BOX, yaw=yaw)
    for res, origin in ((0.1, (0.0, 0.0)), (0.05, (-1.3, 2.7)), (0.25, (0.0, 0.0))):
        together = footprint_polygons(many, res, origin)
        assert len(many.boxes) > _FEW and len(together) == 300
        for i, poly in enumerate(together):
            one = footprint_polygons(many, res, origin, box_mask=np.arange(300) == i)
            assert len(one) == 1 and np.array_equal(one[0], poly)
    cyls = Primitives()
    for _ in range(200):
        cyls.add_cylinder(
            (float(rng.uniform(0.0, 30.0)), float(rng.uniform(0.0, 30.0)), 1.0),
            float(rng.uniform(0.05, 1.0)),
            1.0,
            Kind.PILLAR,
        )
    # Cylinders go through a Python-float loop: the same vertices as numpy arithmetic on the 24-gon arrays.
    ang = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    vectorised = []
    for cx, cy, _, rad, _ in cyls.cylinders:
        rr = (rad + 0.05) / np.cos(np.pi / 24)
        poly = np.stack([cx + rr * np.cos(ang), cy + rr * np.sin(ang)], axis=1)
        vectorised.append(np.rint(poly * (16 / 0.1) - 8.0).astype(np.int32))
    few = footprint_polygons(cyls, 0.1)
    assert len(few) == 200 and all(np.array_equal(a, b) for a, b in zip(few, vectorised))
