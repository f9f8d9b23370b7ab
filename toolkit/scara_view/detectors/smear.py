"""A sphere smeared by motion during the exposure: seen, and measured at mid-exposure.

A sphere of radius ``R`` that moves ``b`` pixels during the exposure leaves a
capsule (a stadium): across the motion its edge is as sharp as a still
sphere's, along it the marker's share of each pixel falls linearly over
``b |cos psi|`` pixels (``psi`` the angle between the ray from the centre and
the motion). `ramp_smear` measures that ramp on rays from the blob's centre
and fits ``b`` and the direction to it (`fit_ramps`): the smear as the edge
shows it. The blob's mask says little: its axis ratio and second moments
(`motion_smear`) are those of the sphere's shading and of the link it sits on
as much as of the motion (on the jumps session of `benchmarks/beyond.py` a
still elbow's moments give "smears" of 7-19 px, and a tip smeared 10 px an
axis ratio of 1.04, `benchmarks/smear_errors.py`).

Whether a blob is smeared is a matter of degree, and a blob on the fence must
not get one of two centres a pixel apart by the last bit of a float, which
differs between builds of numpy and OpenCV: `smeared_centre` gives the smear
model's centre a share that rises from 0 to 1 across a band of smear lengths
(`SMEAR_BAND_PX`; below it the limb fit is the better one, above it the
mid-exposure fit) and blends the two models' centres in between. Where the
ramps cannot be measured (too few rays with a clean edge against a brighter
background), the older test decides: the axis ratio (`SMEAR_BAND`) and the
edge's softness (`EDGE_BAND`).
"""

from __future__ import annotations

import cv2
import numpy as np

from .circle import (
    edge_sharpness,
    fit_circle,
    fit_circle_consensus,
    limb_points,
    sphere_centre_pixel,
)

#: A blob this much longer than wide (axis ratio of its inertia ellipse) is taken as smeared.
SMEAR_RATIO = 1.08
#: Axis ratios over which the smear model's share of the centre rises from 0 to 1.
SMEAR_BAND = (1.06, 1.10)
#: Edge ratios (`edge_softness`) over which the smear model's share falls from 1 to 0.
EDGE_BAND = (0.55, 0.65)
#: Smear lengths (px, `ramp_smear`) over which the smear model's share of the centre rises from 0
#: to 1. On the jumps session of `benchmarks/beyond.py` the limb fit is the better centre of a
#: sphere smeared less than 2-3 px (median 0.06 px against the mid-exposure fit's 0.10 on the tip),
#: the mid-exposure fit of one smeared more (0.09 against 0.69 px at 5-9 px); a still sphere's
#: ramps read 1-3 px (`benchmarks/smear_errors.py`).
SMEAR_BAND_PX = (2.5, 4.0)
#: `SMEAR_BAND_PX` where the lens draws the sphere further than `limb.NOT_A_CIRCLE_PX` from a
#: circle: its silhouette through the lens is the disc model there, which a circle through the
#: smear's edge does not beat on short smears (on the 165-degree session of `benchmarks/beyond.py`
#: a tip smeared 3.3 px: 0.08 px off through the lens, 0.6 px as a smear; on the hard session the
#: silhouette of a tip smeared 11-30 px was 2-5 px off).
LENS_SMEAR_BAND_PX = (3.5, 6.0)
#: `ramp_smear` measures spheres of this radius (px) or more: on smaller ones a still sphere's
#: ramps read 2-3.5 px (12 px spheres on a textured background, JPEG 90), as a smear would.
RAMP_MIN_RADIUS_PX = 8.0
#: `ramp_widths`: a ray counts when its colours between the 75 % and 25 % points of the ramp lie
#: within this share of the marker-to-background distance of the line between the two (a mix of
#: the two, not a third colour: a dark link, a shadow).
MIX_RESIDUAL = 0.25
#: `ramp_widths`: a ray counts where the marker's shading moves its colour towards the background's
#: by less than this (the ``a`` scale, per unit of darkening).
SHADE_KAPPA = 0.5


