"""falter_gym: Gymnasium environments and baselines for depth-camera quadrocopter navigation indoors,
after the FALTER thesis (Kinect depth, spiral safe-area search, A* path planning)."""

from gymnasium.envs.registration import register, registry

from falter_gym.envs.sensor import depth_to_metres, encode_depth

__version__ = "0.1.0"

#: Registered environment ids and their episode limits.
ENV_IDS: dict[str, dict] = {
    "falter_gym/Rooms-v0": {"max_episode_steps": 1500, "kwargs": {"scenario": "rooms"}},
    "falter_gym/Corridor-v0": {"max_episode_steps": 900, "kwargs": {"scenario": "corridor"}},
}

for _env_id, _spec in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="falter_gym.envs.falter_env:FalterEnv",
            max_episode_steps=_spec["max_episode_steps"],
            kwargs=_spec["kwargs"],
        )

__all__ = ["ENV_IDS", "__version__", "depth_to_metres", "encode_depth"]
