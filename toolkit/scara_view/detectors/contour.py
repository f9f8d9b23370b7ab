"""The paper's measurement: colour mask, contours, circular blobs of the right size.

For each marker colour: convert the search window to HSV, threshold it with
the marker's HSV boxes (`colour.hsv_mask`), clean the mask (morphological
opening, which removes speckle, then closing, which bridges small gaps), and
take the external contours. Each blob is regrown into its shaded underside
(`colour.hysteresis_mask` in its own bounding box, option ``grow``) and
filled (which fills the hole a specular highlight leaves). A blob is a
candidate when

* its area is at least ``min_area`` and the diameter of its fitted circle lies
  in ``diameter_px`` (the expected apparent size),
* its *circularity* is at least ``min_circularity``,
* regrown, it does not *run on* to the edge of its own padded bounding box
  (a sphere's shading ends within a few pixels; a patch of a carpet, a
  circuit board or a leaf of the marker's colour goes on); a blob that does
  is regrown once more with the shallower factors ``RUN_ON_RETRY`` (a
  marker touching a darker thing of its hue) before it is turned away, and
* it does not run past an edge of the search window that lies inside the image.

Circularity here is ``sqrt(l_min / l_max) * A / A_hull``: the axis ratio of
the blob's inertia ellipse (second moments) times its solidity. It is 1 for a
disc, 0.5 for a 2:1 ellipse, low for a crescent, and unlike ``4 pi A / P^2``
it is not biased low for small digitised discs (a 20 px disc scores 0.83 on
``4 pi A / P^2``).

Windows larger than 400x400 px (the whole frame, for acquisition) are first
thresholded on every ``coarse``-th pixel (`coarse_boxes`); each blob found is
then measured as above in a small full-resolution window around it.

Centre (``centre`` option)
--------------------------
``limb`` (default)
    Starts from ``cv2.fitEllipse`` on the outline, then finds sub-pixel edge
    points on the image's colours along rays (`circle.limb_points`: the
    steepest change from the marker's colour, extrapolated across the limb,
    to the background's), fits a circle by consensus
    (`circle.fit_circle_consensus`, which ignores a stretch of limb lost
    against a dark object) and, when the camera is known, takes the sphere's
    centre through the lens model (`circle.sphere_centre_pixel`). No
    threshold is involved, so it is not pulled towards the lit side of a
    shaded sphere or by JPEG's blurred chroma. When the camera is known,
    the circle is replaced, wherever the lens draws the sphere more than
    0.3 px from a circle (`not_a_circle`), by the sphere's silhouette as the
    lens projects it (`silhouette.fit_sphere_silhouette`: the cone of rays
    tangent to the sphere, fitted by consensus to the edge points' rays), and the blob's
    roundness is judged on the tangent plane of its ray
    (`silhouette.gnomonic`), where a sphere is round at any field angle: at
    70-80 degrees off axis in a 165-degree fisheye the circle fit's centre is
    1.5-10 px off, the cone fit's within 0.2 px. Measured (``tests/detectors``,
    ``benchmarks/bench_detectors.py``): mean 0.04-0.07 px, max 0.1-0.2 px on
    rendered shaded spheres; mean 0.08, max 0.17 px on the simulator's
    1920x1440 fisheye frames.
``circle``
    `circle.fit_circle_robust` on the outline of the (grown) mask: a
    least-squares circle through the limb, ignoring outline points well
    inside the circle (where the mask fell short of the edge).
``centroid``
    The paper's: the centroid of the filled contour (image moments). Use with
    ``grow=None`` for the paper's plain mask: mean 0.6, max 1.9 px on the
    simulator's frames (towards the lit side).
``ellipse``
    ``cv2.fitEllipse`` on the outline.
``enclosing``
    ``cv2.minEnclosingCircle`` of the outline.

Score
-----
``circularity * fill``, with ``fill = min(1, A / (pi R^2))`` the share of the
fitted circle the blob covers: 1 for a full disc seen whole.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .base import (
    NO_COLOUR,
    REJECTED_SHAPE,
    REJECTED_SIZE,
    Detector,
    MarkerObservation,
    SearchHint,
)
from .circle import (
    edge_sharpness,
    fit_circle_consensus,
    fit_circle_robust,
    fit_ellipse_limb,
    limb_points,
    sphere_centre_pixel,
)
from .colour import Window, hsv_mask, hysteresis_mask, search_window, to_hsv
from .silhouette import fit_sphere_silhouette, gnomonic, rough_cone
from .sizes import detector_diameters, union

#: The paper's image size: its smallest marker area and the blob detector's default
#: working scale are given at this size and scaled with the image.
REFERENCE_SIZE = (1920, 1440)
PAPER_MIN_AREA_PX = 900.0  # the paper's smallest marker blob at 1920x1440
_UNSET = object()
CENTRE_METHODS = ("limb", "circle", "centroid", "ellipse", "enclosing")


def image_scale(image_size: tuple[int, int]) -> float:
    """Linear scale of an image relative to the reference 1920x1440."""
    return float(np.sqrt(image_size[0] * image_size[1]
                         / (REFERENCE_SIZE[0] * REFERENCE_SIZE[1])))


@dataclass
class Candidate:
    """A blob that passed the colour test, measured."""

    uv: np.ndarray
    radius: float
    area: float
    circularity: float
    score: float


def circularity(contour: np.ndarray, area: float | None = None) -> float:
    """``sqrt(l_min / l_max) * A / A_hull`` of a contour (see the module docstring)."""
    m = cv2.moments(contour)
    if m["m00"] <= 0:
        return 0.0
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    ratio = np.sqrt(max(lmin, 0.0) / lmax) if lmax > 0 else 0.0
    a = m["m00"] if area is None else area
    hull = cv2.contourArea(cv2.convexHull(contour))
    solidity = min(1.0, a / hull) if hull > 0 else 0.0
    return float(ratio * solidity)


def contour_centre(contour: np.ndarray, method: str = "circle") -> tuple[np.ndarray, float]:
    """Centre and radius of a blob from its outline (``(N, 1, 2)`` int contour).

    Outline points are the centres of the blob's boundary pixels, half a
    pixel inside its edge, so the fitted radius is increased by 0.5 px.
    """
    pts = contour.reshape(-1, 2).astype(np.float64)
    if method == "circle" and len(pts) >= 6:
        try:
            c, r, _, _ = fit_circle_robust(pts)
            return c, r + 0.5
        except ValueError:  # degenerate outline: fall back to the enclosing circle
            method = "enclosing"
    if method == "ellipse" and len(pts) >= 5:
        (cx, cy), (a, b), _ = cv2.fitEllipse(pts.astype(np.float32))
        return np.array([cx, cy]), 0.25 * (a + b) + 0.5
    if method == "enclosing" or method in ("circle", "ellipse"):
        (cx, cy), r = cv2.minEnclosingCircle(pts.astype(np.float32))
        return np.array([cx, cy]), float(r) + 0.5
    m = cv2.moments(contour)
    if m["m00"] <= 0:
        return pts.mean(axis=0), 0.0
    return (np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]]),
            float(np.sqrt(m["m00"] / np.pi)) + 0.5)


def refine_limb(image: np.ndarray, uv, radius: float, rounds: int = 1,
                min_points: int = 12, camera=None, edge: str = "gradient"
                ) -> tuple[np.ndarray, float, int]:
    """Refine a rough circle on the image's colours: `circle.limb_points` + consensus fit.

    With a `camera`, the centre is then taken through the lens model from the
    kept limb points (`circle.sphere_centre_pixel`): the image of the
    sphere's centre rather than the centre of its image.

    `edge` is `circle.limb_points`'s edge criterion. Returns the centre, the
    radius and the number of edge points used (0 when there were too few and
    the rough circle comes back unchanged).
    """
    c, r, used = np.asarray(uv, float), float(radius), 0
    pts = kept = None
    for _ in range(rounds):
        found = limb_points(image, c, r, edge=edge)
        if len(found) < min_points:
            break
        try:
            c2, r2, _, k2 = fit_circle_consensus(found)
        except ValueError:  # degenerate edge points: keep the rough circle
            break
        if not np.isfinite(c2).all() or np.hypot(*(c2 - c)) > max(2.0, 0.5 * r):
            break
        moved = np.hypot(*(c2 - c))
        c, r, used, pts, kept = c2, r2, int(k2.sum()), found, k2
        if moved < 0.5:
            break
    if camera is not None and pts is not None:
        cone = sphere_centre_pixel(camera, pts[kept])
        if cone is not None and np.hypot(*(cone - c)) < 0.25 * r + 1.0:
            c = cone
    elif pts is not None:
        # No lens model: a sphere off the axis is an ellipse, and a circle fitted by
        # consensus keeps one side of it. Where an ellipse fits the whole limb much better
        # than the circle (not a limb partly hidden, where neither does), take its centre.
        ell = fit_ellipse_limb(pts)
        if ell is not None:
            circle_rms = float(np.sqrt(np.mean((np.hypot(*(pts - c).T) - r) ** 2)))
            if ell[2] < 0.5 * circle_rms and np.hypot(*(ell[0] - c)) < 0.25 * r + 1.0:
                c, r = ell[0], ell[1]
    return c, r, used


def lens_circularity(camera, outline, axis) -> float:
    """`circularity` of a blob's outline (raw pixels ``(N, 2)``) on the tangent plane of `axis`.

    There a sphere's silhouette is round wherever it lies in the image
    (`silhouette.gnomonic`), so the shape test does not turn away a marker
    that the lens squeezed near the edge of a wide fisheye.
    """
    g = gnomonic(camera, outline, axis)
    if not np.isfinite(g).all() or len(g) < 3:
        return 0.0
    pts = g.astype(np.float32).reshape(-1, 1, 2)
    # The outline runs through boundary pixel centres: add back the half pixel
    # `circularity`'s pixel-count area does (scaled to the tangent plane).
    area = cv2.contourArea(pts) + 0.5 * cv2.arcLength(pts, True)
    return circularity(pts, area)


#: Where the lens draws a sphere further than this from a circle (px), its silhouette is fitted.
NOT_A_CIRCLE_PX = 0.3


def not_a_circle(camera, axis, half_angle, tol_px: float = NOT_A_CIRCLE_PX) -> bool:
    """Whether the lens draws this sphere more than `tol_px` away from a circle.

    The outline the lens predicts (`silhouette.cone_outline`) is fitted with a
    circle; where the worst point is off by more than `tol_px`, a circle
    fit would put the centre pixels off and the silhouette is fitted
    instead. Elsewhere (most of an ordinary fisheye's field) the circle fit
    through the image edge is kept: it is the better of the two on
    motion-blurred spheres, whose edge is no outline of any cone.
    """
    from .circle import fit_circle
    from .silhouette import cone_outline

    out = cone_outline(camera, axis, half_angle, 32)
    if not np.isfinite(out).all():
        return True
    c, R, _ = fit_circle(out)
    return float(np.abs(np.hypot(*(out - c).T) - R).max()) > tol_px


#: A blob this much longer than wide (axis ratio of its inertia ellipse) is taken as smeared.
SMEAR_RATIO = 1.08


def motion_smear(outline) -> tuple[np.ndarray, float, float, float] | None:
    """A sphere smeared by motion: ``(centre, radius, length, angle)`` from its outline, or None.

    A sphere moving ``b`` pixels during the exposure leaves a stadium: a disc
    of radius ``R`` swept along a segment. Its inertia ellipse has
    ``l_min = R^2 / 4`` and ``l_max = R^2 / 4 + b^2 / 12`` (second moments of
    the filled outline), so ``b = sqrt(12 (l_max - l_min))`` along the major
    axis. None when the blob is round (axis ratio below `SMEAR_RATIO`).
    """
    pts = np.asarray(outline, dtype=np.float32).reshape(-1, 1, 2)
    m = cv2.moments(pts)
    if m["m00"] <= 0:
        return None
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    if lmin <= 0 or np.sqrt(lmax / lmin) < SMEAR_RATIO:
        return None
    angle = 0.5 * np.arctan2(2 * mu11, mu20 - mu02)
    centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    return centre, 2.0 * np.sqrt(lmin) + 0.5, float(np.sqrt(12.0 * (lmax - lmin))), float(angle)


def edge_is_smeared(image, centre, radius, length, angle) -> bool:
    """Whether an elongated blob's edge is soft along its long axis and sharp across it.

    Motion blur over ``b`` pixels leaves an edge that falls about ``1 / b``
    per pixel along the motion and stays sharp across it; a sphere drawn as
    an ellipse (off a pinhole's axis, or a lentil of a marker) is sharp all
    round. `circle.edge_sharpness` on rays within 25 degrees of either axis:
    smeared when the long axis's edge is less than half as steep.
    """
    spread = np.radians(np.linspace(-25, 25, 5))
    along = np.concatenate([angle + spread, angle + np.pi + spread])
    across = along + np.pi / 2
    reach = 0.5 * length + 4.0

    def dirs(t):
        return np.column_stack([np.cos(t), np.sin(t)])

    sa = edge_sharpness(image, centre, radius + 0.5 * length, dirs(along), reach)
    sc = edge_sharpness(image, centre, radius, dirs(across), reach)
    if np.isfinite(sa).sum() < 3 or np.isfinite(sc).sum() < 3:
        return True  # cannot tell: keep the smear model (the blob is elongated)
    return bool(np.nanmedian(sa) < 0.5 * np.nanmedian(sc))


def refine_blurred(image, centre, radius, length, angle, camera=None, rounds: int = 2
                   ) -> tuple[np.ndarray, float]:
    """The centre of a motion-blurred sphere: the middle of its exposure.

    Where a sphere of radius ``R`` swept ``b`` pixels is half there (half the
    exposure covered the pixel), the image is the circle of radius ``R``
    about the sphere's mid-exposure position (except a flat of ``b^2 / 32 R``
    across the motion). So the edge is taken where the colour is half
    marker, half background (`circle.limb_points` with ``edge='mix'``), its
    band widened along the motion to span the smear, ``band + (b/2)|cos psi|``,
    and a circle fitted by consensus; then the cone's centre through the lens
    when the camera is known.
    """
    c, r = np.asarray(centre, dtype=np.float64), float(radius)
    n = 48
    theta = np.arange(n) * (2 * np.pi / n)
    dirs = np.column_stack([np.cos(theta), np.sin(theta)])
    base = float(np.clip(r / 5.0, 1.5, 4.0))
    bands = base + 0.5 * length * np.abs(np.cos(theta - angle))
    pts = kept = None
    for _ in range(rounds):
        found = limb_points(image, c, r, band=bands, directions=dirs, edge="mix")
        if len(found) < 12:
            break
        try:
            c2, r2, _, k2 = fit_circle_consensus(found)
        except ValueError:
            break
        if not np.isfinite(c2).all() or np.hypot(*(c2 - c)) > max(2.0, 0.5 * r + 0.5 * length):
            break
        c, r, pts, kept = c2, r2, found, k2
    if camera is not None and pts is not None:
        cone = sphere_centre_pixel(camera, pts[kept])
        if cone is not None and np.hypot(*(cone - c)) < 0.25 * r + 1.0:
            c = cone
    return c, r


def lens_limb(image, camera, axis, half_angle):
    """The sphere's silhouette fitted through the lens (`silhouette.fit_sphere_silhouette`),
    or None when its edge is not found (then `refine_limb` takes over)."""
    return fit_sphere_silhouette(image, camera, axis, half_angle)


def clean_mask(mask: np.ndarray, open_px: int = 3, close_px: int = 5) -> np.ndarray:
    """Morphological opening then closing with elliptical kernels (sizes in pixels)."""
    if open_px >= 2:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px, open_px))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
    if close_px >= 2:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    return mask


def _grow_blob(hsv: np.ndarray, contour: np.ndarray, hsv_ranges, grow, open_px, close_px):
    """Regrow one blob with `colour.hysteresis_mask` in its padded bounding box.

    Returns the grown blob's outer contour (window coordinates), or the
    input contour when growing finds nothing better, and whether the grown
    blob *runs on*: reaches an edge of the padded box that lies inside the
    window. A sphere's shaded underside ends within a few pixels of its
    lit part; a blob that grows to the box's edge is a patch of a larger
    surface of the marker's colour (a green carpet, a circuit board, a leaf).
    """
    x, y, w, h = cv2.boundingRect(contour)
    pad = int(max(3, 0.35 * max(w, h)))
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
                    camera=None) -> tuple[list[Candidate], str]:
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

    Returns
    -------
    candidates : list of Candidate
        Best score first, in raw-image pixels.
    reason : str
        Empty when there are candidates, else the miss reason with detail.
    """
    dmin, dmax = diameter_px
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
                continue
            c = g
        if any(interior_edges):
            x, y, w, h = cv2.boundingRect(c)
            if ((interior_edges[0] and x == 0) or (interior_edges[1] and y == 0)
                    or (interior_edges[2] and x + w >= W) or (interior_edges[3] and y + h >= H)):
                cut += 1
                continue
        area = cv2.contourArea(c) + 0.5 * cv2.arcLength(c, True)  # pixel-count area
        largest = max(largest, area)
        if area < min_area:
            small += 1
            continue
        if area > max_area:
            large += 1
            continue
        cone = None
        if camera is not None:
            cone = rough_cone(camera, c.reshape(-1, 2).astype(np.float64) + off)
        circ = (circularity(c, area) if cone is None
                else lens_circularity(camera, c.reshape(-1, 2).astype(np.float64) + off, cone[0]))
        if circ < min_circularity:
            shape_rejects.append(circ)
            continue
        # The limb fit needs a start within a pixel or two: fitEllipse is cheap.
        uv, r = contour_centre(c, "ellipse" if centre == "limb" else centre)
        uv = uv + off
        if centre == "limb" and image is not None:
            fit = None
            if cone is not None and not_a_circle(camera, *cone):
                fit = lens_limb(image, camera, *cone)
            if fit is not None:
                uv, r = fit["uv"], fit["radius_px"]
            else:
                smear = motion_smear(c.reshape(-1, 2).astype(np.float64) + off)
                if smear is not None and not edge_is_smeared(image, *smear):
                    smear = None  # elongated but sharp: an ellipse (off a pinhole's axis)
                if smear is not None:
                    uv, r = refine_blurred(image, *smear, camera=camera)
                else:
                    uv, r, _ = refine_limb(image, uv, r, camera=camera)
        d = 2 * r
        if d < dmin:
            small += 1
            smallest_d = min(smallest_d, d)
            continue
        if d > dmax:
            large += 1
            biggest_d = max(biggest_d, d)
            continue
        fill = min(1.0, area / (np.pi * r * r))
        out.append(Candidate(uv, r, area, circ, float(np.clip(circ * fill, 0, 1))))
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


class ContourDetector(Detector):
    """HSV mask + contours + circular blobs (the paper's Kalman-filter measurement).

    Parameters
    ----------
    markers, image_size, camera
        See `Detector`.
    diameter_px : (float, float), optional
        Accepted apparent marker diameters in pixels for every marker (or the
        flat options ``min_diameter_px``, ``max_diameter_px``, which a
        pipeline spec such as ``contour(min_diameter_px=20)`` can pass).
        Default: each marker's own ``MarkerSpec.diameter_px``, which the
        pipeline fills from the manifest or the calibration (`sizes`), else a
        wide range.
    min_area : float, optional
        Smallest blob area in px^2; default half the smallest disc. The paper
        used 900 px^2 at 1920x1440.
    min_circularity : float
        Smallest circularity of a candidate (1 a disc, 0.5 a 2:1 ellipse);
        default 0.7 (a 1.4:1 ellipse).
    min_diameter_px, max_diameter_px : float, optional
        The smallest and largest apparent marker diameter accepted, pixels.
    centre : {'limb', 'circle', 'centroid', 'ellipse', 'enclosing'}
        Sub-pixel centre method (see the module docstring).
    open_px, close_px : int, optional
        Kernel sizes of the mask cleaning; default scaled with the smallest diameter.
    grow : (float, float) or None
        Factors ``(s, v)`` on the S and V lower bounds of the hysteresis mask
        that recovers the shaded underside (`colour.hysteresis_mask`); default
        ``(0.7, 0.3)``. None uses the plain HSV mask (the paper's).
    coarse : int, optional
        Windows larger than 400x400 px (the whole frame) are searched on every
        ``coarse``-th pixel first and each blob found is measured at full
        resolution (`coarse_boxes`); default ``d_min / 6`` (2 at 1920x1440),
        1 searches at full resolution.
    preset : {'paper'}, optional
        The paper's measurement: ``centre='centroid'``, ``grow=None`` (plain
        HSV mask) and ``min_area`` 900 px^2 at 1920x1440, scaled with the
        image area; options given explicitly win.
    """

    name = "contour"

    def __init__(self, markers, image_size, camera=None, *, diameter_px=None,
                 min_area: float | None = None, min_circularity: float = 0.7,
                 centre: str | None = None, open_px: int | None = None,
                 close_px: int | None = None, grow=_UNSET, coarse: int | None = None,
                 preset: str | None = None, min_diameter_px: float | None = None,
                 max_diameter_px: float | None = None, **options):
        super().__init__(markers, image_size, camera, **options)
        if preset not in (None, "paper"):
            raise ValueError(f"unknown contour preset {preset!r}; valid: paper")
        if preset == "paper":
            centre = "centroid" if centre is None else centre
            grow = None if grow is _UNSET else grow
            if min_area is None:
                s = image_scale(self.image_size)
                min_area = PAPER_MIN_AREA_PX * s * s
        centre = "limb" if centre is None else centre
        grow = (0.7, 0.3) if grow is _UNSET else grow
        self.preset = preset
        if centre not in CENTRE_METHODS:
            raise ValueError(f"unknown centre method {centre!r}; valid: {', '.join(CENTRE_METHODS)}")
        self.diameters = detector_diameters(self.markers, self.image_size, diameter_px,
                                            min_diameter_px, max_diameter_px)
        self.diameter_px = union(self.diameters.values())
        if not 0 <= min_circularity <= 1:
            raise ValueError(f"min_circularity must be in [0, 1], got {min_circularity}")
        self.min_area = min_area
        self.min_circularity = float(min_circularity)
        self.centre = centre
        dmin = self.diameter_px[0]
        self.open_px = int(open_px) if open_px is not None else (3 if dmin >= 8 else 0)
        self.close_px = int(close_px) if close_px is not None else max(3, int(dmin / 4) | 1)
        self.grow = None if grow is None else (float(grow[0]), float(grow[1]))
        self.coarse = int(coarse) if coarse is not None else max(1, min(4, int(dmin / 6)))
        self._spec = {m.name: m for m in self.markers}

    def detect(self, frame, hints: Mapping[str, SearchHint] | None = None,
               markers: Sequence[str] | None = None) -> dict[str, MarkerObservation]:
        cache = FrameCache(frame.image)

        def search(win, spec):
            h, w = win.shape
            if self.coarse > 1 and h * w > COARSE_MIN_PIXELS:
                cands, why = self._coarse_to_fine(frame.image, cache, win, spec)
            else:
                cands, why = self._measure(frame.image, cache, win, spec)
            return drop_out_of_view(cands, why, self.camera)

        return windowed_search(
            self, hints, markers, search,
            lambda name, got: observation(name, *within_size(*got, self.diameters[name])))

    def _measure(self, image, cache, win: Window, spec) -> tuple[list[Candidate], str]:
        return find_candidates(
            cache.hsv(win), spec.hsv_ranges, win.offset, diameter_px=self.diameter_px,
            min_area=self.min_area, min_circularity=self.min_circularity, centre=self.centre,
            grow=self.grow, open_px=self.open_px, close_px=self.close_px, image=image,
            interior_edges=win.interior_edges(self.image_size), camera=self.camera)

    def _coarse_to_fine(self, image, cache, win: Window, spec) -> tuple[list[Candidate], str]:
        """Large windows: find colour blobs on a subsampled copy, measure each at full scale."""
        small = cache.coarse(win, self.coarse)
        boxes, why = coarse_boxes(small, spec.hsv_ranges, self.coarse, self.diameter_px,
                                  self.min_area)
        if not boxes:
            return [], why
        cands: list[Candidate] = []
        reasons = []
        dmax = self.diameter_px[1]
        for x0, y0, x1, y1 in boxes:
            pad = 4 + int(0.25 * max(x1 - x0, y1 - y0))
            sub = Window(max(win.x0, win.x0 + x0 - pad), max(win.y0, win.y0 + y0 - pad),
                         min(win.x1, win.x0 + x1 + pad), min(win.y1, win.y0 + y1 + pad))
            if max(sub.shape) > 3 * dmax:
                reasons.append(f"{REJECTED_SIZE}: a blob {x1 - x0}x{y1 - y0} px, larger than "
                               f"{dmax:.0f} px")
                continue
            got, r = self._measure(image, cache, sub, spec)
            cands.extend(got)
            if r:
                reasons.append(r)
        if cands:
            return sorted(cands, key=lambda c: -c.score), ""
        rank = {NO_COLOUR: 0, REJECTED_SIZE: 1, REJECTED_SHAPE: 2}
        reasons.sort(key=lambda r: -rank.get(r.split(":", 1)[0], 0))
        return [], reasons[0]


#: The shallower regrowth tried when a blob runs on (a marker touching a darker thing of its hue).
RUN_ON_RETRY = (0.9, 0.6)
COARSE_MIN_PIXELS = 400 * 400  # windows larger than this are searched coarse-to-fine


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


def windowed_search(det: Detector, hints, markers, search, observe) -> dict[str, MarkerObservation]:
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
        if key not in done:
            done[key] = search(win, spec)
        out[name] = observe(name, done[key])
    return out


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


def _requested(det: Detector, markers):
    known = [m.name for m in det.markers]
    if markers is None:
        return known
    bad = [m for m in markers if m not in known]
    if bad:
        raise ValueError(f"unknown marker(s) {', '.join(bad)}; this session has {', '.join(known)}")
    return list(markers)
