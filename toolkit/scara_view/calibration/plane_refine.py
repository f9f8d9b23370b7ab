"""Refine the marker plane from the session's own frames: the arm is a calibration target.

Whatever the joints do, the elbow marker stays ``L1`` from the base and the
tip ``L2`` from the elbow. A plane homography that is wrong (a target that
did not lie where the manifest says, ``marker_plane_offset_mm`` off, a
tilted target) maps the detected markers to points that break those
distances: a plane 10 mm too far from the camera scales the world by about
5 % and puts the tip 27 mm off.

The plane is refitted as the plane ``n . X = d`` in the camera frame
(``|n| = 1``; two angles of tilt about the old normal and ``d``). A pixel's
ray ``r`` (`CameraModel.pixel_to_normalized`) meets it at ``X = d r / (n . r)``,
so every frame gives the base ``B``, elbow ``E`` and tip ``T`` in millimetres
and the residuals

    e1 = |E - B| - L1,     e2 = |T - E| - L2      (mm)

minimised over ``(tilt, d)`` with a robust loss (``scipy.optimize.least_squares``,
``soft_l1``, 2 mm), so a frame where a distractor was taken for a marker does
not pull the plane. ``B`` is one point for the session (the median of the
base's pixels: the base does not move).

The distances do not fix the plane's own axes. The new world frame has its
origin at the base's point (the contract's origin) and its ``+y`` along the
old plane's ``+y`` projected onto the new plane (``rotation about the base
from the existing plane``), or, with encoder angles, turned about the base
so that the elbows' angles match the encoders' joint 1 on average (circular
mean of the differences). Then ``H = [e_x, e_y, B]`` (columns, camera frame)
is the new ``world_to_normalized``.

Needs frames where the arm moved: the elbow at different joint-1 angles, or
the tip at different joint-2 angles, or both (at least 8 frames with elbow
and tip).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ..geometry.camera import CameraModel
from ..geometry.kinematics import wrap_angle
from ..geometry.plane import PlaneHomography

MIN_FRAMES = 8
LOSS_SCALE_MM = 2.0


@dataclass(frozen=True)
class LinkResiduals:
    """How far the detected markers are from the link lengths, mm.

    Attributes
    ----------
    elbow, tip : (N,) ndarray
        ``|E - B| - L1`` and ``|T - E| - L2`` per frame (NaN where a marker is missing).
    """

    elbow: np.ndarray
    tip: np.ndarray

    def rms(self) -> tuple[float, float]:
        return tuple(float(np.sqrt(np.nanmean(r ** 2))) if np.isfinite(r).any() else float("nan")
                     for r in (self.elbow, self.tip))

    def max_abs(self) -> tuple[float, float]:
        return tuple(float(np.nanmax(np.abs(r))) if np.isfinite(r).any() else float("nan")
                     for r in (self.elbow, self.tip))

    def median_abs(self) -> tuple[float, float]:
        return tuple(float(np.nanmedian(np.abs(r))) if np.isfinite(r).any() else float("nan")
                     for r in (self.elbow, self.tip))


@dataclass
class PlaneRefinement:
    """The refined plane and what changed.

    Attributes
    ----------
    plane : PlaneHomography
        The refined ``world_to_normalized`` (``rms_mm``: RMS of the link residuals after).
    before, after : LinkResiduals
        Residuals with the old and the new plane.
    n_frames : int
        Frames with elbow or tip that entered the fit.
    yaw_from : str
        ``plane`` (the old plane's axes) or ``encoders``.
    distance_mm : (float, float)
        The plane's distance from the camera centre, old and new.
    tilt_deg : float
        Angle between the old and the new plane normal.
    origin_shift_mm : float
        How far the world origin moved (measured in the new plane).
    yaw_deg : float
        Turn of the world axes about the base from the old plane's (0 unless
        taken from the encoders).
    """

    plane: PlaneHomography
    before: LinkResiduals
    after: LinkResiduals
    n_frames: int
    yaw_from: str
    distance_mm: tuple[float, float]
    tilt_deg: float
    origin_shift_mm: float
    yaw_deg: float
    notes: list[str] = field(default_factory=list)


def _rays(camera: CameraModel, uv) -> np.ndarray:
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    xy = camera.pixel_to_normalized(uv)
    return np.concatenate([xy, np.ones((len(xy), 1))], axis=1)


def plane_in_camera(plane: PlaneHomography) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]:
    """The marker plane of a homography as ``n . X = d`` in the camera frame, and its axes.

    ``H ~ [r1 r2 t]``: scaled so that its first two columns have unit length
    on average and ``t_z > 0`` (the world origin in front of the camera).

    Returns
    -------
    n, d, e_x, e_y, origin
        Unit normal (towards the camera's side: ``d > 0``), distance, the
        world's unit axes and origin in the camera frame.
    """
    H = np.asarray(plane.world_to_normalized, dtype=np.float64)
    s = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    if H[2, 2] < 0:
        s = -s
    ex, ey, o = H[:, 0] * s, H[:, 1] * s, H[:, 2] * s
    n = np.cross(ex, ey)
    n /= np.linalg.norm(n)
    d = float(n @ o)
    if d < 0:
        n, d = -n, -d
    return n, d, ex / np.linalg.norm(ex), ey / np.linalg.norm(ey), o


def link_residuals(camera, plane: PlaneHomography, base_uv, elbow_uv, tip_uv,
                   link_lengths) -> LinkResiduals:
    """Link-length residuals (mm) of detected pixels through a plane (`pixel_to_world`).

    `base_uv` is one pixel (the base does not move); `elbow_uv`, `tip_uv` are
    ``(N, 2)`` with NaN rows where a marker was not measured.
    """
    L1, L2 = link_lengths
    B = plane.pixel_to_world(camera, np.asarray(base_uv, dtype=np.float64).reshape(1, 2))[0]
    E = plane.pixel_to_world(camera, np.asarray(elbow_uv, dtype=np.float64).reshape(-1, 2))
    T = plane.pixel_to_world(camera, np.asarray(tip_uv, dtype=np.float64).reshape(-1, 2))
    return LinkResiduals(np.linalg.norm(E - B, axis=1) - L1, np.linalg.norm(T - E, axis=1) - L2)


def _tilted(n0, p):
    """``n0`` turned by small angles ``p = (u, v)`` about two axes perpendicular to it."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(n0, a)
    u /= np.linalg.norm(u)
    v = np.cross(n0, u)
    n = n0 + p[0] * u + p[1] * v
    return n / np.linalg.norm(n)


def refine_plane(camera: CameraModel, plane: PlaneHomography, base_uv, elbow_uv, tip_uv,
                 link_lengths, joint1=None) -> PlaneRefinement:
    """Refit the marker plane so that the detected markers keep the link lengths.

    Parameters
    ----------
    camera : CameraModel
    plane : PlaneHomography
        The plane to refine (its axes give the rotation about the base).
    base_uv : (2,) or (M, 2) array_like
        The base marker's pixel(s); their median is used.
    elbow_uv, tip_uv : (N, 2) array_like
        Per frame, NaN rows where the marker was not measured.
    link_lengths : (float, float)
    joint1 : (N,) array_like, optional
        Encoder joint-1 angles (radians) of the frames: turn the world axes
        about the base to match them (frames with an elbow and a finite angle).

    Returns
    -------
    PlaneRefinement

    Raises
    ------
    ValueError
        Too few frames, or a fit that does not converge.
    """
    L1, L2 = (float(v) for v in link_lengths)
    base = np.asarray(base_uv, dtype=np.float64).reshape(-1, 2)
    base = base[np.isfinite(base).all(axis=1)]
    if not len(base):
        raise ValueError("the base marker was never measured: its pixel is the world origin")
    b_uv = np.median(base, axis=0)
    E_uv = np.asarray(elbow_uv, dtype=np.float64).reshape(-1, 2)
    T_uv = np.asarray(tip_uv, dtype=np.float64).reshape(-1, 2)
    if len(E_uv) != len(T_uv):
        raise ValueError(f"{len(E_uv)} elbow rows but {len(T_uv)} tip rows")
    e_ok = np.isfinite(E_uv).all(axis=1)
    t_ok = np.isfinite(T_uv).all(axis=1) & e_ok
    if t_ok.sum() < MIN_FRAMES:
        raise ValueError(f"{int(t_ok.sum())} frames with both elbow and tip measured, at least "
                         f"{MIN_FRAMES} are needed (the arm must move in view)")
    rb = _rays(camera, b_uv)[0]
    rE = _rays(camera, E_uv[e_ok])
    rT = _rays(camera, T_uv[t_ok])
    tip_row = np.flatnonzero(t_ok)
    e_index = {int(i): k for k, i in enumerate(np.flatnonzero(e_ok))}
    tE = np.array([e_index[int(i)] for i in tip_row])
    if not (np.isfinite(rb).all() and np.isfinite(rE).all() and np.isfinite(rT).all()):
        raise ValueError("some measured pixels lie outside the lens model's reach")

    n0, d0, ex0, ey0, o0 = plane_in_camera(plane)

    def points(p):
        n = _tilted(n0, p[:2])
        d = d0 * np.exp(p[2])
        B = rb * d / (n @ rb)
        E = rE * (d / (rE @ n))[:, None]
        T = rT * (d / (rT @ n))[:, None]
        return n, d, B, E, T

    def fun(p):
        _, _, B, E, T = points(p)
        return np.concatenate([np.linalg.norm(E - B, axis=1) - L1,
                               np.linalg.norm(T - E[tE], axis=1) - L2])

    sol = least_squares(fun, np.zeros(3), loss="soft_l1", f_scale=LOSS_SCALE_MM, x_scale=[0.01, 0.01, 0.01])
    if not sol.success or not np.isfinite(sol.x).all():
        raise ValueError(f"the plane refinement did not converge ({sol.message})")
    n, d, B, E, T = points(sol.x)
    # Axes: the old plane's, projected into the new plane.
    ey = ey0 - (ey0 @ n) * n
    ey /= np.linalg.norm(ey)
    ex = ex0 - (ex0 @ n) * n - (ex0 @ ey) * ey
    ex /= np.linalg.norm(ex)
    notes = []
    yaw = 0.0
    yaw_from = "plane"
    if joint1 is not None:
        j1 = np.asarray(joint1, dtype=np.float64).ravel()
        if len(j1) != len(E_uv):
            raise ValueError(f"{len(j1)} encoder angles for {len(E_uv)} frames")
        j1 = j1[e_ok]
        rel = E - B
        a = np.arctan2(rel @ ex, rel @ ey)
        good = np.isfinite(j1)
        if good.sum() < MIN_FRAMES:
            raise ValueError(f"{int(good.sum())} frames with an elbow and an encoder angle, at least "
                             f"{MIN_FRAMES} are needed for --use-encoders")
        diff = wrap_angle(a[good] - j1[good])
        yaw = float(np.arctan2(np.sin(diff).mean(), np.cos(diff).mean()))
        spread = float(np.degrees(np.sqrt(np.mean(wrap_angle(diff - yaw) ** 2))))
        notes.append(f"world axes turned {np.degrees(yaw):+.3f} deg about the base to match the "
                     f"encoders (RMS {spread:.3f} deg over {int(good.sum())} frames)")
        ey, ex = np.cos(yaw) * ey + np.sin(yaw) * ex, np.cos(yaw) * ex - np.sin(yaw) * ey
        yaw_from = "encoders"
    H = np.column_stack([ex, ey, B])
    H = H / H[2, 2]
    after_plane = PlaneHomography(H)
    before = link_residuals(camera, plane, b_uv, E_uv, T_uv, (L1, L2))
    after = link_residuals(camera, after_plane, b_uv, E_uv, T_uv, (L1, L2))
    rms_after = float(np.sqrt(np.nanmean(np.concatenate([after.elbow, after.tip]) ** 2)))
    after_plane = PlaneHomography(H, rms_mm=rms_after)
    # How far the old world origin lies from the new one, in the new plane.
    shift = float(np.linalg.norm((o0 * d / (o0 @ n)) - B))
    tilt = float(np.degrees(np.arccos(np.clip(n @ n0, -1.0, 1.0))))
    return PlaneRefinement(after_plane, before, after, int(e_ok.sum()), yaw_from, (d0, float(d)),
                           tilt, shift, float(np.degrees(yaw)), notes)
