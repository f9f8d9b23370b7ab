"""The camera's sensor: optics blur, vignetting, noise and 8-bit quantization.

A linear image ``I`` (float, 0..1 BGR) becomes the recorded one as::

    I_1 = G_sigma * (I * vignette)                    lens blur (Gaussian, sigma px)
    I_2 = I_1 + N(0, read^2 + shot * I_1)             read + shot noise, per channel
    out = clip(round(255 * I_2), 0, 255)              8 bits

``vignette(r) = 1 - a (r / r_corner)^2`` falls off towards the corners.
"""

from __future__ import annotations

import cv2
import numpy as np

_VIGNETTE: dict = {}


def vignette(size, strength: float = 0.22) -> np.ndarray:
    """``(H, W, 1)`` float32 radial fall-off ``1 - strength (r / r_corner)^2`` (cached)."""
    w, h = int(size[0]), int(size[1])
    key = (w, h, float(strength))
    if key not in _VIGNETTE:
        x = (np.arange(w, dtype=np.float32) - (w - 1) / 2) / ((w - 1) / 2)
        y = (np.arange(h, dtype=np.float32) - (h - 1) / 2) / ((w - 1) / 2)
        r2 = x[None, :] ** 2 + y[:, None] ** 2
        r2 /= r2.max()
        if len(_VIGNETTE) > 8:
            _VIGNETTE.clear()
        _VIGNETTE[key] = (1.0 - strength * r2)[:, :, None].astype(np.float32)
    return _VIGNETTE[key]


def expose(image, rng: np.random.Generator, *, blur_px: float = 0.6, read_noise: float = 0.006,
           shot_noise: float = 0.00012, vignetting: float = 0.22,
           valid: np.ndarray | None = None) -> np.ndarray:
    """Turn a linear float image into an 8-bit BGR frame.

    Parameters
    ----------
    image : (H, W, 3) float32 ndarray
        Scene radiance, BGR, nominally 0..1 (values above 1 clip).
    rng : numpy.random.Generator
        Source of the noise (seed it for deterministic frames).
    blur_px : float
        Sigma of the lens blur in pixels (0 for none).
    read_noise, shot_noise : float
        Noise variance ``read_noise^2 + shot_noise * I`` (in 0..1 units).
    vignetting : float
        Corner fall-off of `vignette`.
    valid : (H, W) bool ndarray, optional
        Pixels inside a fisheye's image circle; the rest are black.

    Returns
    -------
    (H, W, 3) uint8 ndarray
    """
    h, w = image.shape[:2]
    img = image * vignette((w, h), vignetting) if vignetting else image.copy()
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    sigma = np.sqrt(np.float32(read_noise**2) + np.float32(shot_noise) * np.maximum(img, 0))
    noise = rng.standard_normal(img.shape, dtype=np.float32)
    img = img + sigma * noise
    if valid is not None and not valid.all():
        img[~valid] = 0
    return np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
