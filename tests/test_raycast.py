"""Tests of the analytic Kinect depth backend :mod:`falter_gym.envs.raycast`.

Three kinds of reference:

* hand-made scenes with closed-form answers;
* an independent oracle: sphere tracing on exact signed distance functions (numpy, slow, ~1e-9 m);
* pybullet ``rayTestBatch`` on the same scene. Bullet's own ray tests are not exact, which decides how
  the comparison is made (measured, see the two tests' docstrings):

  - native ``GEOM_BOX`` / ``GEOM_CYLINDER`` shapes go through Bullet's GJK convex cast, which stops as soon
    as the ray is within 1 mm of the shape: hits come back up to ~1 mm short, near misses count as hits,
    and a few real hits are missed. Checked per pixel against that tolerance, and statistically.
  - static triangle meshes (``GEOM_FORCE_CONCAVE_TRIMESH``; boxes: their 12 triangles, exact; cylinders:
    4096-gons, radial error ~1e-7 m) are intersected exactly, except that Bullet widens every triangle by
    1e-4 of its height (``btTriangleRaycastCallback`` edge tolerance), so a ray grazing just outside a
    silhouette edge can hit the widened triangle. Checked to 1e-4 m on every pixel, where the only
    allowed exceptions are such false hits, proven false by the exact distance functions.
"""

from __future__ import annotations

import numpy as np
import pytest

from falter_gym.envs.raycast import HAVE_NUMBA, RayCaster, beam_directions

BACKENDS = ["numpy", "numba"] if HAVE_NUMBA else ["numpy"]
MAX_RANGE = 7.0


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """Every available backend."""
    return str(request.param)


