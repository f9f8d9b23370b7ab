"""Synthetic marker trajectories for the tracker tests: the truth is known.

Pixels come from the arm's forward kinematics through a plain affine map
(1.5 px/mm, image-like origin), enough for trackers, which only see pixels.
"""

from __future__ import annotations

import numpy as np

from scara_view.detectors.base import MarkerObservation
from scara_view.geometry.kinematics import forward_kinematics

PX_PER_MM = 1.5
ORIGIN_PX = np.array([960.0, 1300.0])


def to_px(world_mm):
    """World mm (..., 2) -> pixels (u right, v down)."""
    w = np.asarray(world_mm, dtype=np.float64)
    return ORIGIN_PX + PX_PER_MM * np.stack([w[..., 0], -w[..., 1]], axis=-1)


def sweep(n, deg_per_frame_max, start_deg=-60.0, dt=1.0, joint2_deg=20.0):
    """A smooth joint-1 sweep: speed ramps up and down as sin^2 (rest at both ends).

    Returns
    -------
    t : (n,) seconds
    elbow, tip : (n, 2) pixels
    joint1 : (n,) radians
    """
    t = np.arange(n) * dt
    s = np.sin(np.pi * np.arange(n) / (n - 1)) ** 2       # speed profile
    steps = deg_per_frame_max * s
    a = np.deg2rad(start_deg + np.concatenate([[0.0], np.cumsum(steps[1:])]))
    elbow, tip = forward_kinematics(a, np.deg2rad(joint2_deg))
    return t, to_px(elbow), to_px(tip), a


def observations(uv, sigma, rng, marker="tip", missing=(), reason="outside-view"):
    """Per-frame observations of one marker: truth + Gaussian noise, misses at `missing`."""
    z = uv + rng.normal(0.0, sigma, uv.shape)
    out = []
    for k in range(len(uv)):
        if k in missing:
            out.append({marker: MarkerObservation.miss(marker, reason)})
        else:
            out.append({marker: MarkerObservation(marker, True, uv=z[k].copy(), score=1.0)})
    return z, out


def run(tracker, t, obs):
    """Predict/update over every frame; the priors and posteriors."""
    priors, posts = [], []
    for tk, ok in zip(t, obs, strict=True):
        priors.append(tracker.predict(tk))
        posts.append(tracker.update(ok))
    return priors, posts
