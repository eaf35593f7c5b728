"""The FALTER expert as an SB3-compatible policy (closed-loop quality is measured by `falter expert`)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from falter_gym.baselines import FalterExpert, load_expert_config
from falter_gym.baselines.expert import ExpertMemory
from falter_gym.baselines.trace import TraceStep, trace_episode
from falter_gym.config import ConfigError

#: The default preset as it was before session 41 (its growth of the unobserved cells beside the map path off:
#: configs/expert/default_s40.yaml as overrides), for the tests of other mechanisms whose hand-made frames or
#: worlds the turn in place toward unobserved cells (``peek``) flies differently, and for the teachers' labels
#: (the DAgger teachers extend default_s38, without it).
BEFORE_S41: dict[str, Any] = {"hidden_radius": None}

#: A 14 m x 3 m corridor (cells of 0.5 m) with one pillar on the straight line from start to goal.
PILLAR_CORRIDOR = "\n".join(
    ["#" * 30]
    + ["#" + "." * 28 + "#"] * 3
    + ["#.S" + "." * 10 + "P" + "." * 13 + "G.#"]
    + ["#" + "." * 28 + "#"] * 3
    + ["#" * 30]
)
#: The same corridor crossed wall to wall by an obstacle hanging from the ceiling down to 1.1 m.
HANGING_BEAM = "\n".join(
    ["#" * 30]
    + ["#" + "." * 12 + "HH" + "." * 14 + "#"] * 3
    + ["#.S" + "." * 10 + "HH" + "." * 12 + "G.#"]
    + ["#" + "." * 12 + "HH" + "." * 14 + "#"] * 3
    + ["#" * 30]
)
#: The same corridor crossed wall to wall by a low obstacle standing on the floor, up to 1.9 m.
LOW_WALL = HANGING_BEAM.replace("H", "L")


def _actions(seed: int, n: int = 40, **expert_overrides: Any) -> np.ndarray:
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env, load_expert_config("default", **expert_overrides))
    obs, _ = env.reset(seed=seed)
    state, out = None, []
    for _ in range(n):
        action, state = expert.predict(obs, state)
        out.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return np.array(out)


def test_expert_is_deterministic():
    a, b = _actions(1_000_003), _actions(1_000_003)
    assert a.shape == b.shape and np.array_equal(a, b)
    assert np.abs(a).max() <= 1.0 and np.abs(a[:, 0]).max() > 0.1  # it flies


def test_ruling_out_disconnected_searches_changes_no_action(monkeypatch):
    """The planner skips band A* searches whose start and goal lie in different free regions
    (_FrameCache.connected); asking A* every time instead gives the same actions (an episode with
    detours, where such searches occur: without the layered search, which finds its path in this episode
    before the bands' partial-path searches that are skipped)."""
    from falter_gym.baselines import expert as expert_module

    real, answers = expert_module._FrameCache.connected, []

    def counted(self, grid, a, b):  # noqa: ANN001, ANN202
        answers.append(real(self, grid, a, b))
        return answers[-1]

    monkeypatch.setattr(expert_module._FrameCache, "connected", counted)
    fast = _actions(1_000_001, 150, layered_bands=False)
    monkeypatch.setattr(expert_module._FrameCache, "connected", lambda self, grid, a, b: True)
    slow = _actions(1_000_001, 150, layered_bands=False)
    assert answers.count(False) > 10  # searches were skipped
    assert fast.shape == slow.shape and np.array_equal(fast, slow)


def test_predict_single_and_batch_agree():
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    obs, _ = env.reset(seed=5)
    single, _ = expert.predict(obs)
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    actions, state = expert.predict(batch, None, np.array([True, True]))
    assert actions.shape == (2, 4) and len(state) == 2 and isinstance(state[0], ExpertMemory)
    assert np.array_equal(actions[0], single) and np.array_equal(actions[1], single)
    env.close()


def test_evaluate_policy_runs_unchanged_on_a_vec_env():
    venv = make_vec_env("falter_gym:falter_gym/Rooms-v0", n_envs=2, seed=1_000_000, env_kwargs={"config": "easy"})
    expert = FalterExpert.from_env(venv)
    rewards, lengths = evaluate_policy(expert, venv, n_eval_episodes=2, return_episode_rewards=True)
    assert len(rewards) == 2 and all(n > 0 for n in lengths)
    venv.close()


def test_brakes_when_the_view_is_blocked():
    """Everything at the minimum depth: no free rectangle, so it brakes and turns (without its looks:
    the default first climbs in place to look over the wall of points, :func:`test_a_look_...`). The map
    path ends short of the mapped points, and the tube along it is clear: the clamped readings (an obstacle
    nearer than 0.9 m) brake along the straight line."""
    env = gym.make("falter_gym/Rooms-v0").unwrapped
    expert = FalterExpert.from_env(env, load_expert_config("default", look_changes=0))
    depth = np.zeros((1, 48, 64), np.uint8)  # everything at 0.9 m
    state = np.zeros(15, np.float32)
    state[12] = 1.0
    state[0], state[3], state[10] = 1.0, 5.0, 1.5
    result = expert.plan(depth, state, ExpertMemory())
    assert result.mode == "brake" and result.action[0] <= 0.0 and abs(result.action[3]) > 0.1
    env.close()


def test_flies_toward_a_free_route():
    """Without session 41's growth of the unobserved cells (BEFORE_S41), which closes the view cone's throat
    ~1.1 m ahead of a copter whose surroundings are unobserved, so that it first turns in place to look."""
    env = gym.make("falter_gym/Rooms-v0").unwrapped
    expert = FalterExpert.from_env(env, load_expert_config("default", **BEFORE_S41))
    depth = np.full((1, 48, 64), 255, np.uint8)  # nothing within 3 m
    state = np.zeros(15, np.float32)
    state[12] = 1.0
    state[0], state[3], state[10] = 1.0, 8.0, 1.5
    memory = ExpertMemory()
    results = [expert.plan(depth, state, memory) for _ in range(6)]
    # From hover the speed command rises by map_speed_rise (0.2) a frame, then holds full speed.
    assert [r.mode for r in results] == ["map"] * 6
    assert results[0].action[0] == pytest.approx(0.2, abs=1e-3)
    result = results[-1]
    assert result.action[0] > 0.9 and abs(result.action[3]) < 0.05
    env.close()


def _flight(env: gym.Env, expert: FalterExpert, seed: int) -> tuple[dict, int, float, float]:
    """One episode of ``expert`` in ``env`` (closed afterwards): the last info, the steps, and the lowest and
    highest flight heights [m]."""
    obs, info = env.reset(seed=seed)
    state, done, steps, lowest, highest = None, False, 0, np.inf, -np.inf
    while not done:
        action, state = expert.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        lowest = min(lowest, float(info["position"][2]))
        highest = max(highest, float(info["position"][2]))
        done, steps = terminated or truncated, steps + 1
    env.close()
    return info, steps, lowest, highest


def _fly(map_text: str) -> tuple[dict, float, float]:
    env = gym.make("falter_gym/Rooms-v0", scenario="map", map_text=map_text, map_cell_size=0.5)
    info, _, lowest, highest = _flight(env, FalterExpert.from_env(env), 0)
    return info, lowest, highest


def test_closed_loop_passes_a_pillar_in_a_corridor():
    info, _, _ = _fly(PILLAR_CORRIDOR)
    assert info["is_success"] and not info["collision"]


def test_closed_loop_flies_under_a_hanging_beam():
    info, lowest, _ = _fly(HANGING_BEAM)
    assert info["is_success"] and not info["collision"]
    assert lowest < 1.1 - 0.125  # it went under the beam's lower edge (1.1 m), not around it


def test_closed_loop_flies_over_a_low_wall():
    info, _, highest = _fly(LOW_WALL)
    assert info["is_success"] and not info["collision"]
    assert highest > 1.9 + 0.125  # it went over the obstacle's top (1.9 m), not around it


def test_thesis_preset_and_bad_keys():
    cfg = load_expert_config("thesis")
    assert cfg.planning_image_wh == (640, 480) and cfg.far_levels == (3.0,) and cfg.rect_margin == 1.0
    with pytest.raises(ConfigError, match="expert.far_level"):
        load_expert_config("default", far_level=[3.0])


def test_known_floor_map_walls_are_in_the_memory_where_the_world_has_them():
    """The walls of the known floor map (DESIGN.md) are in the memory from the first frame, placed in the
    odometry frame (origin at the start) from the goal's position on the map."""
    env = gym.make("falter_gym/Rooms-v0")
    obs, _ = env.reset(seed=1_000_003)
    world = env.unwrapped.world
    _, (memory,) = FalterExpert.from_env(env).predict(obs)
    omap = memory.obstacles
    assert omap is not None and omap.known is not None
    start = np.asarray(world.start, float)[:2]
    fm = world.floor_map
    walls = fm.cells_to_world(np.argwhere(fm.occupancy))
    free = fm.cells_to_world(np.argwhere(~fm.inflated(0.3).occupancy))
    wall_cells = omap.to_cell(walls - start)
    free_cells = omap.to_cell(free - start)
    assert omap.known[wall_cells[:, 0], wall_cells[:, 1]].all()
    assert not omap.known[free_cells[:, 0], free_cells[:, 1]].any()
    occ, lo = omap.window(2, start - start, 20, 2)  # known walls block every height band
    near = omap.known[lo[0] : lo[0] + 41, lo[1] : lo[1] + 41]
    assert near.any() and occ[near].all()
    _, (blind,) = FalterExpert.from_env(env, load_expert_config(use_floor_map=False)).predict(obs)
    assert blind.known_map is None and blind.obstacles is not None and blind.obstacles.known is None
    env.close()


@pytest.mark.parametrize("resolution", [0.1, 0.05, 0.04])
def test_a_finer_memory_keeps_walls_gap_free_and_plans_out_of_its_start(resolution: float):
    """The mapping planner's sample densities were set at 0.1 m cells. In a finer memory the floor map's
    walls (0.1 m cells) still mark every memory cell they cover, and the copter plans out of its start:
    the 16 x 4 samples of its own disc, marked observed, left a ring of unobserved cells round its own cell
    in 0.05 m cells, which enclosed it, and it braked in place for the whole episode (no map path)."""
    env = gym.make("falter_gym/Rooms-v0")
    obs, _ = env.reset(seed=1_500_000)
    world = env.unwrapped.world
    expert = FalterExpert.from_env(env, load_expert_config(map_resolution=resolution))
    result = expert.plan(obs["depth"], obs["state"], memory := expert.new_memory(0))
    omap = memory.obstacles
    assert omap is not None and omap.known is not None and omap.seen is not None
    start = np.asarray(world.start, float)[:2]
    fm = world.floor_map
    n = max(1, round(fm.resolution / resolution))
    sub = (np.arange(n) + 0.5) * (fm.resolution / n) - fm.resolution / 2.0
    walls = fm.cells_to_world(np.argwhere(fm.occupancy))
    covered = (walls[:, None, :] + np.stack(np.meshgrid(sub, sub), -1).reshape(-1, 2)[None]).reshape(-1, 2)
    cells = omap.to_cell(covered - start)
    assert omap.known[cells[:, 0], cells[:, 1]].all()
    # Open floor ahead of the start of this world: a map path at once, or (session 41) a turn in place to look
    # at the unobserved cells beside it, which the planner only takes when that path exists.
    assert result.mode != "brake" or result.extra.get("why") == "peek"
    env.close()


def test_known_maps_come_from_each_env_of_a_vec_env():
    venv = make_vec_env("falter_gym/Rooms-v0", n_envs=2, seed=1_000_010)
    obs = venv.reset()
    _, memory = FalterExpert.from_env(venv).predict(obs, episode_start=np.ones(2, bool))
    goals = [w.goal[:2] for w in venv.get_attr("world")]
    assert not np.allclose(goals[0], goals[1])
    for mem, goal in zip(memory, goals):
        assert mem.known_map is not None
        np.testing.assert_allclose(mem.known_map.goal_xy, goal)
    venv.close()


def test_a_stuck_copter_retreats_along_its_own_trail_not_straight_back():
    """Hand-made L-shaped trail: east 1 m from (0, 0), then north 1 m. Stuck at its end (1, 1) facing
    north (yaw pi/2), the copter flies back down the north leg (body: backwards), not diagonally at the
    trail's start through the corner it came around; after the backtrack distance it plans again."""
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env, load_expert_config(backtrack_distance=0.6))
    east = [(0.1 * i, 0.0, 1.5) for i in range(11)]
    north = [(1.0, 0.1 * i, 1.5) for i in range(1, 11)]
    memory = ExpertMemory(trail=east + north, yaw=np.pi / 2, backtrack_left=0.6)
    action = expert._retreat(np.array([1.0, 1.0]), 1.5, memory)
    assert action is not None
    assert action[0] < -0.1 and abs(action[1]) < 1e-6 and action[3] == 0.0  # straight back, no turn
    # Retreating eats the trail up as the copter passes its points; it ends 0.6 m of trail later.
    memory2 = ExpertMemory(trail=east + north, yaw=np.pi / 2, backtrack_left=0.6)
    for y in np.arange(0.95, 0.0, -0.1):
        action = expert._retreat(np.array([1.0, y]), 1.5, memory2)
        if action is None:
            break
        assert action[0] < 0.0 and abs(action[1]) < 1e-6
    assert 0.35 < y < 0.75  # 0.6 m eaten: the north leg's points from 1.0 m down to ~0.5 m (reach 0.2 m)
    assert memory2.trail[-1][0] == 1.0 and memory2.trail[-1][1] < y
    assert memory2.backtrack_left == 0.0 and memory2.path is None
    env.close()


