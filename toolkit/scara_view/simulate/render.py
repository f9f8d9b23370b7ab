"""Shading and compositing: how a hit surface looks, and how objects stack into a frame.

Radiance of a surface point with albedo ``a`` (BGR), unit normal ``n``, unit
direction to the lamp ``l`` and to the camera ``v`` (Blinn-Phong with a
hemispherical ambient term that leaves the underside darker)::

    ambient  = A (0.72 + 0.28 n_z)               sky above, the pale table's bounce below
    fill     = F max(n . f, 0)                   a window behind the camera, direction f
    diffuse  = 2 L max(n . l, 0) / (1 + (|p - lamp| / falloff)^2)
    specular = 2 k_s L max(n . h, 0)^shininess / (1 + ...),   h = (l + v) / |l + v|
    colour   = tint * (a (ambient + fill + diffuse) + specular)

Objects are drawn into a `Canvas` (radiance, depth and object id per pixel)
with a depth test and analytic edge coverage ``c``:
``I <- (1 - c) I + c colour`` where the object is nearer than what is there.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class Material:
    """Surface of an object: albedo (linear BGR 0..1) and a Blinn-Phong highlight."""

    albedo: tuple[float, float, float]
    specular: float = 0.25
    shininess: float = 40.0

    def drifted(self, dh: float = 0.0, ds: float = 1.0, dv: float = 1.0) -> Material:
        """The same paint with hue shifted by `dh` (OpenCV units, 0-180 per turn),
        saturation and value scaled by `ds`, `dv`."""
        b, g, r = self.albedo
        h, s, v = colorsys.rgb_to_hsv(r, g, b)
        h = (h + dh / 180.0) % 1.0
        s = float(np.clip(s * ds, 0, 1))
        v = float(np.clip(v * dv, 0, 1))
        r, g, b = colorsys.hsv_to_rgb(h, s, v)
        return Material((b, g, r), self.specular, self.shininess)


#: The paper's painted spheres, the arm's black links, distractors.
GREEN_PAINT = Material((0.22, 0.62, 0.12), specular=0.22, shininess=35.0)
RED_PAINT = Material((0.10, 0.09, 0.74), specular=0.22, shininess=35.0)
LINK = Material((0.085, 0.085, 0.09), specular=0.30, shininess=25.0)
HUB = Material((0.05, 0.05, 0.055), specular=0.25, shininess=20.0)
TOMATO = Material((0.05, 0.10, 0.70), specular=0.55, shininess=80.0)
LEAF = Material((0.10, 0.50, 0.16), specular=0.10, shininess=12.0)


@dataclass(frozen=True)
class Lighting:
    """A lamp above the table plus sky light; its level drifts over time.

    Parameters
    ----------
    lamp_mm : (float, float, float)
        Lamp position (world).
    lamp, ambient : float
        Direct and ambient levels.
    falloff_mm : float
        Distance at which the lamp's light has fallen to half (inverse square, softened).
    tint : (float, float, float)
        BGR colour of the light (warm indoor).
    fill : float
        Level of the soft fill light from behind the camera.
    fill_dir : (float, float, float)
        Direction towards the fill light.
    drift : float
        Amplitude of the slow change of the light level over a session.
    """

    lamp_mm: tuple[float, float, float] = (-420.0, 260.0, 950.0)
    lamp: float = 0.66
    ambient: float = 0.40
    fill: float = 0.24
    fill_dir: tuple[float, float, float] = (0.15, -0.93, 0.33)
    falloff_mm: float = 1400.0
    tint: tuple[float, float, float] = (0.95, 1.0, 1.04)
    drift: float = 0.07

    def gain(self, t: float) -> float:
        """Light level at time `t` (s): slow clouds plus a faster flicker."""
        return float(1.0 + self.drift * np.sin(2 * np.pi * t / 97.0 + 0.4)
                     + 0.35 * self.drift * np.sin(2 * np.pi * t / 23.0 + 1.3))


def shade(material: Material, points, normals, view_dirs, lighting: Lighting,
          gain: float = 1.0) -> np.ndarray:
    """Radiance ``(..., 3)`` of surface points (see the module docstring).

    Parameters
    ----------
    material : Material
    points, normals : (..., 3) ndarray
        World hit points and unit normals.
    view_dirs : (..., 3) ndarray
        Unit rays from the camera (the direction to the camera is ``-view_dirs``).
    lighting : Lighting
    gain : float
        Light level (`Lighting.gain`).
    """
    lamp = np.asarray(lighting.lamp_mm, dtype=np.float32)
    to_lamp = lamp - points
    dist = np.linalg.norm(to_lamp, axis=-1, keepdims=True)
    ldir = to_lamp / np.maximum(dist, 1e-6)
    att = 1.0 / (1.0 + (dist / lighting.falloff_mm) ** 2)
    ndl = np.clip(np.sum(normals * ldir, axis=-1, keepdims=True), 0, None)
    hemi = 0.72 + 0.28 * normals[..., 2:3]
    fdir = np.asarray(lighting.fill_dir, dtype=np.float32)
    fdir /= np.linalg.norm(fdir)
    ndf = np.clip(normals @ fdir, 0, None)[..., None]
    albedo = np.asarray(material.albedo, dtype=np.float32)
    colour = albedo * (lighting.ambient * hemi + lighting.fill * ndf
                       + 2.0 * lighting.lamp * att * ndl)
    if material.specular > 0:
        half = ldir - view_dirs
        half /= np.maximum(np.linalg.norm(half, axis=-1, keepdims=True), 1e-6)
        ndh = np.clip(np.sum(normals * half, axis=-1, keepdims=True), 0, None)
        colour = colour + material.specular * 2.0 * lighting.lamp * att * ndh**material.shininess
    return (gain * np.asarray(lighting.tint, dtype=np.float32)) * colour


@dataclass
class Canvas:
    """A frame being drawn: radiance, depth (mm along the ray) and object id per pixel."""

    image: np.ndarray  # (H, W, 3) float32
    depth: np.ndarray  # (H, W) float32
    ids: np.ndarray  # (H, W) int16, -1 background
    origin: tuple[int, int] = (0, 0)  # pixel of image[0, 0] in the full frame
    drawn: dict = field(default_factory=dict)  # id -> silhouette pixels (coverage >= 1/2)

    def crop(self, box) -> tuple[slice, slice]:
        x0, y0, x1, y1 = box
        ox, oy = self.origin
        return slice(y0 - oy, y1 - oy), slice(x0 - ox, x1 - ox)

    def draw(self, box, colour, depth, cov, obj_id: int) -> None:
        """Composite an object's pixels in `box` with a depth test.

        Parameters
        ----------
        box : (x0, y0, x1, y1)
            Full-frame pixel box the arrays cover.
        colour : (h, w, 3) ndarray
        depth : (h, w) ndarray
            Range of the object's surface at each pixel.
        cov : (h, w) ndarray
            Edge coverage in [0, 1].
        obj_id : int
        """
        sl = self.crop(box)
        zb = self.depth[sl]
        c = np.where(depth < zb, cov, 0).astype(np.float32)
        img = self.image[sl]
        img += c[..., None] * (colour - img)
        solid = c >= 0.5
        zb[solid] = depth[solid]
        self.ids[sl][solid] = obj_id
        # Silhouette size regardless of what hides it: for the visible fraction.
        self.drawn[obj_id] = self.drawn.get(obj_id, 0) + int((cov >= 0.5).sum())


def value_noise(shape, scale_px: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth random field in [-1, 1] with features about `scale_px` texels wide."""
    h, w = shape
    gh = max(int(h / scale_px) + 3, 3)
    gw = max(int(w / scale_px) + 3, 3)
    g = rng.uniform(-1, 1, (gh, gw)).astype(np.float32)
    big = cv2.resize(g, (int(gw * scale_px), int(gh * scale_px)), interpolation=cv2.INTER_CUBIC)
    return big[:h, :w]


