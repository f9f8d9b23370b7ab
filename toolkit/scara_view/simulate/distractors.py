"""Red and green things that are not markers: a tomato on the table and a few leaves.

They are placed (seeded) where the camera sees them but never where a
marker appears in any frame of the session: a candidate is rejected when its
image lies within ``r_obj + r_marker + margin`` pixels of a marker's true
projection in any frame, or when the arm's links would pass through it.
"""

from __future__ import annotations

import numpy as np

from .objects import Capsule, Leaf, Sphere
from .raycast import project_valid
from .render import LEAF, TOMATO, Material


def _seg_dist(p, a, b):
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-9), 0, 1)
    return np.linalg.norm(a + t[..., None] * ab - p, axis=-1)


def place_distractors(scene, poses, rng: np.random.Generator, n_leaves: int = 3,
                      margin_px: float | None = None) -> tuple:
    """Choose positions for a tomato and `n_leaves` leaves.

    Parameters
    ----------
    scene : Scene
    poses : (F, 2) ndarray
        Joint angles of every frame of the session.
    rng : numpy.random.Generator
    n_leaves : int
    margin_px : float, optional
        Extra clearance from the markers (default 3% of the image width).

    Returns
    -------
    tuple of objects
        A `Sphere` tomato (id 20) with a calyx of small `Capsule` s (ids 21..),
        and `Leaf` objects (ids 30..).
    """
    rig, cam = scene.rig, scene.camera
    w, h = cam.image_size
    margin = margin_px if margin_px is not None else 0.03 * w
    f = float(cam.K[0, 0])
    C = rig.camera_centre
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 2)
    X = np.stack([rig.marker_positions(*q) for q in poses])  # (F, 3, 3)
    uvm, okm = project_valid(cam, X.reshape(-1, 3) @ scene.R.T + scene.t)
    uvm = uvm[okm]
    dist_m = np.linalg.norm(X.reshape(-1, 3)[okm] - C, axis=1)
    r_m = f * rig.marker_radius_mm / dist_m
    z_link = rig.link_axis_z_mm

    def clear(centre, size_mm, links_too):
        Xc = (np.asarray(centre) - 0.0) @ scene.R.T + scene.t
        uv, ok = project_valid(cam, Xc[None])
        if not ok[0]:
            return False
        u, v = uv[0]
        if not (0.06 * w < u < 0.94 * w and 0.3 * h < v < 0.94 * h):
            return False
        r_px = f * size_mm / np.linalg.norm(np.asarray(centre) - C)
        if uvm.size and np.any(np.linalg.norm(uvm - uv[0], axis=1) < r_px + r_m + margin):
            return False
        if links_too:
            base = np.zeros(3) + [0, 0, z_link]
            el = X[:, 1] + [0, 0, z_link]
            tp = X[:, 2] + [0, 0, z_link]
            p = np.asarray(centre)
            d = np.minimum(_seg_dist(p, base, el), _seg_dist(p, el, tp))
            if np.any(d < size_mm + rig.link_radius_mm + 5):
                return False
        return True

    out = []
    zt = rig.table_z_mm
    r_tom = 32.0
    for _ in range(400):
        x, y = rng.uniform(-500, 500), rng.uniform(80, 900)
        c = (x, y, zt + r_tom)
        if clear(c, r_tom * 1.3, True):
            out.append(Sphere(c, r_tom, TOMATO, 20))
            top = np.array([x, y, zt + 2 * r_tom - 1.5])
            for k in range(5):
                a = 2 * np.pi * k / 5 + rng.uniform(-0.2, 0.2)
                end = top + np.array([11 * np.cos(a), 11 * np.sin(a), -3.5])
                out.append(Capsule(tuple(top), tuple(end), 2.6, LEAF, 21 + k))
            break
    placed = 0
    for _ in range(400 * max(n_leaves, 1)):
        if placed >= n_leaves:
            break
        x, y = rng.uniform(-550, 550), rng.uniform(60, 900)
        half = rng.uniform(35, 60)
        c = (x, y, zt + rng.uniform(0.5, 2.0))
        if clear(c, half, False):
            shade_ = float(rng.uniform(0.85, 1.1))
            mat = Material(tuple(float(v * shade_) for v in LEAF.albedo), LEAF.specular,
                           LEAF.shininess)
            out.append(Leaf(c, half, half * rng.uniform(0.35, 0.5), rng.uniform(0, np.pi),
                            mat, 30 + placed))
            placed += 1
    return tuple(out)