def _memory_map():
    """A 20 m obstacle memory (0.1 m cells, the default preset's bands at 1.5, 0.7, 2.3 and 2.55 m); the copter
    at the origin, heading +x."""
    from falter_gym.planning.obstacle_map import ObstacleMap

    bands = load_expert_config("default").band_centres
    assert bands == (1.5, 0.7, 2.3, 2.55)
    return ObstacleMap.empty(20.0, 0.1, bands, 0.25)


def _block(omap, band, x0, x1, y0, y1, hits=5):
    """Hit counts in ``band`` over the cells of the rectangle [x0, x1] x [y0, y1] [m]."""
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, 0.05), np.arange(y0, y1 + 1e-9, 0.05))
    rc = omap.to_cell(np.column_stack([xs.ravel(), ys.ravel()]))
    omap.counts[band][rc[:, 0], rc[:, 1]] = hits


def test_vertical_decision_judges_the_obstacle_not_the_walls_and_asks_to_back_off_when_too_close():
    """A hanging obstacle across the straight corridor 2 m ahead, mapped at cruise height only. Seen free
    beneath (band 1): passing under is clear, even with a known wall cell inside the corridor before it
    (walls are full height and must not count as the obstacle). Never seen above (bands 2, 3): not clear.
    The same obstacle 0.6 m ahead with nothing seen beneath or above: not clear, all gaps unobserved, and
    the copter must back off until a band's edge is inside the camera's view from 1.42 m: band 1's top at
    0.95 m from (1.42 - 0.95) / tan(21.5 deg) + 0.1 - 0.6 = 0.70 m; band 2's bottom at 2.05 m from further,
    band 3's at 2.3 m from further still."""
    from falter_gym.baselines.expert import _FrameCache

    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    omap = _memory_map()
    _block(omap, 0, 2.0, 2.3, -1.2, 1.2)
    omap.seen[1][:] = True
    omap.add_known(np.array([[1.0, 0.0]]))
    p, target = np.zeros(2), np.array([3.0, 0.0])
    clears, back = expert._other_bands_clear(omap, p, target, 35, 1.5, _FrameCache())
    assert clears == {1: True, 2: False, 3: False}
    omap2 = _memory_map()
    _block(omap2, 0, 0.6, 0.9, -1.2, 1.2)
    clears2, back2 = expert._other_bands_clear(omap2, p, target, 35, 1.5, _FrameCache())
    assert clears2 == {1: False, 2: False, 3: False}
    eye = 1.5 + expert.camera.camera_offset[2]
    assert set(back) == {2, 3} and set(back2) == {1, 2, 3}  # the unobserved gaps (band 1 seen in the first)
    assert back2[1] == pytest.approx((eye - 0.95) / np.tan(np.radians(21.5)) + 0.1 - 0.6, abs=0.11)
    assert back2[3] > back2[2] > back2[1]
    env.close()


