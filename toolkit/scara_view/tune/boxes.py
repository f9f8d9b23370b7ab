"""Choose HSV boxes that take a marker's pixels and reject the background's.

A box is ``[h_lo, h_hi] x [s_lo, s_hi] x [v_lo, v_hi]`` in OpenCV HSV; its
hue interval may wrap (``h_lo > h_hi``: red, written as two ranges). For a
box ``b``, ``m(b)`` is the share of the marker's pixels inside it and
``f(b)`` the share of the background's. A box is scored

    J(b) = m(b) - LAMBDA f(b)

with ``LAMBDA = 50``: taking 1 % of the background (thousands of pixels,
enough for false blobs) costs as much as losing half the marker.

Counting is done on histograms with S and V in bins of ``SV_BIN`` = 4: a
3-D summed-area table of each set gives the pixels of any box from 8
look-ups, so the search is cheap whatever the frame size.

Search (`learn_box`): start from the 1st-99th percentile box of the
marker's pixels (hue percentiles taken around the circular mean; also from
those of each half of a two-means split of them, `two_means`, so that a
lit and a shaded side each get a start, and the best result is kept), then
move one bound at a time, inwards or outwards by 1 or 4 steps, to the move
that raises ``J`` most, until no move does. Then *margin*: each bound is
pushed outwards, round-robin, while the background it adds stays under
``MARGIN_BG`` of the background, up to ``MARGIN_CAP`` (hue 4, S 32, V 48),
so that drifting light and paint still pass.

The marker's pixels are scored as they are and as they would be under a
light 20 % dimmer and 20 % brighter (`relit`: V scaled, hue and saturation
kept), so that frames that were not clicked, under other light, still pass
where the background allows.

`learn_boxes` adds a second box, learnt on the marker pixels the first one
missed, when the first takes less than ``SECOND_BOX_BELOW`` of the marker
and the second adds at least ``SECOND_BOX_GAIN`` (a two-tone marker, or a
lit and a shaded side that no single box holds without the background).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..detectors.colour import HUE_PERIOD

SV_BIN = 4
N_SV = 256 // SV_BIN
LAMBDA = 50.0
MARGIN_BG = 5e-5
MARGIN_CAP = (4, 32 // SV_BIN, 48 // SV_BIN)
MARGIN_FLOOR = 0.5  # lower S and V bounds stay above this share of the marker's 1st percentile
SECOND_BOX_BELOW = 0.85
SECOND_BOX_GAIN = 0.05
LIGHT_GAINS = (1.0, 0.8, 1.2)  # light levels the marker's pixels are scored under
_STEPS = (1, 4)


@dataclass(frozen=True)
class Box:
    """An HSV box: hue bins ``h_lo..h_hi`` (may wrap), S and V bins ``lo..hi`` (inclusive)."""

    h_lo: int
    h_hi: int
    s_lo: int
    s_hi: int
    v_lo: int
    v_hi: int

    def ranges(self) -> list[tuple[tuple[int, int, int], tuple[int, int, int]]]:
        """As OpenCV ``[low, high]`` HSV ranges (two when the hue wraps)."""
        s = (self.s_lo * SV_BIN, min(255, self.s_hi * SV_BIN + SV_BIN - 1))
        v = (self.v_lo * SV_BIN, min(255, self.v_hi * SV_BIN + SV_BIN - 1))
        hues = ([(self.h_lo, self.h_hi)] if self.h_lo <= self.h_hi
                else [(0, self.h_hi), (self.h_lo, HUE_PERIOD - 1)])
        return [((h0, s[0], v[0]), (h1, s[1], v[1])) for h0, h1 in hues]

    @property
    def hue_width(self) -> int:
        return (self.h_hi - self.h_lo) % HUE_PERIOD + 1


class HSVCounts:
    """Pixel counts of HSV boxes from a 3-D summed-area table of a set of pixels.

    Parameters
    ----------
    hsv : (N, 3) uint8 array_like, optional
        The pixels (OpenCV HSV).
    """

    def __init__(self, hsv=None):
        self.hist = np.zeros((HUE_PERIOD, N_SV, N_SV), np.int64)
        self._sat = None
        if hsv is not None:
            self.add(hsv)

    def add(self, hsv) -> None:
        """Add pixels ``(N, 3)`` (or an ``(H, W, 3)`` image with a mask applied by the caller)."""
        p = np.asarray(hsv, dtype=np.uint8).reshape(-1, 3)
        key = (p[:, 0].astype(np.int64) * N_SV + p[:, 1] // SV_BIN) * N_SV + p[:, 2] // SV_BIN
        self.hist += np.bincount(key, minlength=self.hist.size).reshape(self.hist.shape)
        self._sat = None

    @property
    def total(self) -> int:
        return int(self.hist.sum())

    def _table(self) -> np.ndarray:
        if self._sat is None:
            t = np.zeros((HUE_PERIOD + 1, N_SV + 1, N_SV + 1), np.int64)
            t[1:, 1:, 1:] = self.hist.cumsum(0).cumsum(1).cumsum(2)
            self._sat = t
        return self._sat

    def _span(self, h0, h1, s0, s1, v0, v1) -> int:
        t = self._table()
        h1, s1, v1 = h1 + 1, s1 + 1, v1 + 1
        return int(t[h1, s1, v1] - t[h0, s1, v1] - t[h1, s0, v1] - t[h1, s1, v0]
                   + t[h0, s0, v1] + t[h0, s1, v0] + t[h1, s0, v0] - t[h0, s0, v0])

    def count(self, b: Box) -> int:
        """Pixels inside box `b`."""
        if b.s_lo > b.s_hi or b.v_lo > b.v_hi:
            return 0
        if b.h_lo <= b.h_hi:
            return self._span(b.h_lo, b.h_hi, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
        return (self._span(b.h_lo, HUE_PERIOD - 1, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
                + self._span(0, b.h_hi, b.s_lo, b.s_hi, b.v_lo, b.v_hi))

    def share(self, b: Box) -> float:
        n = self.total
        return self.count(b) / n if n else 0.0


def start_box(hsv, low: float = 1.0, high: float = 99.0) -> Box:
    """The percentile box of pixels ``(N, 3)``; hue percentiles around the circular mean."""
    p = np.asarray(hsv, dtype=np.float64).reshape(-1, 3)
    ang = p[:, 0] * (2 * np.pi / HUE_PERIOD)
    mean = np.angle(np.exp(1j * ang).mean()) * HUE_PERIOD / (2 * np.pi)
    rel = (p[:, 0] - mean + HUE_PERIOD / 2) % HUE_PERIOD - HUE_PERIOD / 2
    h0, h1 = np.percentile(rel, [low, high])
    h_lo = int(np.floor(mean + h0)) % HUE_PERIOD
    h_hi = int(np.ceil(mean + h1)) % HUE_PERIOD
    s0, s1 = np.percentile(p[:, 1], [low, high]) // SV_BIN
    v0, v1 = np.percentile(p[:, 2], [low, high]) // SV_BIN
    return Box(h_lo, h_hi, int(s0), int(s1), int(v0), int(v1))


def _moves(b: Box, step: int):
    """Boxes one bound away from `b` (inwards and outwards by `step`)."""
    width = b.hue_width
    for d in (step, -step):
        # hue: -d on the low bound widens, +d narrows; keep 1..HUE_PERIOD-1 hues
        for lo_side in (True, False):
            if not 1 <= width + d <= HUE_PERIOD - 1:
                continue
            if lo_side:
                yield Box((b.h_lo - d) % HUE_PERIOD, b.h_hi, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
            else:
                yield Box(b.h_lo, (b.h_hi + d) % HUE_PERIOD, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
        for name in ("s_lo", "v_lo"):
            v = getattr(b, name) - d
            hi = getattr(b, name.replace("lo", "hi"))
            if 0 <= v <= hi:
                yield _with(b, name, v)
        for name in ("s_hi", "v_hi"):
            v = getattr(b, name) + d
            lo = getattr(b, name.replace("hi", "lo"))
            if lo <= v <= N_SV - 1:
                yield _with(b, name, v)


def _with(b: Box, name: str, value: int) -> Box:
    d = dict(b.__dict__)
    d[name] = value
    return Box(**d)


def score(marker: HSVCounts, background: HSVCounts, b: Box) -> float:
    """``J = m - LAMBDA f`` (see the module docstring)."""
    return marker.share(b) - LAMBDA * background.share(b)


def learn_box(marker: HSVCounts, background: HSVCounts, start: Box,
              max_iter: int = 400) -> Box:
    """Greedy search for the box of highest `score`, then the margin (module docstring)."""
    b, best = start, score(marker, background, start)
    for _ in range(max_iter):
        cand = None
        for step in _STEPS:
            for nb in _moves(b, step):
                j = score(marker, background, nb)
                if j > best + 1e-9:
                    best, cand = j, nb
        if cand is None:
            break
        b = cand
    return widen(b, marker, background)


def _low_percentile_bin(marker: HSVCounts, axis: int, q: float = 0.01) -> int:
    """The S (axis 1) or V (axis 2) bin below which `q` of the marker's pixels lie."""
    other = tuple(i for i in (0, 1, 2) if i != axis)
    h = marker.hist.sum(axis=other)
    c = np.cumsum(h)
    return int(np.searchsorted(c, q * max(c[-1], 1)))


