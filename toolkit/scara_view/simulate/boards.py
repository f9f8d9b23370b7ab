"""Calibration photos: ChArUco and chessboard targets ray cast through the rig's lens.

Board coordinates follow the session contract exactly:

* ChArUco: OpenCV's object points (``board.getChessboardCorners()``,
  ``board.matchImagePoints``): the board's outer corner is the origin, ``x``
  along the rows of squares, ``y`` down the columns, so corner id 0 lies at
  ``(square_mm, square_mm)``. ``board.generateImage`` draws that frame with its
  origin at the image's top-left corner.
* chessboard: inner corner 0 at ``(0, 0)``, ``x`` along its row, ``y`` along its
  column; the squares span ``[-square, (nx - 1) square] x [-square, (ny - 1) square]``
  with the square at the origin's upper-left black.

The board frame's ``z = x cross y`` points into the board (away from a viewer
who reads it), so a board pose ``X_c = R X_b + t`` seen from the front has
``R[:, 2]`` pointing away from the camera.

A photo is rendered by casting the ray ``d`` of every (2x supersampled) pixel
onto the board plane ``n . X = n . t`` (``n = R[:, 2]``), ``X = s d`` with
``s = (n . t) / (n . d)``, reading the board texture at ``X_b = R^T (X - t)``
and box-filtering down to pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry.camera import CameraModel
from ..session.manifest import TargetSpec
from .raycast import pixel_rays, project_valid
from .sensor import expose

#: Paper white and ink as linear reflectances.
PAPER, INK = 0.86, 0.05


def charuco_board(target: TargetSpec) -> cv2.aruco.CharucoBoard:
    """The ``cv2.aruco.CharucoBoard`` of a ChArUco target."""
    if target.kind != "charuco":
        raise ValueError(f"target kind {target.kind!r} is not charuco")
    name = target.dictionary or ""
    if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        raise ValueError(f"unknown ArUco dictionary {name!r} (e.g. DICT_5X5_100, DICT_4X4_50)")
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))
    sx, sy = target.squares
    return cv2.aruco.CharucoBoard((sx, sy), float(target.square_mm), float(target.marker_mm),
                                  dictionary)


def board_extent(target: TargetSpec) -> tuple[float, float, float, float]:
    """``(x0, y0, x1, y1)`` board millimetres covered by the squares."""
    sx, sy = target.squares
    s = float(target.square_mm)
    if target.kind == "charuco":
        return 0.0, 0.0, sx * s, sy * s
    return -s, -s, (sx - 1) * s, (sy - 1) * s


def board_points(target: TargetSpec) -> np.ndarray:
    """``(N, 3)`` board-frame corners a detector finds (ChArUco ids / chessboard order)."""
    if target.kind == "charuco":
        return np.asarray(charuco_board(target).getChessboardCorners(), dtype=np.float64)
    nx, ny = target.inner_corners
    s = float(target.square_mm)
    gx, gy = np.meshgrid(np.arange(nx) * s, np.arange(ny) * s)
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(nx * ny)], axis=1)


@dataclass(frozen=True)
class BoardTexture:
    """A printed board: reflectance image and where board millimetres fall on it.

    Texel ``(i, j)`` (column, row) covers board point
    ``x_b = origin[0] + (i + 0.5) / px_per_mm``, likewise ``y_b``.
    """

    image: np.ndarray  # float32 (H, W) reflectance
    origin: tuple[float, float]
    px_per_mm: float

    def lookup(self, xb, yb) -> tuple[np.ndarray, np.ndarray]:
        """Texture coordinates (for ``cv2.remap``) of board points."""
        mx = (xb - self.origin[0]) * self.px_per_mm - 0.5
        my = (yb - self.origin[1]) * self.px_per_mm - 0.5
        return mx.astype(np.float32), my.astype(np.float32)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        h, w = self.image.shape
        return (self.origin[0], self.origin[1], self.origin[0] + w / self.px_per_mm,
                self.origin[1] + h / self.px_per_mm)


def board_texture(target: TargetSpec, px_per_mm: float = 8.0,
                  margin_squares: float = 0.6) -> BoardTexture:
    """Render a target as it is printed, with a white margin around the squares.

    Parameters
    ----------
    target : TargetSpec
        ``kind`` charuco (drawn by ``board.generateImage``) or chessboard.
    px_per_mm : float
        Texture resolution.
    margin_squares : float
        Width of the white paper margin, in squares.
    """
    x0, y0, x1, y1 = board_extent(target)
    s = float(target.square_mm)
    w_px = int(round((x1 - x0) * px_per_mm))
    h_px = int(round((y1 - y0) * px_per_mm))
    if target.kind == "charuco":
        img = charuco_board(target).generateImage((w_px, h_px), marginSize=0, borderBits=1)
        img = img.astype(np.float32) / 255.0
    else:
        sx, sy = target.squares
        i = np.floor((np.arange(w_px) + 0.5) / (s * px_per_mm)).astype(int)
        j = np.floor((np.arange(h_px) + 0.5) / (s * px_per_mm)).astype(int)
        img = (((i[None, :] + j[:, None]) % 2) == 1).astype(np.float32)  # (0,0) square black
    m = int(round(margin_squares * s * px_per_mm))
    img = cv2.copyMakeBorder(img, m, m, m, m, cv2.BORDER_CONSTANT, value=1.0)
    refl = INK + (PAPER - INK) * img
    return BoardTexture(refl.astype(np.float32), (x0 - m / px_per_mm, y0 - m / px_per_mm),
                        float(px_per_mm))


def plane_board_pose(target: TargetSpec, R_wc, t_wc) -> tuple[np.ndarray, np.ndarray]:
    """Camera pose of a plane target lying flat at ``Z = -marker_plane_offset_mm``.

    ``board_to_world`` ``B`` (2x3) maps ``[x_w, y_w] = B [x_b, y_b, 1]``; in 3D the
    board axes are ``(B00, B10, 0)``, ``(B01, B11, 0)`` and their cross product.

    Returns
    -------
    R, t : ndarray
        Board -> camera: ``X_c = R X_b + t``.
    """
    B = np.asarray(target.board_to_world, dtype=np.float64).reshape(2, 3)
    ex = np.array([B[0, 0], B[1, 0], 0.0])
    ey = np.array([B[0, 1], B[1, 1], 0.0])
    M = np.column_stack([ex, ey, np.cross(ex, ey)])
    T = np.array([B[0, 2], B[1, 2], -float(target.marker_plane_offset_mm)])
    R_wc = np.asarray(R_wc, dtype=np.float64)
    return R_wc @ M, R_wc @ T + np.asarray(t_wc, dtype=np.float64)


def render_board_photo(camera: CameraModel, R, t, target: TargetSpec, rng: np.random.Generator,
                       background: np.ndarray | None = None, *, texture: BoardTexture | None = None,
                       light: float = 1.0, blur_px: float = 0.8,
                       gradient: tuple[float, float] = (0.0, 0.0),
                       hotspot: tuple[float, float, float] = (0.5, 0.4, 0.0)) -> np.ndarray:
    """One raw photo of a target at pose ``X_c = R X_b + t``.

    Parameters
    ----------
    camera : CameraModel
        The lens the photo is taken through.
    R, t : ndarray
        Board -> camera pose (mm).
    target : TargetSpec
    rng : numpy.random.Generator
        Sensor noise.
    background : (H, W, 3) float32 ndarray, optional
        Linear BGR scene behind the board (default: a grey room).
    texture : BoardTexture, optional
        Pre-rendered texture (default `board_texture(target)`).
    light : float
        Overall illumination.
    blur_px : float
        Lens/defocus blur sigma.
    gradient : (float, float)
        Illumination slope across the image (fraction per image width/height).
    hotspot : (float, float, float)
        A lamp's bright spot: centre (fraction of width, height) and strength.

    Returns
    -------
    (H, W, 3) uint8 ndarray
        BGR photo.
    """
    w, h = camera.image_size
    tex = texture or board_texture(target)
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64).ravel()
    board = np.zeros((h, w), np.float32)
    alpha = np.zeros((h, w), np.float32)
    box = _board_box(camera, R, t, tex)
    if box is not None:
        x0, y0, x1, y1 = box
        rays, valid = pixel_rays(camera, 2)
        rays = rays[2 * y0:2 * y1, 2 * x0:2 * x1]
        valid = valid[2 * y0:2 * y1, 2 * x0:2 * x1]
        n = R[:, 2]
        denom = rays @ n.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.float32(n @ t) / denom
        front = np.isfinite(s) & (s > 0)
        s = np.where(front, s, 0).astype(np.float32)
        Xb = (rays * s[..., None] - t.astype(np.float32)) @ R.astype(np.float32)  # R^T (X - t)
        bx0, by0, bx1, by1 = tex.bounds
        inside = front & valid & (Xb[..., 0] >= bx0) & (Xb[..., 0] < bx1)
        inside &= (Xb[..., 1] >= by0) & (Xb[..., 1] < by1)
        mx, my = tex.lookup(Xb[..., 0], Xb[..., 1])
        refl = cv2.remap(tex.image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        a = inside.astype(np.float32)
        size = (x1 - x0, y1 - y0)
        board[y0:y1, x0:x1] = cv2.resize(refl * a, size, interpolation=cv2.INTER_AREA)
        alpha[y0:y1, x0:x1] = cv2.resize(a, size, interpolation=cv2.INTER_AREA)
    # The board is a little brighter the more squarely it faces the camera (and the light).
    cos = 0.75 + 0.25 * abs(float(R[2, 2]))

    u = np.linspace(-0.5, 0.5, w, dtype=np.float32)[None, :]
    v = np.linspace(-0.5, 0.5, h, dtype=np.float32)[:, None]
    cx, cy, strength = hotspot
    illum = 1.0 + gradient[0] * u + gradient[1] * v
    illum = illum + strength * np.exp(-((u + 0.5 - cx) ** 2 + (v + 0.5 - cy) ** 2) / 0.08)
    illum = (light * cos) * illum
    tint = np.array([0.96, 1.0, 1.04], dtype=np.float32)  # warm indoor light
    img = (board * illum)[..., None] * tint
    if background is None:
        background = _grey_room((w, h))
    img = img + (1.0 - alpha)[..., None] * background
    return expose(img.astype(np.float32), rng, blur_px=blur_px,
                  valid=pixel_rays(camera, 1)[1])


def _board_box(camera, R, t, tex: BoardTexture):
    """Pixel box around the image of the board's paper (its outline, densely projected)."""
    from .raycast import bbox_of_points, lens_images

    bx0, by0, bx1, by1 = tex.bounds
    k = np.linspace(0, 1, 200)
    edges = np.concatenate([
        np.stack([bx0 + k * (bx1 - bx0), np.full_like(k, by0)], 1),
        np.stack([bx0 + k * (bx1 - bx0), np.full_like(k, by1)], 1),
        np.stack([np.full_like(k, bx0), by0 + k * (by1 - by0)], 1),
        np.stack([np.full_like(k, bx1), by0 + k * (by1 - by0)], 1),
    ])
    Xc = np.concatenate([edges, np.zeros((len(edges), 1))], 1) @ R.T + t
    ok = lens_images(camera, Xc)
    if not ok.all():
        # Part of the board is outside the lens's field: render the whole frame.
        return (0, 0) + tuple(camera.image_size) if ok.any() else None
    uv = camera.rays_to_pixel(Xc)
    return bbox_of_points(uv, ok, camera.image_size, pad=4)