def test_blind_climb_needs_distance_from_obstacles_mapped_above():
    """The copter's own cell in a band above it is never seen (the camera cannot look up). It counts as
    free for a climb in place, unless an obstacle is mapped in that band within climb_blind_distance. (Without
    session 41's growth of the far unobserved cells, BEFORE_S41, which reaches into the ring of this disc.)"""
    from falter_gym.baselines.expert import _FrameCache

    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env, load_expert_config("default", **BEFORE_S41))
    omap = _memory_map()
    own = expert._cone_geometry(71)[2]
    _, _, hidden = expert._band_view(omap, 0, np.zeros(2), 35, 0.0, _FrameCache(), own_seen=True)
    assert not hidden[own].any()
    _, _, hidden = expert._band_view(omap, 0, np.zeros(2), 35, 0.0, _FrameCache(), own_seen=False)
    assert hidden[own].all()
    _block(omap, 0, -1.3, -1.0, -1.0, 1.0)  # the front face of an obstacle flown under, 1.0 m behind
    _, _, hidden = expert._band_view(omap, 0, np.zeros(2), 35, 0.0, _FrameCache(), own_seen=True)
    assert hidden[own].all()
    env.close()


@pytest.mark.parametrize("skip", [True, False])
def test_min_depth_pixels_through_a_known_wall_stay_out_of_the_memory(skip: bool):
    """A known wall 0.6 m ahead fills the view: every pixel reads the 0.9 m minimum (the true depth is
    unknown), so its point would land behind the wall. With map_skip_near nothing is mapped behind the wall;
    without it the clamped points are. The same reading with no wall on the floor map (near clutter) is
    mapped either way."""
    from falter_gym.baselines.expert import KnownMap

    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env, load_expert_config(map_skip_near=skip))
    cam = expert.camera
    depth = np.zeros((1, cam.height, cam.width), np.uint8)  # all at the minimum depth
    state = np.zeros(15, np.float32)
    state[3], state[10], state[12] = 5.0, 1.5, 1.0  # goal 5 m ahead, 1.5 m high, heading +x
    wall = np.column_stack([np.full(61, 0.65), np.linspace(-3.0, 3.0, 61)])
    for walls, mapped in ((wall, not skip), (wall + [20.0, 0.0], True)):
        memory = ExpertMemory(known_map=KnownMap(walls, np.array([5.0, 0.0])))
        assert np.allclose(expert.observe(depth, state, memory), 0.0, atol=1e-9)  # odometry = map frame here
        omap = memory.obstacles
        hits = np.argwhere(omap.counts.sum(axis=0) > 0)
        behind = (omap.to_xy(hits)[:, 0] > 0.75).sum() if len(hits) else 0
        assert (behind >= 8) == mapped and (behind == 0) == (not mapped)  # a 1 m wide row of cells at 0.9 m
    env.close()


