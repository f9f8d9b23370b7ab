"""Shapes drawn over the camera image: rings, arrows to what lies off the image, short reasons.

Plain functions over arrays, so that the logger stays a list of ``rec.log`` calls.
"""

from __future__ import annotations

import numpy as np


def ring(centre, radius: float, n: int = 40) -> np.ndarray:
    """``(n + 1, 2)`` points of a closed circle (a ring the image shows through)."""
    a = np.linspace(0.0, 2.0 * np.pi, n + 1)
    return np.asarray(centre, dtype=np.float64) + radius * np.stack([np.cos(a), np.sin(a)], 1)


def edge_pointer(uv, image_size, margin: float = 6.0, length: float = 48.0):
    """Where to point at a pixel that lies off the image: ``(origin, vector)`` inside it.

    The arrow starts `length` pixels inside the border, on the line from the
    image centre towards `uv`, and ends at the border: it shows the direction
    of something the camera does not see. None for a pixel in the image, or
    NaN (a point the lens cannot image).
    """
    uv = np.asarray(uv, dtype=np.float64)
    w, h = image_size
    lo, hi = np.array([margin - 0.5, margin - 0.5]), np.array([w - 0.5 - margin, h - 0.5 - margin])
    if not np.isfinite(uv).all() or (np.all(uv >= lo) and np.all(uv <= hi)):
        return None
    c = np.array([(w - 1) / 2.0, (h - 1) / 2.0])
    d = uv - c
    # The largest s with c + s d still inside the margin box.
    with np.errstate(divide="ignore"):
        s = np.min(np.where(d > 0, (hi - c) / d, np.where(d < 0, (lo - c) / d, np.inf)))
    tip = c + s * d
    u = d / np.linalg.norm(d)
    return tip - length * u, length * u


def short_reason(reason: str, limit: int = 48) -> str:
    """A marker's reason cut for a label: the first two ``code: detail`` parts, at most `limit`."""
    text = ": ".join(p.strip() for p in str(reason or "").split(":")[:2] if p.strip())
    return text if len(text) <= limit else text[: limit - 3].rstrip() + "..."
