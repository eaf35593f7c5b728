"""Binned actions for imitation: each action dimension a categorical over evenly spaced set-points.

The FALTER expert's commands are often one of a few modes: it flies on, or it stops and turns in place
(DESIGN.md's normalised velocity and yaw-rate set-points, where ``0`` and ``±1`` are the most common
values of the forward command). A Gaussian policy fitted by maximum likelihood regresses to the mean of
such modes: half speed where the expert would either go or stop. A policy with a categorical per
action dimension over ``bins`` set-points (SB3's ``MultiDiscrete`` action space, one softmax head per
dimension) can put its mass on the modes instead, and its deterministic action is the most likely bin.

``bins`` is odd, so ``0`` (hover, no turn) is one of the set-points ``-1 + 2 k / (bins - 1)``. The env
and the expert are unchanged: the model's action space is the binned one, and
:class:`falter_gym.agents.policies.SB3Policy` maps its bins back to the env's continuous box.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def binned_space(box: spaces.Box, bins: int) -> spaces.MultiDiscrete:
    """The ``MultiDiscrete`` space of ``bins`` set-points for every dimension of ``box`` (a [-1, 1] box)."""
    if bins < 3 or bins % 2 == 0:
        raise ValueError(f"action bins {bins}: allowed values: odd numbers >= 3 (0 must be a set-point)")
    if not (np.all(box.low == -1.0) and np.all(box.high == 1.0)) or len(box.shape) != 1:
        raise ValueError(f"binned actions need a 1-D action box [-1, 1], got {box}")
    return spaces.MultiDiscrete(np.full(box.shape, bins, dtype=np.int64))


def to_bins(actions: np.ndarray, bins: int) -> np.ndarray:
    """The nearest set-point's index (int64) of each action in [-1, 1] (values outside are clipped)."""
    a = np.clip(np.asarray(actions, np.float64), -1.0, 1.0)
    return np.rint((a + 1.0) * 0.5 * (bins - 1)).astype(np.int64)


def from_bins(indices: np.ndarray, bins: int) -> np.ndarray:
    """The set-points [-1, 1] (float32) of bin ``indices``."""
    return (np.asarray(indices, np.float64) * (2.0 / (bins - 1)) - 1.0).astype(np.float32)


def space_bins(space: spaces.Space) -> int:
    """Set-points per dimension of a binned action space (a ``MultiDiscrete``), 0 for any other space."""
    return int(np.asarray(space.nvec).flat[0]) if isinstance(space, spaces.MultiDiscrete) else 0


def bins_of(model_space: spaces.Space, env_space: spaces.Space) -> int | None:
    """0 if the model acts in ``env_space`` itself, ``bins`` if in its :func:`binned_space`, else None."""
    if model_space == env_space:
        return 0
    if isinstance(model_space, spaces.MultiDiscrete) and isinstance(env_space, spaces.Box):
        nvec = np.asarray(model_space.nvec)
        if nvec.ndim == 1 and len(nvec) == int(np.prod(env_space.shape)) and len(set(nvec.tolist())) == 1:
            bins = int(nvec[0])
            try:
                return bins if binned_space(env_space, bins) == model_space else None
            except ValueError:
                return None
    return None