def widen(b: Box, marker: HSVCounts, background: HSVCounts) -> Box:
    """Push each bound outwards while the background it adds stays small (module docstring).

    Lower S and V bounds stay at or above `MARGIN_FLOOR` of the marker's
    1st percentile: below that, dark and grey pixels have no reliable hue.
    """
    budget = MARGIN_BG * max(background.total, 1)
    base = background.count(b)
    floor = {"s_lo": int(MARGIN_FLOOR * _low_percentile_bin(marker, 1)),
             "v_lo": int(MARGIN_FLOOR * _low_percentile_bin(marker, 2))}
    caps = {"h_lo": MARGIN_CAP[0], "h_hi": MARGIN_CAP[0], "s_lo": MARGIN_CAP[1],
            "v_lo": MARGIN_CAP[2], "s_hi": MARGIN_CAP[1], "v_hi": MARGIN_CAP[2]}
    moved = dict.fromkeys(caps, 0)
    grew = True
    while grew:
        grew = False
        for name in moved:
            if moved[name] >= caps[name]:
                continue
            if name == "h_lo":
                nb = Box((b.h_lo - 1) % HUE_PERIOD, b.h_hi, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
            elif name == "h_hi":
                nb = Box(b.h_lo, (b.h_hi + 1) % HUE_PERIOD, b.s_lo, b.s_hi, b.v_lo, b.v_hi)
            elif name.endswith("_lo"):
                v = getattr(b, name) - 1
                if v < floor[name]:
                    continue
                nb = _with(b, name, v)
            else:
                v = getattr(b, name) + 1
                if v > N_SV - 1:
                    continue
                nb = _with(b, name, v)
            if nb.hue_width >= HUE_PERIOD - 1:
                continue
            if background.count(nb) - base <= budget:
                b, moved[name], grew = nb, moved[name] + 1, True
    return b


def two_means(hsv, iterations: int = 10) -> np.ndarray:
    """Split pixels ``(N, 3)`` in two by k-means on (hue as an angle, S, V); labels ``(N,)``.

    Deterministic: the means start at the 10th and 90th percentile of ``S + V``.
    """
    p = np.asarray(hsv, dtype=np.float64).reshape(-1, 3)
    ang = p[:, 0] * (2 * np.pi / HUE_PERIOD)
    f = np.column_stack([60 * np.cos(ang), 60 * np.sin(ang), p[:, 1], p[:, 2]])
    key = p[:, 1] + p[:, 2]
    c = np.stack([f[np.argsort(key)[int(q * (len(p) - 1))]] for q in (0.1, 0.9)])
    lab = np.zeros(len(p), int)
    for _ in range(iterations):
        lab = np.argmin(((f[:, None, :] - c[None]) ** 2).sum(axis=2), axis=1)
        for k in (0, 1):
            if (lab == k).any():
                c[k] = f[lab == k].mean(axis=0)
    return lab


def relit(hsv, gains=LIGHT_GAINS) -> np.ndarray:
    """Pixels ``(N, 3)`` as they would be under each light level in `gains` (V scaled, H and S
    kept: a brighter or dimmer light on the same paint), stacked."""
    p = np.asarray(hsv, dtype=np.float64).reshape(-1, 3)
    out = []
    for g in gains:
        q = p.copy()
        q[:, 2] = np.clip(np.round(q[:, 2] * g), 0, 255)
        out.append(q)
    return np.vstack(out).astype(np.uint8)


def _best_box(px: np.ndarray, background: HSVCounts) -> Box:
    """`learn_box` from the percentile box of all pixels and of each of their `two_means` halves.

    The score counts the marker's pixels under the light levels of `LIGHT_GAINS` too (`relit`),
    so that a box is only as tight in V as the background forces it to be.
    """
    marker = HSVCounts(relit(px))
    starts = [start_box(px)]
    if len(px) >= 40:
        lab = two_means(px)
        starts += [start_box(px[lab == k]) for k in (0, 1) if (lab == k).sum() >= 20]
    boxes = [learn_box(marker, background, s) for s in starts]
    return max(boxes, key=lambda b: score(marker, background, b))


def learn_boxes(marker_hsv, background: HSVCounts, max_boxes: int = 2) -> list[Box]:
    """Boxes for a marker's pixels ``(N, 3)`` against a background (module docstring)."""
    px = np.asarray(marker_hsv, dtype=np.uint8).reshape(-1, 3)
    boxes = [_best_box(px, background)]
    while len(boxes) < max_boxes:
        taken = boxes_mask(px, boxes)
        if taken.mean() >= SECOND_BOX_BELOW or (~taken).sum() < 20:
            break
        nb = _best_box(px[~taken], background)
        gain = boxes_mask(px, boxes + [nb]).mean() - taken.mean()
        if gain < SECOND_BOX_GAIN or background.share(nb) > 10 * MARGIN_BG:
            break
        boxes.append(nb)
    return boxes


def boxes_mask(hsv, boxes) -> np.ndarray:
    """True where pixels ``(N, 3)`` lie in any of `boxes`."""
    p = np.asarray(hsv, dtype=np.int64).reshape(-1, 3)
    out = np.zeros(len(p), bool)
    for b in boxes:
        for (h0, s0, v0), (h1, s1, v1) in b.ranges():
            out |= ((p[:, 0] >= h0) & (p[:, 0] <= h1) & (p[:, 1] >= s0) & (p[:, 1] <= s1)
                    & (p[:, 2] >= v0) & (p[:, 2] <= v1))
    return out


def ranges_of(boxes) -> list:
    """All boxes as one list of OpenCV ``[low, high]`` ranges."""
    return [r for b in boxes for r in b.ranges()]
