"""Image augmentation for imitation: random shifts of the policy's images (DrQ, Kostrikov et al. 2021).

A behaviour-cloned CNN can fit its training worlds by their look instead of by what the look means
(session 21: the selected DAgger model's climb direction matches the expert's labels in 92 % of in-place
samples of its own training aggregate and in 54 % of test-world steps). Shifting each training image by a
few pixels, independently per sample and minibatch, makes an exact pixel pattern useless to remember
while leaving what matters to the action (where the free space is) nearly where it was. Only fitting
sees shifted images; the held-out action errors, the rollouts and the saved model see them as they are.
Measured (session 22, README): 2 px did not raise the memory-map DAgger's test success (0.60 against 0.61).

There is no library routine for this here: torchvision's random crop draws one crop per batch, not per
sample, and OpenCV's ``warpAffine`` works on one image at a time.
"""

from __future__ import annotations

import numpy as np


def random_shift(images: np.ndarray, max_shift: int, rng: np.random.Generator) -> np.ndarray:
    """Each image of the batch ``images`` (shape ``(batch, channels, height, width)``, any dtype) moved by
    its own integer offset, drawn uniformly from ``-max_shift..max_shift`` [px] along each axis; the pixels
    moved in from outside repeat the nearest edge pixel (as edge padding by ``max_shift`` and a random
    crop of the original size). All channels of one image (stacked frames, map bands) move
    together. ``max_shift`` 0 returns ``images`` unchanged. A positive offset moves the content toward
    the top / left: output pixel ``(y, x)`` is input pixel ``(y + dy, x + dx)`` clamped to the image."""
    if max_shift < 0:
        raise ValueError(f"max_shift {max_shift}: allowed values: >= 0 [px]")
    if images.ndim != 4:
        raise ValueError(f"images of shape {images.shape}: allowed: (batch, channels, height, width)")
    if max_shift == 0:
        return images
    dy, dx = rng.integers(-max_shift, max_shift + 1, size=(2, len(images)))
    return shifted(images, dy, dx)


def shifted(images: np.ndarray, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """``images`` (``(batch, channels, height, width)``) with image ``b`` moved by ``dy[b]`` rows and
    ``dx[b]`` columns [px]: output pixel ``(y, x)`` is input pixel ``(y + dy[b], x + dx[b])``, the row and
    column clamped to the image (edge pixels repeat). The batch is edge-padded once and each distinct
    offset's images cropped from it as one slice (:func:`shifted_gather` gathers pixel by pixel instead:
    the same images, slower: ``benchmarks/imitation_speed.py``)."""
    dy, dx = np.asarray(dy, np.int64), np.asarray(dx, np.int64)
    pad = int(max(np.abs(dy).max(initial=0), np.abs(dx).max(initial=0)))
    if pad == 0:
        return images.copy()
    height, width = images.shape[2:]
    padded = np.pad(images, ((0, 0), (0, 0), (pad, pad), (pad, pad)), mode="edge")
    out = np.empty_like(images)
    offsets, group = np.unique(np.stack([dy, dx], 1), axis=0, return_inverse=True)
    for k, (oy, ox) in enumerate(offsets):
        members = np.flatnonzero(group.ravel() == k)
        out[members] = padded[members, :, pad + oy : pad + oy + height, pad + ox : pad + ox + width]
    return out


def shifted_gather(images: np.ndarray, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """The reference of :func:`shifted`: the same images, by one gather of the clamped rows and columns of
    every output pixel."""
    batch, channels, height, width = images.shape
    rows = np.clip(np.arange(height)[None, :] + np.asarray(dy)[:, None], 0, height - 1)  # (batch, height)
    cols = np.clip(np.arange(width)[None, :] + np.asarray(dx)[:, None], 0, width - 1)  # (batch, width)
    b = np.arange(batch)[:, None, None, None]
    c = np.arange(channels)[None, :, None, None]
    return images[b, c, rows[:, None, :, None], cols[:, None, None, :]]