#: The default preset as it was before session 40 (its layered search and speed-rise limit off, and session 41's
#: hidden_radius: configs/expert/default_s39.yaml as overrides), for the closed-loop tests of mechanisms whose failure without
#: them the layered search rescues, or whose worlds the slower speed rise flies differently.
BEFORE_S40: dict[str, Any] = {"layered_bands": False, "map_speed_rise": None, "hidden_radius": None}
#: The default preset as it was before session 39 (its two keys off: configs/expert/default_s38.yaml as
#: overrides), for the closed-loop tests of the mechanisms that session 39's keys also touch in their worlds.
BEFORE_S39: dict[str, Any] = {"unclear_bands_after": None, "retreat_heights_in_place": False, **BEFORE_S40}


def _fly_episode(
    seed: int, max_steps: int, env_id: str = "falter_gym/Rooms-v0", **expert_overrides: Any
) -> tuple[dict, int]:
    """One episode of the default expert with ``expert_overrides``: the last info and the steps."""
    env = gym.make(env_id, max_episode_steps=max_steps)
    info, steps, _, _ = _flight(
        env, FalterExpert.from_env(env, load_expert_config("default", **expert_overrides)), seed
    )
    return info, steps


def test_last_resort_squeeze_passes_a_gap_the_normal_margin_closes():
    """Held-out world 10^6 + 147: a hanging box right behind a door leaves 0.93 m beside it, wider than the
    env's feasibility check (2 x 0.38 m) but closed at the planner's normal clearance (2 x (0.38 + 0.07) m).
    Without ``squeeze_margin`` the expert brakes and turns in place until the time limit; with it (the
    default preset since session 11: margin 0 after 30 frames) it squeezes through after ``squeeze_after``
    frames without a path."""

    def fly(squeeze: float | None) -> tuple[dict, int]:
        return _fly_episode(1_000_147, 400, squeeze_margin=squeeze)

    default = load_expert_config("default")
    assert default.squeeze_margin == 0.0 and default.squeeze_after < default.stuck_frames  # README, session 11
    frozen, steps = fly(None)
    assert not frozen["is_success"] and not frozen["collision"] and steps == 400
    assert float(np.linalg.norm(frozen["position"][:2] - [3.25, 4.68])) < 0.5  # still beside its start
    squeezed, _ = fly(0.0)
    assert squeezed["is_success"] and not squeezed["collision"]


def test_observed_height_change_keeps_height_beside_an_unobserved_low_obstacle():
    """Held-out world 10^6 + 110: flying over at the upper band beside a low obstacle (top 1.78 m), the
    expert descends in place to the nominal band although the obstacle lies under the copter's disc, 0.2 m
    from its centre: the camera never observed those cells at that height (the obstacle's own top
    occluded them), and the start check looks only at the centre cell. With ``observed_height_change`` the
    whole disc must be observed in the target band, so it keeps its height there and reaches the goal."""

    def fly(observed: bool) -> tuple[dict, int]:
        return _fly_episode(1_000_110, 200, observed_height_change=observed)

    assert load_expert_config("default").observed_height_change is True  # on since session 9 (README)
    blind, steps = fly(False)
    assert blind["collision"] and 100 < steps < 150 and 1.85 < blind["position"][2] < 1.95  # sat down on its top
    observed, _ = fly(True)
    assert observed["is_success"] and not observed["collision"]


def test_a_look_over_a_low_box_before_a_door_finds_the_way():
    """Held-out world 10^6 + 500245: a low box (top 1.44 m) stands between the start and the door 1.3 m
    away, the goal behind the door. Beside the box the door is closed at the planner's clearance, and the
    camera at cruise height never sees over the box, so the upper band there stays unobserved; the start
    leaves no trail to back off along. With ``look_changes`` the expert climbs in place into that band
    (mode "look"), sees over the box and flies over it; without, it brakes and turns until the limit. Both runs without
    session 40's layered search (BEFORE_S40), which finds the way here also without the look."""
    looked, steps = _fly_episode(1_500_245, 300, **BEFORE_S40)
    assert looked["is_success"] and not looked["collision"] and steps < 150
    blind, steps = _fly_episode(1_500_245, 300, look_changes=0, **BEFORE_S40)
    assert not blind["is_success"] and not blind["collision"] and steps == 300
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    obs, _ = env.reset(seed=1_500_245)
    memory = expert.new_memory(0)
    first = expert.plan(obs["depth"], obs["state"], memory)
    assert first.mode == "look" and first.extra["band"] == 2 and first.action[2] > 0.5
    assert first.action[0] == 0.0 and first.action[1] == 0.0 and memory.looks == 1
    env.close()


def test_a_kept_detour_survives_reaching_its_first_vertex():
    """A bar across the straight way to the goal, detours above and below equally long. The previous
    frame's detour (on the side A* does not pick by itself) is kept while it stays free, also when its
    first vertex lies within two cells of the copter (reached): only that vertex is dropped. Before, a
    reached first vertex dropped the whole kept path, and two detours could flip with 0.1 m of drift."""
    from falter_gym.baselines.expert import _FrameCache

    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    omap = _memory_map()
    p, goal = np.array([0.05, 0.05]), np.array([3.05, 0.05])
    lo = omap.to_cell(p) - 35
    grid = np.zeros((71, 71), bool)
    grid[20:51, 48:53] = True  # y in [-1.45, 1.65] m, x in [1.35, 1.85] m
    start = tuple(int(v) for v in omap.to_cell(p) - lo)

    def path(previous):
        return expert._band_path_from(omap, grid, start, goal, lo, previous, 0, False, _FrameCache())

    free = path(None)
    side = np.sign(free[np.argmax(np.abs(free[:, 1])), 1])
    assert side != 0 and np.allclose(free[-1], goal)
    previous = np.array([p, [0.15, 0.05], [1.55, -side * 1.95], goal])
    kept = path(previous)
    assert len(kept) == 3 and np.allclose(kept[1], [1.55, -side * 1.95]) and np.allclose(kept[-1], goal)
    env.close()


