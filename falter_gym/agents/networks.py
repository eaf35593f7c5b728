"""Feature extractors for the small images of this env (the 1x48x64 depth frame, the 3x48x48 memory map).

SB3's ``MultiInputPolicy`` reads every image with NatureCNN (8x8/4, 4x4/2, 3x3/1 convolutions, made for
84x84 Atari frames): on a 48x64 frame its last grid is 2x4 cells, each ~25 px (1.3 m at 3 m depth) wide,
and on the 48x48 memory map (0.1 m a pixel) 2x2 cells of 2.4 m. :class:`SmallImageCNN` keeps a finer grid
(4x4/2, 3x3/2, 3x3/2: 5x7 cells on the depth frame, 5x5 on the map) for about 1.2x NatureCNN's fitting time
per sample (session 14's memory-map DAgger runs: 3200 against 3800 sample passes a second), and
:class:`DictExtractor` is SB3's ``CombinedExtractor`` with a choice of the two (``policy.cnn``).
"""

from __future__ import annotations

import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import get_flattened_obs_dim, is_image_space
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, NatureCNN
from torch import nn

from falter_gym.agents.config import CNN_KINDS


class SmallImageCNN(BaseFeaturesExtractor):
    """Conv 4x4/2 (16), 3x3/2 (32), 3x3/2 (32), ReLU after each, flattened, then a ReLU linear layer of
    ``features_dim``; a channel-first image box (uint8 scaled to [0, 1] by SB3's preprocessing)."""

    def __init__(self, observation_space: spaces.Box, features_dim: int = 128, normalized_image: bool = False) -> None:
        assert is_image_space(observation_space, check_channels=False, normalized_image=normalized_image)
        super().__init__(observation_space, features_dim)
        self.cnn = nn.Sequential(
            nn.Conv2d(observation_space.shape[0], 16, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=3, stride=2),
            nn.ReLU(),
            nn.Conv2d(32, 32, kernel_size=3, stride=2),
            nn.ReLU(),
            nn.Flatten(),
        )
        with th.no_grad():
            n_flatten = self.cnn(th.as_tensor(observation_space.sample()[None]).float()).shape[1]
        self.linear = nn.Sequential(nn.Linear(n_flatten, features_dim), nn.ReLU())

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return self.linear(self.cnn(observations))


class DictExtractor(BaseFeaturesExtractor):
    """SB3's ``CombinedExtractor`` (each image key through its own CNN of ``cnn_output_dim`` features,
    every other key flattened, all concatenated) with the CNN chosen by ``cnn`` (:data:`CNN_KINDS`)."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        cnn_output_dim: int = 256,
        normalized_image: bool = False,
        cnn: str = "small",
    ) -> None:
        if cnn not in CNN_KINDS:
            raise ValueError(f"policy.cnn {cnn!r}: allowed values: {', '.join(CNN_KINDS)}")
        super().__init__(observation_space, features_dim=1)
        image_cnn = SmallImageCNN if cnn == "small" else NatureCNN
        extractors: dict[str, nn.Module] = {}
        total = 0
        for key, subspace in observation_space.spaces.items():
            if is_image_space(subspace, normalized_image=normalized_image):
                extractors[key] = image_cnn(subspace, features_dim=cnn_output_dim, normalized_image=normalized_image)
                total += cnn_output_dim
            else:
                extractors[key] = nn.Flatten()
                total += get_flattened_obs_dim(subspace)
        self.extractors = nn.ModuleDict(extractors)
        self._features_dim = total

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        return th.cat([extractor(observations[key]) for key, extractor in self.extractors.items()], dim=1)
