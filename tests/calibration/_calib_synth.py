"""Synthetic photos of calibration targets through a known lens, for the calibration tests.

A board texture (``board.generateImage`` for ChArUco, a drawn chessboard)
lies in its own plane ``Z = 0`` in board millimetres. Every output pixel is
undistorted to a ray with the true `CameraModel`, intersected with the board
plane and looked up in the texture (2x supersampling, slight blur and noise),
so the truth of every corner is its exact projection.
"""

from __future__ import annotations

import cv2
import numpy as np

from scara_view.calibration.targets import make_board
from scara_view.geometry import CameraModel
from scara_view.session import TargetSpec

PPM = 8.0  # texture pixels per board millimetre


def board_texture(spec: TargetSpec, ppm: float = PPM, margin_mm: float | None = None):
    """Texture of the board and the affine board-mm -> texture-pixel map ``(scale, offset)``.

    Board millimetres follow the manifest convention: ChArUco origin at the
    outer corner, chessboard origin at inner corner 0.
    """
    sx, sy = spec.squares
    sq = spec.square_mm
    margin_mm = sq * 0.75 if margin_mm is None else margin_mm
    m = int(round(margin_mm * ppm))
    w, h = int(round(sx * sq * ppm)), int(round(sy * sq * ppm))
    if spec.kind == "charuco":
        img = make_board(spec).generateImage((w, h), marginSize=0, borderBits=1)
        origin = 0.0
    else:
        jj, ii = np.meshgrid(np.arange(w), np.arange(h))
        cell = (np.floor((jj + 0.5) / (sq * ppm)) + np.floor((ii + 0.5) / (sq * ppm))) % 2
        img = np.where(cell == 0, 0, 255).astype(np.uint8)
        origin = -sq  # inner corner 0 is one square in from the outer corner
    tex = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=255)
    # a texture pixel centre j covers board mm [(j - m) / ppm, ...]: centre at +0.5
    return tex, ppm, m - 0.5 - origin * ppm


