"""The env's fast paths compute what the straightforward versions compute (issue 6).

* compiled A* and string pulling == ``falter_gym.planning`` (same cells);
* windowed rasterisation == the full grid;
* ``Route.project`` / ``point_at`` (float loops) == the numpy formulas, bit for bit;
* ``Scene.touching`` (compound bodies + per-primitive closest-point queries) reports exactly the
  contacts Bullet reports with one body per primitive, also within 10 um of the contact distance;
* a world prepared in steps before ``reset()`` (``prepare_world_step``) == the world the reset generates.
"""

from __future__ import annotations

import hashlib

import gymnasium as gym
import numpy as np
import pybullet as pb
import pytest

import falter_gym  # noqa: F401
from falter_gym.envs import gridsearch
from falter_gym.envs.generation import RoomsConfig, WorldConfig, generate_rooms, generate_rooms_steps, run_steps
from falter_gym.envs.route import Route
from falter_gym.envs.scene import Scene
from falter_gym.envs.world import footprint_polygons, polygon_window, rasterize
from falter_gym.planning import astar, line_of_sight, simplify_path

RADIUS, HEIGHT = 0.38, 0.25  # the L3-ME collision cylinder


def test_compiled_astar_and_simplify_match_the_reference():
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(150):
        rows, cols = rng.integers(3, 50, 2)
        occ = rng.random((rows, cols)) < rng.uniform(0.0, 0.45)
        start, goal = tuple(rng.integers(0, [rows, cols])), tuple(rng.integers(0, [rows, cols]))
        path = astar(occ, start, goal)
        assert gridsearch.astar(occ, start, goal) == path
        if path is not None:
            found += 1
            assert gridsearch.simplify_path(occ, path) == simplify_path(occ, path)
        # arbitrary cell sequences exercise line of sight beyond A* paths
        cells = [tuple(c) for c in rng.integers(0, [rows, cols], (6, 2)).tolist()]
        assert gridsearch.simplify_path(occ, cells) == simplify_path(occ, cells)
    assert found > 30


def test_free_cells_share_a_component_label_exactly_when_astar_joins_them():
    """gridsearch.components (4-connected free regions) predicts A*'s success: diagonal moves may not cut
    corners, so they never join regions that orthogonal moves do not. Grids at the percolation density
    give many of both answers; a diagonal pair of free cells between two occupied ones is not joined."""
    rng = np.random.default_rng(5)
    joined = apart = 0
    for _ in range(200):
        rows, cols = rng.integers(3, 40, 2)
        occ = rng.random((rows, cols)) < rng.uniform(0.3, 0.5)
        labels = gridsearch.components(occ)
        assert (labels[occ] == 0).all() and (labels[~occ] > 0).all()
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        a, b = (tuple(int(v) for v in free[i]) for i in rng.choice(len(free), 2, replace=False))
        same = labels[a] == labels[b]
        assert (gridsearch.astar(occ, a, b) is not None) == same
        joined, apart = joined + same, apart + (not same)
    assert joined > 30 and apart > 30
    corner = np.array([[False, True], [True, False]])
    labels = gridsearch.components(corner)
    assert labels[0, 0] != labels[1, 1] and gridsearch.astar(corner, (0, 0), (1, 1)) is None


def test_compiled_line_of_sight_matches_the_reference_on_every_segment():
    rng = np.random.default_rng(1)
    occ = rng.random((14, 17)) < 0.15
    for _ in range(2000):
        a, b = tuple(rng.integers(0, [14, 17])), tuple(rng.integers(0, [14, 17]))
        assert gridsearch._nb_line_of_sight(occ, a[0], a[1], b[0], b[1]) == line_of_sight(occ, a, b)
        assert gridsearch.line_of_sight(occ, a, b) == line_of_sight(occ, a, b)
    # Off-grid endpoints: blocked, as in the reference.
    assert gridsearch.line_of_sight(occ, (-1, 0), (3, 3)) is line_of_sight(occ, (-1, 0), (3, 3)) is False


def test_windowed_rasterisation_matches_the_full_grid():
    world = generate_rooms(WorldConfig(), RoomsConfig(), np.random.default_rng(4), RADIUS)
    prims, shape, res = world.primitives, world.floor_map.shape, world.floor_map.resolution
    full = rasterize(prims, shape, res)
    for i in range(prims.n_boxes):
        mask = np.zeros(prims.n_boxes, bool)
        mask[i] = True
        none = np.zeros(prims.n_cylinders, bool)
        win = polygon_window(footprint_polygons(prims, res, box_mask=mask, cylinder_mask=none), shape, margin=2)
        r0, c0, r1, c1 = win
        one = rasterize(prims, shape, res, box_mask=mask, cylinder_mask=none)
        assert np.array_equal(
            rasterize(prims, shape, res, box_mask=mask, cylinder_mask=none, window=win), one[r0:r1, c0:c1]
        )
        assert not one.any() or one[r0:r1, c0:c1].sum() == one.sum()  # the window holds all its cells
    assert full.any()


