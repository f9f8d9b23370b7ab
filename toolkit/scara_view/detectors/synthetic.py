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

`LensSphere` is a sphere placed in the camera frame (millimetres) and seen
through a lens model (`geometry.camera.CameraModel`): each sample's ray is
the lens's inverse, and it hits the sphere where ``|d s - S| = rho``. Its
image is the lens's picture of the cone of rays tangent to the sphere, not
a disc, and its truth is the projection of its centre,
``camera.rays_to_pixel(S)`` -- what a detector of sphere centres must
report at any field angle.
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


@dataclass(frozen=True)
class LensSphere:
    """A sphere in the camera frame: ``centre`` (X, Y, Z) mm, ``radius_mm``, albedo BGR."""

    centre: tuple[float, float, float]
    radius_mm: float
    bgr: tuple[int, int, int] = GREEN_BGR

    def truth_uv(self, camera) -> np.ndarray:
        """The raw pixel of the sphere's centre."""
        return camera.rays_to_pixel(np.asarray(self.centre, dtype=np.float64)[None])[0]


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


def draw_lens_sphere(img: np.ndarray, camera, sphere: LensSphere, light=DEFAULT_LIGHT,
                     ambient: float = 0.3, specular: float = 0.6, shininess: float = 40.0,
                     supersample: int = 4) -> None:
    """Draw a shaded sphere seen through `camera`'s lens into a float32 BGR image, in place.

    The pixel box is the projected outline of the tangent cone (plus 2 px);
    each sub-pixel sample becomes a unit ray ``d`` (``camera.pixel_to_normalized``)
    and hits the sphere (centre ``S``, radius ``rho``) at ``s = d.S - sqrt(rho^2 - |S|^2 +
    (d.S)^2)``; the normal there is ``(s d - S) / rho``. Shading as `draw_sphere`
    with the view direction ``-d``.
    """
    S = np.asarray(sphere.centre, dtype=np.float64)
    rho = float(sphere.radius_mm)
    dist = np.linalg.norm(S)
    if not dist > rho:
        raise ValueError("the camera is inside the sphere")
    # The outline: rays at the cone's half-angle around the axis S / |S|.
    from .silhouette import cone_outline

    outline = cone_outline(camera, S / dist, np.arcsin(rho / dist), 64)
    outline = outline[np.isfinite(outline).all(axis=1)]
    if not len(outline):
        return
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    centre = 0.5 * (lo + hi)
    grid = _supersampled_patch(centre, 0.5 * float(np.max(hi - lo)) + 2.0,
                               (img.shape[1], img.shape[0]), supersample)
    if grid is None:
        return
    bounds, uu, vv = grid
    xy = camera.pixel_to_normalized(np.stack([uu.ravel(), vv.ravel()], axis=1))
    d = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    s0 = d @ S
    disc = rho * rho - (dist * dist - s0 * s0)
    inside = np.isfinite(disc) & (disc > 0) & (s0 > 0)
    s_hit = s0 - np.sqrt(np.clip(disc, 0, None))
    n = (d * s_hit[:, None] - S) / rho
    lvec = np.asarray(light, float)
    lvec = lvec / np.linalg.norm(lvec)
    hvec = lvec - d
    hvec /= np.linalg.norm(hvec, axis=1, keepdims=True)
    lambert = np.clip(n @ lvec, 0.0, None)
    spec = np.clip((n * hvec).sum(axis=1), 0.0, None) ** shininess
    albedo = np.asarray(sphere.bgr, np.float32)
    colour = (albedo * (ambient + (1.0 - ambient) * lambert)[:, None]
              + 255.0 * specular * spec[:, None])
    shape = uu.shape
    _composite(img, bounds, inside.reshape(shape), colour.reshape(shape + (3,)).astype(np.float32))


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
                 jpeg_quality: int | None = None, background: np.ndarray | None = None,
                 camera=None, lens_spheres: Sequence[LensSphere] = ()) -> np.ndarray:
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
    camera : CameraModel, optional
        The lens `lens_spheres` are seen through.
    lens_spheres : sequence of LensSphere
        Spheres placed in the camera frame (`draw_lens_sphere`); their truth
        is `LensSphere.truth_uv`.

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
    if lens_spheres and camera is None:
        raise ValueError("lens_spheres need the camera they are seen through")
    for s in lens_spheres:
        draw_lens_sphere(img, camera, s, light, ambient, specular, shininess, supersample)
    if noise > 0:
        img += np.random.default_rng(seed + 1).normal(0.0, noise, img.shape).astype(np.float32)
    out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return out