def table_texture(rng: np.random.Generator, size_mm=(2600, 2400), px_per_mm: float = 1.0):
    """Albedo of a worn laminate table top (linear BGR, low saturation).

    Returns
    -------
    texture : (H, W, 3) float32 ndarray
    origin : (float, float)
        World ``(x, y)`` mm of texel ``[0, 0]``'s corner.
    px_per_mm : float
    """
    w = int(size_mm[0] * px_per_mm)
    h = int(size_mm[1] * px_per_mm)
    n = 0.55 * value_noise((h, w), 180 * px_per_mm, rng) + 0.3 * value_noise(
        (h, w), 35 * px_per_mm, rng) + 0.15 * value_noise((h, w), 8 * px_per_mm, rng)
    lum = 1.0 + 0.12 * n
    base = np.array([0.50, 0.56, 0.61], dtype=np.float32)  # pale beige-grey, S ~ 45/255
    tex = lum[..., None] * base
    # A few darker stains and scratches.
    for _ in range(int(12 * size_mm[0] * size_mm[1] / 2600 / 2400)):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        r = rng.uniform(10, 60) * px_per_mm
        cv2.circle(tex, (int(cx), int(cy)), int(r), tuple(float(x) for x in base * 0.9), -1,
                   lineType=cv2.LINE_AA)
    for _ in range(40):
        p0 = rng.uniform(0, [w, h])
        p1 = p0 + rng.normal(0, 60, 2) * px_per_mm
        cv2.line(tex, tuple(int(v) for v in p0), tuple(int(v) for v in p1),
                 tuple(float(x) for x in base * 1.08), 1, lineType=cv2.LINE_AA)
    tex = cv2.GaussianBlur(tex, (0, 0), 0.7 * px_per_mm)
    return tex.astype(np.float32), (-size_mm[0] / 2, -500.0), float(px_per_mm)