def _route_reference(route: Route, xy: np.ndarray) -> tuple[float, float]:
    rel = np.asarray(xy[:2], dtype=float) - route.points[:-1]
    t = np.clip(np.einsum("ij,ij->i", rel, route.seg) / np.maximum(route.seg_len**2, 1e-12), 0.0, 1.0)
    dist = np.linalg.norm(route.points[:-1] + t[:, None] * route.seg - xy[:2], axis=1)
    i = int(np.argmin(dist))
    return float(route.cum[i] + t[i] * route.seg_len[i]), float(dist[i])


def _point_reference(route: Route, s: float) -> np.ndarray:
    s = min(max(s, 0.0), route.length)
    i = int(np.clip(np.searchsorted(route.cum, s, side="right") - 1, 0, len(route.seg) - 1))
    t = 0.0 if route.seg_len[i] < 1e-12 else (s - route.cum[i]) / route.seg_len[i]
    return route.points[i] + t * route.seg[i]


def test_route_queries_are_bit_identical_to_the_numpy_formulas():
    rng = np.random.default_rng(2)
    for trial in range(300):
        pts = rng.uniform(0, 16, (int(rng.integers(1, 9)), 2))
        if trial % 4 == 0:
            pts = np.round(pts)  # axis-aligned segments, ties between segments
        route = Route(pts)
        for xy in rng.uniform(-1, 17, (10, 2)):
            assert route.project(xy) == _route_reference(route, xy)
        for s in [*rng.uniform(-1, route.length + 1, 10), *route.cum]:
            assert np.array_equal(route.point_at(float(s)), _point_reference(route, float(s)))


@pytest.fixture(scope="module")
def two_scenes():
    """The same world twice: as the env builds it (compounds) and with one pybullet body per primitive."""
    world = generate_rooms(WorldConfig(), RoomsConfig(), np.random.default_rng(11), RADIUS)
    clients = pb.connect(pb.DIRECT), pb.connect(pb.DIRECT)
    copters = []
    for c in clients:
        pb.setGravity(0, 0, 0, physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=RADIUS, height=HEIGHT, physicsClientId=c)
        copters.append(pb.createMultiBody(1.8, col, -1, [0, 0, 1], physicsClientId=c))
    scene = Scene(clients[0], visuals=False, probe_cylinder=(RADIUS, HEIGHT))
    scene.build(world)
    c = clients[1]
    for row in world.primitives.boxes:
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=row[3:6].tolist(), physicsClientId=c)
        orn = pb.getQuaternionFromEuler([0, 0, float(row[6])])
        pb.createMultiBody(0.0, col, -1, row[:3].tolist(), orn, physicsClientId=c)
    for row in world.primitives.cylinders:
        col = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=float(row[3]), height=2 * float(row[4]), physicsClientId=c
        )
        pb.createMultiBody(0.0, col, -1, row[:3].tolist(), physicsClientId=c)
    yield world, scene, clients, copters
    for c in clients:
        pb.disconnect(c)


def _touch_both(two_scenes, position: np.ndarray, orientation) -> tuple[bool, bool]:
    _, scene, clients, copters = two_scenes
    for c, q in zip(clients, copters):
        pb.resetBasePositionAndOrientation(q, position.tolist(), orientation, physicsClientId=c)
        pb.resetBaseVelocity(q, [0, 0, 0], [0, 0, 0], physicsClientId=c)
    ours = scene.touching(copters[0], tuple(position))
    pb.stepSimulation(physicsClientId=clients[1])
    bullet = bool(pb.getContactPoints(bodyA=copters[1], physicsClientId=clients[1]))
    return ours, bullet


def test_touching_reports_the_contacts_of_one_body_per_primitive(two_scenes):
    world = two_scenes[0]
    prims = world.primitives
    shapes = [(r[:3], r[3:6]) for r in prims.boxes] + [(r[:3], np.array([r[3], r[3], r[4]])) for r in prims.cylinders]
    rng = np.random.default_rng(5)
    contacts = boundary = 0
    for trial in range(300):
        centre, half = shapes[int(rng.integers(len(shapes)))]
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        orn = pb.getQuaternionFromEuler(rng.uniform(-0.4, 0.4, 3).tolist())
        surface = centre + d * float((half * np.abs(d)).sum())
        pos = surface + d * rng.uniform(0.15, 0.6)
        ours, bullet = _touch_both(two_scenes, pos, orn)
        assert ours == bullet, (trial, pos)
        contacts += bullet
        if trial % 10 == 0:  # bisect Bullet's contact distance along d, then test just either side of it
            lo, hi = 0.0, 1.5
            if not _touch_both(two_scenes, surface, orn)[1] or _touch_both(two_scenes, surface + d * hi, orn)[1]:
                continue
            for _ in range(30):
                mid = (lo + hi) / 2
                lo, hi = (mid, hi) if _touch_both(two_scenes, surface + d * mid, orn)[1] else (lo, mid)
            for p in (surface + d * (lo - 1e-5), surface + d * (hi + 1e-5)):
                ours, bullet = _touch_both(two_scenes, p, orn)
                assert ours == bullet
                boundary += 1
    assert contacts > 50 and boundary > 20


