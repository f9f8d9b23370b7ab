"""Camera intrinsics from views of a flat target: fit, per-view residuals, outliers, coverage.

For views ``i`` with board points ``X_ij`` (mm, ``Z = 0``) seen at raw pixels
``u_ij``, the fit minimises the reprojection error over the intrinsics
``(K, D)`` and one pose ``(R_i, t_i)`` per view::

    min  sum_ij || u_ij - project(K, D, R_i X_ij + t_i) ||^2

with ``cv2.fisheye.calibrate`` (Kannala-Brandt, flags
``CALIB_RECOMPUTE_EXTRINSIC | CALIB_FIX_SKEW``) or ``cv2.calibrateCamera``
(Brown-Conrady ``k1 k2 p1 p2 k3``). The RMS of a view is
``sqrt(mean_j ||u_ij - project(...)||^2)``.

Robustness, in this order:

1. single corners whose residual is far off the rest (``> max(1 px, median +
   5 sigma)``, ``sigma = 1.4826 MAD`` of all residual lengths) are dropped, the
   worst of each view at a time, and the fit repeated, so one bad corner does
   not cost its view;
2. views whose RMS is far above the rest are outliers: ``rms_i > max(median +
   5 sigma, 2 median, 0.3 px)`` with ``sigma = 1.4826 MAD`` over views. They
   are dropped and the fit repeated (up to three rounds), unless
   ``keep_outliers``.

Coverage says where in the image the corners were: a distortion model is
only measured where there were corners and extrapolated elsewhere.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import cv2
import numpy as np

from ..geometry.camera import CameraModel

#: Fewer usable views than this cannot be calibrated.
MIN_VIEWS = 4
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
GRID = (8, 6)


@dataclass(frozen=True)
class View:
    """Corners of the target in one photo (the input of a fit).

    Parameters
    ----------
    name : str
        The photo's file name.
    object_points : (N, 3) array_like
        Board coordinates (mm, ``Z = 0``).
    image_points : (N, 2) array_like
        Raw pixels.
    ids : (N,) array_like of int, optional
        Corner ids (default ``0..N-1``).
    """

    name: str
    object_points: np.ndarray
    image_points: np.ndarray
    ids: np.ndarray | None = None

    def __post_init__(self):
        obj = np.asarray(self.object_points, np.float64).reshape(-1, 3)
        img = np.asarray(self.image_points, np.float64).reshape(-1, 2)
        if len(obj) != len(img):
            raise ValueError(f"{self.name}: {len(obj)} object points but {len(img)} image points")
        ids = np.arange(len(obj)) if self.ids is None else np.asarray(self.ids, int).ravel()
        object.__setattr__(self, "object_points", obj)
        object.__setattr__(self, "image_points", img)
        object.__setattr__(self, "ids", ids)


@dataclass
class ViewFit:
    """How one view fits the calibrated camera.

    ``residuals`` are ``observed - reprojected`` pixels of every corner of the
    view (NaN rows for corners dropped as outliers, see ``corner_used``).
    ``used`` is False for a view dropped as an outlier (its residuals then
    come from its own pose fitted to the final intrinsics).
    """

    view: View
    rvec: np.ndarray
    tvec: np.ndarray
    residuals: np.ndarray
    corner_used: np.ndarray
    used: bool = True
    reason: str | None = None

    @property
    def name(self) -> str:
        return self.view.name

    @property
    def rms_px(self) -> float:
        r = self.residuals[self.corner_used]
        return float(np.sqrt(np.mean(np.sum(r * r, axis=1)))) if len(r) else float("nan")

    def reprojected(self) -> np.ndarray:
        return self.view.image_points - self.residuals


@dataclass
class Coverage:
    """Where the corners of the used views lie in the image.

    Attributes
    ----------
    grid : (rows, cols) ndarray of int
        Corner count per cell of a ``GRID`` (8 x 6) split of the image.
    cell_fraction : float
        Fraction of the cells with at least one corner.
    edge_gap_px : dict
        Distance from each image edge (``left``, ``right``, ``top``,
        ``bottom``) to the nearest corner.
    radius_fraction : float
        Largest corner distance from the principal point over the largest
        distance of an image pixel from it (clipped by the fisheye circle).
    ring_sectors : float
        Fraction of 8 angular sectors that have a corner in the outer ring
        (beyond 70 % of that largest radius).
    """

    grid: np.ndarray
    cell_fraction: float
    edge_gap_px: dict
    radius_fraction: float
    ring_sectors: float

    def warnings(self, image_size) -> list[str]:
        w, h = image_size
        out = []
        far = {k: v for k, v in self.edge_gap_px.items()
               if v > 0.1 * (w if k in ("left", "right") else h)}
        if far:
            sides = ", ".join(f"{k} {v:.0f} px" for k, v in far.items())
            out.append(f"corners never come near the image edges ({sides} away): the "
                       "distortion there is extrapolated; add photos with the target at the edges")
        if self.radius_fraction < 0.85 or self.ring_sectors < 0.75:
            out.append(f"the outer ring of the image is poorly covered (corners reach "
                       f"{100 * self.radius_fraction:.0f} % of the radius, "
                       f"{100 * self.ring_sectors:.0f} % of the outer sectors): the lens "
                       "model is extrapolated there")
        if self.cell_fraction < 0.6:
            out.append(f"only {100 * self.cell_fraction:.0f} % of the image has corners: "
                       "spread the target over the whole view")
        return out


@dataclass
class IntrinsicsResult:
    """The calibrated camera and how well it fits.

    Attributes
    ----------
    camera : CameraModel
        With ``rms_px`` set.
    rms_px : float
        Overall reprojection RMS of the used views and corners.
    views : list of ViewFit
        Every view that had corners, in input order (``used`` says whether it
        entered the fit).
    rejected : list of (str, str)
        Photos left out before the fit (no target, too few corners): name, reason.
    coverage : Coverage
    warnings : list of str
    corners_dropped : int
        Single corners dropped as outliers.
    """

    camera: CameraModel
    rms_px: float
    views: list[ViewFit]
    rejected: list[tuple[str, str]] = field(default_factory=list)
    coverage: Coverage | None = None
    warnings: list[str] = field(default_factory=list)
    corners_dropped: int = 0

    @property
    def used_views(self) -> list[ViewFit]:
        return [v for v in self.views if v.used]

    @property
    def outliers(self) -> list[ViewFit]:
        return [v for v in self.views if not v.used]


# -- the fit ------------------------------------------------------------------

def _fit(model, views, masks, image_size):
    """One OpenCV calibration over the used corners: (K, D, rvecs, tvecs, rms)."""
    obj = [v.object_points[m] for v, m in zip(views, masks, strict=True)]
    img = [v.image_points[m] for v, m in zip(views, masks, strict=True)]
    if model == "fisheye":
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
            [o.reshape(-1, 1, 3) for o in obj], [i.reshape(-1, 1, 2) for i in img],
            tuple(image_size), np.eye(3), np.zeros(4), flags=flags, criteria=_CRITERIA)
    else:
        rms, K, D, rvecs, tvecs = cv2.calibrateCamera(
            [o.astype(np.float32) for o in obj], [i.astype(np.float32) for i in img],
            tuple(image_size), None, None, criteria=_CRITERIA)
    return (np.asarray(K, float), np.asarray(D, float).ravel(),
            [np.asarray(r, float).ravel() for r in rvecs],
            [np.asarray(t, float).ravel() for t in tvecs], float(rms))


def project(camera: CameraModel, object_points, rvec, tvec) -> np.ndarray:
    """Raw pixels ``(N, 2)`` of board points ``(N, 3)`` at pose ``(rvec, tvec)``."""
    obj = np.asarray(object_points, np.float64).reshape(-1, 1, 3)
    rvec = np.ascontiguousarray(rvec, np.float64).reshape(3, 1)
    tvec = np.ascontiguousarray(tvec, np.float64).reshape(3, 1)
    if camera.model == "fisheye":
        px, _ = cv2.fisheye.projectPoints(obj, rvec, tvec, camera.K, camera.D)
    else:
        px, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, camera.D)
    return px.reshape(-1, 2)


def view_pose(camera: CameraModel, view: View):
    """Pose ``(rvec, tvec)`` of a view's board for a known camera (PnP on normalized points)."""
    xy = camera.pixel_to_normalized(view.image_points)
    ok, rvec, tvec = cv2.solvePnP(view.object_points, xy.reshape(-1, 1, 2), np.eye(3), None,
                                  flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        ok, rvec, tvec = cv2.solvePnP(view.object_points, xy.reshape(-1, 1, 2), np.eye(3), None)
    rvec, tvec = cv2.solvePnPRefineLM(view.object_points, xy.reshape(-1, 1, 2), np.eye(3), None,
                                      rvec, tvec)
    return rvec.ravel(), tvec.ravel()


def _robust_sigma(x) -> float:
    x = np.asarray(x, float)
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


def outlier_threshold(rms) -> float:
    """Per-view RMS above which a view is an outlier: ``max(med + 5 sigma, 2 med, 0.3 px)``."""
    med = float(np.median(rms))
    return max(med + 5 * _robust_sigma(rms), 2 * med, 0.3)


def coverage(camera: CameraModel, points) -> Coverage:
    """Coverage of the image by corner pixels ``(N, 2)`` (see `Coverage`)."""
    w, h = camera.image_size
    pts = np.asarray(points, float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    gx, gy = GRID
    grid = np.zeros((gy, gx), int)
    if len(pts):
        ci = np.clip((pts[:, 0] + 0.5) / w * gx, 0, gx - 1).astype(int)
        ri = np.clip((pts[:, 1] + 0.5) / h * gy, 0, gy - 1).astype(int)
        np.add.at(grid, (ri, ci), 1)
    gaps = {"left": w, "right": w, "top": h, "bottom": h}
    if len(pts):
        gaps = {"left": float(pts[:, 0].min() + 0.5), "right": float(w - 0.5 - pts[:, 0].max()),
                "top": float(pts[:, 1].min() + 0.5), "bottom": float(h - 0.5 - pts[:, 1].max())}
    c = camera.K[:2, 2]
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    r_max = float(np.linalg.norm(corners - c, axis=1).max())
    circle = camera.valid_mask_radius()
    if circle is not None:
        r_max = min(r_max, circle)
    d = pts - c
    r = np.hypot(d[:, 0], d[:, 1])
    ring = r > 0.7 * r_max
    sectors = np.unique(((np.arctan2(d[ring, 1], d[ring, 0]) + np.pi) / (2 * np.pi) * 8)
                        .astype(int) % 8)
    return Coverage(grid, float((grid > 0).mean()), gaps,
                    float(r.max() / r_max) if len(r) else 0.0, len(sectors) / 8)


def calibrate_intrinsics(views, model: str, image_size, *, keep_outliers: bool = False,
                         rejected=None, min_views: int = MIN_VIEWS) -> IntrinsicsResult:
    """Calibrate a camera from views of a flat target.

    Parameters
    ----------
    views : sequence of View
        Corners per usable photo (at least `min_views`).
    model : {'fisheye', 'pinhole'}
        Lens model to fit.
    image_size : (int, int)
        ``(width, height)`` of the photos.
    keep_outliers : bool
        Keep views whose RMS is far above the rest (they are still reported).
    rejected : list of (str, str), optional
        Photos already left out (name, reason), passed through to the result.
    min_views : int
        Fewest views a fit may use.

    Returns
    -------
    IntrinsicsResult

    Raises
    ------
    ValueError
        Unknown model, too few views, or a fit that does not converge.
    """
    if model not in ("fisheye", "pinhole"):
        raise ValueError(f"camera model {model!r} is not one of fisheye, pinhole")
    views = list(views)
    if len(views) < min_views:
        raise ValueError(f"{len(views)} usable views of the target, at least {min_views} are "
                         "needed (10-20 recommended)")
    image_size = (int(image_size[0]), int(image_size[1]))
    masks = [np.ones(len(v.object_points), bool) for v in views]
    used = np.ones(len(views), bool)

    reasons = {}

    def run():
        while True:
            sel = np.flatnonzero(used)
            try:
                K, D, rvecs, tvecs, rms = _fit(model, [views[i] for i in sel],
                                               [masks[i] for i in sel], image_size)
                break
            except cv2.error as e:
                # cv2.fisheye starts every view's pose from an undistorted homography; a
                # view near the edge of a very wide lens can defeat it ("Cannot compute the
                # initial pose for input array N"). Leave that view out and fit the rest.
                # OpenCV sets `err` on the cv2.error class, not on the error raised: an error
                # built in Python would carry the last real one's text. str(e) is this error's.
                text = str(e).strip().splitlines()[-1] if str(e).strip() else "no message"
                m = re.search(r"input array (\d+)", text)
                if m is None or int(m.group(1)) >= len(sel) or used.sum() - 1 < min_views:
                    raise ValueError(f"the {model} calibration failed ({text}); check "
                                     "the photos in the Rerun view for wrong corners") from None
                bad = int(sel[int(m.group(1))])
                used[bad] = False
                reasons[bad] = "left out: its first pose estimate is degenerate for the lens model"
        if not (np.isfinite(K).all() and np.isfinite(D).all()):
            raise ValueError(f"the {model} calibration did not converge")
        cam = CameraModel(model, K, D, image_size, rms)
        res = {}
        for k, i in enumerate(sel):
            res[i] = views[i].image_points - project(cam, views[i].object_points, rvecs[k],
                                                      tvecs[k]), rvecs[k], tvecs[k]
        return cam, res

    cam, res = run()
    # 1. single corners far off: the worst of a view at a time, then refit
    dropped = 0
    for _ in range(5):
        lengths = np.concatenate([np.linalg.norm(res[i][0][masks[i]], axis=1) for i in res])
        limit = max(1.0, float(np.median(lengths)) + 5 * _robust_sigma(lengths))
        n0 = dropped
        for i in res:
            r = np.linalg.norm(res[i][0], axis=1)
            r[~masks[i]] = 0
            worst = int(np.argmax(r))
            if r[worst] > limit and masks[i].sum() > 6:
                masks[i][worst] = False
                dropped += 1
        if dropped == n0:
            break
        cam, res = run()
    # 2. outlier views
    for _ in range(3):
        if keep_outliers:
            break
        rms = {i: float(np.sqrt(np.mean(np.sum(res[i][0][masks[i]] ** 2, axis=1)))) for i in res}
        thr = outlier_threshold(list(rms.values()))
        bad = [i for i in rms if rms[i] > thr]
        if not bad or used.sum() - len(bad) < min_views:
            break
        for i in bad:
            used[i] = False
            reasons[i] = (f"outlier: RMS {rms[i]:.2f} px > {thr:.2f} px "
                          f"(median {np.median(list(rms.values())):.2f} px)")
        cam, res = run()
    fits = []
    for i, v in enumerate(views):
        if used[i]:
            r, rvec, tvec = res[i]
        else:
            rvec, tvec = view_pose(cam, v)
            r = v.image_points - project(cam, v.object_points, rvec, tvec)
        fits.append(ViewFit(v, rvec, tvec, r, masks[i].copy(), bool(used[i]), reasons.get(i)))
    all_r = np.concatenate([f.residuals[f.corner_used] for f in fits if f.used])
    rms_all = float(np.sqrt(np.mean(np.sum(all_r ** 2, axis=1))))
    cam = CameraModel(model, cam.K, cam.D, image_size, rms_all)
    cov = coverage(cam, np.concatenate([f.view.image_points for f in fits if f.used]))
    warnings = cov.warnings(image_size)
    if keep_outliers:
        rms = [f.rms_px for f in fits]
        thr = outlier_threshold(rms)
        for f in fits:
            if f.rms_px > thr:
                warnings.append(f"{f.name}: RMS {f.rms_px:.2f} px is far above the rest "
                                f"(> {thr:.2f} px), kept because of --keep-outliers")
    if used.sum() < 8:
        warnings.append(f"only {int(used.sum())} views were used: 10-20 give a steadier fit")
    return IntrinsicsResult(cam, rms_all, fits, list(rejected or []), cov, warnings, dropped)
