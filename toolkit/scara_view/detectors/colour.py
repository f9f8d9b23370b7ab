"""Marker colours: HSV masks, a soft colour likelihood, and search windows.

A marker's colour is a list of OpenCV HSV boxes ``[low, high]`` (H 0-179,
S and V 0-255); a pixel has the colour when it lies in any box. Red wraps hue,
so it takes two boxes (``[0, 10]`` and ``[170, 179]``).

Hard test -- `hsv_mask`: ``cv2.inRange`` per box, OR-ed.

Soft test -- `ColourModel`: the paper's Eq. 17 with mean and spread taken
from the box,

    w = exp(-((H - mu_H) / s_H)^2 / 2) * exp(-((S - mu_S) / s_S)^2 / 2) * exp(-((V - mu_V) / s_V)^2 / 2)

where ``mu`` is the box centre and ``s = half_width / sqrt(2 ln 10)``, so that
``w = 0.1`` (the paper's "negligible" level) exactly at a box edge in one
channel. The hue distance is circular (period 180), and boxes that touch
across the wrap (red) are merged into one hue interval first, so pure red
(H = 0) sits at the centre rather than at the edge of two boxes. A channel
whose box reaches the end of its scale (S or V up to 255, the usual "at
least this saturated") is one-sided: ``w = 1`` from ``mu`` to the end. That
departs from the plain Gaussian, which would down-weight the most saturated
pixels.

Windows -- `search_window`: the pixel rectangle a `SearchHint` asks for,
clipped to the image; ``None`` with a reason when it lies wholly outside the
image or the fisheye circle (`CameraModel.valid_mask_radius`). Detectors
convert only the window to HSV.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .base import OUTSIDE_VIEW, SearchHint

HUE_PERIOD = 180
NEGLIGIBLE = 0.1  # the paper's weight below which a pixel does not count
_EDGE_Z = np.sqrt(2.0 * np.log(1.0 / NEGLIGIBLE))  # w(edge) = NEGLIGIBLE


def as_ranges(hsv_ranges) -> np.ndarray:
    """HSV boxes as an ``(R, 2, 3)`` int array (``[low, high]`` per box)."""
    arr = np.asarray(hsv_ranges, dtype=np.int64).reshape(-1, 2, 3)
    if arr.size == 0:
        raise ValueError("hsv_ranges is empty; give at least one [low, high] HSV box")
    return arr


def hsv_mask(hsv: np.ndarray, hsv_ranges) -> np.ndarray:
    """Binary mask (uint8 0/255) of the pixels of `hsv` inside any of the boxes.

    Parameters
    ----------
    hsv : (H, W, 3) uint8 ndarray
        OpenCV HSV image (``cv2.COLOR_BGR2HSV``).
    hsv_ranges : array_like, (R, 2, 3)
        ``[low, high]`` boxes.
    """
    boxes = as_ranges(hsv_ranges).astype(np.uint8)
    mask = cv2.inRange(hsv, boxes[0, 0], boxes[0, 1])
    for lo, hi in boxes[1:]:
        mask |= cv2.inRange(hsv, lo, hi)
    return mask


def relaxed_ranges(hsv_ranges, s_factor: float = 0.7, v_factor: float = 0.3) -> np.ndarray:
    """The boxes with their S and V lower bounds scaled down (hue unchanged)."""
    boxes = as_ranges(hsv_ranges).copy()
    boxes[:, 0, 1] = np.floor(boxes[:, 0, 1] * s_factor)
    boxes[:, 0, 2] = np.floor(boxes[:, 0, 2] * v_factor)
    return boxes


def hysteresis_mask(hsv: np.ndarray, hsv_ranges, s_factor: float = 0.7,
                    v_factor: float = 0.3, strong: np.ndarray | None = None) -> np.ndarray:
    """Colour mask grown into the marker's shaded parts (hysteresis thresholding).

    A pixel is kept when it passes the boxes (*strong*), or when it passes the
    boxes with S and V lower bounds scaled by `s_factor`, `v_factor` (*weak*)
    and is connected (8-neighbourhood) to a strong pixel through weak pixels.
    Shading scales a painted sphere's V but keeps its hue and saturation, so
    the dark underside, which fails V, is recovered without admitting the
    dull background.

    Parameters
    ----------
    hsv : (H, W, 3) uint8 ndarray
    hsv_ranges : array_like, (R, 2, 3)
    s_factor, v_factor : float
        Factors on the lower S and V bounds of the weak test (1 = no growth).
    strong : (H, W) uint8 ndarray, optional
        Seed pixels to grow from, instead of the pixels passing the boxes.

    Returns
    -------
    (H, W) uint8 ndarray, 0 or 255
    """
    if strong is None:
        strong = hsv_mask(hsv, hsv_ranges)
    if s_factor >= 1 and v_factor >= 1:
        return strong
    weak = hsv_mask(hsv, relaxed_ranges(hsv_ranges, s_factor, v_factor)) | strong
    n, labels = cv2.connectedComponents(weak, connectivity=8)
    if n <= 1:
        return strong
    keep = np.zeros(n, np.uint8)
    keep[labels[strong > 0]] = 255
    keep[0] = 0
    return keep[labels]


def _merge_hue(boxes: np.ndarray) -> list[np.ndarray]:
    """Merge boxes whose hue intervals overlap or touch, also across the wrap.

    Returns float boxes whose hue interval may run past 179 (``[170, 190]``).
    S and V of merged boxes are their union.
    """
    order = sorted((b.astype(float) for b in boxes), key=lambda b: b[0, 0])
    merged: list[np.ndarray] = []
    for b in order:
        if merged and b[0, 0] <= merged[-1][1, 0] + 1:
            m = merged[-1]
            m[0] = np.minimum(m[0], b[0])
            m[1] = np.maximum(m[1], b[1])
            m[0, 0] = min(m[0, 0], b[0, 0])
        else:
            merged.append(b.copy())
    if len(merged) > 1 and merged[0][0, 0] <= 0 and merged[-1][1, 0] >= HUE_PERIOD - 1:
        first, last = merged.pop(0), merged.pop()
        box = np.empty((2, 3))
        box[0] = np.minimum(first[0], last[0])
        box[1] = np.maximum(first[1], last[1])
        box[0, 0] = last[0, 0]
        box[1, 0] = first[1, 0] + HUE_PERIOD
        merged.append(box)
    return merged


def _channel_z(x, ch: int, mu, sg, flat_high, flat_low) -> np.ndarray:
    """Standardized distance of channel `ch` values `x` from one box's centre.

    Hue (channel 0) is circular; a channel flat above (below) the centre counts
    no distance there.
    """
    d = x - np.float32(mu[ch])
    if ch == 0:
        d = (d + HUE_PERIOD / 2) % HUE_PERIOD - HUE_PERIOD / 2
    if flat_high[ch]:
        d = np.minimum(d, 0)
    if flat_low[ch]:
        d = np.maximum(d, 0)
    return d / np.float32(sg[ch])


@dataclass(frozen=True)
class ColourModel:
    """Per-box Gaussian colour model built from HSV boxes (see the module docstring).

    Attributes
    ----------
    mu, sigma : (R, 3) ndarray
        Centre and spread of each (merged) box in H, S, V.
    flat_high, flat_low : (R, 3) bool ndarray
        Channels where the weight stays 1 above (below) ``mu``.
    """

    mu: np.ndarray
    sigma: np.ndarray
    flat_high: np.ndarray
    flat_low: np.ndarray

    @classmethod
    def from_ranges(cls, hsv_ranges) -> ColourModel:
        boxes = _merge_hue(as_ranges(hsv_ranges))
        lo = np.array([b[0] for b in boxes])
        hi = np.array([b[1] for b in boxes])
        mu = 0.5 * (lo + hi)
        sigma = np.maximum(0.5 * (hi - lo), 0.5) / _EDGE_Z
        top = np.array([HUE_PERIOD - 1, 255, 255])
        flat_high = hi >= top
        flat_low = lo <= 0
        # Hue is circular: it has no end, except when a box covers every hue.
        full_hue = (hi[:, 0] - lo[:, 0]) >= HUE_PERIOD - 1
        flat_high[:, 0] = full_hue
        flat_low[:, 0] = full_hue
        return cls(mu, sigma, flat_high, flat_low)

    def weight(self, hsv: np.ndarray) -> np.ndarray:
        """Colour likelihood ``w`` in [0, 1] of HSV values (Eq. 17), max over boxes.

        Parameters
        ----------
        hsv : (..., 3) array_like
            OpenCV HSV values (uint8 images or float samples).

        Returns
        -------
        (...) float32 ndarray
        """
        if isinstance(hsv, np.ndarray) and hsv.dtype == np.uint8:
            return self._weight_u8(hsv)
        x = np.asarray(hsv, dtype=np.float32)
        best = None
        for mu, sg, fh, fl in zip(self.mu, self.sigma, self.flat_high, self.flat_low,
                                  strict=True):
            expo = np.zeros(x.shape[:-1], np.float32)
            for ch in range(3):
                z = _channel_z(x[..., ch], ch, mu, sg, fh, fl)
                expo += z * z
            w = np.exp(-0.5 * expo)
            best = w if best is None else np.maximum(best, w)
        return best

    def _weight_u8(self, hsv: np.ndarray) -> np.ndarray:
        """`weight` of a uint8 image by table look-up: the Gaussian of a sum of squares is the
        product of one Gaussian per channel, and a channel has only 256 values."""
        tables = self._tables()
        h, s_, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        best = None
        for th, ts, tv in tables:
            w = th[h]
            w *= ts[s_]
            w *= tv[v]
            best = w if best is None else np.maximum(best, w, out=best)
        return best

    def _tables(self):
        cached = self.__dict__.get("_lut")
        if cached is None:
            values = np.arange(256, dtype=np.float32)
            cached = []
            for mu, sg, fh, fl in zip(self.mu, self.sigma, self.flat_high, self.flat_low,
                                      strict=True):
                per_channel = []
                for ch in range(3):
                    z = _channel_z(values, ch, mu, sg, fh, fl)
                    per_channel.append(np.exp(-0.5 * z * z).astype(np.float32))
                cached.append(tuple(per_channel))
            object.__setattr__(self, "_lut", cached)  # a frozen dataclass: cache by hand
        return cached


def colour_likelihood(hsv: np.ndarray, hsv_ranges) -> np.ndarray:
    """Per-pixel colour likelihood image (float32 in [0, 1]) of an HSV image."""
    return ColourModel.from_ranges(hsv_ranges).weight(hsv)


def to_hsv(bgr: np.ndarray) -> np.ndarray:
    """OpenCV HSV (H 0-179) of a BGR uint8 image or of ``(N, 3)`` BGR samples."""
    bgr = np.ascontiguousarray(bgr, dtype=np.uint8)
    if bgr.ndim == 2:
        return cv2.cvtColor(bgr[:, None, :], cv2.COLOR_BGR2HSV)[:, 0, :]
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)


# -- search windows ----------------------------------------------------------
@dataclass(frozen=True)
class Window:
    """A pixel rectangle ``[x0, x1) x [y0, y1)`` of the raw image (columns, rows)."""

    x0: int
    y0: int
    x1: int
    y1: int

    @classmethod
    def full(cls, image_size: tuple[int, int]) -> Window:
        return cls(0, 0, int(image_size[0]), int(image_size[1]))

    @property
    def offset(self) -> np.ndarray:
        """``(u, v)`` of the window's top-left pixel: add it to window pixels."""
        return np.array([self.x0, self.y0], dtype=np.float64)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.y1 - self.y0, self.x1 - self.x0)

    def interior_edges(self, image_size: tuple[int, int]) -> tuple[bool, bool, bool, bool]:
        """Which edges (left, top, right, bottom) lie inside the image, not on its border."""
        return (self.x0 > 0, self.y0 > 0, self.x1 < image_size[0], self.y1 < image_size[1])

    def crop(self, image: np.ndarray) -> np.ndarray:
        """The window's view of `image` (no copy)."""
        return image[self.y0:self.y1, self.x0:self.x1]

    def contains(self, uv) -> np.ndarray:
        """True where raw pixels ``(N, 2)`` lie inside the window."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return ((uv[:, 0] >= self.x0 - 0.5) & (uv[:, 0] < self.x1 - 0.5)
                & (uv[:, 1] >= self.y0 - 0.5) & (uv[:, 1] < self.y1 - 0.5))


def search_window(hint: SearchHint | None, image_size: tuple[int, int], camera=None,
                  pad: float = 0.0) -> tuple[Window | None, str]:
    """The window a hint asks to search, clipped to the image.

    Parameters
    ----------
    hint : SearchHint or None
        Centre and radius (pixels); None asks for the whole frame.
    image_size : (int, int)
        ``(width, height)``.
    camera : CameraModel, optional
        When it has a fisheye circle, a window wholly outside it is out of view.
    pad : float
        Widen the window by this many pixels beyond the hint's radius (e.g. the
        largest marker radius, so that a marker centred on the hint's circle
        is seen whole).

    Returns
    -------
    window : Window or None
        None when nothing of the window can be seen.
    reason : str
        ``""``, or ``"outside-view: ..."`` when `window` is None.
    """
    w, h = int(image_size[0]), int(image_size[1])
    if hint is None:
        return Window.full((w, h)), ""
    uv = np.asarray(hint.uv, dtype=np.float64).ravel()
    r = float(hint.radius) + float(pad)
    if uv.size != 2 or not np.isfinite(uv).all() or not np.isfinite(r) or hint.radius <= 0:
        raise ValueError(f"a SearchHint needs a finite uv (2,) and a positive radius, got "
                         f"uv={hint.uv!r}, radius={hint.radius!r}")
    x0 = max(0, int(np.floor(uv[0] - r)))
    y0 = max(0, int(np.floor(uv[1] - r)))
    x1 = min(w, int(np.ceil(uv[0] + r)) + 1)
    y1 = min(h, int(np.ceil(uv[1] + r)) + 1)
    where = f"window ({uv[0]:.0f}, {uv[1]:.0f}) +-{r:.0f} px"
    if x0 >= x1 or y0 >= y1:
        return None, f"{OUTSIDE_VIEW}: {where} is outside the {w}x{h} image"
    circle = camera.valid_mask_radius() if camera is not None else None
    if circle is not None:
        cx, cy = camera.K[0, 2], camera.K[1, 2]
        nx = np.clip(cx, x0 - 0.5, x1 - 0.5)
        ny = np.clip(cy, y0 - 0.5, y1 - 0.5)
        if np.hypot(nx - cx, ny - cy) > circle:
            return None, (f"{OUTSIDE_VIEW}: {where} is outside the fisheye circle "
                          f"(radius {circle:.0f} px)")
    return Window(x0, y0, x1, y1), ""
