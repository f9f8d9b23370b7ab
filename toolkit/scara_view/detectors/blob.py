"""Blobs on a colour-likelihood image (scikit-image), refined at full scale.

1. The search window is reduced by ``scale`` (``cv2.INTER_AREA``) and turned
   into the marker's colour likelihood (`colour.ColourModel`, Eq. 17).
2. ``skimage.feature.blob_log`` / ``blob_dog`` / ``blob_doh`` (``method``)
   find bright blobs there, in the boxes around the coloured pixels only
   (`colour_regions`), over the sigmas the expected marker size allows:
   radius ``r = sigma sqrt(2)`` for LoG and DoG, ``r = sigma`` for DoH, over
   ``[0.6 r_min, 1.3 r_max]`` at the reduced scale. (A full 1920x1440 frame
   takes seconds with ``blob_log``; at 1/4 scale tens of milliseconds.
   ``blob_dog``'s default sigmas miss 40 px discs: the sigmas here come from
   the marker size.)
3. Each blob is re-measured in a small full-resolution window with the
   contour detector's steps (`contour.find_candidates`: size and shape tests,
   limb-fit centre), which also gives the miss reasons. Blobs whose window
   cuts the blob (something larger than a marker) are dropped.

The scale space is the expensive step, and it is only needed to *acquire* a
marker. Once a tracker has locked on, its hint window is small (at most
`TRACK_MAX_FRACTION` of the frame; the pipeline's windows after lock are under
8 %): that window is measured directly with step 3, as the contour detector
does (coarse-to-fine when it is over 200x200 px, `search.COARSE_MIN_PIXELS`:
colour blobs found on every ``coarse``-th pixel, each measured at full
resolution around itself), and the blob search runs only on large windows
(the whole frame at acquisition, a coasting tracker's wide one).

The scale space only has to *find* a marker, since step 3 measures it at full
resolution, so it runs as coarse as the smallest marker allows: by default
the reduction brings the smallest accepted marker to a radius of
`ACQUIRE_RADIUS_PX` (1.5 px; 1/8 at 1920x1440 for 25 px markers), never
finer than 1/4 at 1920x1440. Its cost grows as the cube of the scale (pixels
times kernel length): on the simulated 1920x1440 wander session a
``blob_log`` call took 13 ms at 1/4 and takes 4.5 ms at 1/8, and the
pipeline's estimates are the same to 0.0002 px (docs/performance.md). The
sigmas are spaced logarithmically (a scale space's usual spacing: the same
relative step at every size, and fewer large, costly kernels than a linear
spacing).

One frame's searches are kept for the frame (`FrameState`): the pipeline
asks again for the markers its windows missed, over the whole frame, and a
second time when the first retry placed another marker; the reduced frame,
the blobs and their full-resolution measurements of that frame are reused,
not computed again. A blob whose measurement window lies inside one measured
already (a second peak on a marker or a leaf beside it) takes that window's
measurement, which saw everything in its own: with leaves in view a
whole-frame search finds many blobs on them, and most of the search's time
is their measurement.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import numpy as np
from skimage.feature import blob_dog, blob_doh, blob_log

from .base import (
    NO_COLOUR,
    REJECTED_SHAPE,
    REJECTED_SIZE,
    Detector,
    KnownBlob,
    MarkerObservation,
    SearchHint,
)
from .candidates import known_candidate
from .colour import NEGLIGIBLE, ColourModel, Window, search_window, to_hsv
from .contour import (
    Candidate,
    drop_out_of_view,
    find_candidates,
    image_scale,
    observation,
    within_size,
)
from .search import COARSE_MIN_PIXELS, FrameCache, coarse_to_fine, on_known, windowed_search
from .sizes import detector_diameters, union

METHODS = ("log", "dog", "doh")
DEFAULT_THRESHOLD = {"log": 0.1, "dog": 0.1, "doh": 0.005}
_REASON_RANK = {NO_COLOUR: 0, REJECTED_SIZE: 1, REJECTED_SHAPE: 2}

#: Windows up to this share of the frame's area (a locked marker's) skip the scale space.
TRACK_MAX_FRACTION = 0.15
#: Default reduction: the smallest accepted marker's radius in the reduced image, pixels.
ACQUIRE_RADIUS_PX = 1.5
#: The finest default reduction, at 1920x1440 (scaled with the image).
FINEST_SCALE = 0.25


def default_scale(image_size: tuple[int, int], min_diameter_px: float) -> float:
    """The blob search's default reduction, ``1 / n``, for an image and its smallest marker.

    As coarse as brings a marker of `min_diameter_px` to a radius of
    `ACQUIRE_RADIUS_PX`, never finer than `FINEST_SCALE` at 1920x1440 (about
    the same reduced size at every resolution), never an enlargement; ``n``
    is whole (rounded down) so that the reduction averages whole pixel cells.
    """
    n = max(image_scale(image_size) / FINEST_SCALE, float(min_diameter_px) / (2 * ACQUIRE_RADIUS_PX))
    return 1.0 / max(1, int(np.floor(n + 1e-9)))


class FrameState:
    """One frame's work, shared by the detect calls made on that frame.

    Holds the frame's HSV windows (`FrameCache`), its reduced windows, the
    search result of each (window, colour) and the full-resolution
    measurement of each refinement window. `is_for` tells whether a frame is
    this one (the same image array and index).
    """

    def __init__(self, frame):
        self.image = frame.image
        self.index = frame.index
        self.cache = FrameCache(frame.image)
        self.reduced: dict[tuple, tuple] = {}
        self.results: dict[tuple, tuple] = {}
        self.measured: dict[tuple, tuple] = {}

    def is_for(self, frame) -> bool:
        return frame.image is self.image and frame.index == self.index


def find_blobs(likelihood: np.ndarray, radius_px: tuple[float, float], method: str = "log",
               threshold: float | None = None, num_sigma: int = 6) -> np.ndarray:
    """Bright round blobs of a likelihood image: ``(K, 3)`` rows of ``(u, v, radius)``.

    Parameters
    ----------
    likelihood : (H, W) float ndarray
        In [0, 1].
    radius_px : (float, float)
        Smallest and largest blob radius to look for, pixels of this image.
    method : {'log', 'dog', 'doh'}
    threshold : float, optional
        Detector response threshold; default `DEFAULT_THRESHOLD` of the method.
    num_sigma : int
        Scales tried by LoG and DoH, spaced logarithmically.
    """
    if method not in METHODS:
        raise ValueError(f"unknown blob method {method!r}; valid: {', '.join(METHODS)}")
    th = DEFAULT_THRESHOLD[method] if threshold is None else float(threshold)
    k = 1.0 if method == "doh" else np.sqrt(2.0)
    smin = max(0.7, radius_px[0] / k)
    smax = max(smin * 1.01, radius_px[1] / k)
    if method == "log":
        b = blob_log(likelihood, min_sigma=smin, max_sigma=smax, num_sigma=num_sigma,
                     threshold=th, exclude_border=False, log_scale=True)
    elif method == "dog":
        b = blob_dog(likelihood, min_sigma=smin, max_sigma=smax, sigma_ratio=1.6,
                     threshold=th, exclude_border=False)
    else:
        b = blob_doh(likelihood.astype(np.float64), min_sigma=smin, max_sigma=smax,
                     num_sigma=num_sigma, threshold=th, log_scale=True)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([b[:, 1], b[:, 0], b[:, 2] * k])


class BlobDetector(Detector):
    """scikit-image blob detection on the colour likelihood, refined at full scale.

    Parameters
    ----------
    markers, image_size, camera
        See `Detector`.
    method : {'log', 'dog', 'doh'}
        scikit-image blob detector (default ``log``).
    scale : float, optional
        Reduction of the search window before blob detection, at most 1;
        default a whole 1/n, as coarse as brings the smallest accepted marker
        to a radius of 1.5 px (1/8 at 1920x1440 for 25 px markers), never
        finer than 1/4 at 1920x1440.
    threshold : float, optional
        Blob response threshold; default per method (`DEFAULT_THRESHOLD`).
    num_sigma : int
        Scales tried by LoG and DoH, spaced logarithmically.
    diameter_px : (float, float), optional
        Accepted apparent marker diameters in pixels, as the contour
        detector's (or the flat options ``min_diameter_px``, ``max_diameter_px``).
    min_diameter_px, max_diameter_px : float, optional
        The smallest and largest apparent marker diameter accepted, pixels.
    min_area : float, optional
        Smallest blob area in px^2 of the full-scale refinement; default half
        the smallest disc.
    min_circularity : float
        Smallest circularity of the full-scale refinement (1 a disc, 0.5 a 2:1
        ellipse); default 0.7.
    centre : {'limb', 'circle', 'centroid', 'ellipse', 'enclosing'}
        Sub-pixel centre method of the refinement, as the contour detector's.
    coarse : int, optional
        A tracked window larger than 200x200 px is thresholded on every
        ``coarse``-th pixel first and each colour blob in it measured at full
        resolution, as the contour detector does; default ``d_min / 6`` (at
        most 4); 1 measures the whole window at full resolution.
    """

    name = "blob"
    takes_known = True

    def __init__(self, markers, image_size, camera=None, *, method: str = "log",
                 scale: float | None = None, threshold: float | None = None,
                 num_sigma: int = 6, diameter_px=None, min_area: float | None = None,
                 min_circularity: float = 0.7, centre: str = "limb",
                 min_diameter_px: float | None = None,
                 max_diameter_px: float | None = None, coarse: int | None = None, **options):
        super().__init__(markers, image_size, camera, **options)
        if method not in METHODS:
            raise ValueError(f"unknown blob method {method!r}; valid: {', '.join(METHODS)}")
        self.method = method
        self.threshold = threshold
        self.num_sigma = int(num_sigma)
        self.diameters = detector_diameters(self.markers, self.image_size, diameter_px,
                                            min_diameter_px, max_diameter_px)
        self.diameter_px = union(self.diameters.values())
        self.scale = (default_scale(self.image_size, self.diameter_px[0]) if scale is None
                      else float(scale))
        if not 0 < self.scale <= 1:
            raise ValueError(f"scale must be in (0, 1], got {scale}")
        self.min_area = min_area
        self.min_circularity = float(min_circularity)
        self.centre = centre
        dmin = self.diameter_px[0]
        self.coarse = int(coarse) if coarse is not None else max(1, min(4, int(dmin / 6)))
        if self.coarse < 1:
            raise ValueError(f"coarse must be a whole number >= 1, got {coarse}")
        self._spec = {m.name: m for m in self.markers}
        self._model = {m.name: ColourModel.from_ranges(m.hsv_ranges) for m in self.markers}
        self._frame: FrameState | None = None

    def reset(self) -> None:
        self._frame = None

    def frame_state(self, frame) -> FrameState:
        """The `FrameState` of `frame`: the one kept when the frame is the last one seen."""
        if self._frame is None or not self._frame.is_for(frame):
            self._frame = FrameState(frame)
        return self._frame

    def detect(self, frame, hints: Mapping[str, SearchHint] | None = None,
               markers: Sequence[str] | None = None,
               known: Sequence[KnownBlob] = ()) -> dict[str, MarkerObservation]:
        """See `Detector.detect`; a scale-space blob on a `known` blob is not measured,
        the known blob is a candidate at its known place instead, ranked last."""
        state = self.frame_state(frame)
        told = tuple((k.name, float(k.uv[0]), float(k.uv[1]), float(k.radius)) for k in known)

        def search(win, spec):
            key = (win.x0, win.y0, win.x1, win.y1, spec.hsv_array().tobytes(), told)
            if key not in state.results:
                w, h = self.image_size
                if win.shape[0] * win.shape[1] <= TRACK_MAX_FRACTION * w * h:
                    got = self._track(frame.image, state.cache, win, spec)
                else:
                    got = self._search(frame.image, state, win, spec.name, known)
                state.results[key] = got
            return state.results[key]

        return windowed_search(
            self, hints, markers, search,
            lambda name, got: observation(name, *within_size(got[0], got[1], self.diameters[name]),
                                          blobs=got[2].copy()))

    def _track(self, image, cache, win: Window, spec):
        """A small window (a locked marker's): the full-scale measurement alone, no scale
        space; coarse-to-fine when it is larger than 200x200 px, as the contour detector's."""
        if self.coarse > 1 and win.shape[0] * win.shape[1] > COARSE_MIN_PIXELS:
            got, why = coarse_to_fine(cache, win, spec.hsv_ranges, self.coarse, self.diameter_px,
                                      self.min_area,
                                      lambda sub: self._measure(image, cache, sub, spec))
        else:
            got, why = self._measure(image, cache, win, spec)
        got, why = drop_out_of_view(got, why, self.camera)
        blobs = np.array([[c.uv[0], c.uv[1], c.radius] for c in got], float).reshape(-1, 3)
        return got, why, blobs

    def _measure(self, image, cache, win: Window, spec):
        """The contour detector's full-resolution measurement of one window."""
        h, w = image.shape[:2]
        return find_candidates(
            cache.hsv(win), spec.hsv_ranges, win.offset, diameter_px=self.diameter_px,
            min_area=self.min_area, min_circularity=self.min_circularity, centre=self.centre,
            image=image, interior_edges=win.interior_edges((w, h)), camera=self.camera)

    def _refine(self, image, state: FrameState, spec, u, v, radius):
        """Contour measurement in a window of `radius` (+4 px) around a blob (or in a
        window of this frame, measured already, that holds that one)."""
        h, w = image.shape[:2]
        sub, _ = search_window(SearchHint(np.array([u, v]), radius), (w, h), pad=4)
        colour = spec.hsv_array().tobytes()
        key = next((k for k in state.measured if k[4] == colour and k[0] <= sub.x0
                    and k[1] <= sub.y0 and k[2] >= sub.x1 and k[3] >= sub.y1),
                   (sub.x0, sub.y0, sub.x1, sub.y1, colour))
        if key not in state.measured:
            state.measured[key] = find_candidates(
                state.cache.hsv(sub), spec.hsv_ranges, sub.offset, diameter_px=self.diameter_px,
                min_area=self.min_area, min_circularity=self.min_circularity,
                centre=self.centre, image=image, interior_edges=sub.interior_edges((w, h)),
                camera=self.camera)
        got, why = state.measured[key]
        got = [c for c in got if np.hypot(u - c.uv[0], v - c.uv[1]) <= max(radius, c.radius)]
        if not got and not why:
            why = f"{REJECTED_SIZE}: no marker-sized blob at ({u:.0f}, {v:.0f})"
        return got, why

    def _reduced(self, image, win: Window, reduced: dict):
        """HSV of the window reduced by `scale`, and the reduction factors along x and y
        (kept in `reduced`, by window).

        At a scale of 1/n (the default's) the window is first made a whole number of
        n x n cells, grown into the image (or, at its border, trimmed by less than n
        pixels): ``cv2.INTER_AREA`` then averages whole cells, 3-4x faster than at a
        fractional factor.
        """
        key = (win.x0, win.y0, win.x1, win.y1)
        if key not in reduced:
            s = self.scale
            n = round(1.0 / s)
            if s < 1 and abs(n * s - 1.0) < 1e-9:
                h, w = image.shape[:2]
                win = Window(win.x0, win.y0, _whole_cells(win.x0, win.x1, n, w),
                             _whole_cells(win.y0, win.y1, n, h))
            crop = win.crop(image)
            if s < 1:
                size = (max(1, round(crop.shape[1] * s)), max(1, round(crop.shape[0] * s)))
                small = cv2.resize(crop, size, interpolation=cv2.INTER_AREA)
                sx, sy = crop.shape[1] / size[0], crop.shape[0] / size[1]
            else:
                small, sx, sy = crop, 1.0, 1.0
            reduced[key] = (to_hsv(small), sx, sy)
        return reduced[key]

    def _search(self, image, state: FrameState, win: Window, name, known=()):
        """The scale space on a large window, each blob measured at full resolution."""
        spec = self._spec[name]
        hsv_small, sx, sy = self._reduced(image, win, state.reduced)
        lik = self._model[name].weight(hsv_small)
        dmin, dmax = self.diameter_px
        none = np.empty((0, 3))
        if lik.max(initial=0.0) < NEGLIGIBLE:
            return [], f"{NO_COLOUR}: no pixel reached colour likelihood {NEGLIGIBLE}", none
        rmin, rmax = 0.6 * dmin / 2 / sx, 1.3 * dmax / 2 / sx
        found = [find_blobs(lik[y0:y1, x0:x1], (rmin, max(r, rmin)), self.method,
                            self.threshold, self.num_sigma) + (x0, y0, 0)
                 for x0, y0, x1, y1, r in colour_regions(lik, rmax)]
        found = np.concatenate(found) if found else np.empty((0, 3))
        # Back to raw pixels: a reduced pixel's centre is at (i + 0.5) * s - 0.5.
        blobs = np.column_stack([win.x0 + (found[:, 0] + 0.5) * sx - 0.5,
                                 win.y0 + (found[:, 1] + 0.5) * sy - 0.5, found[:, 2] * sx])
        if not len(blobs):
            area = float((lik >= NEGLIGIBLE).sum()) * sx * sy
            small_area = 0.5 * np.pi * (dmin / 2) ** 2 if self.min_area is None else self.min_area
            if area < small_area:
                why = f"{REJECTED_SIZE}: colour area {area:.0f} px^2 < {small_area:.0f}, no blob"
            elif area > 1.2 * np.pi * (dmax / 2) ** 2:
                why = f"{REJECTED_SIZE}: colour area {area:.0f} px^2, no blob {dmax:.0f} px or less"
            else:
                why = f"{REJECTED_SHAPE}: colour area {area:.0f} px^2 but no round blob"
            return [], why, blobs
        cands: list[Candidate] = []
        reasons = []
        hit: list[KnownBlob] = []
        # Largest first: a smaller blob inside a marker measured already (the scale space's
        # second peak on a shaded sphere) is that marker, and is not measured again.
        for u, v, r in blobs[np.argsort(-blobs[:, 2], kind="stable")]:
            if on_known((u, v), known, hit):
                continue
            if any(np.hypot(u - c.uv[0], v - c.uv[1]) < c.radius for c in cands):
                continue
            got, why = self._refine(image, state, spec, u, v, max(2.0 * r, dmin))
            if not got and why.startswith(REJECTED_SIZE) and "window" in why:
                got, why = self._refine(image, state, spec, u, v, dmax / 2 + 4)
            cands.extend(got)
            if why:
                reasons.append(why)
        # A known blob is a candidate at its known place, unmeasured, ranked last.
        last = [known_candidate(k) for k in hit]
        cands, why = drop_out_of_view(_dedupe(cands) + last, "", self.camera)
        if cands:
            return cands, "", blobs
        if why:
            return [], why, blobs
        reasons.sort(key=lambda r: -_REASON_RANK.get(r.split(":", 1)[0], 0))
        return [], reasons[0], blobs


def colour_regions(likelihood: np.ndarray, max_radius: float,
                   whole_above: float = 0.5) -> list[tuple[int, int, int, int, float]]:
    """Boxes around the pixels of some colour likelihood, each with the largest blob radius
    it can hold: ``(x0, y0, x1, y1, radius)``.

    Outside the coloured pixels the likelihood is nil and no bright blob can
    be centred there, so the scale space is needed only around them. A blob
    is no larger than the coloured patch it comes from: a patch of area A
    holds blobs up to ``1.5 sqrt(A / pi) + 1`` (at most `max_radius`). Each
    patch's box is padded by three of those radii (a LoG's reach is four
    sigmas, sigma = r / sqrt 2), overlapping boxes are merged (the larger
    radius kept). When the boxes cover more than `whole_above` of the image,
    the image is one box with `max_radius`.
    """
    h, w = likelihood.shape
    mask = (likelihood >= NEGLIGIBLE).astype(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    boxes = []
    for x, y, bw, bh, area in stats[1:n]:
        r = min(max_radius, 1.5 * np.sqrt(area / np.pi) + 1.0)
        pad = int(np.ceil(3.0 * r)) + 2
        boxes.append([max(0, x - pad), max(0, y - pad), min(w, x + bw + pad), min(h, y + bh + pad),
                      r])
    merged = True
    while merged and len(boxes) > 1:
        merged = False
        out: list[list] = []
        for b in boxes:
            for o in out:
                if b[0] < o[2] and o[0] < b[2] and b[1] < o[3] and o[1] < b[3]:
                    o[:] = [min(o[0], b[0]), min(o[1], b[1]), max(o[2], b[2]), max(o[3], b[3]),
                            max(o[4], b[4])]
                    merged = True
                    break
            else:
                out.append(b)
        boxes = out
    if sum((b[2] - b[0]) * (b[3] - b[1]) for b in boxes) > whole_above * w * h:
        return [(0, 0, w, h, float(max_radius))]
    return [(int(b[0]), int(b[1]), int(b[2]), int(b[3]), float(b[4])) for b in boxes]


def _whole_cells(lo: int, hi: int, n: int, end: int) -> int:
    """The end of ``[lo, hi)`` moved to a whole number of `n`-pixel cells: out while within
    ``end``, else in; `hi` when the span is less than one cell."""
    grown = lo + -(-(hi - lo) // n) * n
    if grown <= end:
        return grown
    return lo + (hi - lo) // n * n if hi - lo >= n else hi


def _dedupe(cands: list[Candidate]) -> list[Candidate]:
    """Best first; a candidate within half a radius of a better one is the same blob."""
    out: list[Candidate] = []
    for c in sorted(cands, key=lambda c: -c.score):
        if all(np.hypot(*(c.uv - o.uv)) > 0.5 * max(c.radius, o.radius) for o in out):
            out.append(c)
    return out