def render(spec: TargetSpec, camera: CameraModel, R, t, *, noise=1.5, blur=0.6, rng=None,
           background=110, gain=(0.85, 1.0)):
    """Render the board seen by `camera` at pose ``X_c = R X_b + t`` (board mm).

    Returns the grey image ``(H, W)`` uint8.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    tex, ppm, off = board_texture(spec)
    tex = cv2.GaussianBlur(tex.astype(np.float32), (0, 0), 0.5)
    w, h = camera.image_size
    ss = 2
    us = (np.arange(w * ss) - (ss - 1) / 2) / ss
    vs = (np.arange(h * ss) - (ss - 1) / 2) / ss
    uu, vv = np.meshgrid(us, vs)
    # undistort on a coarse grid and interpolate (exact to ~1e-4 px, 20x faster)
    step = 4
    gu, gv = np.meshgrid(np.arange(-step, w * ss + 2 * step, step),
                         np.arange(-step, h * ss + 2 * step, step))
    guv = np.stack([(gu - (ss - 1) / 2) / ss, (gv - (ss - 1) / 2) / ss], -1).reshape(-1, 2)
    gxy = camera.pixel_to_normalized(guv).reshape(gu.shape + (2,)).astype(np.float32)
    xy = np.stack([
        cv2.remap(gxy[..., k], ((uu * ss + (ss - 1) / 2 + step) / step).astype(np.float32),
                  ((vv * ss + (ss - 1) / 2 + step) / step).astype(np.float32), cv2.INTER_CUBIC)
        for k in range(2)], -1).reshape(-1, 2).astype(np.float64)
    if camera.model == "fisheye":  # rays beyond ~85 degrees: outside the lens circle
        r = np.hypot(uu - camera.K[0, 2], vv - camera.K[1, 2]).ravel()
        xy[r > 0.97 * camera.valid_mask_radius()] = np.nan
    d = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
    R = np.asarray(R, float)
    t = np.asarray(t, float).ravel()
    Rd = d @ R  # rows: R^T d
    Rt = R.T @ t
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = Rt[2] / Rd[:, 2]
    X = lam[:, None] * Rd - Rt
    ok = (lam > 0) & np.isfinite(xy).all(axis=1)
    mapx = np.where(ok, X[:, 0] * ppm + off, -1e6).astype(np.float32).reshape(h * ss, w * ss)
    mapy = np.where(ok, X[:, 1] * ppm + off, -1e6).astype(np.float32).reshape(h * ss, w * ss)
    img = cv2.remap(tex, mapx, mapy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=float(background))
    # uneven lighting: a gain ramp across the image
    ramp = np.linspace(gain[0], gain[1], w * ss, dtype=np.float32)[None, :]
    img = img * ramp
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    if blur:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.normal(0, noise, img.shape).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


def true_corners(spec: TargetSpec, camera: CameraModel, R, t):
    """Board-mm object points ``(N, 3)`` of every corner and their true pixels ``(N, 2)``."""
    if spec.kind == "charuco":
        obj = make_board(spec).getChessboardCorners().astype(float)
    else:
        cols, rows = spec.inner_corners
        jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
        obj = np.stack([jj.ravel(), ii.ravel(), np.zeros(cols * rows)], 1) * spec.square_mm
    Xc = obj @ np.asarray(R, float).T + np.asarray(t, float).ravel()
    return obj, camera.rays_to_pixel(Xc)


def look_at(camera_pos, target, up=(0, -1, 0)):
    """Rotation world->camera for a camera at `camera_pos` looking at `target` (board mm).

    Returns ``(R, t)`` with ``X_c = R X + t``.
    """
    c = np.asarray(camera_pos, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(np.asarray(up, float), z)
    if np.linalg.norm(x) < 1e-6:
        x = np.cross((1.0, 0, 0), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ c


def rot(axis, deg):
    """Rotation matrix about an axis."""
    v = np.asarray(axis, float)
    v = v / np.linalg.norm(v) * np.deg2rad(deg)
    return cv2.Rodrigues(v)[0]


def fisheye_camera(size=(960, 720)):
    """A Pi-like fisheye, about 165 degrees across the diagonal at this size."""
    w, h = size
    f = 0.42 * w
    K = np.array([[f, 0, w / 2 + 7.3], [0, f * 1.003, h / 2 - 4.1], [0, 0, 1]])
    return CameraModel("fisheye", K, [0.08, -0.03, 0.012, -0.003], size)


def pinhole_camera(size=(960, 720)):
    w, h = size
    f = 0.9 * w
    K = np.array([[f, 0, w / 2 - 5.2], [0, f * 0.998, h / 2 + 3.7], [0, 0, 1]])
    return CameraModel("pinhole", K, [-0.28, 0.11, 0.0008, -0.0005, -0.02], size)


def calibration_poses(spec: TargetSpec, camera: CameraModel, n=12, rng=None):
    """Board poses that fill the image including its edges: ``[(R, t), ...]``.

    The board centre is placed along rays spread over the image (centre,
    edges, corners), at a distance where it fills a good part of the view,
    tilted up to ~40 degrees.
    """
    rng = np.random.default_rng(1) if rng is None else rng
    w, h = camera.image_size
    sx, sy = spec.squares
    centre = np.array([sx * spec.square_mm / 2, sy * spec.square_mm / 2, 0.0])
    if spec.kind == "chessboard":
        centre[:2] -= spec.square_mm
    size = max(sx, sy) * spec.square_mm
    f = camera.K[0, 0]
    dist = f * size / (0.55 * w)
    targets = [(0.5, 0.5), (0.15, 0.2), (0.85, 0.2), (0.15, 0.8), (0.85, 0.8), (0.5, 0.12),
               (0.5, 0.88), (0.1, 0.5), (0.9, 0.5), (0.3, 0.35), (0.7, 0.65), (0.65, 0.3),
               (0.35, 0.7), (0.5, 0.5)]
    poses = []
    for k in range(n):
        fu, fv = targets[k % len(targets)]
        uv = np.array([[fu * w, fv * h]])
        ray = np.append(camera.pixel_to_normalized(uv)[0], 1.0)
        ray /= np.linalg.norm(ray)
        tilt = rot(rng.normal(size=3), rng.uniform(15, 40))
        spin = rot((0, 0, 1), rng.uniform(-25, 25))
        Rb = tilt @ spin  # board -> camera rotation
        if Rb[2, 2] < 0:  # keep the printed side facing the camera (board +Z away from it)
            Rb = Rb @ rot((1, 0, 0), 180)
        d = dist * rng.uniform(0.9, 1.2)
        t = ray * d - Rb @ centre
        poses.append((Rb, t))
    return poses


def rig_pose(camera_pos=(0.0, -260.0, 190.0), look_at_world=(0.0, 250.0, 0.0)):
    """World -> camera pose ``(R, t)`` of the paper's rig: behind and above the base marker."""
    return look_at(camera_pos, look_at_world, up=(0, 0, 1))


def board_pose_in_camera(board_to_world, R_w, t_w):
    """Board -> camera pose for a target lying in the world plane (face towards the camera).

    ``X_w = A X_b + m`` with ``A = [[M, 0], [0, det M]]``: a board frame with
    ``z`` into the board maps to world ``-Z`` when ``M`` is a mirror (face up).
    """
    M = np.asarray(board_to_world, float)
    A = np.zeros((3, 3))
    A[:2, :2] = M[:, :2]
    A[2, 2] = np.sign(np.linalg.det(M[:, :2]))
    m = np.array([M[0, 2], M[1, 2], 0.0])
    return R_w @ A, R_w @ m + t_w


def workspace_points(L=(350.0, 260.0), step=40.0):
    """World points over the arm's reach (half disk in front of the base, radius L1 + L2)."""
    r = L[0] + L[1]
    xs = np.arange(-r, r + 1e-9, step)
    ys = np.arange(-60.0, r + 1e-9, step)
    X, Y = np.meshgrid(xs, ys)
    P = np.stack([X.ravel(), Y.ravel()], 1)
    return P[np.hypot(P[:, 0], P[:, 1]) <= r]