def euler_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Camera-to-world rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (angles in rad)."""
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


NO_CYL = np.zeros((0, 5))
NO_BOX = np.zeros((0, 7))


def wall_at(x: float, thickness: float = 0.2) -> np.ndarray:
    """A large wall whose face towards the origin is the plane ``x`` [m]."""
    return np.array([[x + thickness / 2, 0.0, 0.0, thickness / 2, 50.0, 50.0, 0.0]])


# ----------------------------------------------------------------------------------------------------
# beam directions
# ----------------------------------------------------------------------------------------------------


def test_beam_directions_layout() -> None:
    w, h = 64, 48
    d = beam_directions(w, h)
    assert d.shape == (h, w, 3)
    assert np.all(d[..., 0] == 1.0)
    ty, tz = np.tan(np.radians(57.0) / 2), np.tan(np.radians(43.0) / 2)
    # pixel (0, 0) is top left: looks left (+y) and up (+z), half a pixel inside the field of view
    np.testing.assert_allclose(d[0, 0], [1.0, ty * (1 - 1 / w), tz * (1 - 1 / h)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d[-1, -1], [1.0, -ty * (1 - 1 / w), -tz * (1 - 1 / h)], rtol=0, atol=1e-15)
    i, j = 5, 17
    np.testing.assert_allclose(d[i, j, 1], -ty * ((2 * j + 1) / w - 1), rtol=0, atol=1e-15)
    np.testing.assert_allclose(d[i, j, 2], tz * (1 - (2 * i + 1) / h), rtol=0, atol=1e-15)
    # symmetric about the optical axis; an odd grid has a beam exactly on it
    np.testing.assert_array_equal(d[:, ::-1, 1], -d[:, :, 1])
    np.testing.assert_array_equal(d[::-1, :, 2], -d[:, :, 2])
    np.testing.assert_array_equal(beam_directions(5, 3)[1, 2], [1.0, 0.0, 0.0])


def test_beam_directions_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError):
        beam_directions(0, 48)
    with pytest.raises(ValueError):
        beam_directions(64, 48, hfov_deg=180.0)


# ----------------------------------------------------------------------------------------------------
# hand-made scenes with analytic answers
# ----------------------------------------------------------------------------------------------------


def test_wall_facing_camera_reads_two_metres_everywhere(backend: str) -> None:
    rc = RayCaster(wall_at(2.0), NO_CYL, backend=backend)
    dirs = beam_directions(64, 48)
    depth = rc.depth(np.zeros(3), np.eye(3), dirs)
    assert depth.shape == (48, 64)
    np.testing.assert_allclose(depth, 2.0, rtol=0, atol=1e-12)


def test_depth_is_z_depth_not_ray_length(backend: str) -> None:
    """An off-axis pixel on a wall facing the camera reads the perpendicular distance."""
    rc = RayCaster(wall_at(2.0), NO_CYL, backend=backend)
    dirs = beam_directions(64, 48)
    depth = rc.depth(np.array([0.0, 0.0, 1.5]), np.eye(3), dirs)
    ray_length = 2.0 * np.linalg.norm(dirs[0, 0])
    assert ray_length > 2.2  # the corner beam is long ...
    assert depth[0, 0] == pytest.approx(2.0, abs=1e-12)  # ... but its z-depth is 2.0


def test_direction_length_does_not_matter(backend: str) -> None:
    rc = RayCaster(wall_at(2.0), np.array([[1.5, 0.3, 0.0, 0.2, 1.0]]), backend=backend)
    dirs = beam_directions(32, 24)
    scale = np.random.default_rng(0).uniform(0.3, 3.0, (24, 32, 1))
    a = rc.depth(np.zeros(3), np.eye(3), dirs)
    b = rc.depth(np.zeros(3), np.eye(3), dirs * scale)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)


def test_wall_seen_by_a_yawed_camera(backend: str) -> None:
    """Camera yawed by +90 deg looks along world +y; wall at y = 3 -> 3.0 everywhere."""
    wall = np.array([[0.0, 3.1, 0.0, 50.0, 0.1, 50.0, 0.0]])
    rc = RayCaster(wall, NO_CYL, backend=backend)
    depth = rc.depth(np.zeros(3), euler_rotation(0.0, 0.0, np.pi / 2), beam_directions(16, 12))
    np.testing.assert_allclose(depth, 3.0, rtol=0, atol=1e-12)


def test_yawed_box_face_on_the_optical_axis(backend: str) -> None:
    """Box at x = 3 yawed by 30 deg: the axis beam enters its local -x face at t = 3 - hx / cos(yaw)."""
    yaw = np.radians(30.0)
    box = np.array([[3.0, 0.0, 0.0, 0.5, 1.0, 1.0, yaw]])
    rc = RayCaster(box, NO_CYL, backend=backend)
    depth = rc.depth(np.zeros(3), np.eye(3), beam_directions(5, 3))
    assert depth[1, 2] == pytest.approx(3.0 - 0.5 / np.cos(yaw), abs=1e-12)


def test_yawed_box_corner_on_the_optical_axis(backend: str) -> None:
    box = np.array([[3.0, 0.0, 0.0, 0.5, 0.5, 1.0, np.pi / 4]])
    rc = RayCaster(box, NO_CYL, backend=backend)
    depth = rc.depth(np.zeros(3), np.eye(3), beam_directions(5, 3))
    assert depth[1, 2] == pytest.approx(3.0 - 0.5 * np.sqrt(2.0), abs=1e-12)


def test_yawed_plank_across_the_image_sign_of_yaw(backend: str) -> None:
    """A long thin plank through (3, 0) yawed by +30 deg comes nearer to the left (+y) of the image.

    Its near face is the plane n.(p - (3,0)) = -hx with n = (cos yaw, sin yaw); a beam (1, u, 0) meets it
    at t = (3 cos yaw - hx) / (cos yaw + u sin yaw).
    """
    yaw, hx = np.radians(30.0), 0.05
    plank = np.array([[3.0, 0.0, 0.0, hx, 20.0, 1.0, yaw]])
    rc = RayCaster(plank, NO_CYL, backend=backend)
    dirs = beam_directions(64, 49)
    depth = rc.depth(np.zeros(3), np.eye(3), dirs)
    u = dirs[24, :, 1]
    expected = (3 * np.cos(yaw) - hx) / (np.cos(yaw) + u * np.sin(yaw))
    np.testing.assert_allclose(depth[24], expected, rtol=0, atol=1e-12)
    assert depth[24, 0] < depth[24, -1]  # column 0 is the left of the image


def test_cylinder_on_the_centre_pixel(backend: str) -> None:
    cyl = np.array([[4.0, 0.0, 0.0, 0.5, 1.0]])
    rc = RayCaster(NO_BOX, cyl, backend=backend)
    dirs = beam_directions(65, 49)
    depth = rc.depth(np.zeros(3), np.eye(3), dirs)
    assert depth[24, 32] == pytest.approx(3.5, abs=1e-12)
    # every beam of the centre row: (t - 4)^2 + (t u)^2 = r^2, nearer root, where it hits
    u = dirs[24, :, 1]
    a, b, c = 1 + u**2, -8.0, 16.0 - 0.25
    disc = b * b - 4 * a * c
    expected = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
    np.testing.assert_allclose(depth[24], expected, rtol=0, atol=1e-9)
    assert np.isfinite(expected).sum() >= 3 and np.isinf(expected).sum() >= 3


def test_cylinder_cap_seen_from_above(backend: str) -> None:
    """Camera 2 m above a cylinder's top cap looking straight down: the axis beam reads 2.0."""
    cyl = np.array([[1.0, 2.0, 0.5, 0.3, 0.5]])  # top cap at z = 1.0
    look_down = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # columns: cam x, y, z
    rc = RayCaster(NO_BOX, cyl, backend=backend)
    depth = rc.depth(np.array([1.0, 2.0, 3.0]), look_down, beam_directions(5, 3))
    assert depth[1, 2] == pytest.approx(2.0, abs=1e-12)


