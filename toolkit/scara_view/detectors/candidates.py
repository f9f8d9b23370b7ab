"""A colour blob measured as a marker candidate: mask, regrowth, size and shape tests, centre.

`find_candidates` is the contour detector's measurement of one window for one
colour (its tests are in the module docstring of `contour`); `observation`
turns the candidates into a `MarkerObservation`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .base import (
    NO_COLOUR,
    REJECTED_SHAPE,
    REJECTED_SIZE,
    MarkerObservation,
)
from .colour import hsv_mask, hysteresis_mask
from .limb import lens_limb, not_a_circle
from .merged import MERGED, has_corner, leaves_circle, separate
from .reflection import mirror_images
from .shape import circularity, contour_centre, lens_circularity
from .silhouette import pixel_rays, rough_cone
from .smear import capsule_roundness, smeared_centre

RUN_ON_RETRY = (0.9, 0.6)
#: A blob that runs on is regrown for `separate_merged` in a box this many times its size wide
#: on each side: a marker and the tomato or leaf it touches end within it.
MERGED_PAD = 3.0

#: A blob is regrown (`_grow_blob`) in its bounding box widened by this share of its size
#: (at least 3 px) on each side.
GROW_PAD = 0.35


@dataclass
class Candidate:
    """A blob that passed the colour test, measured.

    ``outline`` is the blob's outer contour in raw pixels (boundary pixel centres,
    in order), kept when `find_candidates` is asked for `Blob` s; ``merged`` says
    that outline leaves the fitted circle (`merged.leaves_circle`: something of
    the marker's colour touches it); ``separated`` that the candidate was measured
    from its own arc of such a blob (`merged.separate`), not from the whole blob.
    """

    uv: np.ndarray
    radius: float
    area: float
    circularity: float
    score: float
    outline: np.ndarray | None = None
    merged: bool = False
    separated: bool = False


@dataclass
class Blob:
    """A blob of a marker's colour turned away as a whole (too large, not round): perhaps a
    marker merged with something of its colour (`merged.separate`).

    ``outline`` is its outer contour in raw pixels (boundary pixel centres, in order),
    ``reason`` why it was turned away.
    """

    outline: np.ndarray
    area: float
    reason: str


def known_candidate(blob) -> Candidate:
    """A `base.KnownBlob` as a candidate: at its known place and radius, unmeasured, with
    score 0 (ranked after every measured one)."""
    return Candidate(np.asarray(blob.uv, dtype=np.float64).copy(), float(blob.radius),
                     float(np.pi * blob.radius ** 2), 1.0, 0.0)


def clean_mask(mask: np.ndarray, open_px: int = 3, close_px: int = 5) -> np.ndarray:
    """Morphological opening then closing with elliptical kernels (sizes in pixels)."""
    if open_px >= 2:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px, open_px))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
    if close_px >= 2:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    return mask


def _grow_blob(hsv: np.ndarray, contour: np.ndarray, hsv_ranges, grow, open_px, close_px,
               pad_share: float = GROW_PAD):
    """Regrow one blob with `colour.hysteresis_mask` in its padded bounding box.

    Returns the grown blob's outer contour (window coordinates), or the
    input contour when growing finds nothing better, and whether the grown
    blob *runs on*: reaches an edge of the padded box that lies inside the
    window. A sphere's shaded underside ends within a few pixels of its
    lit part; a blob that grows to the box's edge is a patch of a larger
    surface of the marker's colour (a green carpet, a circuit board, a leaf).
    `pad_share` is the box's margin as a share of the blob's size.
    """
    x, y, w, h = cv2.boundingRect(contour)
    pad = int(max(3, pad_share * max(w, h)))
    H, W = hsv.shape[:2]
    x0, y0 = max(0, x - pad), max(0, y - pad)
    x1, y1 = min(W, x + w + pad), min(H, y + h + pad)
    sub = hsv[y0:y1, x0:x1]
    seed = np.zeros(sub.shape[:2], np.uint8)
    cv2.drawContours(seed, [contour - np.array([x0, y0])], -1, 255, thickness=cv2.FILLED)
    grown = clean_mask(hysteresis_mask(sub, hsv_ranges, *grow, strong=seed), open_px, close_px)
    cs, _ = cv2.findContours(grown, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return contour, False
    best = max(cs, key=cv2.contourArea)
    bx, by, bw, bh = cv2.boundingRect(best)
    runs_on = ((x0 > 0 and bx == 0) or (y0 > 0 and by == 0)
               or (x1 < W and bx + bw >= x1 - x0) or (y1 < H and by + bh >= y1 - y0))
    return best + np.array([x0, y0], dtype=best.dtype), runs_on


def find_candidates(hsv: np.ndarray, hsv_ranges, offset=(0.0, 0.0), *,
                    diameter_px=(14.0, 100.0), min_area: float | None = None,
                    min_circularity: float = 0.7, centre: str = "limb",
                    grow=(0.7, 0.3), open_px: int = 3, close_px: int = 5,
                    image: np.ndarray | None = None,
                    interior_edges=(False, False, False, False),
                    camera=None, blobs: list | None = None,
                    hint=None) -> tuple[list[Candidate], str]:
    """Find and measure the marker-like blobs of one colour in an HSV window.

    Steps: `colour.hsv_mask`, `clean_mask`, external contours; each blob that
    is not too small is regrown into its shaded parts (`colour.hysteresis_mask`,
    in its own bounding box only, so a full frame costs no more than the plain
    mask), filled, tested for size and circularity and given a centre.

    Parameters
    ----------
    hsv : (H, W, 3) uint8 ndarray
        HSV of the search window.
    hsv_ranges : array_like, (R, 2, 3)
        The marker's HSV boxes.
    offset : (2,) array_like
        ``(u, v)`` of the window's top-left pixel in the raw image.
    diameter_px : (float, float)
        Accepted diameters of the fitted circle.
    min_area : float, optional
        Smallest blob area in px^2; default half the area of the smallest disc.
    min_circularity : float
        See `circularity`.
    centre : str
        One of `CENTRE_METHODS`; ``limb`` needs `image`.
    grow : (float, float) or None
        S and V factors of the hysteresis regrowth; None keeps the plain mask.
    open_px, close_px : int
        Kernel sizes of `clean_mask`.
    image : (H, W, 3) ndarray, optional
        The raw frame the window was cut from (for ``centre='limb'``).
    interior_edges : 4 bools
        Window edges (left, top, right, bottom) inside the image
        (`Window.interior_edges`): a blob touching one continues outside the
        window, so it is not measured (its centre would be cut off).
    camera : CameraModel, optional
        Judge roundness on the tangent plane of the blob's ray, and for
        ``limb`` fit the sphere's silhouette through the lens
        (`lens_limb`); without one, both are done in the image.
    blobs : list, optional
        When given, each blob turned away as too large, not round or running
        past the window's edge is appended as a `Blob`, and each candidate keeps its outline and says
        whether it leaves its fitted circle (`Candidate.merged`): the places
        where a marker may be merged with something of its colour
        (`separate_merged`).
    hint : SearchHint, optional
        Where the marker is looked for (the tracker's prediction): a blob
        smeared by motion is measured as a sphere of its ``marker_radius_px``
        (`smear.smeared_centre`), and a blob too elongated to be round is still
        a candidate when it is a sphere's capsule whose smear the motion
        explains (`smear.capsule_roundness`: its ``motion_px``, when known).

    Returns
    -------
    candidates : list of Candidate
        Best score first, in raw-image pixels.
    reason : str
        Empty when there are candidates, else the miss reason with detail.
    """
    dmin, dmax = diameter_px
    marker_radius = None if hint is None else getattr(hint, "marker_radius_px", None)
    if min_area is None:
        min_area = 0.5 * np.pi * (dmin / 2) ** 2
    max_area = 1.2 * np.pi * (dmax / 2) ** 2
    raw = hsv_mask(hsv, hsv_ranges)
    n_raw = cv2.countNonZero(raw)
    if n_raw == 0:
        return [], f"{NO_COLOUR}: no pixel passed the HSV test"
    mask = clean_mask(raw, open_px, close_px)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return [], (f"{REJECTED_SIZE}: only speckle ({n_raw} px) passed the HSV test, "
                    f"removed by the {open_px} px opening")
    off = np.asarray(offset, dtype=np.float64)
    out: list[Candidate] = []
    small = large = 0
    largest = 0.0
    smallest_d, biggest_d = np.inf, 0.0
    shape_rejects: list[float] = []
    cut = 0
    H, W = mask.shape[:2]
    runs_on = 0
    for c in contours:
        if grow is not None and cv2.contourArea(c) >= 0.25 * min_area:
            g, on = _grow_blob(hsv, c, hsv_ranges, grow, open_px, close_px)
            if on:  # touching something darker of its hue? grow less before giving up
                g, on = _grow_blob(hsv, c, hsv_ranges, RUN_ON_RETRY, open_px, close_px)
            if on:
                runs_on += 1
                if blobs is not None:
                    # Into a thing of its colour, or a surface? Regrown in a box `MERGED_PAD`
                    # times its size, a marker touching a tomato or a leaf ends; a surface does
                    # not.
                    g, on = _grow_blob(hsv, c, hsv_ranges, grow, open_px, close_px, MERGED_PAD)
                    if not on and not _at_edges(g, interior_edges, W, H):
                        _keep(blobs, g, off, cv2.contourArea(g), REJECTED_SHAPE)
                continue
            c = g
        if _at_edges(c, interior_edges, W, H):
            cut += 1
            # A marker merged with something larger may be whole inside the window.
            _keep(blobs, c, off, cv2.contourArea(c), REJECTED_SIZE)
            continue
        area = cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True)  # pixel-count area
        largest = max(largest, area)
        if area < min_area:
            small += 1
            continue
        if area > max_area:
            large += 1
            _keep(blobs, c, off, area, REJECTED_SIZE)
            continue
        cone = rays = None
        if camera is not None:
            outline = c.reshape(-1, 2).astype(np.float64) + off
            rays = pixel_rays(camera, outline)  # once, for the cone and the roundness
            cone = rough_cone(camera, outline, rays=rays)
        circ = (circularity(c, area) if cone is None
                else lens_circularity(camera, outline, cone[0], rays=rays))
        if circ < min_circularity and centre == "limb" and image is not None:
            # A sphere smeared along its motion is a capsule: round once its smear is taken off.
            circ = max(circ, capsule_roundness(
                image, c.reshape(-1, 2).astype(np.float64) + off, marker_radius,
                None if hint is None else getattr(hint, "motion_px", None),
                np.nan if hint is None else getattr(hint, "motion_sd_px", np.nan)) or 0.0)
        if circ < min_circularity:
            shape_rejects.append(circ)
            _keep(blobs, c, off, area, REJECTED_SHAPE)
            continue
        # The limb fit needs a start within a pixel or two: fitEllipse is cheap.
        uv, r = contour_centre(c, "ellipse" if centre == "limb" else centre)
        uv = uv + off
        smear = None
        if centre == "limb" and image is not None:
            fit = None
            if cone is not None and not_a_circle(camera, *cone):
                fit = lens_limb(image, camera, *cone)
            # Smeared by motion, or not (an elongated but sharp blob is an ellipse): the disc
            # model is the silhouette through the lens where the lens draws no circle.
            disc = None if fit is None else (fit["uv"], fit["radius_px"])
            uv, r, _, _ = smeared_centre(image, c.reshape(-1, 2).astype(np.float64) + off,
                                         uv, r, camera=camera, disc=disc,
                                         expected_radius=marker_radius)
        d = 2 * r
        if d < dmin:
            small += 1
            smallest_d = min(smallest_d, d)
            continue
        if d > dmax:
            large += 1
            biggest_d = max(biggest_d, d)
            _keep(blobs, c, off, area, REJECTED_SIZE)
            continue
        fill = min(1.0, area / (np.pi * r * r))
        cand = Candidate(uv, r, area, circ, float(np.clip(circ * fill, 0, 1)))
        if blobs is not None:
            cand.outline = c.reshape(-1, 2).astype(np.float64) + off
            # A smeared sphere's streak leaves its mid-exposure circle: that is not a merge.
            cand.merged = smear is None and leaves_circle(cand.outline, uv, r, camera,
                                                          rays=rays)
        out.append(cand)
    if out:
        out.sort(key=lambda c: -c.score)
        return out, ""
    n = len(contours)
    if runs_on and runs_on + cut >= n - small:
        return [], (f"{REJECTED_SHAPE}: {runs_on} blob(s) run on into more of the marker's colour "
                    "(a surface of that colour, not a sphere)")
    if cut == n:
        return [], (f"{REJECTED_SIZE}: {cut} blob(s) run past the search window's edge "
                    "(larger than a marker, or off the hint)")
    if shape_rejects:
        return [], (f"{REJECTED_SHAPE}: {len(shape_rejects)} of {n} blob(s) of the right size, "
                    f"best circularity {max(shape_rejects):.2f} < {min_circularity:.2f}")
    if large and not small:
        detail = (f"largest diameter {biggest_d:.0f} px > {dmax:.0f}" if biggest_d > 0
                  else f"largest {largest:.0f} px^2 > {max_area:.0f}")
        return [], f"{REJECTED_SIZE}: {n} blob(s) too large, {detail}"
    if np.isfinite(smallest_d) and largest >= min_area:
        detail = f"fitted diameter {smallest_d:.1f} px < {dmin:.0f}"
    else:
        detail = f"largest {largest:.0f} px^2 < {min_area:.0f}"
    return [], f"{REJECTED_SIZE}: {n} blob(s) too small, {detail}"


def _at_edges(contour, interior_edges, W, H) -> bool:
    """Whether a contour (window pixels) reaches one of the window's `interior_edges`."""
    if not any(interior_edges):
        return False
    x, y, w, h = cv2.boundingRect(contour)
    return bool((interior_edges[0] and x == 0) or (interior_edges[1] and y == 0)
                or (interior_edges[2] and x + w >= W) or (interior_edges[3] and y + h >= H))


def _keep(blobs, contour, off, area, reason):
    """Append a turned-away blob to `blobs` (when it is a list) as a `Blob`."""
    if blobs is not None:
        blobs.append(Blob(contour.reshape(-1, 2).astype(np.float64) + off, float(area), reason))


def observation(marker: str, candidates: Sequence[Candidate], reason: str,
                **extra) -> MarkerObservation:
    """A `MarkerObservation` from measured candidates (best first)."""
    if not candidates:
        return MarkerObservation.miss(marker, reason, **extra)
    best = candidates[0]
    return MarkerObservation(
        marker=marker, found=True, uv=np.asarray(best.uv, float).copy(), score=best.score,
        candidates=np.array([c.uv for c in candidates], float).reshape(-1, 2),
        candidate_scores=np.array([c.score for c in candidates], float),
        radius_px=float(best.radius),
        extra={"candidate_radii": np.array([c.radius for c in candidates], float), **extra},
    )


def drop_mirror_images(image, cands: list[Candidate]) -> list[Candidate]:
    """`cands` without those that are a ball's mirror image in a glossy surface below it
    (`reflection.mirror_images`); the best first, as they came."""
    if not cands:
        return cands
    mirror = mirror_images(image, [c.uv for c in cands], [c.radius for c in cands])
    return [c for c, m in zip(cands, mirror, strict=True) if not m]


def drop_out_of_view(cands, why, camera):
    """Drop candidates outside the fisheye circle (folded-over image there)."""
    if camera is None or not cands:
        return cands, why
    ok = camera.in_view(np.array([c.uv for c in cands]))
    kept = [c for c, k in zip(cands, ok, strict=True) if k]
    if not kept:
        from .base import OUTSIDE_VIEW
        return [], f"{OUTSIDE_VIEW}: {len(cands)} blob(s) only outside the fisheye circle"
    return kept, why


def within_size(cands: list[Candidate], why: str, diameter_px) -> tuple[list[Candidate], str]:
    """Keep the candidates whose fitted diameter lies in one marker's `diameter_px`.

    A search runs once per window and colour with the union of the markers'
    ranges; each marker then keeps only the blobs of its own size.
    """
    lo, hi = diameter_px
    kept = [c for c in cands if lo <= 2 * c.radius <= hi]
    if kept or not cands:
        return kept, why
    d = [2 * c.radius for c in cands]
    return [], (f"{REJECTED_SIZE}: {len(cands)} blob(s) {min(d):.0f}-{max(d):.0f} px across, "
                f"outside its {lo:.0f}-{hi:.0f} px")


#: A marker whose apparent size is known at its predicted place (`base.SearchHint.marker_radius_px`)
#: is looked for in a merged blob with radii within this share of it (and 1 px).
SIZE_TOL = 0.2
#: A blob on the prediction this many times the marker's area (or more) holds the marker merged.
MERGED_AREA = 1.3
#: Only a blob this many times the marker's area (or more) is separated into arcs.
SEPARATE_AREA = 2.0


def separate_merged(image, cands: list[Candidate], why: str, blobs: Sequence[Blob], hint,
                    diameter_px, camera=None, radii_at=None) -> tuple[list[Candidate], str]:
    """One marker's candidates with merged blobs replaced by the markers their arcs hold.

    A blob that is more than the marker (`Blob` s turned away as too large or
    not round, candidates whose outline leaves their circle, and, when the
    marker's apparent size at the prediction is known, candidates larger than
    it) is looked at as a marker merged with something of its colour: each
    circle of the marker's size that a long arc of its outline follows
    becomes a candidate (`merged.separate`, ``separated``), and the blob's own
    candidate is dropped (also when it is larger than the marker here, or its
    outline bends in where two things meet: `merged.has_corner`). With a
    `hint` (the tracker's prediction) only blobs near it are looked at, and
    where nothing is left and a merged blob covers the prediction, the reason
    is ``merged``; without one (a whole-frame search), every blob, for the
    marker's whole range of sizes, or, with `radii_at`, for the marker's sizes
    where each blob lies.

    Parameters
    ----------
    image : (H, W, 3) ndarray
    cands, why
        The search's candidates (best first) and miss reason.
    blobs : sequence of Blob
        The blobs the search turned away as a whole.
    hint : SearchHint or None
    diameter_px : (float, float)
        The marker's accepted diameters.
    camera : CameraModel, optional
    radii_at : callable, optional
        ``radii_at(uv) -> (lo, hi) | None``: the radii the marker may have at
        a raw pixel (`base.Detector.marker_radii`), for a search without a
        `hint`. Through a wide lens the marker's size changes across the image
        by a factor of two to five, and arcs looked for over the whole range
        fit the marker badly and the things of its colour well.
    """
    lo, hi = 0.5 * diameter_px[0], 0.5 * diameter_px[1]
    exp = None if hint is None else getattr(hint, "marker_radius_px", None)
    exp = float(exp) if exp is not None and np.isfinite(exp) and exp > 0 else None
    if exp is not None:
        lo, hi = max(lo, (1 - SIZE_TOL) * exp - 1.0), min(hi, (1 + SIZE_TOL) * exp + 1.0)
    uv0 = None if hint is None else np.asarray(hint.uv, dtype=np.float64)
    at = radii_at if hint is None else None
    reach = np.inf if hint is None else float(hint.radius) + hi

    def near(outline):
        return outline is not None and (uv0 is None or np.hypot(*(outline - uv0).T).min() <= reach)

    # Candidates that are more than the marker, with their outlines, and the blobs turned away.
    # With the marker's size here known (at the prediction, or with `radius_at` where the
    # candidate lies), a candidate larger than it holds more than the marker.
    # Without, one whose outline bends in somewhere (`merged.has_corner`)
    # may: the marker in front of a larger thing, or behind it. (A candidate outside the
    # marker's range is `within_size`'s to drop.)
    if exp is not None:
        def big(c):
            return c.radius > hi
    elif at is not None:  # larger than the pipeline lets the marker be there
        def big(c):
            b = at(c.uv)
            return b is not None and c.radius > b[1]
    else:
        def big(c):
            return False
    suspects = [(c.outline, c) for c in cands if c.outline is not None and near(c.outline)
                and (c.merged or big(c) or (uv0 is None and has_corner(c.outline, c.radius)))]
    suspects += [(b.outline, None) for b in blobs if near(b.outline)]
    if not suspects or lo >= hi:
        return cands, why
    found, dropped = [], []
    disc = np.pi * (exp if exp is not None else lo) ** 2
    for outline, whole in suspects:
        o_lo, o_hi, o_exp, o_disc = lo, hi, exp, disc
        if at is not None:  # the marker's sizes where this blob lies, over its extent
            b = [at(q) for q in _extent(outline)]
            b = [v for v in b if v is not None]
            if b:
                # (Its area is judged against the smallest marker it may hold, as over the
                # whole range: a marker and a crumb turned away as a whole are separated.)
                o_lo, o_hi = max(lo, min(v[0] for v in b)), min(hi, max(v[1] for v in b))
                o_exp, o_disc = None, np.pi * o_lo ** 2
                if o_lo >= o_hi:
                    continue
        # Less than twice the marker's area is the marker and a crumb at most, or one thing
        # (a far leaf, its midrib notching both ends): not separated.
        if cv2.contourArea(outline.astype(np.float32)) < SEPARATE_AREA * o_disc:
            continue
        arcs = [Candidate(s.uv, s.radius, float(np.pi * s.radius ** 2), 1.0,
                          float(np.clip(s.support, 0, 1)), separated=True)
                for s in separate(image, outline, (o_lo, o_hi), camera, near=uv0,
                                  expected=o_exp)]
        # Two blobs that run on into each other are regrown into the same one: its arcs once.
        found += [a for a in arcs if all(np.hypot(*(a.uv - f.uv)) > 1.0 for f in found)]
        # A whole blob's own candidate goes when its arcs were separated, when it is larger
        # than the marker here, or when it bends in where two things meet; otherwise its
        # protrusion is taken for the mask's noise and it stays.
        if whole is not None and (arcs or big(whole) or has_corner(outline, whole.radius)):
            dropped.append(whole)
    kept = [c for c in cands if not any(c is d for d in dropped)]
    out = sorted(kept + found, key=lambda c: -c.score)
    if out:
        return out, ""
    if uv0 is None:  # without a prediction, nothing says the marker is in one of them
        return [], why or (f"{REJECTED_SIZE}: {len(dropped)} blob(s) of its colour hold more than "
                           "a marker and no arc of one fits it")
    # Merged: a blob larger than the marker here lies on the prediction.
    covers = [cv2.contourArea(o.astype(np.float32)) for o, _ in suspects
              if cv2.pointPolygonTest(o.astype(np.float32).reshape(-1, 1, 2),
                                      (float(uv0[0]), float(uv0[1])), True) > -hi]
    covers = [a for a in covers if a > MERGED_AREA * disc]
    if covers:
        return [], (f"{MERGED}: a blob of its colour {max(covers) / disc:.1f} times its area "
                    f"covers the prediction, and no arc of its outline fits a sphere of "
                    f"{2 * lo:.0f}-{2 * hi:.0f} px")
    return [], why or (f"{REJECTED_SIZE}: {len(dropped)} blob(s) of its colour larger than it "
                       f"({2 * lo:.0f}-{2 * hi:.0f} px here) and no arc of one fits it")


def _extent(outline) -> np.ndarray:
    """An outline's centroid and its four extreme points: where its marker may lie."""
    p = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    ext = [p[np.argmin(p[:, 0])], p[np.argmax(p[:, 0])], p[np.argmin(p[:, 1])],
           p[np.argmax(p[:, 1])]]
    return np.vstack([p.mean(axis=0), *ext])
