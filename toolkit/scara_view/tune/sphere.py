"""Find the sphere a person clicked: its outline, centre and apparent diameter.

Around the clicked pixel, in a window a few marker sizes wide:

1. The sphere's own colour is the median CIE L*a*b* colour of the most
   saturated half of the pixels within a few pixels of the click (a click on
   the specular highlight still reads the paint).
2. Each pixel's distance to that colour, with lightness down-weighted
   (shading darkens a sphere but keeps its chroma):
   ``d = sqrt((dL / 2)^2 + da^2 + db^2)``.
3. The distances are split by Otsu's threshold into "like the click" and
   "not". While the like-the-click region connected to the click runs to the
   window's edge or is larger than a marker (the threshold split the
   background in two and left the sphere with the nearer half), Otsu is
   applied again to the like-the-click pixels alone. The region is grown
   into the sphere's shaded side (`_grow_shaded`: the same hue, less
   saturated and darker, connected to it); with its holes (the highlight)
   filled and opened to cut thin bridges to touching things of the same
   colour, it is the sphere's silhouette.
4. A circle is fitted to its outline by consensus
   (`detectors.circle.fit_circle_consensus`), which ignores a stretch of
   outline merged with a neighbour.

The sphere's *pixels* are then the disc of the fitted circle: its body
(inside ``BODY`` of the radius, clear of the limb, where colours blend
with the background) is what the colour boxes must take, and everything
beyond ``CLEAR`` radii of every clicked sphere is the background.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..detectors.base import SearchHint
from ..detectors.circle import fit_circle_consensus
from ..detectors.colour import Window, search_window

BODY = 0.85   # share of the radius whose disc is the sphere's body
CLEAR = 1.5   # radii around a sphere left out of the background
SEED_PX = 4   # radius of the patch around the click that gives the sphere's colour
HUE_TOL = 10  # OpenCV hue units a shaded pixel may differ from the click's


@dataclass
class ClickedSphere:
    """A sphere found around a click.

    Attributes
    ----------
    click : (2,) ndarray
        The clicked pixel.
    centre : (2,) ndarray
        Centre of the fitted circle (raw pixels).
    radius : float
        Its radius in pixels (NaN when no sphere was found).
    reason : str
        Empty when found, else why not.
    """

    click: np.ndarray
    centre: np.ndarray
    radius: float
    reason: str = ""

    @property
    def found(self) -> bool:
        return not self.reason

    @property
    def diameter(self) -> float:
        return 2.0 * self.radius

    def disc(self, shape, scale: float = 1.0) -> np.ndarray:
        """Boolean mask (image `shape`) of the disc of ``scale`` radii."""
        h, w = shape[:2]
        yy, xx = np.ogrid[:h, :w]
        r = scale * self.radius
        return (xx - self.centre[0]) ** 2 + (yy - self.centre[1]) ** 2 <= r * r


def _window(image, uv, half: float) -> Window:
    h, w = image.shape[:2]
    win, _ = search_window(SearchHint(np.asarray(uv, float), half), (w, h))
    return win


def find_sphere(image: np.ndarray, uv, max_diameter: float | None = None) -> ClickedSphere:
    """The sphere around a clicked pixel (see the module docstring).

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
        BGR frame.
    uv : (2,) array_like
        The clicked pixel (near the sphere's centre).
    max_diameter : float, optional
        Largest diameter to expect; default a third of the image's short side.

    Returns
    -------
    ClickedSphere

    Notes
    -----
    When nothing sphere-like is found in the window, the search is tried
    again in windows of half and a quarter the size (at least 24 px): in a
    large window the threshold may split the background rather than the
    sphere from it.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(2)
    h, w = image.shape[:2]
    if not (0 <= uv[0] <= w - 1 and 0 <= uv[1] <= h - 1):
        return ClickedSphere(uv.copy(), uv, float("nan"), f"({uv[0]:.0f}, {uv[1]:.0f}) is "
                             f"outside the {w}x{h} frame")
    dmax = float(max_diameter) if max_diameter else min(w, h) / 3.0
    got = None
    for d in (dmax, dmax / 2, dmax / 4):
        if d < 24 and got is not None:
            break
        got = _find(image, uv, d)
        if got.found:
            return got
    return got


def _find(image, uv, dmax: float) -> ClickedSphere:
    """`find_sphere` in one window of ``1.2 dmax`` around the click."""
    click = uv.copy()
    win = _window(image, uv, 1.2 * dmax)
    crop = win.crop(image)
    lab = cv2.cvtColor(crop, cv2.COLOR_BGR2LAB).astype(np.float32)
    sat = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV)[..., 1]
    cu, cv_ = uv - win.offset
    yy, xx = np.mgrid[:crop.shape[0], :crop.shape[1]]
    near = (xx - cu) ** 2 + (yy - cv_) ** 2 <= SEED_PX ** 2
    s = sat[near]
    seed = np.median(lab[near][s >= np.median(s)], axis=0)
    d = lab - seed
    d[..., 0] *= 0.5
    dist = np.sqrt((d * d).sum(axis=2))
    iu, iv = int(round(cu)), int(round(cv_))
    region = _region_at(dist, iu, iv, dmax)
    if region is None:
        return ClickedSphere(click, uv, float("nan"), "no region of the clicked colour stands "
                             "out from its surroundings")
    region = _grow_shaded(cv2.cvtColor(crop, cv2.COLOR_BGR2HSV), region, near)
    region = _fill_holes(region)
    k = max(3, int(0.1 * np.sqrt(cv2.countNonZero(region))) | 1)
    opened = cv2.morphologyEx(region, cv2.MORPH_OPEN,
                              cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    if opened[iv, iu]:
        n, labels = cv2.connectedComponents(opened, connectivity=8)
        region = (labels == labels[iv, iu]).astype(np.uint8) * 255
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return ClickedSphere(click, uv, float("nan"), "no region of the clicked colour")
    c = max(contours, key=cv2.contourArea)
    pts = c.reshape(-1, 2).astype(np.float64)
    if len(pts) < 8:
        return ClickedSphere(click, uv, float("nan"), "the clicked region is a few pixels")
    try:
        centre, r, _, _ = fit_circle_consensus(pts, tol=1.0)
    except ValueError:
        (cx, cy), r = cv2.minEnclosingCircle(pts.astype(np.float32))
        centre = np.array([cx, cy])
    r = float(r) + 0.5  # outline pixels are half a pixel inside the edge
    centre = np.asarray(centre, float) + win.offset
    if not np.isfinite(r) or r < 2 or 2 * r > 2.4 * dmax:
        return ClickedSphere(click, uv, float("nan"), "no sphere-sized region at the click")
    if np.hypot(*(centre - uv)) > max(3.0, r):
        return ClickedSphere(click, centre, r, f"the fitted circle's centre ({centre[0]:.0f}, "
                             f"{centre[1]:.0f}) is not at the click")
    return ClickedSphere(click, centre, r)


def _region_at(dist: np.ndarray, iu: int, iv: int, dmax: float, rounds: int = 5):
    """The like-the-click region at ``(iu, iv)`` by repeated Otsu thresholds (module docstring)."""
    from skimage.filters import threshold_otsu

    h, w = dist.shape
    sel = np.ones(dist.shape, bool)
    max_area = np.pi * (1.2 * dmax) ** 2
    for _ in range(rounds):
        vals = dist[sel]
        if vals.size < 16 or float(vals.max() - vals.min()) < 1e-3:
            return None
        like = (dist <= threshold_otsu(vals)).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(like, connectivity=8)
        k = labels[iv, iu]
        if k == 0:  # the click itself is unlike its neighbours (a highlight): the nearest region
            ys, xs = np.nonzero(labels)
            if not len(xs):
                return None
            j = int(np.argmin((xs - iu) ** 2 + (ys - iv) ** 2))
            k = labels[ys[j], xs[j]]
        x, y, bw, bh, area = stats[k]
        touches = x == 0 or y == 0 or x + bw >= w or y + bh >= h
        if not touches and area <= max_area:
            return (labels == k).astype(np.uint8) * 255
        sel = like.astype(bool)
    return None


def _grow_shaded(hsv: np.ndarray, region: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Grow the lit region into the sphere's shaded side: same hue, lower S and V.

    Shading darkens the paint but keeps its hue. Pixels within `HUE_TOL` of
    the click's hue, with at least half its saturation and a quarter of its
    value, connected to the region, join it; unless that runs on to more than
    1.6 times the region's size (a surface of that hue), when the region is
    kept as it was.
    """
    s = hsv[near]
    seed = s[s[:, 1] >= np.median(s[:, 1])]
    h0 = int(np.median(seed[:, 0]))
    s0, v0 = float(np.median(seed[:, 1])), float(np.median(seed[:, 2]))
    dh = np.abs(((hsv[..., 0].astype(np.int16) - h0 + 90) % 180) - 90)
    weak = ((dh <= HUE_TOL) & (hsv[..., 1] >= 0.5 * s0) & (hsv[..., 2] >= 0.25 * v0)).astype(np.uint8)
    weak |= region > 0
    n, labels = cv2.connectedComponents(weak, connectivity=8)
    ids = np.unique(labels[region > 0])
    grown = np.isin(labels, ids[ids > 0])
    if grown.sum() > 1.6 ** 2 * max(int((region > 0).sum()), 1):
        return region
    return grown.astype(np.uint8) * 255


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    """Fill the holes of a binary mask (what the border cannot reach)."""
    h, w = mask.shape
    pad = np.zeros((h + 2, w + 2), np.uint8)
    pad[1:-1, 1:-1] = mask
    flood = pad.copy()
    ff = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(flood, ff, (0, 0), 255)
    return (pad | cv2.bitwise_not(flood))[1:-1, 1:-1]