def test_pitched_camera_sees_the_floor(backend: str) -> None:
    """Camera at 1.5 m pitched 30 deg down: the axis beam meets the floor at 1.5 / sin(30 deg) = 3.0."""
    floor = np.array([[8.0, 6.0, -0.05, 8.0, 6.0, 0.05, 0.0]])
    rc = RayCaster(floor, NO_CYL, backend=backend)
    rot = euler_rotation(0.0, np.radians(30.0), 0.0)  # +pitch turns the optical axis down
    assert rot[2, 0] < 0
    depth = rc.depth(np.array([2.0, 6.0, 1.5]), rot, beam_directions(5, 3))
    assert depth[1, 2] == pytest.approx(3.0, abs=1e-12)


def test_nothing_is_infinite(backend: str) -> None:
    dirs = beam_directions(64, 48)
    assert np.all(np.isinf(RayCaster(NO_BOX, NO_CYL, backend=backend).depth(np.zeros(3), np.eye(3), dirs)))
    # something behind the camera and something beyond max_range are not seen either
    behind = np.array([[-3.0, 0.0, 0.0, 1.0, 5.0, 5.0, 0.0]])
    far = wall_at(MAX_RANGE + 0.01)
    rc = RayCaster(np.vstack([behind, far]), np.array([[0.0, -4.0, 0.0, 0.5, 1.0]]), backend=backend)
    assert np.all(np.isinf(rc.depth(np.zeros(3), np.eye(3), dirs, max_range=MAX_RANGE)))


def test_max_range_is_a_z_depth_limit(backend: str) -> None:
    rc = RayCaster(wall_at(6.9), NO_CYL, backend=backend)
    dirs = beam_directions(16, 12)
    np.testing.assert_allclose(rc.depth(np.zeros(3), np.eye(3), dirs, max_range=7.0), 6.9, atol=1e-12)
    assert np.all(np.isinf(rc.depth(np.zeros(3), np.eye(3), dirs, max_range=6.8)))


