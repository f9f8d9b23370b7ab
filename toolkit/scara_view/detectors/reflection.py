"""A sphere's mirror image in a glossy surface under it: of its colour and size, but not it.

A ball on (or just above) a polished table, a wet floor or a glossy bench
shows its reflection right below it in the image: the same hue, the same
apparent size, darker (the surface reflects a share of the light), and, where
the ball rests on the surface, touching it at the contact point, so that the
colour mask holds one blob for both (`merged` then finds an arc of each).
A detector that keeps both as candidates lets the better-scored one win, and
the reflection is rounder than the ball as often as not.

`mirror_images` tells them apart by what a reflection is: of two candidates,
one right under the other (in the image's ``+v`` direction: the camera is
upright and the surface below the marker), their discs against each other
(or a gap of up to `MAX_GAP` radii: the ball lifted off the surface), of one
size and hue, the fainter one is the other's mirror image. Both must be
candidates: a thing of the marker's colour above a fainter marker (a tomato
behind the tip, its lit top stronger than the tip's shaded side) is larger
than the marker, and the test is not made against what is not a candidate.
So a mirror image whose ball the detector turned away (its shaded side run
into its image) stays a candidate, for the pipeline's geometry and tracking
to judge like any look-alike; as does a reflection further below, off a ball
well above the surface.

Faintness is judged by chroma, ``max(B, G, R) - min(B, G, R)``, its median
over the inner 60 % of each disc: what the surface shows is a share ``k`` of
the ball's light plus ``1 - k`` of its own, and the ball's colour is strong
while a table's is weak, so the mirror image's chroma is about ``k`` times the
ball's, on a dark table (where it is also darker) as on a light one (where it
is paler, its brightness nearly the ball's). ``k`` is the surface's
reflectance: 0.05-0.1 for glass at normal incidence, a few tenths at grazing
angles and on polished or wet surfaces.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Largest difference of hue between a mirror image and its ball (OpenCV's 0-180 scale).
HUE_TOL = 10.0
#: Largest gap between a ball's disc and its mirror image's, in radii (a ball half a radius
#: above the surface), and largest overlap (the merged blob split unevenly).
MAX_GAP = 1.0
#: Largest horizontal offset of a mirror image from its ball, in radii.
MAX_OFFSET = 0.25
#: Largest difference of the two radii, as a share of the ball's.
SIZE_TOL = 0.2
#: A mirror image's median chroma is at most this share of its ball's.
FAINTER = 0.8


def _disc(image: np.ndarray, uv, radius: float, share: float):
    """The pixels of `image` within ``share * radius`` of `uv`: ``(patch, inside)``, the
    bounding patch and its mask, or None where the disc misses the image."""
    h, w = image.shape[:2]
    r = max(1.0, share * float(radius))
    x0, x1 = max(int(np.floor(uv[0] - r)), 0), min(int(np.ceil(uv[0] + r)) + 1, w)
    y0, y1 = max(int(np.floor(uv[1] - r)), 0), min(int(np.ceil(uv[1] + r)) + 1, h)
    if x1 <= x0 or y1 <= y0:
        return None
    yy, xx = np.mgrid[y0:y1, x0:x1]
    inside = (xx - uv[0]) ** 2 + (yy - uv[1]) ** 2 <= r * r
    return (image[y0:y1, x0:x1], inside) if inside.any() else None


def disc_chroma(image: np.ndarray, uv, radius: float, share: float = 0.6) -> float:
    """Median chroma ``max - min`` of the BGR channels (0-255) within ``share * radius`` of
    `uv`; NaN off the image."""
    disc = _disc(image, uv, radius, share)
    if disc is None:
        return float("nan")
    patch, inside = disc
    patch = patch.astype(np.int16)
    return float(np.median((patch.max(axis=2) - patch.min(axis=2))[inside]))


def disc_hue(image: np.ndarray, uv, radius: float, share: float = 0.6) -> float:
    """Circular mean hue (OpenCV's 0-180 scale) within ``share * radius`` of `uv`; NaN off the
    image."""
    disc = _disc(image, uv, radius, share)
    if disc is None:
        return float("nan")
    patch, inside = disc
    hue = cv2.cvtColor(np.ascontiguousarray(patch), cv2.COLOR_BGR2HSV)[..., 0]
    a = hue[inside].astype(np.float64) * (np.pi / 90.0)
    return float(np.degrees(np.arctan2(np.sin(a).mean(), np.cos(a).mean())) / 2.0) % 180.0


def _hue_gap(a: float, b: float) -> float:
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def mirror_images(image: np.ndarray, uvs, radii) -> np.ndarray:
    """Which candidates are another candidate's mirror image, right under it.

    Parameters
    ----------
    image : (H, W, 3) ndarray
        The raw frame, BGR.
    uvs : (K, 2) array_like
        Candidate centres, raw pixels.
    radii : (K,) array_like
        Their apparent radii, pixels.

    Returns
    -------
    (K,) bool ndarray
        True for a candidate lying directly below another (within
        ``MAX_OFFSET`` of its radius sideways), its disc against the other's
        (a gap or an overlap of at most ``MAX_GAP`` radii), of its size
        (within ``SIZE_TOL``), of its hue (within ``HUE_TOL``) and fainter
        (its chroma at most ``FAINTER`` of the other's).
    """
    uv = np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    k = len(uv)
    out = np.zeros(k, bool)
    chroma = hue = None
    for i in range(k):          # i: the ball
        for j in range(k):      # j: its image under it?
            if i == j or out[i] or not (np.isfinite(r[i]) and np.isfinite(r[j])):
                continue
            du, dv = uv[j] - uv[i]
            if (abs(du) > MAX_OFFSET * r[i] or abs(dv - r[i] - r[j]) > MAX_GAP * r[i]
                    or abs(r[j] - r[i]) > SIZE_TOL * r[i]):
                continue
            if chroma is None:
                chroma = [disc_chroma(image, uv[m], r[m]) for m in range(k)]
                hue = [disc_hue(image, uv[m], r[m]) for m in range(k)]
            if chroma[j] <= FAINTER * chroma[i] and _hue_gap(hue[i], hue[j]) <= HUE_TOL:
                out[j] = True
    return out
