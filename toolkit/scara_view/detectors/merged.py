"""A marker merged with a blob of its colour, measured from the arc of its outline that is its own.

Where a marker touches or overlaps something of its colour (the red tip in
front of a tomato, a tomato hanging in front of it, the green elbow on a
leaf), the colour mask holds one blob for both, and that blob's centre is
neither's. The blob's outline, though, is made of pieces of each
silhouette: where the marker meets the background its own limb is on the
outline, whichever of the two is in front (the union of two discs is bounded
by an arc of each). So the marker is the circle *of its own apparent size*
that a long stretch of the outline follows and that no part of the outline
cuts into; the rest of the outline belongs to the other object.

Steps (`separate`):

1. **Plane.** Through a wide lens a sphere is not round in the image but is
   on the plane tangent to the view sphere at its ray (`silhouette.gnomonic`);
   with a camera the outline is mapped there, at the ray of the tracker's
   prediction (or of the blob's centroid), where a sphere near that ray is a
   circle of radius ``f tan(alpha)`` (``alpha`` its angular radius). Without
   one, the image is the plane.
2. **Hypotheses** (`circle_arcs`). Circles through triples of outline points
   a fixed distance apart along it (spanning 90 and 150 degrees of a circle
   of the expected radius: `circle.circle_through`), kept where their radius
   is the marker's (``radius_range``).
3. **Votes.** Each circle scores the outline points within ``tol`` of it,
   less twice the points lying more than ``2 tol`` inside it: the marker's
   disc lies wholly within the blob, so no outline point cuts into it, while
   a small circle laid inside a larger object's arc, or across the notch
   where the two meet, is cut. The best circle is refitted to its points
   (`circle.fit_circle`), its points chosen again, twice.
4. **Support.** The share of the circle's angle (36 bins of 10 degrees)
   its points cover must be at least ``min_support`` (0.4, 144 degrees):
   shorter arcs are too weakly curved to place a centre. The points of an
   accepted arc are taken off the outline and the search repeats for
   another (the other object may be of the marker's size too: which arc is
   the marker is the caller's choice, here the association's geometry and
   prediction; for a marker touching its own mirror image in a glossy
   surface it would be the upper one).
5. **Sub-pixel** (`refine_arc`). `circle.limb_points` on the image along the
   rays of the arc only (its own limb, not the edge against the other
   object), a consensus circle fit, and through the lens the sphere's centre
   (`circle.sphere_centre_pixel`). With a known apparent size the radius of
   a short arc is held to it.

The blob's own centre is never a result: every centre comes from an arc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import MERGED  # noqa: F401  (the reason code of a marker that could not be told apart)
from .circle import circle_through, fit_circle, fit_circle_consensus, limb_points
from .silhouette import _basis, gnomonic, pixel_rays

#: Angular bins of `arc_support`.
SUPPORT_BINS = 36


@dataclass(frozen=True)
class Arc:
    """A circle that part of an outline follows.

    Attributes
    ----------
    centre : (2,) ndarray
        Its centre, in the plane it was found in.
    radius : float
    support : float
        Share of the circle's angle its points cover (0-1).
    rms : float
        RMS distance of its points from the circle.
    kept : (N,) bool ndarray
        The outline points on it.
    """

    centre: np.ndarray
    radius: float
    support: float
    rms: float
    kept: np.ndarray


def arc_support(points, centre, bins: int = SUPPORT_BINS) -> float:
    """Share of the angle around `centre` that `points` (``(K, 2)``) cover, in `bins` bins."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if not len(p):
        return 0.0
    ang = np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0])
    k = np.floor((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    return float(len(np.unique(k)) / bins)


def fit_circle_radius(points, radius: float, centre, iterations: int = 8) -> np.ndarray:
    """The centre of a circle of known `radius` through `points`: Gauss-Newton from `centre`.

    Minimises ``sum (|p_i - c| - R)^2`` over ``c`` alone; ``d r_i / d c = -(p_i - c) / |p_i - c|``.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(centre, dtype=np.float64).copy()
    for _ in range(iterations):
        d = p - c
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        J = -d / dist[:, None]
        res = dist - radius
        try:
            step = np.linalg.solve(J.T @ J + 1e-9 * np.eye(2), -(J.T @ res))
        except np.linalg.LinAlgError:
            break
        c += step
        if np.abs(step).max() < 1e-4:
            break
    return c


def _hypotheses(p, radius_range, step):
    """Circles through outline triples spanning 90 and 150 degrees of the expected circle."""
    n = len(p)
    lo, hi = radius_range
    r_mid = float(np.sqrt(lo * hi))
    idx = []
    i = np.arange(n)
    for span in (90.0, 150.0):
        s = max(2, int(round(r_mid * np.radians(span) / 2 / step)))
        if 2 * s >= n:
            continue
        idx.append(np.column_stack([i, (i + s) % n, (i + 2 * s) % n]))
    if not idx:
        return np.empty((0, 2)), np.empty(0)
    idx = np.concatenate(idx)
    centres, radii = circle_through(p[idx[:, 0]], p[idx[:, 1]], p[idx[:, 2]])
    ok = np.isfinite(radii) & (radii >= lo) & (radii <= hi)
    return centres[ok], radii[ok]


def circle_arcs(points, radius_range, tol: float = 1.0, min_support: float = 0.4,
                max_arcs: int = 3, expected: float | None = None) -> list[Arc]:
    """The circles of a radius in `radius_range` that long arcs of an outline follow.

    Parameters
    ----------
    points : (N, 2) array_like
        The outline, ordered along it (a contour), in a plane where the
        marker is round.
    radius_range : (float, float)
        Radii a marker may have there.
    tol : float
        Distance of a point on a circle, in the plane's units.
    min_support : float
        Smallest share of the circle's angle an arc must cover (`arc_support`).
    max_arcs : int
        Arcs to find at most.
    expected : float, optional
        The marker's radius when it is known: an arc whose free fit leaves
        `radius_range` is fitted at this radius instead (`fit_circle_radius`).

    Returns
    -------
    list of Arc
        Best supported first.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    lo, hi = (float(v) for v in radius_range)
    if n < 12 or not 0 < lo < hi:
        return []
    step = float(np.hypot(*np.diff(np.vstack([p, p[:1]]), axis=0).T).mean())
    centres, radii = _hypotheses(p, (lo, hi), max(step, 1e-6))
    if not len(radii):
        return []
    res = np.hypot(p[None, :, 0] - centres[:, None, 0], p[None, :, 1] - centres[:, None, 1]) - radii[:, None]
    cut = (res < -2 * tol).sum(axis=1)
    free = np.ones(n, bool)
    alive = np.ones(len(radii), bool)
    arcs: list[Arc] = []
    while len(arcs) < max_arcs and alive.any():
        votes = ((np.abs(res) <= tol) & free[None, :]).sum(axis=1) - 2 * cut
        votes[~alive] = -n
        best = int(np.argmax(votes))
        if votes[best] < 6:
            break
        c, r = centres[best], radii[best]
        kept = (np.abs(np.hypot(*(p - c).T) - r) <= tol) & free
        for _ in range(2):
            if kept.sum() < 6:
                break
            try:
                c2, r2, _ = fit_circle(p[kept], iterations=3)
            except ValueError:  # collinear points: a straight stretch, no circle
                break
            if not lo <= r2 <= hi:
                if expected is None:
                    break
                r2 = float(expected)
                c2 = fit_circle_radius(p[kept], r2, c)
            c, r = c2, r2
            kept = (np.abs(np.hypot(*(p - c).T) - r) <= tol) & free
        alive[best] = False
        alive &= np.hypot(*(centres - c).T) > 0.5 * r  # this circle is decided
        d = np.hypot(*(p - c).T) - r
        support = arc_support(p[kept], c)
        if kept.sum() < 6 or support < min_support or (d < -2 * tol).sum() > max(2, 0.05 * n):
            continue
        rms = float(np.sqrt(np.mean(d[kept] ** 2)))
        arcs.append(Arc(np.asarray(c, float), float(r), support, rms, kept))
        free &= ~kept
    arcs.sort(key=lambda a: -a.support)
    return arcs


def plane_radius(camera, uv, radius: float) -> tuple[np.ndarray, float] | None:
    """The ray of a sphere's centre pixel and its silhouette's radius on the tangent plane there.

    `radius` is the silhouette's mean distance from `uv` in the image (px);
    its angular radius is ``alpha = radius / s`` with ``s`` the lens's mean
    scale across the outline (`silhouette.outline_scale`, px per radian), and
    on the tangent plane (scaled by the mean focal length ``f``) the
    silhouette is the circle of radius ``f tan(alpha)``. None where the lens
    has no ray for `uv`.
    """
    from .silhouette import outline_scale

    axis = pixel_rays(camera, np.asarray(uv, dtype=np.float64)[None])[0]
    if not np.isfinite(axis).all():
        return None
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    scale = float(np.nanmean(outline_scale(camera, axis, max(radius, 1.0) / f, 16)))
    if not np.isfinite(scale) or scale <= 0:
        return None
    return axis, float(f * np.tan(min(radius / scale, 1.5)))


def leaves_circle(outline, uv, radius: float, camera=None, share: float = 0.15,
                  rays=None) -> bool:
    """Whether a blob's outline leaves the circle fitted to it: something of its colour touches it.

    A lone sphere's outline lies on its limb, or inside it where something
    hides part of it; an outline of which more than `share` lies beyond the
    fitted circle by over ``max(2 px, 0.2 radius)`` holds more than the
    sphere. With a camera it is judged on the tangent plane of the centre's
    ray (`plane_radius`), where the sphere is round; `rays`, if given, are the
    outline's `pixel_rays` (computed once by a caller that needs them too).
    """
    out = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    if len(out) < 8 or not np.isfinite(radius) or radius <= 0:
        return False
    centre, rho = np.asarray(uv, dtype=np.float64), float(radius)
    if camera is not None:
        pr = plane_radius(camera, uv, radius)
        g = None if pr is None else _to_plane(camera, out, pr[0], rays)
        if g is None:
            return False
        out, centre, rho = g, np.zeros(2), pr[1]
    beyond = np.hypot(*(out - centre).T) > rho + max(2.0, 0.2 * rho)
    return bool(beyond.mean() > share)


def _to_plane(camera, outline, axis, rays=None):
    """The outline on the tangent plane at `axis` (`silhouette.gnomonic`), or None."""
    g = gnomonic(camera, outline, axis, rays=rays)
    return g if np.isfinite(g).all() else None


def _from_plane(camera, g, axis) -> np.ndarray:
    """Raw pixels of tangent-plane points ``(K, 2)`` at `axis` (inverse of `gnomonic`)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    e1, e2 = _basis(a)
    f = 0.5 * (camera.K[0, 0] + camera.K[1, 1])
    g = np.asarray(g, dtype=np.float64).reshape(-1, 2)
    rays = a[None, :] + (g[:, :1] / f) * e1[None, :] + (g[:, 1:] / f) * e2[None, :]
    return camera.rays_to_pixel(rays / np.linalg.norm(rays, axis=1, keepdims=True))


def arc_directions(points, centre, margin_deg: float = 15.0, n_rays: int = 72,
                   hole_deg: float = 25.0) -> np.ndarray:
    """Directions (radians) of `n_rays` even rays from `centre` that lie on the arc `points` span.

    The points' angles about `centre` are sorted; a gap between neighbours
    wider than `hole_deg` (or three times their median spacing) is a hole,
    and the rest is the arc. Rays within `margin_deg` of an end of the arc
    are left out: there the outline turns onto the other object.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return np.empty(0)
    ang = np.sort(np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    hole = max(np.radians(hole_deg), 3.0 * float(np.median(gaps)))
    theta = np.arange(n_rays) * (2 * np.pi / n_rays) - np.pi
    # A ray is on the arc when it lies inside no hole widened by the margin at both ends.
    m = np.radians(margin_deg)
    keep = np.ones(n_rays, bool)
    for i in np.flatnonzero(gaps > hole):
        start = ang[i] - m
        width = gaps[i] + 2 * m
        keep &= np.mod(theta - start, 2 * np.pi) > width
    return theta[keep]


def turning(outline, span: int) -> np.ndarray:
    """Signed turn (radians) of the outline at each point over `span` points either side.

    The angle from ``p[i] - p[i - span]`` to ``p[i + span] - p[i]``, positive where
    the outline bends round the blob (convex) and negative where it bends into
    it (a concave corner), whichever way the contour runs.
    """
    p = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    a = p - np.roll(p, span, axis=0)
    b = np.roll(p, -span, axis=0) - p
    t = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
    x, y = p[:, 0], p[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))  # > 0: counter-clockwise
    return t if area2 >= 0 else -t


#: A corner of `has_corner` lies at least this share of the radius inside the blob's convex hull.
#: Where a marker touches or overlaps a thing 1.3-3 times its size (a quarter to half its radius
#: overlapping), the notch between them is 0.43-1.26 radii deep; a lone sphere's mask is dented
#: by its pixels, JPEG and a dark stalk below it by up to 0.19 radius (the demo's tip, 8-10 px
#: in radius: 1.3-1.6 px), with the turn of a corner over its few pixels.
CORNER_DEPTH = 0.3


def hull_depth(outline) -> np.ndarray:
    """Each outline point's distance (px) inside the outline's convex hull (0 on the hull)."""
    import cv2

    p = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    h = cv2.convexHull(p.astype(np.float32)).reshape(-1, 2).astype(np.float64)
    if len(h) < 3:
        return np.zeros(len(p))
    e = np.roll(h, -1, axis=0) - h
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.maximum(np.hypot(*e.T), 1e-12)[:, None]
    # Inward normals: the hull's centroid lies on their side of every edge.
    sign = np.sign(((h.mean(axis=0) - h) * n).sum(axis=1))
    n *= np.where(sign == 0, 1.0, sign)[:, None]
    d = ((p[:, None, :] - h[None, :, :]) * n[None, :, :]).sum(axis=2)  # (N, M), >= 0 inside
    return np.maximum(d.min(axis=1), 0.0)


def has_corner(outline, radius: float, min_turn_deg: float = 20.0,
               min_depth: float = CORNER_DEPTH) -> bool:
    """Whether an outline bends into the blob anywhere: a concave corner, where two things meet.

    A corner is where the outline turns into the blob (`turning` over half
    `radius` of outline either side below ``-min_turn_deg``) at a point that
    lies at least ``min_depth * radius`` inside the blob's convex hull
    (`hull_depth`, `CORNER_DEPTH`): over a small marker's few pixels a dent
    of a pixel or two turns as sharply as a corner, but is not as deep.
    """
    p = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    step = float(np.hypot(*np.diff(np.vstack([p, p[:1]]), axis=0).T).mean())
    span = max(2, int(round(0.5 * radius / max(step, 1e-6))))
    if 2 * span >= len(p):
        return False
    bent = turning(p, span) <= -np.radians(min_turn_deg)
    if not bent.any():
        return False
    return bool(hull_depth(p)[bent].max() >= max(1.0, min_depth * radius))


def notched(outline, kept, radius: float, step: float = 1.0,
            min_turn_deg: float = 20.0) -> bool:
    """Whether the outline turns into a notch at both ends of an arc: where two things meet.

    Where a marker meets another object, the outline bends into the blob (a
    concave corner: `turning` below ``-min_turn_deg`` over half or a third of
    the marker's radius either side); where an arc is the rounded end of one thing (a
    leaf's tip, the end of a streak) it runs on from it convex. Each end of
    the arc (along the outline, `kept` its points) must have such a corner
    within one `radius` of it; `step` is the outline's mean point spacing.
    """
    kept = np.asarray(kept, bool)
    n = len(kept)
    if kept.all() or not kept.any():
        return False
    # The turn over a few outline pixels is coarse (steps of the pixel grid): the sharper of the
    # turns over half and over a third of the radius, the latter only where that is 3 points or
    # more (below, a third of a radius is 2 points, and two pixels of a larger thing's outline
    # turn as sharply as a corner).
    half = max(2, int(round(0.5 * radius / max(step, 1e-6))))
    third = int(round(radius / 3 / max(step, 1e-6)))
    spans = [k for k in {half, third} if k >= 2 and (k == half or k >= 3) and 2 * k < n]
    if not spans:
        return False
    bend = np.min([turning(outline, k) for k in spans], axis=0)
    reach = max(2, int(np.ceil(radius / max(step, 1e-6))))
    # The arc's ends: its points on either side of the longest stretch of outline off it.
    idx = np.flatnonzero(kept)
    gaps = np.diff(np.concatenate([idx, idx[:1] + n]))
    i = int(np.argmax(gaps))
    last, first = idx[i], idx[(i + 1) % len(idx)]
    near = np.arange(-reach, reach + 1)
    lim = -np.radians(min_turn_deg)
    return bool(bend[(first + near) % n].min() <= lim and bend[(last + near) % n].min() <= lim)


@dataclass(frozen=True)
class Separated:
    """A marker measured from its arc of a merged blob: raw-pixel centre, radius and support."""

    uv: np.ndarray
    radius: float
    support: float
    rms: float
    used: int  # sub-pixel edge points of the final fit


def _fit_arc(points, expected: float | None):
    """Consensus circle through limb points of an arc (`circle.fit_circle_consensus`), held
    to the `expected` radius where the arc is short or its free radius is implausible.

    Returns ``(centre, radius, rms, kept, support)`` or None.
    """
    try:
        c, r, rms, kept = fit_circle_consensus(points)
    except ValueError:
        return None
    support = arc_support(points[kept], c, SUPPORT_BINS)
    if expected is not None and (support < FIXED_RADIUS_BELOW
                                 or abs(r - expected) > 0.15 * expected + 1.0):
        c = fit_circle_radius(points[kept], float(expected), c)
        r = float(expected)
        rms = float(np.sqrt(np.mean((np.hypot(*(points[kept] - c).T) - r) ** 2)))
    return (c, float(r), float(rms), kept, support) if np.isfinite(c).all() else None


#: An arc covering less than this share of its circle is fitted at the expected radius.
FIXED_RADIUS_BELOW = 0.4


def refine_arc(image, uv, radius: float, arc_outline, camera=None, expected: float | None = None,
               margin_deg: float = 15.0, min_points: int = 8) -> Separated | None:
    """Sub-pixel centre of a marker from its own limb: edge points on its arc's rays only.

    `arc_outline` are the outline pixels on the arc (raw px); rays from `uv`
    within the arc's angles, less `margin_deg` at each end (where the
    outline turns onto the other object), are searched for the limb
    (`circle.limb_points`) and fitted by consensus (`_fit_arc`). With a
    camera the fit is made on the plane tangent to the view sphere at the
    centre's ray (`silhouette.gnomonic`), where the sphere is a circle of
    radius ``f tan(alpha)``, and repeated at the new centre until it moves
    less than 0.01 px (three times at most): a cone fitted to part of a
    limb is as poorly held as a free circle, this one is not. An arc
    shorter than `FIXED_RADIUS_BELOW` of its circle is fitted at the
    `expected` radius when that is known. None when too few edge points are
    found or the fit leaves the arc.
    """
    c = np.asarray(uv, dtype=np.float64)
    theta = arc_directions(arc_outline, c, margin_deg)
    if len(theta) < min_points:
        return None
    dirs = np.column_stack([np.cos(theta), np.sin(theta)])
    pts = limb_points(image, c, radius, directions=dirs)
    if len(pts) < min_points:
        return None
    if camera is None:
        fit = _fit_arc(pts, expected)
        if fit is None:
            return None
        centre, r, rms, kept, support = fit
    else:
        centre, r = c, float(radius)
        for _ in range(3):
            pr = plane_radius(camera, centre, r)
            g = None if pr is None else _to_plane(camera, pts, pr[0])
            if g is None:
                return None
            rho_e = None if expected is None else plane_radius(camera, centre, expected)[1]
            fit = _fit_arc(g, rho_e)
            if fit is None:
                return None
            gc, rho, rms, kept, support = fit
            new = _from_plane(camera, gc[None], pr[0])[0]
            ring = gc + rho * np.column_stack([np.cos(theta), np.sin(theta)])
            r = float(np.hypot(*(_from_plane(camera, ring, pr[0]) - new).T).mean())
            moved = float(np.hypot(*(new - centre)))
            centre = new
            if not np.isfinite(centre).all() or moved < 0.01:
                break
    if not np.isfinite(centre).all() or np.hypot(*(centre - c)) > max(2.0, 0.3 * radius):
        return None
    return Separated(np.asarray(centre, float), float(r), support, float(rms), int(kept.sum()))


def separate(image, outline, radius_range, camera=None, near=None, expected: float | None = None,
             tol: float = 1.0, min_support: float = 0.4) -> list[Separated]:
    """The markers of a blob that holds a marker and something of its colour, from their arcs.

    Parameters
    ----------
    image : (H, W, 3) ndarray
        The raw frame.
    outline : (N, 2) array_like
        The blob's outer contour, raw pixels (boundary pixel centres), in order.
    radius_range : (float, float)
        The marker's apparent radii, pixels.
    camera : CameraModel, optional
        Find the arcs on the tangent plane of the view sphere (module docstring).
    near : (2,) array_like, optional
        Where the marker is predicted (raw px): the tangent plane's ray.
    expected : float, optional
        The marker's apparent radius there, pixels, when known.
    tol, min_support
        As `circle_arcs` takes them.

    Returns
    -------
    list of Separated
        Best supported first; empty when no arc of the marker's size is found.
    """
    out = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    if len(out) < 12:
        return []
    lo, hi = (float(v) for v in radius_range)
    exp = None if expected is None else float(expected)
    if camera is not None:
        ref = np.asarray(near, float) if near is not None else out.mean(axis=0)
        axis = pixel_rays(camera, ref[None])[0]
        plane = _to_plane(camera, out, axis) if np.isfinite(axis).all() else None
        if plane is None:
            camera = None
    if camera is None:
        plane = out
    # Outline pixels are the centres of the blob's boundary pixels, half a pixel inside.
    arcs = circle_arcs(plane, (lo - 0.5, hi - 0.5), tol, min_support,
                       expected=None if exp is None else exp - 0.5)
    step = float(np.hypot(*np.diff(np.vstack([out, out[:1]]), axis=0).T).mean())
    found = []
    for a in arcs:
        if not notched(out, a.kept, a.radius, step):
            continue  # an arc the outline runs on from smoothly: the end of one thing, not two
        if camera is not None:
            uv = _from_plane(camera, a.centre[None], axis)[0]
            ring = a.centre + (a.radius + 0.5) * np.column_stack(
                [np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
                 np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False))])
            r_img = float(np.hypot(*(_from_plane(camera, ring, axis) - uv).T).mean())
        else:
            uv, r_img = a.centre, a.radius + 0.5
        if not np.isfinite(uv).all():
            continue
        fine = refine_arc(image, uv, r_img, out[a.kept], camera, exp)
        if fine is not None:  # an arc whose limb the image does not show is not measured
            found.append(fine)
    return found