def test_nearest_of_overlapping_primitives(backend: str) -> None:
    boxes = np.vstack([wall_at(5.0), np.array([[3.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.3]])])
    cyl = np.array([[2.4, 0.0, 0.0, 0.3, 0.2]])  # pokes out of the box's front
    rc = RayCaster(boxes, cyl, backend=backend)
    depth = rc.depth(np.zeros(3), np.eye(3), beam_directions(65, 49))
    assert depth[24, 32] == pytest.approx(2.1, abs=1e-12)
    assert depth[0, 0] == pytest.approx(5.0, abs=1e-12)


def test_camera_inside_a_primitive_reads_zero(backend: str) -> None:
    dirs = beam_directions(32, 24)
    box = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.7]])
    np.testing.assert_array_equal(RayCaster(box, NO_CYL, backend=backend).depth(np.zeros(3), np.eye(3), dirs), 0)
    cyl = np.array([[0.1, 0.0, 0.0, 0.5, 0.5]])
    np.testing.assert_array_equal(RayCaster(NO_BOX, cyl, backend=backend).depth(np.zeros(3), np.eye(3), dirs), 0)


def test_non_grid_directions_give_the_same_beams(backend: str) -> None:
    """Shuffled beams (not a pinhole grid: per-pixel culling path) see exactly what the grid sees."""
    rng = np.random.default_rng(3)
    boxes, cyls = random_room(rng)
    rc = RayCaster(boxes, cyls, backend=backend)
    origin, rot = random_pose(rng, rc)
    dirs = beam_directions(32, 24)
    perm = rng.permutation(32 * 24)
    shuffled = dirs.reshape(-1, 3)[perm].reshape(24, 32, 3)
    a = rc.depth(origin, rot, dirs).reshape(-1)[perm].reshape(24, 32)
    np.testing.assert_array_equal(rc.depth(origin, rot, shuffled), a)


def test_input_validation() -> None:
    with pytest.raises(ValueError):
        RayCaster(np.array([[0, 0, 0, 0.0, 1, 1, 0]]), NO_CYL)
    with pytest.raises(ValueError):
        RayCaster(NO_BOX, NO_CYL, backend="gpu")  # type: ignore[arg-type]
    rc = RayCaster(wall_at(2.0), NO_CYL)
    bad = beam_directions(4, 3)
    bad[1, 1, 0] = 0.0
    with pytest.raises(ValueError):
        rc.depth(np.zeros(3), np.eye(3), bad)
    with pytest.raises(ValueError):
        rc.depth(np.zeros(3), np.eye(3), np.ones((4, 3)))
    with pytest.raises(ValueError):
        rc.depth(np.zeros(3), 2.0 * np.eye(3), beam_directions(4, 3))
    assert rc.depth(np.zeros(3), np.eye(3), np.ones((0, 4, 3))).shape == (0, 4)


# ----------------------------------------------------------------------------------------------------
# random rooms: independent oracle, backends, pybullet
# ----------------------------------------------------------------------------------------------------


def random_room(rng: np.random.Generator, n_clutter: int = 50, n_cylinders: int = 10) -> tuple[np.ndarray, ...]:
    """A 16 x 12 x 3 m room (floor, ceiling, 4 walls) with yawed boxes and upright cylinders."""
    length, width, height = 16.0, 12.0, 3.0
    boxes = [
        [length / 2, width / 2, -0.05, length / 2, width / 2, 0.05, 0.0],
        [length / 2, width / 2, height + 0.05, length / 2, width / 2, 0.05, 0.0],
        [length / 2, -0.05, height / 2, length / 2, 0.05, height / 2, 0.0],
        [length / 2, width + 0.05, height / 2, length / 2, 0.05, height / 2, 0.0],
        [-0.05, width / 2, height / 2, 0.05, width / 2, height / 2, 0.0],
        [length + 0.05, width / 2, height / 2, 0.05, width / 2, height / 2, 0.0],
    ]
    for _ in range(n_clutter):
        half = rng.uniform(0.1, 0.8, 3)
        centre = [rng.uniform(0, length), rng.uniform(0, width), rng.uniform(0, height)]
        boxes.append([*centre, *half, rng.uniform(-np.pi, np.pi)])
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