def test_the_plan_ahead_point_gives_way_to_the_waypoint_only_when_reached_the_long_way():
    """The route turns at a waypoint 1 m ahead; the point 3 m along the waypoint's direction lies behind a
    wall: reached by a 9 m detour, not by the 1 m to the waypoint plus the 2 m beyond it. A detour of 0.5 m
    around clutter on the way (3.5 m against 3 m) keeps the plan-ahead point (slack 1 m)."""
    from falter_gym.baselines.expert import _takes_long_way

    p = np.zeros(2)
    wp_path = np.array([[1.0, 0.0]])
    behind_wall = np.array([[0.0, 3.0], [3.0, 3.0], [3.0, 0.0]])  # 3 + 3 + 3 = 9 m
    beyond = 2.0  # [m] from the waypoint to the plan-ahead point
    assert _takes_long_way(p, behind_wall, wp_path, beyond + 1.0)
    around_clutter = np.array([[1.5, 0.87], [3.0, 0.0]])  # ~1.73 + ~1.73 = 3.46 m
    assert not _takes_long_way(p, around_clutter, wp_path, beyond + 1.0)
    assert _takes_long_way(p, around_clutter, wp_path, beyond + 0.4)


def test_near_fill_maps_min_depth_pixels_nearer_but_not_through_known_walls():
    """Every pixel at the 0.9 m minimum: an obstacle nearer than that, somewhere on the first 0.9 m. The
    clamped points alone land at x = 0.25 + 0.9 m (camera 0.25 m ahead of the centre) and map the face
    too far away; with ``near_fill: 0.75`` the same rays also map a row at x = 0.25 + 0.75 m. Not where
    the ray meets a known wall first (0.65 m ahead): that point would lie in front of the wall, in free
    space."""
    from falter_gym.baselines.expert import KnownMap

    env = gym.make("falter_gym/Rooms-v0")
    cam_depth = np.zeros((1, 48, 64), np.uint8)  # all at the minimum depth
    state = np.zeros(15, np.float32)
    state[3], state[10], state[12] = 5.0, 1.5, 1.0  # goal 5 m ahead, 1.5 m high, heading +x
    wall = np.column_stack([np.full(61, 0.65), np.linspace(-3.0, 3.0, 61)])

    def mapped_x(fill: float | None, walls: np.ndarray) -> np.ndarray:
        expert = FalterExpert.from_env(env, load_expert_config(near_fill=fill))
        memory = ExpertMemory(known_map=KnownMap(walls, np.array([5.0, 0.0])))
        expert.observe(cam_depth, state, memory)
        omap = memory.obstacles
        hits = np.argwhere(omap.counts.sum(axis=0) >= 2)
        return omap.to_xy(hits)[:, 0] if len(hits) else np.zeros(0)

    assert load_expert_config("default").near_fill == 0.75
    far_wall = wall + [20.0, 0.0]
    clamped = mapped_x(None, far_wall)
    assert len(clamped) >= 8 and clamped.min() > 1.05  # the row at 1.15 m only
    filled = mapped_x(0.75, far_wall)
    assert ((filled > 0.9) & (filled < 1.1)).sum() >= 8 and filled.min() > 0.9  # plus the row at 1.0 m
    assert len(mapped_x(0.75, wall)) == 0  # a known wall before the minimum depth: nothing either way
    env.close()


