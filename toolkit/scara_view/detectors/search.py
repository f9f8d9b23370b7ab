"""Where a detector looks: the search windows of a frame, coarse-to-fine for large ones.

`windowed_search` runs a detector's measurement once per (window, colour);
`coarse_boxes` finds colour blobs on every ``step``-th pixel of a large window
(the whole frame, at acquisition) so that each is measured at full resolution
only around itself (`coarse_to_fine`; `drop_known` leaves out those the
caller knows); `FrameCache` keeps one frame's conversions for its windows.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from .base import (
    NO_COLOUR,
    REJECTED_SHAPE,
    REJECTED_SIZE,
    Detector,
    KnownBlob,
    MarkerObservation,
)
from .candidates import GROW_PAD, known_candidate
from .colour import Window, hsv_mask, search_window, to_hsv


class FrameCache:
    """HSV windows and masks of one frame, shared by markers that search alike."""

    def __init__(self, image: np.ndarray):
        self.image = image
        self._hsv: dict[tuple, np.ndarray] = {}
        self._full: np.ndarray | None = None

    def coarse(self, win: Window, step: int) -> np.ndarray:
        """`coarse_hsv` of a window, once per frame."""
        key = ("coarse", win.x0, win.y0, win.x1, win.y1, step)
        if key not in self._hsv:
            self._hsv[key] = coarse_hsv(win.crop(self.image), step)
        return self._hsv[key]

    def hsv(self, win: Window) -> np.ndarray:
        h, w = self.image.shape[:2]
        if self._full is not None:
            return win.crop(self._full)
        key = (win.x0, win.y0, win.x1, win.y1)
        if key not in self._hsv:
            hsv = to_hsv(win.crop(self.image))
            if win.shape == (h, w):
                self._full = hsv
            self._hsv[key] = hsv
        return self._hsv[key]


#: Windows larger than this (pixels) are searched coarse-to-fine: the whole frame at acquisition,
#: and a tracked marker's window at 1920x1440 (up to ~380 px square), where the colour conversion,
#: mask and morphology of the whole window cost as much as the marker's measurement.
COARSE_MIN_PIXELS = 200 * 200


def coarse_hsv(bgr: np.ndarray, step: int) -> np.ndarray:
    """HSV of every `step`-th pixel of every `step`-th row (``cv2.resize`` nearest:
    far cheaper than a strided numpy copy)."""
    h, w = bgr.shape[:2]
    small = cv2.resize(bgr, (max(1, w // step), max(1, h // step)),
                       interpolation=cv2.INTER_NEAREST)
    return to_hsv(small)


def coarse_boxes(hsv_small: np.ndarray, hsv_ranges, step: int, diameter_px, min_area=None
                 ) -> tuple[list[tuple[int, int, int, int]], str]:
    """Bounding boxes (window pixels, ``x0, y0, x1, y1``) of colour blobs, found subsampled.

    `hsv_small` is `coarse_hsv` of the window; it is thresholded, and blobs
    smaller than a quarter of the smallest marker (at that scale) are
    speckle. About ``step^2`` times cheaper than the full-resolution mask;
    each box is then measured at full resolution.

    Returns the boxes and, when there are none, the miss reason.
    """
    mask = hsv_mask(hsv_small, hsv_ranges)
    n_raw = cv2.countNonZero(mask)
    if n_raw == 0:
        return [], f"{NO_COLOUR}: no pixel passed the HSV test"
    if min_area is None:
        min_area = 0.5 * np.pi * (diameter_px[0] / 2) ** 2
    least = max(1.0, 0.25 * min_area / (step * step))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    boxes = []
    for c in contours:
        if cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True) + 1 >= least:
            x, y, w, h = cv2.boundingRect(c)
            boxes.append((x * step, y * step, (x + w) * step, (y + h) * step))
    if not boxes:
        return [], (f"{REJECTED_SIZE}: only speckle ({n_raw * step * step} px) passed the "
                    f"HSV test, no blob of {min_area:.0f} px^2")
    return boxes, ""


#: `coarse_to_fine` measures blobs up to this many times the largest marker across when asked
#: for merged blobs (``large=True``): a marker merged with a tomato or a leaf.
MERGED_MAX_SIZE = 5.0


def coarse_to_fine(cache: FrameCache, win: Window, hsv_ranges, step: int, diameter_px,
                   min_area, measure, known: Sequence[KnownBlob] = (), large: bool = False
                   ) -> tuple[list, str]:
    """Measure a large window blob by blob: colour blobs found on every `step`-th pixel
    (`coarse_boxes`), each measured at full resolution in a window around it.

    That window holds the blob's regrowth box (`candidates.GROW_PAD`) whole, so a
    blob is judged as in a whole-frame measurement: one whose regrowth runs on
    into a touching thing of its colour is regrown less, not cut at the window's
    edge. A blob on a `known` one is not measured: it is a candidate at the
    known place, ranked last.

    Parameters
    ----------
    cache : FrameCache
        The frame's (for `FrameCache.coarse`).
    win : Window
        The large window.
    hsv_ranges, step, diameter_px, min_area
        As `coarse_boxes` takes them.
    measure : callable
        ``measure(sub_window) -> (candidates, reason)``, the full-resolution measurement.
    known : sequence of KnownBlob
        Blobs the caller has located (`drop_known`).
    large : bool
        Also measure blobs up to `MERGED_MAX_SIZE` times the largest marker
        across (the measurement turns them away as a whole, but a marker
        merged with something of its colour may be separated from them).

    Returns
    -------
    The candidates (best first) and, when there are none, the miss reason
    (the most telling of the blobs': shape before size before colour).
    A blob whose coarse box is more than twice the largest marker across is not
    measured (unless `large`).
    """
    boxes, why = coarse_boxes(cache.coarse(win, step), hsv_ranges, step, diameter_px, min_area)
    if not boxes:
        return [], why
    boxes, hit = drop_known(boxes, win.offset, known)
    last = [known_candidate(k) for k in hit]
    cands: list = []
    reasons = []
    dmax = diameter_px[1]
    if large:  # blobs apart at the coarse scale may touch at full resolution: measure them together
        boxes = join_near(boxes, lambda size: _pad(step, size), MERGED_MAX_SIZE * dmax)
    for x0, y0, x1, y1 in boxes:
        size = max(x1 - x0, y1 - y0)
        if size > (MERGED_MAX_SIZE if large else 2.0) * dmax:
            reasons.append(f"{REJECTED_SIZE}: a blob {x1 - x0}x{y1 - y0} px, larger than "
                           f"{dmax:.0f} px")
            continue
        # The box is within `step` px of the blob; the regrowth reaches GROW_PAD beyond it.
        pad = _pad(step, size)
        sub = Window(max(win.x0, win.x0 + x0 - pad), max(win.y0, win.y0 + y0 - pad),
                     min(win.x1, win.x0 + x1 + pad), min(win.y1, win.y0 + y1 + pad))
        got, r = measure(sub)
        cands.extend(got)
        if r:
            reasons.append(r)
    if cands or last:
        return sorted(cands, key=lambda c: -c.score) + last, ""
    rank = {NO_COLOUR: 0, REJECTED_SIZE: 1, REJECTED_SHAPE: 2}
    reasons.sort(key=lambda r: -rank.get(r.split(":", 1)[0], 0))
    return [], reasons[0]


def _pad(step: int, size: int) -> int:
    """Margin (px) around a coarse box of `size`: the box is within `step` px of its blob, and
    the regrowth reaches `candidates.GROW_PAD` of the blob's size beyond it."""
    return step + 2 + int(np.ceil(GROW_PAD * (size + step)))


def join_near(boxes, pad, max_size: float = np.inf) -> list[tuple[int, int, int, int]]:
    """Boxes ``(x0, y0, x1, y1)`` whose margins (``pad(size)`` px) overlap, joined into one.

    Repeated until no two overlap, so each result holds every blob near
    another, but two are joined only while the joined box is at most
    `max_size` px across: a row of tomatoes a margin apart from one another
    (and the tip among them) would otherwise chain into one box too large to
    measure, and every blob in it, the tip's too, would be lost.
    """
    out = [tuple(int(v) for v in b) for b in boxes]
    joined = True
    while joined and len(out) > 1:
        joined = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                pa = pad(max(a[2] - a[0], a[3] - a[1]))
                pb = pad(max(b[2] - b[0], b[3] - b[1]))
                u = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                if (a[0] - pa < b[2] + pb and b[0] - pb < a[2] + pa
                        and a[1] - pa < b[3] + pb and b[1] - pb < a[3] + pa
                        and max(u[2] - u[0], u[3] - u[1]) <= max_size):
                    out[i] = u
                    del out[j]
                    joined = True
                    break
            if joined:
                break
    return out


def drop_known(boxes, origin, known: Sequence[KnownBlob] = ()):
    """Split boxes (window pixels, `coarse_boxes`) into those to measure and the `known`
    blobs that some box's centre lies on (each known blob once).

    `origin` is the window's top-left raw pixel.
    """
    if not known or not boxes:
        return list(boxes), []
    kept, hit = [], []
    for b in boxes:
        uv = (origin[0] + 0.5 * (b[0] + b[2]), origin[1] + 0.5 * (b[1] + b[3]))
        if not on_known(uv, known, hit):
            kept.append(b)
    return kept, hit


def on_known(uv, known: Sequence[KnownBlob], hit: list) -> bool:
    """Whether pixel `uv` lies on one of the `known` blobs; those it lies on are added to
    `hit` (each once)."""
    on = [k for k in known if k.covers(uv)]
    hit.extend(k for k in on if all(k is not h for h in hit))
    return bool(on)


def windowed_search(det: Detector, hints, markers, search, observe, sized: bool = False
                    ) -> dict[str, MarkerObservation]:
    """Search each requested marker in its window, once per (window, colour).

    Base and elbow share a colour: when their windows coincide (both searched
    over the whole frame, say) the search runs once and both get its result.

    Parameters
    ----------
    det : Detector
        With ``image_size``, ``camera``, ``diameters`` (name -> (min, max) px) and ``_spec``
        (name -> MarkerSpec).
    hints, markers
        As `Detector.detect` takes them.
    search : callable
        ``search(window, spec) -> result``.
    observe : callable
        ``observe(name, result) -> MarkerObservation``.
    sized : bool
        Call ``search(window, spec, hint)`` with the marker's hint (None without one: what
        it says of the marker's size and motion, `base.SearchHint`): markers searched with
        hints never share a search.
    """
    done: dict[tuple, object] = {}
    out = {}
    for name in _requested(det, markers):
        spec = det._spec[name]
        win, why = search_window((hints or {}).get(name), det.image_size, det.camera,
                                 pad=det.diameters[name][1] / 2)
        if win is None:
            out[name] = MarkerObservation.miss(name, why)
            continue
        key = (win.x0, win.y0, win.x1, win.y1, spec.hsv_array().tobytes())
        hint = (hints or {}).get(name) if sized else None
        if hint is not None:
            key += (name,)
        if key not in done:
            done[key] = search(win, spec, hint) if sized else search(win, spec)
        out[name] = observe(name, done[key])
    return out


def _requested(det: Detector, markers):
    known = [m.name for m in det.markers]
    if markers is None:
        return known
    bad = [m for m in markers if m not in known]
    if bad:
        raise ValueError(f"unknown marker(s) {', '.join(bad)}; this session has {', '.join(known)}")
    return list(markers)
