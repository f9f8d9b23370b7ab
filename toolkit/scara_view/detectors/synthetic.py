"""Synthetic frames whose truth is known: shaded spheres on a textured background.

Like trackpy's ``artificial.py``: tests draw markers at chosen sub-pixel
centres and check what the detectors report against them.

A sphere of radius ``R`` centred at pixel ``c`` is drawn as a Lambert +
Blinn-Phong shaded disc. At offset ``d = (p - c) / R`` (``|d| < 1``) its
surface normal, in a camera frame with x right, y down and z into the scene, is
``n = (d_x, d_y, -sqrt(1 - |d|^2))``, and the pixel's colour is

    albedo * (ambient + (1 - ambient) * max(0, n . l)) + 255 * specular * max(0, n . h)^shininess

with ``l`` the unit vector towards the light and ``h`` the half vector of
``l`` and the view direction ``(0, 0, -1)``. So the sphere has a dark side
(which may fail a V threshold) and a white highlight (which fails an S
threshold), as painted spheres under a lamp do. Edges are anti-aliased by
supersampling each pixel ``supersample^2`` times.

Distractors are flat-shaded ellipses (a leaf, a tomato) in marker colours.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

GREEN_BGR = (40, 170, 50)    # HSV about (58, 195, 170): passes the manifest's green range
RED_BGR = (35, 40, 190)      # HSV about (1, 208, 190)
RED_WRAP_BGR = (60, 30, 190)  # HSV about (174, 216, 190): red on the far side of the hue wrap

DEFAULT_LIGHT = (-0.35, -0.55, -0.76)  # from the upper left, in front of the sphere


@dataclass(frozen=True)
class Sphere:
    """A shaded sphere: centre ``uv`` (raw pixels), radius in pixels, albedo BGR."""

    uv: tuple[float, float]
    radius: float
    bgr: tuple[int, int, int] = GREEN_BGR


@dataclass(frozen=True)
class Blob:
    """A flat-coloured ellipse: centre ``uv``, semi-axes ``(a, b)`` px, angle in degrees."""

    uv: tuple[float, float]
    axes: tuple[float, float]
    bgr: tuple[int, int, int] = RED_BGR
    angle_deg: float = 0.0


def textured_background(size: tuple[int, int], seed: int = 0, mean_bgr=(105, 115, 120),
                        contrast: float = 35.0) -> np.ndarray:
    """A low-saturation, smoothly varying background.

    Parameters
    ----------
    size : (int, int)
        ``(width, height)``.
    seed : int
        Random seed.
    mean_bgr : 3-tuple
        Average colour (a greyish brown: far from every marker range in S).
    contrast : float
        Amplitude of the brightness texture, grey levels.

    Returns
    -------
    (H, W, 3) float32 ndarray
    """
    w, h = int(size[0]), int(size[1])
    rng = np.random.default_rng(seed)
    out = np.zeros((h, w), np.float32)
    for cell, amp in ((64, 1.0), (16, 0.5), (4, 0.25)):
        small = rng.uniform(-1, 1, (max(2, h // cell + 2), max(2, w // cell + 2))).astype(np.float32)
        out += amp * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    out *= contrast / 1.75
    tint = rng.uniform(-6, 6, 3)
    img = np.empty((h, w, 3), np.float32)
    for ch in range(3):
        img[..., ch] = mean_bgr[ch] + tint[ch] + out
    return img


def _supersampled_patch(uv, extent, size, supersample):
    """Sub-pixel sample grid of the pixels within ``extent`` of ``uv``.

    Returns the patch slice bounds and sample coordinates ``(h, w, s*s)`` in u and v.
    """
    w, h = size
    x0 = max(0, int(np.floor(uv[0] - extent)))
    x1 = min(w, int(np.ceil(uv[0] + extent)) + 1)
    y0 = max(0, int(np.floor(uv[1] - extent)))
    y1 = min(h, int(np.ceil(uv[1] + extent)) + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    off = (np.arange(supersample) + 0.5) / supersample - 0.5
    ou, ov = np.meshgrid(off, off)
    uu = np.arange(x0, x1)[None, :, None] + ou.ravel()[None, None, :]
    vv = np.arange(y0, y1)[:, None, None] + ov.ravel()[None, None, :]
    uu = np.broadcast_to(uu, (y1 - y0, x1 - x0, supersample * supersample))
    vv = np.broadcast_to(vv, (y1 - y0, x1 - x0, supersample * supersample))
    return (x0, x1, y0, y1), uu, vv


def _composite(img, bounds, inside, colour):
    """Blend per-sample ``colour (h, w, s, 3)`` where ``inside (h, w, s)`` over `img`."""
    x0, x1, y0, y1 = bounds
    patch = img[y0:y1, x0:x1]
    samples = np.where(inside[..., None], colour, patch[:, :, None, :])
    img[y0:y1, x0:x1] = samples.mean(axis=2)


def draw_sphere(img: np.ndarray, sphere: Sphere, light=DEFAULT_LIGHT, ambient: float = 0.3,
                specular: float = 0.6, shininess: float = 40.0, supersample: int = 4) -> None:
    """Draw a shaded sphere into a float32 BGR image, in place (see the module docstring)."""
    size = (img.shape[1], img.shape[0])
    grid = _supersampled_patch(sphere.uv, sphere.radius + 1.5, size, supersample)
    if grid is None:
        return
    bounds, uu, vv = grid
    dx = (uu - sphere.uv[0]) / sphere.radius
    dy = (vv - sphere.uv[1]) / sphere.radius
    r2 = dx * dx + dy * dy
    inside = r2 < 1.0
    nz = -np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    lvec = np.asarray(light, float)
    lvec = lvec / np.linalg.norm(lvec)
    hvec = lvec + np.array([0.0, 0.0, -1.0])
    hvec = hvec / np.linalg.norm(hvec)
    lambert = np.clip(dx * lvec[0] + dy * lvec[1] + nz * lvec[2], 0.0, None)
    spec = np.clip(dx * hvec[0] + dy * hvec[1] + nz * hvec[2], 0.0, None) ** shininess
    albedo = np.asarray(sphere.bgr, np.float32)
    colour = (albedo * (ambient + (1.0 - ambient) * lambert)[..., None]
              + 255.0 * specular * spec[..., None])
    _composite(img, bounds, inside, colour)


def draw_blob(img: np.ndarray, blob: Blob, supersample: int = 4) -> None:
    """Draw a flat-coloured anti-aliased ellipse into a float32 BGR image, in place."""
    size = (img.shape[1], img.shape[0])
    a, b = blob.axes
    grid = _supersampled_patch(blob.uv, max(a, b) + 1.5, size, supersample)
    if grid is None:
        return
    bounds, uu, vv = grid
    t = np.deg2rad(blob.angle_deg)
    du, dv = uu - blob.uv[0], vv - blob.uv[1]
    x = du * np.cos(t) + dv * np.sin(t)
    y = -du * np.sin(t) + dv * np.cos(t)
    inside = (x / a) ** 2 + (y / b) ** 2 < 1.0
    colour = np.broadcast_to(np.asarray(blob.bgr, np.float32), inside.shape + (3,))
    _composite(img, bounds, inside, colour)


def render_frame(size: tuple[int, int] = (640, 480), spheres: Sequence[Sphere] = (),
                 blobs: Sequence[Blob] = (), *, seed: int = 0, noise: float = 2.0,
                 light=DEFAULT_LIGHT, ambient: float = 0.3, specular: float = 0.6,
                 shininess: float = 40.0, supersample: int = 4,
                 jpeg_quality: int | None = None, background: np.ndarray | None = None
                 ) -> np.ndarray:
    """Render a BGR uint8 frame with spheres and distractor blobs at known places.

    Parameters
    ----------
    size : (int, int)
        ``(width, height)``.
    spheres : sequence of Sphere
        Markers; their ``uv`` is the truth a detector should report.
    blobs : sequence of Blob
        Distractors, drawn before the spheres.
    seed : int
        Seed of the background texture and the pixel noise.
    noise : float
        Standard deviation of additive Gaussian pixel noise, grey levels.
    light, ambient, specular, shininess : see `draw_sphere`
    supersample : int
        Samples per pixel along each axis, for anti-aliased edges.
    jpeg_quality : int, optional
        When given, round-trip the frame through JPEG at this quality.
    background : (H, W, 3) ndarray, optional
        Use this background instead of `textured_background`.

    Returns
    -------
    (H, W, 3) uint8 ndarray
    """
    img = (textured_background(size, seed) if background is None
           else np.asarray(background, np.float32).copy())
    for b in blobs:
        draw_blob(img, b, supersample)
    for s in spheres:
        draw_sphere(img, s, light, ambient, specular, shininess, supersample)
    if noise > 0:
        img += np.random.default_rng(seed + 1).normal(0.0, noise, img.shape).astype(np.float32)
    out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out