def test_path_clearance_follows_the_path_round_its_corners():
    """Hand-computed: the path turns left at 1 m ahead. A wall point 1.8 m straight ahead stops the
    straight tube at 1.8 m but lies 0.8 m beside the second segment (outside the 0.38 + 0.07 m half width);
    a point 0.5 m along the second segment is 1.5 m along the path; the length caps the answer; nothing
    counts beyond the path's end."""
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    env.close()
    vertices = np.array([[1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    wall_ahead = np.array([[1.8, 0.0, 0.0]])
    assert expert.tube_clearance(wall_ahead, vertices[0], 2.2, 0.07) == pytest.approx(1.8)
    assert expert.path_clearance(wall_ahead, vertices, 2.2, 0.07) == pytest.approx(2.2)
    on_turn = np.array([[1.1, 0.5, 0.0]])
    assert expert.path_clearance(on_turn, vertices, 2.2, 0.07) == pytest.approx(1.5)
    assert expert.path_clearance(on_turn, vertices, 1.2, 0.07) == pytest.approx(1.2)
    assert expert.path_clearance(np.vstack([on_turn, [[0.6, 0.1, 0.0]]]), vertices, 2.2, 0.07) == pytest.approx(0.6)
    partial = np.array([[0.4, 0.0, 0.0]])  # a path ending short of the wall stops there (the map's margin)
    assert expert.path_clearance(np.array([[0.85, 0.0, 0.0]]), partial, 2.2, 0.07) == pytest.approx(2.2)


def test_the_tube_check_along_the_path_passes_a_corner_the_straight_tube_brakes_at():
    """Validation world 1.5 x 10^6 + 328: with the current frame's tube check along the straight line to
    the next path vertex (extended to 2.2 m), the wall beyond the path's corners brakes the copter again
    and again (it timed out at 1500 steps); along the path's own segments it reaches the goal. Both runs
    without session 41's key (BEFORE_S41), which flies this world differently."""
    along, steps = _fly_episode(1_500_328, 300, **BEFORE_S41)
    assert along["is_success"] and not along["collision"] and steps < 250
    straight, steps = _fly_episode(1_500_328, 300, tube_follows_path=False, **BEFORE_S41)
    assert not straight["is_success"] and not straight["collision"] and steps == 300


def test_own_route_goes_through_the_open_door_when_the_route_door_is_blocked():
    """Hand-made: a known wall at x = 2 m from y = -4 to 4 m with doors at y in [-0.5, 0.5] (the straight
    way) and [2.5, 3.5]; a box mapped in the straight door. The own route from the origin to the goal at
    (4, 0) passes the wall through the other door; with that door mapped shut too there is none."""
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env)
    env.close()
    omap = _memory_map()
    ys = np.arange(-4.0, 4.0, 0.05)
    wall = ys[~(((ys > -0.5) & (ys < 0.5)) | ((ys > 2.5) & (ys < 3.5)))]
    omap.add_known(np.column_stack([np.full(len(wall), 2.05), wall]))
    _block(omap, 0, 1.9, 2.2, -0.5, 0.5)
    memory = ExpertMemory(goal_odom=np.array([4.05, 0.05]))
    route = expert._own_route(omap, np.array([0.05, 0.05]), memory)
    assert route is not None
    crossing = route.points[np.argmin(np.abs(route.points[:, 0] - 2.05))]
    s_wall = next(s for s in np.arange(0.0, route.length, 0.05) if route.point_at(s)[0] >= 2.05)
    assert 2.5 < route.point_at(s_wall)[1] < 3.5, crossing
    assert np.allclose(route.points[0], [0.05, 0.05]) and np.allclose(route.points[-1], [4.05, 0.05])
    assert route.length > 2 * np.hypot(2.0, 3.0) - 0.1  # up to the door and back down: ~7.2 m
    _block(omap, 0, 1.9, 2.2, 2.5, 3.5)
    assert expert._own_route(omap, np.array([0.05, 0.05]), memory) is None


def test_a_stalled_copter_routes_round_a_blocked_door():
    """Validation world 1.5 x 10^6 + 389: a pillar 0.85 m behind the route's door closes it at the
    planner's clearance. After one stall the expert plans its own route over its memory, through another
    door, and reaches the goal; following the env's route it brakes and backs off until the limit. (Both
    without the default's squeeze, which since session 11 passes the pillar at the guard radius, and without
    session 39's keys, which pass it as well.)"""
    no_squeeze = {"squeeze_margin": None, "squeeze_after": 90, **BEFORE_S39}
    own, steps = _fly_episode(1_500_389, 600, **no_squeeze)
    assert own["is_success"] and not own["collision"] and steps < 550
    env_route, steps = _fly_episode(1_500_389, 600, reroute_stalls=None, **no_squeeze)
    assert not env_route["is_success"] and not env_route["collision"] and steps == 600


def test_a_copter_that_brakes_and_flies_in_place_stalls_once_the_count_survives_the_flight():
    """Validation world 1.5 x 10^6 + 74: the copter alternates map-path frames with tube brakes without
    getting anywhere. When every frame of flight clears the braking count it never reaches a stall (no
    back-off, no own route) and times out; with ``stuck_progress`` the count is cleared only 0.6 m away. Both runs without
    session 40's layered search (BEFORE_S40), which finds the way here also without the stall."""
    kept, steps = _fly_episode(1_500_074, 600, **BEFORE_S40)
    assert kept["is_success"] and not kept["collision"] and steps < 500
    cleared, steps = _fly_episode(1_500_074, 600, stuck_progress=None, **BEFORE_S40)
    assert not cleared["is_success"] and not cleared["collision"] and steps == 600


def test_a_climb_after_backing_off_under_a_hanging_box_is_checked_as_a_height_change():
    """Validation world 1.5 x 10^6 + 359: the copter flew under a hanging box (bottom 1.09 m) at
    0.7 m, stalled and backed off along its trail, which keeps the trail's heights. Its band was still the
    nominal one, so the climb back to 1.5 m under the box's edge was planned as no height change at all:
    no check of the copter's disc in the band above, and it climbed into the box. With
    ``band_after_retreat`` (the default preset) the band after the retreat is the one at the copter's
    height, the climb is checked, and the copter reaches the goal. (Both without session 39's keys; with them
    the copter gets there too, later.)"""
    assert load_expert_config("default").band_after_retreat is True
    checked, steps = _fly_episode(1_500_359, 400, **BEFORE_S39)
    assert checked["is_success"] and not checked["collision"] and steps < 350
    now, steps = _fly_episode(1_500_359, 600)
    assert now["is_success"] and not now["collision"]
    unchecked, steps = _fly_episode(1_500_359, 400, band_after_retreat=False, **BEFORE_S39)
    assert unchecked["collision"] and steps < 250
    assert unchecked["position"][2] < 1.1  # under the box, climbing


def test_the_observed_disc_check_keeps_its_own_frame_count_when_the_squeeze_comes_early():
    """Validation world 1.5 x 10^6 + 399: ``observed_height_change`` is dropped after frames without a map
    path so that a frozen copter gets out. That count was ``squeeze_after``; with the default's squeeze
    at 30 frames (session 11) the check would go after 30 frames too (``observed_after=None``), and here
    the copter then times out. With its own 90 frames (the default) it reaches the goal. Both runs without
    session 40's layered search (BEFORE_S40), which finds the way here also with either count."""
    default = load_expert_config("default")
    assert default.squeeze_after == 30 and default.observed_after == 90
    own, steps = _fly_episode(1_500_399, 600, **BEFORE_S40)
    assert own["is_success"] and not own["collision"] and steps < 500
    coupled, steps = _fly_episode(1_500_399, 600, observed_after=None, **BEFORE_S40)
    assert not coupled["is_success"] and not coupled["collision"] and steps == 600


def _seen(omap, band, x0, x1, y0, y1):
    """Mark the cells of the rectangle [x0, x1] x [y0, y1] [m] observed in ``band``."""
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, 0.05), np.arange(y0, y1 + 1e-9, 0.05))
    omap.mark_seen(np.column_stack([xs.ravel(), ys.ravel()]), band)


def _memory_for(omap, trail: list[tuple[float, float, float]]) -> ExpertMemory:
    return ExpertMemory(obstacles=omap, trail=list(trail), yaw=0.0)


def test_a_trail_too_short_to_back_off_is_extended_through_observed_free_space():
    """``retreat_into_seen``: the copter at the origin (its whole trail), the route waypoint straight ahead
    (+x), a back-off of 1.5 m. With the band observed free 2 m behind it the trail gains a straight stretch
    to (-1.45, 0.05), every map cell. Observed only from the cell [-0.8, -0.7) m on, straight back gives
    0.8 m (in 0.1 m steps: 0.9 m would end at x = -0.85); turned by 45 deg toward -y it gives 1.2 m
    (x = 0.05 - 1.2 cos 45 = -0.799; 1.3 m: -0.869), 90 deg only 1.0 m (y >= -1.0), so the trail ends at
    the 45 deg point. Nothing observed behind: unchanged."""
    env = gym.make("falter_gym/Rooms-v0")
    expert = FalterExpert.from_env(env, load_expert_config("default", retreat_into_seen=True))
    env.close()
    p, wp = np.array([0.05, 0.05]), np.array([1.0, 0.0, 0.0])

    omap = _memory_map()
    _seen(omap, 0, -2.0, 0.3, -1.0, 1.0)
    memory = _memory_for(omap, [(0.05, 0.05, 1.5)])
    expert._extend_trail(omap, p, wp, 1.5, memory)
    assert len(memory.trail) == 16
    np.testing.assert_allclose(memory.trail[0], (-1.45, 0.05, 1.5), atol=1e-9)
    steps = np.diff(np.array(memory.trail)[:, 0])
    np.testing.assert_allclose(steps, 0.1, atol=1e-9)  # one point per map cell, toward the copter

    omap = _memory_map()
    _seen(omap, 0, -0.75, 0.3, -1.0, 1.0)
    memory = _memory_for(omap, [(0.05, 0.05, 1.5)])
    expert._extend_trail(omap, p, wp, 1.5, memory)
    run = 1.2 / np.sqrt(2.0)
    np.testing.assert_allclose(memory.trail[0][:2], (0.05 - run, 0.05 - run), atol=1e-9)

    omap = _memory_map()  # behind the copter never observed: no back-off to be had
    memory = _memory_for(omap, [(0.05, 0.05, 1.5)])
    expert._extend_trail(omap, p, wp, 1.5, memory)
    assert memory.trail == [(0.05, 0.05, 1.5)]