def _grey_room(size) -> np.ndarray:
    w, h = size
    v = np.linspace(0.0, 1.0, h, dtype=np.float32)[:, None, None]
    base = np.array([0.42, 0.44, 0.46], dtype=np.float32)
    return np.broadcast_to((0.8 + 0.3 * v) * base, (h, w, 3)).astype(np.float32)


def intrinsics_poses(camera: CameraModel, target: TargetSpec, n: int, rng: np.random.Generator,
                     min_visible: float = 0.6) -> list[tuple[np.ndarray, np.ndarray]]:
    """Varied board poses whose views together cover the image, edges included.

    The board centre is put on the ray of a target pixel (a 3x3 grid, the
    four corners and the edge midpoints first, then random pixels), 350-700 mm
    away, facing the camera and then tilted by up to ~40 degrees about its
    own x and y axes and turned by up to 30 degrees in its plane. A pose is
    kept when at least `min_visible` of the board's corners land in the image.

    Returns
    -------
    list of (R, t)
        Board -> camera poses.
    """
    w, h = camera.image_size
    x0, y0, x1, y1 = board_extent(target)
    centre_b = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    corners = board_points(target)
    size_mm = max(x1 - x0, y1 - y0)
    f = float(camera.K[0, 0])
    anchors = [(0.5, 0.5)]
    anchors += [(a, b) for b in (0.2, 0.5, 0.8) for a in (0.2, 0.5, 0.8) if (a, b) != (0.5, 0.5)]
    anchors += [(0.14, 0.14), (0.86, 0.14), (0.14, 0.86), (0.86, 0.86), (0.12, 0.5), (0.88, 0.5),
                (0.5, 0.12), (0.5, 0.88)]
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    tries = 0
    k = 0
    while len(poses) < n and tries < 50 * n:
        tries += 1
        if k < len(anchors):
            a, b = anchors[k]
        else:
            a, b = rng.uniform(0.05, 0.95, 2)
        uv = np.array([[a * (w - 1), b * (h - 1)]])
        xy = camera.pixel_to_normalized(uv)[0]
        d = np.array([xy[0], xy[1], 1.0])
        d /= np.linalg.norm(d)
        # Board spans 30-55% of the image width at the centre, less near the edges so
        # that it fits into the corners of the image.
        edge = max(abs(a - 0.5), abs(b - 0.5)) > 0.3
        frac = rng.uniform(0.24, 0.36) if edge else rng.uniform(0.30, 0.55)
        dist = f * size_mm / (frac * w)
        zb = d
        xb = np.array([1.0, 0.0, 0.0]) - d[0] * d
        xb /= np.linalg.norm(xb)
        yb = np.cross(zb, xb)
        R0 = np.column_stack([xb, yb, zb])
        ax, ay = rng.uniform(-40, 40, 2) * np.pi / 180
        az = rng.uniform(-30, 30) * np.pi / 180
        R = R0 @ _rot_x(ax) @ _rot_y(ay) @ _rot_z(az)
        P = d * dist
        t = P - R @ centre_b
        Xc = corners @ R.T + t
        _, ok = project_valid(camera, Xc)
        # The board must face the camera and not be seen edge-on.
        facing = float(R[:, 2] @ d) > 0.35
        if facing and ok.mean() >= min_visible:
            poses.append((R, t))
            k += 1
        elif k < len(anchors) and tries % 5 == 0:
            k += 1  # give up on an anchor that does not fit
    return poses


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def photo_settings(rng: np.random.Generator) -> dict:
    """Random but mild photo conditions: light level, blur, uneven lighting."""
    return {
        "light": float(rng.uniform(0.85, 1.1)),
        "blur_px": float(rng.uniform(0.5, 1.1)),
        "gradient": (float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3))),
        "hotspot": (float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.2, 0.8)),
                    float(rng.uniform(0.0, 0.25))),
    }