#: sha256 (first 16 hex digits) of boxes, cylinders, route, occupancy, start, goal and shortest path length
#: of ``generate_rooms`` seeds 0-4, computed with the generator before it ran in steps (commit eaf65f6).
_ROOMS_DIGESTS = ("36c3e444b5134683", "7d2737143033e660", "dcec0ade24477e80", "005d10ba9d2a8c18", "213771573398cfd2")


def _world_digest(world) -> str:
    h = hashlib.sha256()
    for a in (world.primitives.boxes, world.primitives.cylinders, world.route, world.occupancy.occupancy):
        h.update(np.ascontiguousarray(a).tobytes())
    for a in (world.start, world.goal):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr(world.shortest_path_length).encode())
    return h.hexdigest()[:16]


def test_stepwise_generation_is_the_generation():
    for seed in range(5):
        world = generate_rooms(WorldConfig(), RoomsConfig(), np.random.default_rng(seed), RADIUS)
        steps = generate_rooms_steps(WorldConfig(), RoomsConfig(), np.random.default_rng(seed), RADIUS)
        n = 0
        while True:
            try:
                next(steps)
                n += 1
            except StopIteration as done:
                stepped = done.value
                break
        assert n >= 10  # one step a clutter candidate and an A* search: many short steps
        assert _world_digest(stepped) == _ROOMS_DIGESTS[seed]  # the worlds of before the steps, bit for bit
        np.testing.assert_array_equal(stepped.primitives.boxes, world.primitives.boxes)
        np.testing.assert_array_equal(stepped.occupancy.occupancy, world.occupancy.occupancy)
        np.testing.assert_array_equal(stepped.route, world.route)
        assert (
            run_steps(
                generate_rooms_steps(WorldConfig(), RoomsConfig(), np.random.default_rng(seed), RADIUS)
            ).goal.tolist()
            == world.goal.tolist()
        )


def _episode(env: gym.Env, prepare_steps: int | None, seed: int | None, n: int = 12) -> list:
    """``prepare_steps`` steps of preparing the next world (None: all of them), a reset, ``n`` steps."""
    u = env.unwrapped
    more = True
    for _ in range(10**6 if prepare_steps is None else prepare_steps):
        more = u.prepare_world_step()
        if not more:
            break
    assert prepare_steps is not None or not more
    obs, info = env.reset(seed=seed)
    out = [obs["depth"].tobytes(), obs["state"].tobytes(), info["world_seed"], u.world.primitives.boxes.tobytes()]
    for k in range(n):
        obs, reward, *_ = env.step(np.array([0.8, 0.3 * (k % 3 - 1), 0.1, 0.5], np.float32))
        out += [obs["depth"].tobytes(), obs["state"].tobytes(), reward]
    return out


def test_prepared_worlds_give_the_episodes_of_generated_ones():
    plain, prepared = gym.make("falter_gym/Rooms-v0"), gym.make("falter_gym/Rooms-v0")
    try:
        assert prepared.unwrapped.prepare_world_step() is False  # before the first reset: nothing to prepare
        assert _episode(prepared, None, 7) == _episode(plain, 0, 7)  # seeded: the prepared world is not used
        assert prepared.unwrapped.prepared_resets == 0
        # the next unseeded resets: prepared in full, in part, not at all; every episode as without preparing
        for steps in (None, 3, 0, None):
            assert _episode(prepared, steps, None) == _episode(plain, 0, None)
        assert prepared.unwrapped.prepared_resets == 3
        # a preparation for a given seed: used by the reset with that seed only
        while prepared.unwrapped.prepare_world_step(seed=41):
            pass
        assert _episode(prepared, 0, 40) == _episode(plain, 0, 40)
        assert prepared.unwrapped.prepared_resets == 3
        for _ in range(5):
            prepared.unwrapped.prepare_world_step(seed=41)
        assert _episode(prepared, 0, 41) == _episode(plain, 0, 41)
        assert prepared.unwrapped.prepared_resets == 4
        assert plain.unwrapped.prepared_resets == 0
    finally:
        plain.close()
        prepared.close()