def test_a_back_off_changes_height_only_where_the_trail_did():
    """``retreat_heights_in_place``: the trail came at 1.5 m to x = -0.9 m, descended there in place to
    0.7 m and flew on at 0.7 m to the origin (under a hanging obstacle, say). Backing off from x = -0.5 m,
    the old retreat already climbs (it steers at the trail point 0.4 m back, at 1.5 m: up > 0 under the
    obstacle's edge); with the option it flies back level (up = 0, -x), and climbs in place, without
    moving, once it has reached the point where the descent was."""
    env = gym.make("falter_gym/Rooms-v0")
    trail = [(-1.2 + 0.1 * i, 0.0, 1.5) for i in range(4)] + [(-0.8 + 0.1 * i, 0.0, 0.7) for i in range(9)]

    def retreat(x: float, in_place: bool) -> np.ndarray:
        expert = FalterExpert.from_env(env, load_expert_config("default", retreat_heights_in_place=in_place))
        memory = _memory_for(_memory_map(), [t for t in trail if t[0] <= x + 1e-9])
        memory.backtrack_left = 1.5
        action = expert._retreat(np.array([x, 0.0]), 0.7, memory)
        assert action is not None
        return action

    old = retreat(-0.5, in_place=False)
    assert old[2] > 0.1 and old[0] < 0.0
    level = retreat(-0.5, in_place=True)
    assert level[2] == 0.0 and level[0] < -0.1 and level[1] == 0.0
    there = retreat(-0.82, in_place=True)
    assert there[0] == 0.0 and there[1] == 0.0 and there[2] > 0.1
    env.close()


def test_over_low_clutter_the_copter_plans_on_in_its_own_band():
    """Corridor-v0 validation world 1.5 x 10^6 + 45: the copter flies over low boxes in the 2.55 m band and,
    at 16 m, the target 3 m ahead is out of reach in every band. The partial path toward it was planned in
    the nominal band only, where the copter's own cell lies over a box: no path at all, so it braked, backed
    off and came back again and again. With ``partial_in_current_band`` (the default preset since session
    12) the partial path is planned in the band it flies in, and it reaches the corridor's end. Both runs
    without session 40's keys (BEFORE_S40), with which it gets there also without the partial path."""
    assert load_expert_config("default").partial_in_current_band is True
    on, steps = _fly_episode(1_500_045, 450, "falter_gym/Corridor-v0", **BEFORE_S40)
    assert on["is_success"] and not on["collision"] and steps < 400
    off, steps = _fly_episode(1_500_045, 450, "falter_gym/Corridor-v0", partial_in_current_band=False, **BEFORE_S40)
    assert not off["is_success"] and steps == 450


def test_after_a_stall_a_band_off_the_straight_line_is_flown():
    """Corridor-v0 validation world 1.5 x 10^6 + 87: a pillar at x = 8.4 m closes the straight corridor, and a
    hanging box beside it (x = 7.9 m, its lower edge at 1.0 m) leaves the way under it. The band under it was
    never tried: the first obstacle across the straight corridor is the pillar, full height, so no other band
    counts as clear, and the copter braked, backed off and came back until the time limit, always before
    x = 7.5 m. With ``unclear_bands_after`` (20 frames without a map path; the default since session 39) it
    descends to the 0.7 m band, passes under the box and is beyond the pillar within 200 steps. Both runs without
    session 40's layered search (BEFORE_S40), which finds the way here also without the unclear band."""
    assert load_expert_config("default").unclear_bands_after == 20
    on, _ = _fly_episode(1_500_087, 200, "falter_gym/Corridor-v0", **BEFORE_S40)
    assert not on["collision"] and on["position"][0] > 9.0
    off, _ = _fly_episode(1_500_087, 200, "falter_gym/Corridor-v0", unclear_bands_after=None, **BEFORE_S40)
    assert not off["collision"] and not off["is_success"] and off["position"][0] < 7.6


def test_a_path_across_the_bands_leaves_a_hanging_box_sideways_and_climbs_over_the_table_beyond():
    """Corridor-v0 validation world 1.5 x 10^6 + 137: the copter passes under a hanging box (x = 8.1 m) in the
    0.7 m band and meets a table (x = 10.1 m, 0.73 m tall) that closes that band; the nominal band is closed
    where it is (under the box). No band alone reaches the target, so without the layered search it braked,
    backed off along its trail and came back until the limit, never beyond x = 9 m in 250 steps. With
    ``layered_bands`` (the default since session 40) one search across the bands moves it out from under the
    box, climbs to the nominal band there and flies over the table: beyond x = 11 m within 250 steps. Both
    runs without session 41's key (BEFORE_S41), with which the copter turns in place to look three times before
    the first hanging box and is not past x = 4 m at the limit."""
    assert load_expert_config("default").layered_bands is True
    on, _ = _fly_episode(1_500_137, 250, "falter_gym/Corridor-v0", **BEFORE_S41)
    assert not on["collision"] and on["position"][0] > 11.0
    off, _ = _fly_episode(1_500_137, 250, "falter_gym/Corridor-v0", **BEFORE_S40)
    assert not off["collision"] and not off["is_success"] and off["position"][0] < 9.0