def motion_smear(outline, min_ratio: float = SMEAR_RATIO
                 ) -> tuple[np.ndarray, float, float, float] | None:
    """A sphere smeared by motion: ``(centre, radius, length, angle)`` from its outline, or None.

    A sphere moving ``b`` pixels during the exposure leaves a stadium: a disc
    of radius ``R`` swept along a segment. Its inertia ellipse has
    ``l_min = R^2 / 4`` and ``l_max = R^2 / 4 + b^2 / 12`` (second moments of
    the filled outline), so ``b = sqrt(12 (l_max - l_min))`` along the major
    axis. None when the blob is round (axis ratio below `min_ratio`).
    """
    m = _smear_moments(outline)
    if m is None or m[0] < min_ratio:
        return None
    return m[1:]


def _smear_moments(outline):
    """``(axis ratio, centre, radius, length, angle)`` of an outline's inertia ellipse, or None."""
    pts = np.asarray(outline, dtype=np.float32).reshape(-1, 1, 2)
    m = cv2.moments(pts)
    if m["m00"] <= 0:
        return None
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    common = np.sqrt(((mu20 - mu02) / 2) ** 2 + mu11 ** 2)
    lmax = (mu20 + mu02) / 2 + common
    lmin = (mu20 + mu02) / 2 - common
    if lmin <= 0:
        return None
    angle = 0.5 * np.arctan2(2 * mu11, mu20 - mu02)
    centre = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    return (float(np.sqrt(lmax / lmin)), centre, 2.0 * np.sqrt(lmin) + 0.5,
            float(np.sqrt(12.0 * (lmax - lmin))), float(angle))


def edge_is_smeared(image, centre, radius, length, angle) -> bool:
    """Whether an elongated blob's edge is soft at both ends of its long axis, sharp across it:
    `edge_softness` below 0.6, or unknown (then the blob's elongation decides)."""
    q = edge_softness(image, centre, radius, length, angle)
    return bool(not np.isfinite(q) or q < 0.6)


def edge_softness(image, centre, radius, length, angle) -> float:
    """Whether an elongated blob's edge is soft at both ends of its long axis, sharp across it.

    Motion blur over ``b`` pixels leaves an edge that falls about ``2 / b``
    per pixel at both ends of the motion and stays sharp across it. A blob
    elongated otherwise is not smeared: a sphere drawn as an ellipse (off a
    pinhole's axis, or a lentil of a marker) is sharp all round, and a sphere
    whose shaded side blends into a dark object behind it (a link) is soft at
    that end only. `circle.edge_sharpness` on rays within 25 degrees of each
    end and of the cross axis: the steeper end's median over the sides'
    (smeared below about 0.6), NaN when it cannot tell. (On the simulator's
    demo, whose spheres sit on the black links, a one-sided test took 30 of 40
    frames' elbows for smears.)
    """
    spread = np.radians(np.linspace(-25, 25, 5))
    reach = 0.5 * length + 4.0

    def sharpness(angles, r):
        rays = np.column_stack([np.cos(angles), np.sin(angles)])
        return edge_sharpness(image, centre, r, rays, reach)

    def steep(v):
        return _median(v[~np.isnan(v)]) if np.isfinite(v).sum() >= 2 else np.nan

    # Both ends in one call (each ray's sharpness is its own: the same floats as one call
    # an end, for less overhead).
    ends = sharpness(np.concatenate([angle + spread, angle + np.pi + spread]),
                     radius + 0.5 * length)
    front, back = steep(ends[:len(spread)]), steep(ends[len(spread):])
    sides = steep(sharpness(np.concatenate([angle + np.pi / 2 + spread,
                                            angle - np.pi / 2 + spread]), radius))
    if not np.isfinite([front, back, sides]).all() or sides <= 0:
        return np.nan
    return float(max(front, back) / sides)