def random_pose(rng: np.random.Generator, rc: RayCaster) -> tuple[np.ndarray, np.ndarray]:
    """A camera pose in the room, outside every primitive by > 5 cm: any yaw, roll/pitch within 0.2 rad."""
    probe = np.array([[[1.0, 0.0, 0.0]]])
    while True:
        origin = np.array([rng.uniform(1, 15), rng.uniform(1, 11), rng.uniform(1.0, 2.0)])
        if sdf_min(rc.boxes, rc.cylinders, origin[None])[0] > 0.05:
            break
    rot = euler_rotation(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-np.pi, np.pi))
    assert rc.depth(origin, rot, probe)[0, 0] > 0
    return origin, rot


def sdf_min(boxes: np.ndarray, cyls: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Exact signed distance [m] from points ``x`` (P,3) to the union of the primitives (< 0 inside)."""
    c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
    px, py, pz = (x[:, None, r] - boxes[None, :, r] for r in range(3))
    q = np.abs(np.stack([c * px + s * py, -s * px + c * py, pz], axis=-1)) - boxes[None, :, 3:6]
    d_box = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(axis=-1), 0)
    radial = np.hypot(x[:, None, 0] - cyls[None, :, 0], x[:, None, 1] - cyls[None, :, 1]) - cyls[None, :, 3]
    axial = np.abs(x[:, None, 2] - cyls[None, :, 2]) - cyls[None, :, 4]
    d_cyl = np.hypot(np.maximum(radial, 0), np.maximum(axial, 0)) + np.minimum(np.maximum(radial, axial), 0)
    return np.concatenate([d_box, d_cyl], axis=1).min(axis=1)


def sphere_trace(
    boxes: np.ndarray,
    cyls: np.ndarray,
    origin: np.ndarray,
    rot: np.ndarray,
    dirs: np.ndarray,
    tol: float = 1e-10,
) -> np.ndarray:
    """Reference z-depth (H,W) [m] by sphere tracing (never steps past a surface); inf beyond MAX_RANGE."""
    d = dirs.reshape(-1, 3) / dirs.reshape(-1, 3)[:, :1]  # forward component 1: t is the z-depth
    dw = d @ rot.T
    step = 1.0 / np.linalg.norm(dw, axis=1)
    t = np.zeros(len(dw))
    out = np.full(len(dw), np.inf)
    active = np.arange(len(dw))
    for _ in range(20000):
        dist = sdf_min(boxes, cyls, origin + dw[active] * t[active, None])
        hit = dist <= tol
        out[active[hit]] = t[active[hit]]
        t[active] += np.maximum(dist, 0.0) * step[active]
        active = active[~hit & (t[active] <= MAX_RANGE)]
        if active.size == 0:
            break
    return out.reshape(dirs.shape[:2])


def depth_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| with inf == inf counting as 0 and a hit against no hit as inf."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isinf(a) & np.isinf(b), 0.0, np.abs(a - b))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_rooms_match_sphere_tracing(backend: str, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    boxes, cyls = random_room(rng)
    rc = RayCaster(boxes, cyls, backend=backend)
    origin, rot = random_pose(rng, rc)
    dirs = beam_directions(64, 48)
    ours = rc.depth(origin, rot, dirs)
    ref = sphere_trace(boxes, cyls, origin, rot, dirs)
    assert np.isfinite(ref).mean() > 0.5
    assert depth_error(ours, ref).max() < 1e-6


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("size", [(64, 48), (160, 120)])
def test_numba_and_numpy_backends_agree(size: tuple[int, int]) -> None:
    rng = np.random.default_rng(7)
    dirs = beam_directions(*size)
    for _ in range(5):
        boxes, cyls = random_room(rng)
        fast, slow = RayCaster(boxes, cyls, backend="numba"), RayCaster(boxes, cyls, backend="numpy")
        origin, rot = random_pose(rng, fast)
        assert depth_error(fast.depth(origin, rot, dirs), slow.depth(origin, rot, dirs)).max() < 1e-9


# ----------------------------------------------------------------------------------------------------
# pybullet rayTestBatch
# ----------------------------------------------------------------------------------------------------


def bullet_scene(boxes: np.ndarray, cyls: np.ndarray, meshes: bool) -> int:
    """A DIRECT pybullet client holding the primitives (native shapes, or exact static triangle meshes)."""
    import pybullet as p

    cid = p.connect(p.DIRECT)
    signs = np.array([[sx, sy, sz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)], dtype=float)
    quads = [(0, 2, 6, 4), (1, 5, 7, 3), (0, 4, 5, 1), (2, 3, 7, 6), (0, 1, 3, 2), (4, 6, 7, 5)]
    box_tris = [i for a, b, c, d in quads for i in (a, b, c, a, c, d)]
    n = 4096
    ring = np.arange(n)
    cyl_tris = np.stack(
        [ring, (ring + 1) % n, n + (ring + 1) % n, ring, n + (ring + 1) % n, n + ring]
        + [np.full(n, 2 * n), (ring + 1) % n, ring, np.full(n, 2 * n + 1), n + ring, n + (ring + 1) % n],
        axis=1,
    ).reshape(-1)
    for box in boxes:
        quat = p.getQuaternionFromEuler([0.0, 0.0, box[6]])
        if meshes:
            rz = euler_rotation(0.0, 0.0, box[6])
            verts = box[:3] + (signs * box[3:6]) @ rz.T
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                vertices=verts.tolist(),
                indices=box_tris,
                flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=cid,
            )
            p.createMultiBody(0, shape, physicsClientId=cid)
        else:
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=box[3:6].tolist(), physicsClientId=cid)
            p.createMultiBody(0, shape, basePosition=box[:3].tolist(), baseOrientation=quat, physicsClientId=cid)
    for cyl in cyls:
        if meshes:
            ang = 2 * np.pi * ring / n
            xy = cyl[:2] + cyl[3] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            lo, hi = cyl[2] - cyl[4], cyl[2] + cyl[4]
            verts = np.vstack(
                [
                    np.c_[xy, np.full(n, lo)],
                    np.c_[xy, np.full(n, hi)],
                    [[cyl[0], cyl[1], lo], [cyl[0], cyl[1], hi]],
                ]
            )
            shape = p.createCollisionShape(
                p.GEOM_MESH,
                vertices=verts.tolist(),
                indices=cyl_tris.tolist(),
                flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=cid,
            )
            p.createMultiBody(0, shape, physicsClientId=cid)
        else:
            shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=cyl[3], height=2 * cyl[4], physicsClientId=cid)
            p.createMultiBody(0, shape, basePosition=cyl[:3].tolist(), physicsClientId=cid)
    return cid


def bullet_depth(cid: int, origin: np.ndarray, rot: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """z-depth (H,W) [m] by ``rayTestBatch`` from ``origin`` to ``origin + MAX_RANGE * rot @ d``."""
    import pybullet as p

    d = dirs.reshape(-1, 3) / dirs.reshape(-1, 3)[:, :1]
    to = origin + MAX_RANGE * d @ rot.T
    hits = p.rayTestBatch([origin.tolist()] * len(d), to.tolist(), numThreads=1, physicsClientId=cid)
    fraction = np.array([h[2] if h[0] >= 0 else np.inf for h in hits])
    return (fraction * MAX_RANGE).reshape(dirs.shape[:2])  # forward component 1: t is the z-depth


def _ours_and_bullet(seed: int, backend: str, meshes: bool) -> tuple[np.ndarray, ...]:
    """A random room and camera pose: (boxes, cylinders, origin, rotation, directions, our depth, Bullet's
    rayTestBatch depth) at 64x48, Bullet's scene built from exact meshes or native shapes."""
    pytest.importorskip("pybullet")
    import pybullet as p

    rng = np.random.default_rng(seed)
    boxes, cyls = random_room(rng)
    rc = RayCaster(boxes, cyls, backend=backend)
    origin, rot = random_pose(rng, rc)
    dirs = beam_directions(64, 48)
    cid = bullet_scene(boxes, cyls, meshes=meshes)
    try:
        ref = bullet_depth(cid, origin, rot, dirs)
    finally:
        p.disconnect(cid)
    return boxes, cyls, origin, rot, dirs, rc.depth(origin, rot, dirs), ref


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_rooms_match_pybullet_meshes_within_1e4(backend: str, seed: int) -> None:
    """rayTestBatch on exact triangle meshes: every pixel within 1e-4 m, or a proven false Bullet hit.

    Bullet accepts a hit up to 1e-4 of a triangle's height outside the triangle, so a beam grazing just
    past a silhouette edge may hit in Bullet but not here. Such a pixel is accepted only if Bullet's hit
    point lies outside every primitive (exact distance > 1e-7 m, and at most that edge tolerance) and
    Bullet is nearer than us; they are at most 0.2 % of the pixels (measured over 40 rooms, seeds 200-239:
    0-3 of 3072 per room, every one of them such a false hit).
    """
    boxes, cyls, origin, rot, dirs, ours, ref = _ours_and_bullet(200 + seed, backend, meshes=True)
    err = depth_error(ours, ref)
    bad = np.flatnonzero(err.reshape(-1) > 1e-4)
    if bad.size:
        z = ref.reshape(-1)[bad]
        assert np.all(np.isfinite(z)) and np.all(z < ours.reshape(-1)[bad])
        d = dirs.reshape(-1, 3)[bad] / dirs.reshape(-1, 3)[bad, :1]
        outside = sdf_min(boxes, cyls, origin + (d @ rot.T) * z[:, None])
        edge_tolerance = 1e-4 * 2 * np.linalg.norm(np.r_[boxes[:, 3:6], cyls[:, [3, 3, 4]]], axis=1).max()
        assert np.all((outside > 1e-7) & (outside < edge_tolerance)), outside
    assert bad.size <= 0.002 * ours.size
    assert np.isfinite(ours).mean() > 0.5


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_random_rooms_match_pybullet_native_shapes(backend: str, seed: int) -> None:
    """rayTestBatch on native GEOM_BOX / GEOM_CYLINDER shapes (the bodies the physics collides with).

    Checks that the primitive conventions agree (yaw about +z via getQuaternionFromEuler([0, 0, yaw]),
    cylinder height = 2 hz): every point Bullet reports lies on our surfaces within Bullet's 1 mm GJK
    tolerance. Because of that tolerance only most pixels agree to 1e-4 m. Measured over 40 rooms (seeds
    300-339): >= 87.3 % of the pixels within 1e-4 m, >= 97.5 % within 1e-3 m, hit/no-hit disagreements
    <= 0.13 %, Bullet's hit points within [-1.9e-4, +1.0e-3] m of the exact surfaces.
    """
    boxes, cyls, origin, rot, dirs, ours, ref = _ours_and_bullet(300 + seed, backend, meshes=False)
    err = depth_error(ours, ref)
    hit = np.isfinite(ref).reshape(-1)
    d = dirs.reshape(-1, 3)[hit] / dirs.reshape(-1, 3)[hit, :1]
    surface_distance = sdf_min(boxes, cyls, origin + (d @ rot.T) * ref.reshape(-1)[hit, None])
    assert np.all(np.abs(surface_distance) <= 1e-3 + 1e-6)
    assert np.median(err) < 1e-6
    assert (err <= 1e-4).mean() >= 0.80
    assert (err <= 1e-3).mean() >= 0.95
    assert (np.isinf(ours) != np.isinf(ref)).mean() <= 0.01
