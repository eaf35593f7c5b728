"""An egocentric obstacle memory for learned policies: the expert's map, not its decisions.

A memoryless policy sees one depth frame (57° wide, 0.9–3.0 m): an obstacle beside the copter, or one it
flies under, is gone from view exactly when it matters. The FALTER expert keeps a 2.5D obstacle memory
(:class:`falter_gym.planning.obstacle_map.ObstacleMap`) built from the same observations, by dead
reckoning (eq. 8.1) and the known floor map. :class:`MemoryMapper` runs only that mapping step
(:meth:`falter_gym.baselines.FalterExpert.observe`, no planning) and renders the memory around the copter
as a ``uint8`` image the policy's CNN reads beside the depth frame, under the observation key ``map``:

- shape ``(bands, size, size)``: one channel per height band of the expert's memory, lowest first
  (bands 0.7, 1.5, 2.3 m, each ±0.25 m: :data:`MAP_PRESET`); ``map_resolution`` (0.1 m) per pixel;
- heading up: row 0 is ``size - behind`` cells ahead of the copter, the copter sits ``behind`` cells above
  the bottom edge, in the middle column; left of the copter is left in the image;
- values: :data:`OCCUPIED` (obstacle points mapped there, a wall of the floor map, or off the map),
  :data:`UNSEEN` (never observed in that band), :data:`FREE` (observed, no obstacle);
- with ``trail`` one more channel, last: the copter's own flown trail by dead reckoning, each cell the
  frames of the episode spent in it (:func:`dwell_pixels`: 0 never, from :data:`TRAIL_FIRST` for one frame
  up to 255 for :data:`TRAIL_FULL` frames or more). It is the policy's own history, not the expert's: where
  it came from (the way back), and how long it has hovered where it is, which the expert's decisions
  depend on (it backs off after braking ``stuck_frames`` frames in a row) and one frame cannot show.

Like frame stacking (:mod:`falter_gym.agents.stacking`) it lives on the policy side: the env and its
observation are unchanged, a policy keeps its memory in the recurrent ``state`` of ``predict``
(:class:`falter_gym.agents.policies.SB3Policy`) and imitation records the rendered images with each step.
For RL training, :class:`MemoryMapObservation` adds the same image to an env's observation (the same
mapper, so a model sees the same input in training and in evaluation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from falter_gym.agents.config import MIN_MEMORY_MAP
from falter_gym.baselines import FalterExpert
from falter_gym.baselines.expert import ExpertMemory, load_expert_config
from falter_gym.planning.obstacle_map import ObstacleMap

#: Pixel values of the memory image.
OCCUPIED, UNSEEN, FREE = 255, 96, 0
#: The observation key of the memory image.
MAP_KEY = "map"
#: The trail channel's value for a cell the copter spent one frame in, and the frames that give 255: 48
#: frames (3.2 s at 15 Hz) cover the expert's 45 braking frames before it backs off (``stuck_frames``).
TRAIL_FIRST, TRAIL_FULL = 64, 48
#: The expert preset (configs/expert) whose memory (resolution, bands, hit threshold) the image shows: its
#: band count is the image's channel count, fixed for saved models (configs/expert/memory_map.yaml).
MAP_PRESET = "memory_map"


def behind_cells(size: int) -> int:
    """Cells of the image behind the copter: a quarter of the side (the camera looks forward)."""
    return size // 4


def map_space(channels: int, size: int) -> spaces.Box:
    """The observation space of the memory image."""
    return spaces.Box(0, 255, (channels, size, size), np.uint8)


def map_bands() -> int:
    """The memory image's band channels (:data:`MAP_PRESET`'s bands)."""
    return len(load_expert_config(MAP_PRESET).band_centres)


def with_map(space: spaces.Dict, size: int, trail: bool = False) -> spaces.Dict:
    """``space`` plus the memory image of side ``size`` [px] under :data:`MAP_KEY` (with the trail channel
    if ``trail``)."""
    return spaces.Dict({**space.spaces, MAP_KEY: map_space(map_bands() + int(trail), size)})


def has_trail(image_space: spaces.Box) -> bool:
    """Whether a model's memory image (``image_space``) carries the trail channel: one channel more than
    the bands. Raises ValueError for any other channel count."""
    bands, channels = map_bands(), int(image_space.shape[0])
    if channels not in (bands, bands + 1):
        raise ValueError(
            f"memory image of {channels} channels: allowed values: {bands} (the bands) or {bands + 1} (and the trail)"
        )
    return channels == bands + 1


def dwell_pixels(frames: np.ndarray) -> np.ndarray:
    """The trail channel's pixel values (uint8) for ``frames`` spent per cell: 0 for none, else
    :data:`TRAIL_FIRST` rising linearly to 255 at :data:`TRAIL_FULL` frames and beyond."""
    frames = np.asarray(frames)
    step = (255 - TRAIL_FIRST) / (TRAIL_FULL - 1)
    values = np.minimum(TRAIL_FIRST + step * (frames.astype(np.float64) - 1.0), 255.0)
    return np.where(frames > 0, np.rint(values), 0).astype(np.uint8)


def egocentric_image(
    omap: ObstacleMap,
    position: np.ndarray,
    yaw: float,
    size: int,
    min_hits: int,
    band_order: list[int],
    dwell: np.ndarray | None = None,
) -> np.ndarray:
    """The memory around the copter at odometry ``position`` (2,) [m], heading ``yaw`` [rad], as a
    ``(len(band_order) [+ 1 with dwell], size, size)`` uint8 image (layout in the module docstring; nearest cell per pixel).
    ``min_hits``: points per cell before it counts as occupied (the expert's ``map_min_hits``). With
    ``dwell`` (frames spent per cell of ``omap``'s grid) the trail channel follows, last."""
    res = omap.resolution
    reach = int(math.ceil(math.hypot(size, size))) + 1  # every pixel's cell lies within this many cells
    centre = omap.to_cell(np.asarray(position, float))
    lo = centre - reach
    r0, c0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
    r1, c1 = min(int(lo[0]) + 2 * reach + 1, omap.size), min(int(lo[1]) + 2 * reach + 1, omap.size)
    if r1 <= r0 or c1 <= c0:
        out = np.full((len(band_order) + (dwell is not None), size, size), OCCUPIED, np.uint8)
        if dwell is not None:
            out[-1] = 0
        return out
    counts = omap.counts[band_order, r0:r1, c0:c1]
    crop = np.full(counts.shape, UNSEEN, np.uint8)
    if omap.seen is not None:
        crop[omap.seen[band_order, r0:r1, c0:c1]] = FREE
    occupied = counts >= min_hits
    if omap.known is not None:
        occupied |= omap.known[None, r0:r1, c0:c1]
    crop[occupied] = OCCUPIED
    # Destination pixel (row i, col j) -> body offset (forward, left) [cells] -> odometry cell -> crop pixel.
    cy, sy = math.cos(yaw), math.sin(yaw)
    fwd0, left0 = size - behind_cells(size) - 0.5, size / 2.0 - 0.5
    half = omap.size // 2
    px, py = float(position[0]) / res + half - c0 - 0.5, float(position[1]) / res + half - r0 - 0.5
    warp = np.array(
        [
            [sy, -cy, px + cy * fwd0 - sy * left0],
            [-cy, -sy, py + sy * fwd0 + cy * left0],
        ]
    )
    flags = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    out = cv2.warpAffine(
        np.ascontiguousarray(crop.transpose(1, 2, 0)),
        warp,
        (size, size),
        flags=flags,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(OCCUPIED,) * 4,
    )
    image = out.reshape(size, size, -1).transpose(2, 0, 1)
    if dwell is None:
        return image.copy()
    trail = cv2.warpAffine(
        dwell_pixels(dwell[r0:r1, c0:c1]),
        warp,
        (size, size),
        flags=flags,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )
    return np.concatenate([image, trail[None]])


@dataclass
class MapMemory:
    """One env's memory behind its image: the expert's mapping memory and, with the trail channel, the
    frames spent per cell of its obstacle map's grid (uint16, None without the trail)."""

    expert: ExpertMemory
    dwell: np.ndarray | None = None

    @property
    def obstacles(self) -> ObstacleMap:
        omap = self.expert.obstacles
        assert omap is not None
        return omap


class MemoryMapper:
    """Renders, per env of a batch, the memory image of the episode so far.

    ``expert`` supplies the mapping (its config's map resolution, bands and hit threshold) and the known
    floor map of each env's current episode (:meth:`FalterExpert.from_env`); with ``trail`` the image has
    the trail channel too (module docstring)."""

    def __init__(self, expert: FalterExpert, size: int, trail: bool = False) -> None:
        if size < MIN_MEMORY_MAP:
            raise ValueError(
                f"memory map size {size}: allowed values: >= {MIN_MEMORY_MAP} (NatureCNN's smallest input)"
            )
        if expert.cfg.planner != "mapping":
            raise ValueError(f"memory map: the expert preset's planner is {expert.cfg.planner!r}; allowed: 'mapping'")
        self.expert, self.size, self.trail = expert, size, trail
        centres = expert.cfg.band_centres
        self.band_order = sorted(range(len(centres)), key=lambda k: centres[k])

    @classmethod
    def from_env(cls, env: Any, size: int, trail: bool = False, preset: str = MAP_PRESET) -> MemoryMapper:
        return cls(FalterExpert.from_env(env, preset), size, trail)

    @property
    def bands(self) -> int:
        return len(self.band_order)

    @property
    def channels(self) -> int:
        """The image's channels: the bands, then the trail if any."""
        return self.bands + int(self.trail)

    def space(self) -> spaces.Box:
        return map_space(self.channels, self.size)

    def new_memory(self, env_index: int) -> MapMemory:
        return MapMemory(self.expert.new_memory(env_index))

    def push(
        self,
        depth: np.ndarray,
        state: np.ndarray,
        episode_start: np.ndarray,
        memories: list[MapMemory] | None,
    ) -> tuple[np.ndarray, list[MapMemory]]:
        """Map one observation per env (``depth (n, 1, H, W)`` uint8, ``state (n, S)`` unnormalised) into
        ``memories`` (new ones where ``episode_start`` or when ``memories`` is None) and render them.
        Returns the images ``(n, channels, size, size)`` and the memories."""
        n = len(state)
        start = np.asarray(episode_start, bool).reshape(-1)
        if memories is None or len(memories) != n:  # fresh memories: every env starts an episode now
            memories, start = [self.new_memory(i) for i in range(n)], np.zeros(n, bool)
        out = np.empty((n, self.channels, self.size, self.size), np.uint8)
        for i in range(n):
            if start[i]:
                memories[i] = self.new_memory(i)
            mem = memories[i]
            p = self.expert.observe(depth[i], state[i], mem.expert)
            omap = mem.obstacles
            if self.trail:
                if mem.dwell is None:
                    mem.dwell = np.zeros((omap.size, omap.size), np.uint16)
                r, c = (int(v) for v in omap.to_cell(np.asarray(p, float)))
                if 0 <= r < omap.size and 0 <= c < omap.size:
                    mem.dwell[r, c] = min(int(mem.dwell[r, c]) + 1, np.iinfo(np.uint16).max)
            out[i] = egocentric_image(
                omap, p, mem.expert.yaw, self.size, self.expert.cfg.map_min_hits, self.band_order, mem.dwell
            )
        return out, memories


class MemoryMapObservation(gym.Wrapper):
    """Adds the memory image (side ``size`` [px]) to a falter_gym env's observation under :data:`MAP_KEY`;
    for RL training of memory-map policies (``falter train`` with ``policy.memory_map``)."""

    def __init__(self, env: gym.Env, size: int, trail: bool = False) -> None:
        super().__init__(env)
        self.mapper = MemoryMapper.from_env(env, size, trail)
        self.observation_space = spaces.Dict({**env.observation_space.spaces, MAP_KEY: self.mapper.space()})
        self._memories: list[MapMemory] | None = None

    def _add(self, obs: dict[str, np.ndarray], start: bool) -> dict[str, np.ndarray]:
        image, self._memories = self.mapper.push(
            obs["depth"][None], obs["state"][None], np.array([start]), self._memories
        )
        return {**obs, MAP_KEY: image[0]}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        return self._add(obs, True), info

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._add(obs, False), float(reward), terminated, truncated, info