def ramp_widths(image, centre, radius: float, band, n_rays: int = 48, step: float = 0.5,
                min_contrast: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """How wide the marker-to-background ramp of a blob's edge is along each ray (px).

    Along each of `n_rays` rays from `centre`, across the rough edge at
    `radius` (within `band`), the colours are projected on the line from the
    marker's colour to the background's, both fitted as straight lines in
    ``r`` inside and outside the band (as `circle.limb_points` does): ``a(r)``
    is the marker's share of the pixel, 1 on the marker, 0 off it. The width
    is the distance from its 75 % point to its 25 % point about the one place
    it crosses 1/2. For a sphere smeared ``b`` px along ``phi`` it is about
    ``sqrt(w0^2 + (b cos(theta - phi) / 2)^2)``, ``w0`` the lens's own blur.

    A ray counts only where the ramp can be nothing but a mix of the two: its
    colours lie within `MIX_RESIDUAL` of the line between them, and the
    marker's shading, which darkens it towards its limb (``k M``, ``k < 1``),
    moves it towards the background by less than `SHADE_KAPPA` ``(1 - k)``
    on the ``a`` scale (``kappa = M . (M - B) / |M - B|^2``): against a dark
    link behind (kappa 1.2 for the simulator's green and red on black), a
    shaded limb reads as a soft edge; against its pale table kappa is below 0.

    Returns the rays' angles and widths (NaN where a ray does not count).
    """
    from .circle import _line_fits, _line_values, sample_bilinear

    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    h, w = img.shape[:2]
    c = np.asarray(centre, dtype=np.float64).ravel()
    R = float(radius)
    theta = np.arange(n_rays) * (2 * np.pi / n_rays)
    dirs = np.column_stack([np.cos(theta), np.sin(theta)])
    band = float(band)
    base = float(np.clip(R / 5.0, 1.5, 4.0))
    reach = band + base
    widths = np.full(n_rays, np.nan)
    if not R > reach:
        return theta, widths
    off = np.arange(-reach, reach + 1e-9, step)
    r = R + off[None, :]
    u = c[0] + dirs[:, 0:1] * r
    v = c[1] + dirs[:, 1:2] * r
    inside_img = ((u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)).all(axis=1)
    prof = sample_bilinear(img, u, v)
    o = np.broadcast_to(off[None, :], (n_rays, len(off)))
    inner, outer = o <= -band, o >= band
    lines = _line_fits(off, prof, np.stack([inner, outer]))
    # The rays' colours at the rough edge first: those with too little contrast, or a shading
    # that reads as a ramp, are out whatever their ramps, and the rest is worked out on the
    # others' samples within the band alone (where everything below looks).
    k0 = int(np.searchsorted(off, 0.0))
    at0 = off[k0:k0 + 1]
    M0, B0 = _line_values(lines, at0, 0)[:, 0], _line_values(lines, at0, 1)[:, 0]  # (n_rays, C)
    d0 = M0 - B0
    dd0 = np.maximum((d0 * d0).sum(axis=1), 1e-9)
    ok = inside_img & (np.sqrt(dd0) >= min_contrast)
    # How far the marker's shading (k M, k < 1) moves a towards the background: (1 - k) kappa.
    kappa = (M0 * (M0 - B0)).sum(axis=1) / dd0
    ok &= kappa < SHADE_KAPPA
    rows = np.flatnonzero(ok)
    if len(rows) == 0:
        return theta, widths
    cols = np.flatnonzero(np.abs(off) <= band)
    c0, c1 = int(cols[0]), int(cols[-1]) + 1                 # the band: off[c0:c1]
    sub = tuple(x[:, rows] for x in lines)
    offm = off[c0:c1]
    M, B = _line_values(sub, offm, 0), _line_values(sub, offm, 1)   # (K, Lm, C)
    pr = prof[rows, c0:c1]
    d = M - B
    dd = np.maximum((d * d).sum(axis=2), 1e-9)
    a = ((pr - B) * d).sum(axis=2) / dd
    res = np.sqrt(((pr - B - a[..., None] * d) ** 2).sum(axis=2) / dd)
    above = a >= 0.5
    cross = above[:, :-1] & ~above[:, 1:]
    good = cross.sum(axis=1) == 1
    k = np.argmax(cross, axis=1)
    idx = np.arange(c1 - c0)[None, :]
    hi = (a >= 0.75) & (idx <= k[:, None])
    lo = (a <= 0.25) & (idx > k[:, None])
    good &= hi.any(axis=1) & lo.any(axis=1)
    i75 = c1 - c0 - 1 - np.argmax(hi[:, ::-1], axis=1)
    i25 = np.argmax(lo, axis=1)
    span = (idx >= i75[:, None]) & (idx <= i25[:, None])
    good &= np.where(span, res, 0.0).max(axis=1) <= MIX_RESIDUAL
    # (A ray's 75 % and 25 % points lie inside the band, never at the ends of its samples.)
    ks = np.arange(len(rows))
    i75c, i25c = np.clip(i75, 0, c1 - c0 - 2), np.clip(i25, 1, c1 - c0 - 1)
    a75, a75n = a[ks, i75c], a[ks, i75c + 1]
    a25p, a25 = a[ks, i25c - 1], a[ks, i25c]
    r75 = off[c0 + i75c] + (a75 - 0.75) / np.maximum(a75 - a75n, 1e-9) * step
    r25 = off[c0 + i25c - 1] + (a25p - 0.25) / np.maximum(a25p - a25, 1e-9) * step
    widths[rows[good]] = (r25 - r75)[good]
    return theta, widths


def fit_ramps(theta, widths, max_length: float, min_rays: int = 12, cap_px: float = 1.0,
              end_deg: float = 35.0, min_end_rays: int = 2, min_side_rays: int = 3
              ) -> tuple[float, float] | None:
    """A smear's length and direction from its edge's ramp widths (`ramp_widths`), or None.

    Fits ``width = sqrt(w0^2 + (b cos(theta - phi) / 2)^2)``, ``w0^2`` the
    median of what each ray's squared width leaves, by the sum of each ray's misfit capped
    at `cap_px` (a ray grazing a link counts as one miss, not as its size):
    over a grid of directions (6 degrees) and lengths (0.5 px, up to
    `max_length`), then finer about the best (1.5 degrees, 0.125 px). None
    when fewer than `min_rays` rays count, or when either end of the motion
    has fewer than `min_end_rays` rays within `end_deg` of it: a ramp seen at
    one end only may be anything soft on that side. No smear (length 0) when
    either end is not softer than the sharper side (their median widths, a
    side seen on `min_side_rays` rays at least) by half of what the fit gives
    them: a few wide rays on one side (or a smear whose ends' ramps overrun
    the band: `ramp_smear`).
    """
    ok = np.isfinite(widths)
    if ok.sum() < min_rays:
        return None
    th, w = np.asarray(theta, dtype=np.float64)[ok], np.asarray(widths, dtype=np.float64)[ok]
    w2 = w * w
    n = len(w)
    kth = [n // 2 - 1, n // 2] if n % 2 == 0 else [n // 2]

    def costs(c2, qb):
        """The fit's cost of each grid cell: ``c2`` its rays' ``cos^2`` (K, N), ``qb`` its
        ``b^2 / 4`` (K,)."""
        q = qb[:, None] * c2
        # w0^2: the median over the rays of w^2 - q (as np.median: the middle one, or the mean
        # of the middle two), partitioned in place.
        d = np.subtract(w2, q)
        d.partition(kth, axis=1)
        med = d[:, kth[0]] if len(kth) == 1 else (d[:, kth[0]] + d[:, kth[1]]) / 2.0
        np.add(q, np.maximum(med, 0.0)[:, None], out=q)
        np.sqrt(q, out=q)
        np.subtract(q, w, out=q)
        np.abs(q, out=q)
        np.minimum(q, cap_px, out=q)
        return q.sum(axis=1)

    def best(phis, bs, prune=False):
        c2 = np.cos(th[None, :] - phis[:, None]) ** 2                      # (P, N)
        qb = 0.25 * bs ** 2
        P, B = len(phis), len(bs)
        if not prune:
            cell = np.arange(P * B)
            cost = costs(np.repeat(c2, B, axis=0), np.tile(qb, P))
        else:
            # Each ray's misfit is at least what its smear alone, b |cos| / 2, overruns its width
            # by (w0^2 >= 0), capped: a lower bound of each cell's cost, rising with b. Cells are
            # costed in order of their bound until the next bound exceeds the best cost found:
            # none after it can be the least (nor tie with it), and the least is the full grid's.
            # The bound is taken at every fourth length and held up to the next (it rises with b).
            half = np.abs(np.cos(th[None, :] - phis[:, None]))              # (P, N)
            lb = np.clip((0.5 * bs[::4])[None, :, None] * half[:, None, :] - w, 0.0,
                         cap_px).sum(axis=2)
            lb = np.repeat(lb, 4, axis=1)[:, :B]
            order = np.argsort(lb, axis=None, kind="stable")
            lbs = lb.ravel()[order]
            got, done, top_cost = [], 0, np.inf
            chunk = max(P, len(order) // 8)
            while done < len(order) and lbs[done] <= top_cost + 1e-9:
                end = min(len(order), done + chunk)
                end = done + int(np.searchsorted(lbs[done:end], top_cost + 1e-9, side="right"))
                idx = order[done:end]
                c = costs(c2[idx // B], qb[idx % B])
                got.append((idx, c))
                top_cost = min(top_cost, float(c.min()))
                done = end
            cell = np.concatenate([g[0] for g in got])
            cost = np.concatenate([g[1] for g in got])
        m = cost.min()
        k = int(cell[cost == m].min())      # the first of the least, as np.argmin over the grid
        i, j = divmod(k, B)
        return float(phis[i]), float(bs[j])

    top = max(float(max_length), 1.0)
    phi, b = best(np.radians(np.arange(0.0, 180.0, 6.0)), np.arange(0.0, top + 1e-9, 0.5),
                  prune=True)
    phi, b = best(phi + np.radians(np.arange(-4.5, 4.6, 1.5)),
                  np.clip(b + np.arange(-0.5, 0.51, 0.125), 0.0, top))
    phi = float(phi % np.pi)
    dev = np.abs((th - phi + np.pi) % (2 * np.pi) - np.pi)
    near = np.radians(end_deg)
    front, back = dev < near, dev > np.pi - near
    if min(front.sum(), back.sum()) < min_end_rays:
        return None
    # The sides: the rays across the motion, on either side (one may be shaded).
    across = (th - phi) % (2 * np.pi)
    left, right = np.abs(across - np.pi / 2) < near, np.abs(across - 1.5 * np.pi) < near
    sides = [_median(w[k]) for k in (left, right) if k.sum() >= min_side_rays]
    if b > 0.0 and sides:
        # Each end must be softer than the sharper side by half what the fit says at least: a
        # few wide rays on one side (a textured background, a link's edge) are no smear.
        w0 = min(sides)
        want = 0.5 * (np.sqrt(w0 * w0 + 0.25 * b * b) - w0)
        if min(_median(w[front]), _median(w[back])) - w0 < want:
            return 0.0, phi
    return b, phi


def ramp_smear(image, centre, radius: float, longest: float = 0.0) -> tuple[float, float] | None:
    """A blob's smear ``(length, angle)`` (px, radians) from its edge's ramps, or None.

    `ramp_widths` in a band of ``clip(R / 5, 1.5, 4) + 0.3 R`` about the edge
    and `fit_ramps`: the ramps' 25-75 % points lie in it for smears up to
    about four times the band, the colours fitted beyond it are the marker's
    and the background's for smears up to twice. Where that band cannot tell,
    or sees no smear, and the outline is elongated by more than twice the band
    (`longest`, its moments' length), the ramps overrun it: they are read once
    more in one that holds them, up to ``0.6 R`` (the marker's colour is then
    fitted from a few pixels off its centre), and where that cannot tell
    either, nor can the ramps. (A wider band where the first one could tell
    made things worse: on a shaded sphere it reaches the highlight.) None when
    the ramps cannot tell (`fit_ramps`), or the sphere's radius is under
    `RAMP_MIN_RADIUS_PX`.
    """
    R = float(radius)
    if not (np.isfinite(R) and R >= RAMP_MIN_RADIUS_PX) or not np.all(np.isfinite(centre)):
        return None
    base = float(np.clip(R / 5.0, 1.5, 4.0))
    band = base + 0.3 * R
    got = fit_ramps(*ramp_widths(image, centre, R, band), 2.0 * R)
    if (got is None or got[0] == 0.0) and longest > 2.0 * band:
        wider = min(base + 0.5 * float(longest) + 2.0, base + 0.6 * R)
        got = fit_ramps(*ramp_widths(image, centre, R, wider), 2.0 * R) if wider > band + 0.5 else None
    return got


#: `capsule_roundness`: the smear lies within this many degrees of the blob's long axis (and of
#: the motion the tracker predicts, when it moves enough to say), explains the blob's length
#: within `CAPSULE_LENGTH_TOL` of itself (and 3 px), and the blob is as wide as the sphere within
#: `CAPSULE_WIDTH` of its apparent size, when known.
CAPSULE_ANGLE_DEG = 20.0
CAPSULE_LENGTH_TOL = 0.35
CAPSULE_WIDTH = (0.8, 1.3)
#: `capsule_roundness`: a smear longer than the predicted motion over a frame interval by this
#: factor (plus 3 standard deviations and 3 px) is not the marker's.
MOTION_SLACK = 1.25
#: `capsule_roundness`: a capsule is taken only where the tracker predicts the motion this well
#: (its standard deviation over a frame interval, px): at a camera's rate. Frames seconds apart
#: (the jumps sessions) have none worth the name, and there the image alone would take the hard
#: session's 29 px smears, measured 4 px off along the motion (joint 2's p95 0.41 -> 0.75 deg).
CAPSULE_MOTION_SD_PX = 10.0


def capsule_roundness(image, outline, expected_radius: float | None = None, motion=None,
                      motion_sd: float = float("nan")) -> float | None:
    """How round a blob elongated by a smear is once the smear is taken off, or None.

    A sphere smeared along its motion is a capsule, not a disc; its circularity
    (`shape.circularity`) falls with the smear (0.67 for a 34 px sphere
    smeared 29 px, the hard session's tip, turned away as not round). It is
    taken for one when its edge shows a smear (`ramp_smear`, at least
    `SMEAR_BAND_PX`'s end; where the ramps cannot tell, soft at both ends of
    its long axis and sharp across, `edge_softness` below `EDGE_BAND`) that
    lies along its long axis and explains its length (the outline's moments,
    `motion_smear`: `CAPSULE_ANGLE_DEG`, `CAPSULE_LENGTH_TOL`), when it is as
    wide as the sphere where it is looked for (`expected_radius`,
    `CAPSULE_WIDTH`), and when the tracker predicts the marker's `motion`
    over the time since the last frame (px) well (its standard deviation
    `motion_sd` at most `CAPSULE_MOTION_SD_PX`) and the smear is no longer
    than that (`MOTION_SLACK`: an exposure lasts a frame interval at most)
    and, where the motion is clear, along it. Returns the blob's circularity
    with the smear's ``b^2 / 12`` taken off its long axis' second moment,
    times its solidity; None without such a prediction.
    """
    if motion is None or not np.all(np.isfinite(motion)):
        return None
    if not (np.isfinite(motion_sd) and motion_sd <= CAPSULE_MOTION_SD_PX):
        return None
    pts = np.asarray(outline, dtype=np.float64).reshape(-1, 2)
    m = _smear_moments(pts)
    if m is None:
        return None
    ratio, centre, radius, length, angle = m
    seen = ramp_smear(image, centre, radius, longest=length)
    if seen is None:
        q = edge_softness(image, centre, radius, length, angle)
        if not (np.isfinite(q) and q < EDGE_BAND[0]):
            return None
        b, phi = length, angle
    elif seen[0] >= SMEAR_BAND_PX[1]:
        b, phi = seen
    else:
        return None
    if _angle_off(phi, angle) > CAPSULE_ANGLE_DEG:
        return None
    if abs(b - length) > CAPSULE_LENGTH_TOL * b + 3.0:
        return None
    if expected_radius is not None and np.isfinite(expected_radius) and expected_radius > 0:
        if not CAPSULE_WIDTH[0] <= radius / float(expected_radius) <= CAPSULE_WIDTH[1]:
            return None
    move = float(np.hypot(*np.asarray(motion, dtype=np.float64)))
    sd = float(motion_sd) if np.isfinite(motion_sd) else 0.0
    if b > MOTION_SLACK * (move + 3.0 * sd) + 3.0:
        return None
    if move > 3.0 * sd + 5.0:
        towards = float(np.arctan2(motion[1], motion[0]))
        if _angle_off(phi, towards) > CAPSULE_ANGLE_DEG + 5.0:
            return None
    lmin = ((radius - 0.5) / 2.0) ** 2
    lmax = lmin + max(length * length - b * b, 0.0) / 12.0
    f32 = pts.astype(np.float32).reshape(-1, 1, 2)
    hull = cv2.contourArea(cv2.convexHull(f32))
    area = cv2.contourArea(f32) + 0.5 * cv2.arcLength(f32, True)
    solidity = min(1.0, area / hull) if hull > 0 else 0.0
    return float(np.sqrt(lmin / lmax) * solidity)


def _median(x) -> float:
    """`np.median` of a small 1-D array, from one sort (the middle value, or the mean of the
    middle two; NaN when empty or with a NaN): np.median's own overhead was most of its cost on
    the few dozen values it is asked for here."""
    s = np.sort(np.asarray(x, dtype=np.float64).ravel())
    n = len(s)
    if n == 0 or np.isnan(s[-1]):
        return float("nan")
    h = n // 2
    return float(s[h]) if n % 2 else float((s[h - 1] + s[h]) / 2.0)


def _angle_off(a: float, b: float) -> float:
    """Degrees between two directions of a line (mod 180)."""
    return abs((np.degrees(a - b) + 90.0) % 180.0 - 90.0)


def _ramp(x: float, lo: float, hi: float) -> float:
    """0 below `lo`, 1 above `hi`, linear between."""
    return float(np.clip((x - lo) / (hi - lo), 0.0, 1.0))


def smear_share(image, outline, radius: float | None = None, fallback: bool = True,
                band_px=SMEAR_BAND_PX) -> tuple[float, tuple | None]:
    """The smear model's share of a blob's centre (0-1) and the smear ``(centre, radius, length,
    angle)`` (`refine_blurred`'s start), or ``(0, None)``.

    The smear as its edge's ramps show it (`ramp_smear`, about the centre of
    the blob's outline, at `radius`, default the outline's half-width): the
    share rises across `band_px` (`SMEAR_BAND_PX`) of its length. Where the ramps cannot
    tell, the older test: the product of two ramps, the axis ratio across
    `SMEAR_BAND` (rising) and `edge_softness` across `EDGE_BAND` (falling;
    an edge that cannot be judged counts as soft, as in `edge_is_smeared`),
    with the outline's moments as the smear; not with `fallback` False (an
    outline that the lens draws elongated: its axis ratio is the lens's).
    """
    m = _smear_moments(outline)
    if m is None:
        return 0.0, None
    R = m[2] if radius is None or not np.isfinite(radius) or radius <= 0 else float(radius)
    seen = ramp_smear(image, m[1], R, longest=m[3] if m[0] >= SMEAR_BAND[1] else 0.0)
    if seen is not None:
        w = _ramp(seen[0], *band_px)
        return w, ((m[1], R, seen[0], seen[1]) if w > 0.0 else None)
    if not fallback:
        return 0.0, None
    w = _ramp(m[0], *SMEAR_BAND)
    if w == 0.0:
        return 0.0, None
    smear = m[1:]
    q = edge_softness(image, *smear)
    if np.isfinite(q):
        w *= 1.0 - _ramp(q, *EDGE_BAND)
    return w, (smear if w > 0.0 else None)


def smeared_centre(image, outline, uv, radius, camera=None, expected_radius: float | None = None,
                   disc=None) -> tuple[np.ndarray, float, float, tuple | None]:
    """A blob's centre and radius, the smear model's share of them and the smear.

    The disc model's centre (`limb.refine_limb` from the rough start `uv`,
    `radius`, or `disc`, a ``(centre, radius)`` measured already: the
    silhouette through the lens), then `smear_share` at the sphere's radius
    (`expected_radius`, the marker's apparent size where it lies, when known:
    `base.SearchHint.marker_radius_px`). Smeared (share 1), the centre is
    `refine_blurred`'s; between the two models both are blended by the share,
    so that the centre moves continuously with the blob's shape: a blob on a
    threshold is not put a pixel one way or the other by the last bits of a
    float. Returns ``(centre, radius, share, smear)``, the smear ``(centre,
    radius, length, angle)`` or None.

    With the sphere's size known, the smear's circle is started at it. The
    disc model is measured only where it has a share (below 1).
    """
    from .limb import refine_limb

    known = expected_radius is not None and np.isfinite(expected_radius) and expected_radius > 0
    R = float(expected_radius) if known else None
    # Where the lens draws the sphere elongated, the outline's elongation says nothing of a smear.
    w, smear = smear_share(image, outline, fallback=disc is None,
                           band_px=SMEAR_BAND_PX if disc is None else LENS_SMEAR_BAND_PX)
    if w < 1.0:  # the disc model's centre has a share (not measured where it has none)
        if disc is None:
            c, r, _ = refine_limb(image, uv, radius, camera=camera)
        else:
            c, r = disc
        c, r = np.asarray(c, dtype=np.float64), float(r)
    if w <= 0.0:
        return c, r, 0.0, None
    # Started at the sphere's size where it is known: the outline's half-width overstates it
    # on a long smear, and a circle started too large was pulled off by one side's edge (a dark
    # link behind: 9 px on the hard session's 20 px smears).
    cs, rs = refine_blurred(image, smear[0], R if known else smear[1], smear[2], smear[3],
                            camera=camera)
    cs = np.asarray(cs, dtype=np.float64)
    if w >= 1.0:
        return cs, float(rs), 1.0, smear
    return (1.0 - w) * c + w * cs, float((1.0 - w) * r + w * rs), w, smear


def centre_blurred_or_not(image, outline, uv, radius, camera=None) -> tuple[np.ndarray, float]:
    """A blob's centre and radius: `refine_blurred` if it is smeared, `limb.refine_limb` if not,
    blended between (`smeared_centre` without its share)."""
    return smeared_centre(image, outline, uv, radius, camera)[:2]


def refine_blurred(image, centre, radius, length, angle, camera=None, rounds: int = 3
                   ) -> tuple[np.ndarray, float]:
    """The centre of a motion-blurred sphere: the middle of its exposure.

    Where a sphere of radius ``R`` swept ``b`` pixels is half there (half the
    exposure covered the pixel), the image is the circle of radius ``R``
    about the sphere's mid-exposure position (except a flat of ``b^2 / 32 R``
    across the motion). So the edge is taken where the colour is half
    marker, half background (`circle.limb_points` with ``edge='mix'``), its
    band widened along the motion to span the smear, ``band + (b/2)|cos psi|``,
    and a circle fitted by consensus, then refitted by least squares to the
    points within 2.5 of their spread (`fit_circle_inliers`); then the cone's
    centre through the lens when the camera is known. (On a smeared sphere
    the edge points scatter by 0.3-0.8 px; the consensus circle alone, which
    keeps those within 0.5 px of the best triple's, moved by up to 0.6 px
    from one round to the next on the jumps session's smears of 5-13 px.)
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
            c2, r2, k2 = fit_circle_inliers(found, c2, r2, k2)
        except ValueError:
            break
        if not np.isfinite(c2).all() or np.hypot(*(c2 - c)) > max(2.0, 0.5 * r + 0.5 * length):
            break
        moved = np.hypot(*(c2 - c))
        c, r, pts, kept = c2, r2, found, k2
        if moved < 0.05:
            break
    if camera is not None and pts is not None:
        cone = sphere_centre_pixel(camera, pts[kept])
        if cone is not None and np.hypot(*(cone - c)) < 0.25 * r + 1.0:
            c = cone
    return c, r


def fit_circle_inliers(points, centre, radius, kept, spread: float = 2.5, floor_px: float = 1.0,
                       min_points: int = 12, rounds: int = 2):
    """A circle refitted by least squares to the points within ``max(floor_px, spread * s)`` of
    it, ``s`` the robust spread (1.4826 MAD) of their distances to it; ``(centre, radius,
    kept)``, the input's where fewer than `min_points` would be left."""
    p = np.asarray(points, dtype=np.float64)
    c, r, k = np.asarray(centre, dtype=np.float64), float(radius), kept
    refitted = False
    for _ in range(rounds):
        res = np.hypot(*(p - c).T) - r
        s = 1.4826 * _median(np.abs(res - _median(res)))
        new = np.abs(res) <= max(floor_px, spread * s)
        if new.sum() < min_points:
            break
        if refitted and np.array_equal(new, k):
            break  # the same points: the same circle again
        c, r, _ = fit_circle(p[new])
        k, refitted = new, True
    return c, r, k
