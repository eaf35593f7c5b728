"""Canny edge detection (thesis ch. 5.3) and its detections: gray -> Gaussian 5x5 (eq. 5.1) -> Sobel
gradients (eq. 5.4, 5.5) -> magnitude ``sqrt(Gx^2 + Gy^2)`` (eq. 5.6) -> threshold 100.

OpenCV's ``cv2.Canny`` computes the Sobel gradients with a 3x3 aperture (``cv2.getDerivKernels``, the
masks of eq. 5.4/5.5) and, with ``L2gradient=True``, the magnitude of eq. 5.6; it adds non-maximum
suppression and hysteresis. The thesis describes one fixed threshold, so both hysteresis thresholds
are set to it. ``cv2.Canny`` does not smooth: the Gaussian of eq. 5.1 is applied first with
``cv2.GaussianBlur`` (``cv2.getGaussianKernel(5, 1.4)``, whose outer product times 159 rounds to
the printed integer kernel). Detections are the connected edge chains (8-connected) with a large
enough bounding box.
"""

from __future__ import annotations

import cv2
import numpy as np

from falter_gym.perception.detection import Detection, check_positive, detect_components, to_gray

#: Gaussian kernel size of eq. 5.1 [px].
GAUSSIAN_SIZE = 5
#: Standard deviation [px] whose 5x5 Gaussian rounds to eq. 5.1's ``1/159 [[2 4 5 4 2] ...]``.
GAUSSIAN_SIGMA = 1.4
#: Normaliser of the printed integer kernel of eq. 5.1.
GAUSSIAN_NORMALISER = 159
#: Sobel aperture of eq. 5.4/5.5 [px].
SOBEL_APERTURE = 3
#: The threshold selected in ch. 5.3 (of 50, 100, 200) on the gradient magnitude.
CANNY_THRESHOLD = 100.0
#: Smallest bounding box [px] of an edge chain kept as a detection (chains are one pixel wide, so the
#: box, not the pixel count, measures what they outline).
DEFAULT_MIN_BOX_AREA = 100


def gaussian_kernel(size: int = GAUSSIAN_SIZE, sigma: float = GAUSSIAN_SIGMA) -> np.ndarray:
    """OpenCV's 2D Gaussian ``(size, size)``: the outer product of ``cv2.getGaussianKernel``."""
    g = cv2.getGaussianKernel(size, sigma)
    return g @ g.T


def sobel_kernels(aperture: int = SOBEL_APERTURE) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's Sobel masks ``(Gx, Gy)`` (``cv2.getDerivKernels``; rows = y, columns = x)."""
    kx, ky = cv2.getDerivKernels(1, 0, aperture)
    gx = ky @ kx.T
    kx, ky = cv2.getDerivKernels(0, 1, aperture)
    gy = ky @ kx.T
    return gx, gy


def canny_edges(image: np.ndarray, threshold: float = CANNY_THRESHOLD, sigma: float = GAUSSIAN_SIGMA) -> np.ndarray:
    """uint8 0/255 edge map of a gray or RGB uint8 image: Gaussian (eq. 5.1), then ``cv2.Canny`` with
    one threshold on the L2 gradient magnitude (eq. 5.4-5.6)."""
    check_positive(threshold, "threshold")
    check_positive(sigma, "sigma")
    gray = to_gray(image)
    smooth = cv2.GaussianBlur(gray, (GAUSSIAN_SIZE, GAUSSIAN_SIZE), sigma) if sigma > 0 else gray
    return cv2.Canny(smooth, threshold, threshold, apertureSize=SOBEL_APERTURE, L2gradient=True)


def detect_edges(
    image: np.ndarray,
    threshold: float = CANNY_THRESHOLD,
    min_box_area: int = DEFAULT_MIN_BOX_AREA,
    depth_m: np.ndarray | None = None,
) -> list[Detection]:
    """One detection per 8-connected edge chain of :func:`canny_edges` whose bounding box has at least
    ``min_box_area`` [px]; ``area`` is the chain's pixel count, ``depth_m`` [m] adds its median depth."""
    return detect_components(canny_edges(image, threshold), depth_m, min_box_area=min_box_area)