def test_the_map_paths_speed_command_rises_by_at_most_map_speed_rise_a_frame():
    """Rooms-v0 validation world 1.5 x 10^6 + 410 (session 39: beside a wall the map path's first vertices moved
    and the forward command jumped from +0.01 to +0.75 in one frame). With ``map_speed_rise`` (0.2, the default
    since session 40) no map-path frame's horizontal command exceeds the last frame's by more than 0.2 (a
    frame of another mode counts as 0); without it such jumps occur. Falling is never limited."""
    assert load_expert_config("default").map_speed_rise == 0.2

    def rises(**overrides: Any) -> tuple[float, float]:
        env = gym.make("falter_gym/Rooms-v0")
        trace, _ = trace_episode(env, FalterExpert.from_env(env, load_expert_config("default", **overrides)), 1_500_410)
        env.close()
        speeds = [float(np.hypot(*s.action[:2])) if s.mode == "map" else 0.0 for s in trace]
        steps = np.diff(speeds)
        return float(steps.max()), float(steps.min())

    up, down = rises()
    assert up <= 0.2 + 1e-6 and down < -0.5  # (a brake drops it at once)
    up_free, _ = rises(map_speed_rise=None)
    assert up_free > 0.5


def test_unobserved_cells_beside_the_path_are_looked_at_before_the_copter_passes_them():
    """Rooms-v0 validation world 1.5 x 10^6 + 2826 (session 41): the map path turns right round a corner past a
    pillar (centre (6.59, 4.70) m, radius 0.17 m) that the camera, looking along the path, never had in view.
    Without ``hidden_radius`` the unobserved cells block only themselves, the path passes beside them and the
    copter's body hits the pillar within 50 steps. With it (0.5 m, the default since session 41) the growth
    closes that path, the copter brakes and turns in place toward the unobserved cells (mode ``brake``, why
    ``peek``: no horizontal command), sees the pillar, and flies on past it without contact."""
    assert load_expert_config("default").hidden_radius == 0.5

    def fly(**overrides: Any) -> tuple[list[TraceStep], dict]:
        env = gym.make("falter_gym/Rooms-v0", max_episode_steps=120)
        trace, info = trace_episode(
            env, FalterExpert.from_env(env, load_expert_config("default", **overrides)), 1_502_826
        )
        env.close()
        return trace, info

    trace, info = fly()
    assert not info["collision"] and len(trace) == 120
    peeks = [s for s in trace if s.extra.get("why") == "peek"]
    turned = [s for s in peeks if 25 <= s.step <= 50]
    assert len(turned) >= 10 and all(s.mode == "brake" and s.action[:2] == (0.0, 0.0) for s in peeks)
    assert turned[0].yaw_deg - turned[-1].yaw_deg > 30  # turned right, toward the pillar
    blind, info = fly(hidden_radius=None)
    assert info["collision"] and len(blind) < 60 and not any(s.extra.get("why") == "peek" for s in blind)
    assert np.hypot(blind[-1].position[0] - 6.59, blind[-1].position[1] - 4.70) < 0.17 + 0.38 + 0.05


class _HoldHeight:
    """A learner stand-in (SB3's ``predict``) that only changes height, to ``height`` [m], and then hovers."""

    def __init__(self, height: float) -> None:
        self.height = height

    def predict(self, obs: dict, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        error = self.height - float(np.asarray(obs["state"]).reshape(-1)[10])
        return np.array([[0.0, 0.0, float(np.clip(2.0 * error, -1.0, 1.0)), 0.0]], np.float32), state


def _labels_at(map_text: str, height: float, steps: int, **expert_overrides: Any) -> list[TraceStep]:
    """The default expert's (with ``expert_overrides``; without session 41's key, as the DAgger teachers)
    decisions on the states of a copter that goes to ``height`` and hovers there, from the step it is within
    0.02 m of it, ``steps`` of them."""
    env = gym.make("falter_gym/Rooms-v0", scenario="map", map_text=map_text, map_cell_size=0.5, max_episode_steps=80)
    expert = FalterExpert.from_env(env, load_expert_config("default", **{**BEFORE_S41, **expert_overrides}))
    trace, _ = trace_episode(env, expert, 0, policy=_HoldHeight(height))
    env.close()
    return [s for s in trace if abs(s.position[2] - height) < 0.02][:steps]


def test_the_nominal_height_tolerance_applies_in_the_nominal_band_only():
    """``nominal_height_tolerance`` (configs/expert/teacher_nominal.yaml) labels a state 0.2 m below the nominal
    band with flight on, where the default's 0.08 m asks for a climb in place. Under a hanging beam (band 1,
    0.7 m; its lower edge 1.1 m) the copter still flies on only within 0.08 m of the band, where
    ``height_tolerance`` 0.3 in every band flies on up to 0.3 m above it, the body's top (0.125 m above its
    centre) near the beam's edge."""
    wide = {"nominal_height_tolerance": 0.3}
    default = _labels_at(PILLAR_CORRIDOR, 1.3, 5)
    assert len(default) == 5 and all(s.mode == "climb" and s.action[0] == 0.0 and s.action[2] > 0 for s in default)
    nominal = _labels_at(PILLAR_CORRIDOR, 1.3, 5, **wide)
    assert len(nominal) == 5 and all(s.band == 0 and s.mode == "map" and s.action[0] > 0.3 for s in nominal)

    def band1_flight_height_errors(**overrides: Any) -> list[float]:
        env = gym.make("falter_gym/Rooms-v0", scenario="map", map_text=HANGING_BEAM, map_cell_size=0.5)
        trace, info = trace_episode(env, FalterExpert.from_env(env, load_expert_config("default", **overrides)), 0)
        env.close()
        assert info["is_success"]
        return [abs(s.position[2] - 0.7) for s in trace if s.band == 1 and s.mode == "map"]

    assert max(band1_flight_height_errors(**wide)) < 0.1
    assert max(band1_flight_height_errors(height_tolerance=0.3)) > 0.2


def test_height_slowdown_scales_the_speed_with_the_height_error():
    """``height_slowdown`` (configs/expert/teacher_smooth.yaml): 0.2 m below the band the copter flies on at
    (0.3 - 0.2) / (0.3 - 0.08) of the speed it flies at with a 0.3 m tolerance, with the same climb command;
    the learner stand-in flies the same states under both."""
    slow = _labels_at(PILLAR_CORRIDOR, 1.3, 5, height_slowdown=0.3)
    full = _labels_at(PILLAR_CORRIDOR, 1.3, 5, height_tolerance=0.3)
    assert len(slow) == len(full) == 5
    for s, f in zip(slow, full):
        assert s.mode == f.mode == "map" and s.position == f.position
        assert s.action[2] == pytest.approx(f.action[2]) and s.action[2] > 0
        assert 0.3 < s.action[0] / f.action[0] < 0.6
