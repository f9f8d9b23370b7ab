"""Things in the scene that rays can hit: spheres, capsules (rounded bars) and flat leaves.

Each object knows its pixel box in a camera (`bbox`) and, given the world
rays of the pixels in that box, returns what they see (`hit`): surface
range, edge coverage and radiance. See `raycast` for the intersections and
`render.shade` for the shading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import raycast
from .render import Lighting, Material, shade

_CUBE = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)],
                 dtype=np.float64)


def _box(points_world, view, pad=3):
    camera, R, t = view
    Xc = np.asarray(points_world, dtype=np.float64).reshape(-1, 3) @ R.T + t
    ok = raycast.lens_images(camera, Xc)
    if not ok.any():
        return None
    uv = camera.rays_to_pixel(Xc[ok])
    return raycast.bbox_of_points(uv, np.ones(len(uv), bool), camera.image_size, pad=pad)


@dataclass(frozen=True)
class Sphere:
    """A ball: a painted marker or a tomato."""

    centre: tuple[float, float, float]
    radius: float
    material: Material
    obj_id: int = 0

    def bbox(self, view):
        return _box(np.asarray(self.centre) + self.radius * _CUBE, view)

    def hit(self, origin, rays, footprint, lighting: Lighting, gain: float):
        s, rho, n = raycast.hit_sphere(origin, rays, self.centre, self.radius)
        cov = raycast.coverage(rho, self.radius, s, footprint)
        p = np.asarray(origin, np.float32) + rays * s[..., None]
        return s, cov, shade(self.material, p, n, rays, lighting, gain)


@dataclass(frozen=True)
class Capsule:
    """A rounded bar: the segment ``a b`` swept by a ball of `radius` (links, hubs)."""

    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float
    material: Material
    obj_id: int = 0

    def bbox(self, view):
        a = np.asarray(self.a, dtype=np.float64)
        b = np.asarray(self.b, dtype=np.float64)
        k = np.linspace(0, 1, 9)[:, None, None]
        pts = (a + k * (b - a)) + self.radius * _CUBE[None]
        return _box(pts.reshape(-1, 3), view)

    def hit(self, origin, rays, footprint, lighting: Lighting, gain: float):
        s, rho, n = raycast.hit_capsule(origin, rays, self.a, self.b, self.radius)
        cov = raycast.coverage(rho, self.radius, s, footprint)
        p = np.asarray(origin, np.float32) + rays * s[..., None]
        return s, cov, shade(self.material, p, n, rays, lighting, gain)


@dataclass(frozen=True)
class Leaf:
    """A flat leaf lying horizontally: an ellipse at height ``z`` with a darker midrib.

    Points ``(x, y)`` with local coordinates ``(p, q)`` along/across the leaf
    belong to it when ``(p / a)^2 + (q / b)^2 <= 1``.
    """

    centre: tuple[float, float, float]
    half_length: float
    half_width: float
    angle: float  # radians, direction of the long axis from +x
    material: Material
    obj_id: int = 0

    def bbox(self, view):
        k = np.linspace(0, 2 * np.pi, 48, endpoint=False)
        c, s = np.cos(self.angle), np.sin(self.angle)
        p = self.half_length * np.cos(k)
        q = self.half_width * np.sin(k)
        pts = np.stack([self.centre[0] + c * p - s * q, self.centre[1] + s * p + c * q,
                        np.full_like(k, self.centre[2])], axis=1)
        return _box(pts, view)

    def hit(self, origin, rays, footprint, lighting: Lighting, gain: float):
        z = self.centre[2]
        s = raycast.hit_plane(origin, rays, (0.0, 0.0, 1.0), z)
        finite = np.isfinite(s)
        s = np.where(finite, s, 1e9).astype(np.float32)
        p = np.asarray(origin, np.float32) + rays * s[..., None]
        dx = p[..., 0] - self.centre[0]
        dy = p[..., 1] - self.centre[1]
        c, sn = np.cos(self.angle), np.sin(self.angle)
        lp = c * dx + sn * dy
        lq = -sn * dx + c * dy
        # Pointed tips: the width tapers as |p| -> a.
        taper = np.sqrt(np.clip(1 - (lp / self.half_length) ** 2, 0, 1))
        edge = self.half_width * taper - np.abs(lq)  # mm inside the outline
        pix = np.maximum(s * footprint, 1e-3)
        cov = np.where(finite, np.clip(edge / pix + 0.5, 0, 1), 0).astype(np.float32)
        n = np.zeros_like(p)
        n[..., 2] = 1.0
        col = shade(self.material, p, n, rays, lighting, gain)
        rib = np.clip(1.0 - np.abs(lq) / (0.8 + 0.6 * pix), 0, 1) * (np.abs(lp) < self.half_length)
        col = col * (1 - 0.35 * rib[..., None])
        return s, cov, col
