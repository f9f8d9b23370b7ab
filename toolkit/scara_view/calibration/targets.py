"""Calibration targets: build the board of a `TargetSpec` and find its corners in a photo.

Two kinds of target (``[calibration.intrinsics]`` / ``[calibration.plane]``):

* ``charuco`` -- ``cv2.aruco.CharucoBoard((sx, sy), square, marker, dictionary)``
  in OpenCV's (>= 4.7) layout. Corners are found with
  ``cv2.aruco.CharucoDetector(board).detectBoard`` and matched to board
  coordinates with ``board.matchImagePoints``. Board coordinates: the board's
  outer corner is the origin, corner id 0 lies at ``(square, square)``.
  ``detectBoard`` without intrinsics interpolates the corners from the
  markers by a local homography that ignores lens distortion; the corners are
  then snapped to the true saddle points with ``cv2.cornerSubPix`` in a
  window per corner that stays inside the white margin around the markers.
* ``chessboard`` -- ``cv2.findChessboardCornersSB`` (``CALIB_CB_EXHAUSTIVE |
  CALIB_CB_ACCURACY``) with ``squares - 1`` inner corners, then
  ``cv2.cornerSubPix`` per corner in a window sized by its neighbours;
  inner corner 0 at ``(0, 0)``, x along its row, y along its column. A
  chessboard looks the same after a half turn: `orient_chessboard` picks the
  ordering whose corner 0 is nearest a hint pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from ..session.manifest import TargetSpec

#: A view needs at least this many corners to be used.
MIN_CORNERS = 8
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 60, 1e-4)

# Reasons a photo gives no usable corners (stable strings: printed and logged).
NOT_FOUND = "target not found"
NO_MARKERS = "no ArUco markers found"
TOO_FEW = "too few corners"
COLLINEAR = "corners are (nearly) collinear"
UNREADABLE = "cannot be decoded as an image"


@dataclass(frozen=True)
class TargetDetection:
    """Corners of a target found in one photo.

    Attributes
    ----------
    object_points : (N, 3) ndarray
        Board coordinates (mm, ``Z = 0``) of the corners.
    image_points : (N, 2) ndarray
        Raw pixels of the corners.
    ids : (N,) ndarray of int
        Corner ids (ChArUco ids; chessboard: row-major index).
    reason : str or None
        Why the photo is unusable (``None`` when it is usable).
    marker_ids : (M,) ndarray of int
        ChArUco only: ids of every ArUco marker seen (also those not on the board).
    marker_corners : (M, 4, 2) ndarray
        ChArUco only: their corners.
    layout_checked : bool
        ChArUco only: False when the markers passed only without OpenCV's
        layout check (``CharucoParameters.checkMarkers``), which rejects
        strongly distorted views but also boards that do not match the spec.
    """

    object_points: np.ndarray
    image_points: np.ndarray
    ids: np.ndarray
    reason: str | None = None
    marker_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    marker_corners: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    layout_checked: bool = True

    @property
    def ok(self) -> bool:
        return self.reason is None

    def __len__(self) -> int:
        return len(self.ids)


def _empty(reason, **kw) -> TargetDetection:
    return TargetDetection(np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0, int), reason, **kw)


def make_board(spec: TargetSpec) -> cv2.aruco.CharucoBoard:
    """The ``cv2.aruco.CharucoBoard`` of a ChArUco `spec`."""
    if spec.kind != "charuco":
        raise ValueError(f"a {spec.kind} target has no ArUco board")
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard(tuple(int(s) for s in spec.squares), float(spec.square_mm),
                                  float(spec.marker_mm), dictionary)


def board_corners(spec: TargetSpec) -> np.ndarray:
    """Board coordinates ``(N, 3)`` of every corner of the target, in id order."""
    if spec.kind == "charuco":
        return np.asarray(make_board(spec).getChessboardCorners(), np.float64).reshape(-1, 3)
    cols, rows = spec.inner_corners
    jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
    return np.stack([jj.ravel(), ii.ravel(), np.zeros(cols * rows)], 1) * float(spec.square_mm)


def to_gray(image) -> np.ndarray:
    """8-bit grey image from a grey, BGR or BGRA array (16-bit scaled down)."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    if img.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        img = cv2.cvtColor(img, code)
    return img


def _collinear(obj: np.ndarray, square_mm: float) -> bool:
    xy = obj[:, :2] - obj[:, :2].mean(axis=0)
    s = np.linalg.svd(xy, compute_uv=False)
    return s[-1] / np.sqrt(len(xy)) < 0.25 * square_mm


def _check(obj, img, ids, spec, min_corners, **kw) -> TargetDetection:
    if len(ids) < min_corners:
        return _empty(f"{TOO_FEW} ({len(ids)} found, at least {min_corners} needed)", **kw)
    if _collinear(obj, spec.square_mm):
        return _empty(f"{COLLINEAR} ({len(ids)} found in one row)", **kw)
    return TargetDetection(obj, img, ids, None, **kw)


def detect_target(image, spec: TargetSpec, *, min_corners: int = MIN_CORNERS,
                  refine: bool = True) -> TargetDetection:
    """Find the corners of the target in a raw photo.

    Parameters
    ----------
    image : ndarray
        Grey or BGR photo.
    spec : TargetSpec
        The target (kind, squares, sizes, dictionary).
    min_corners : int
        Fewer corners than this make the photo unusable.
    refine : bool
        ChArUco only: snap the interpolated corners to the saddle points with
        ``cv2.cornerSubPix`` (see the module notes).

    Returns
    -------
    TargetDetection
        With ``reason`` set when the photo is unusable.
    """
    gray = to_gray(image)
    if spec.kind == "chessboard":
        return _detect_chessboard(gray, spec, min_corners)
    return _detect_charuco(gray, spec, min_corners, refine)


def _detect_chessboard(gray, spec, min_corners) -> TargetDetection:
    cols, rows = spec.inner_corners
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    found, corners = cv2.findChessboardCornersSB(gray, (cols, rows), flags=flags)
    if not found or corners is None:
        return _empty(f"{NOT_FOUND} (no {cols}x{rows} inner-corner chessboard)")
    img = np.asarray(corners, np.float64).reshape(-1, 2)
    # The SB detector's corners are biased by a few tenths of a pixel where the
    # board is foreshortened; the saddle-point fit in a window inside the
    # neighbouring squares removes most of it.
    img = refine_corners(gray, img, chessboard_windows(img, cols, rows))
    obj = board_corners(spec)
    return _check(obj, img, np.arange(len(img)), spec, min_corners)


def chessboard_windows(image_points, cols: int, rows: int) -> np.ndarray:
    """Half-size (px) of the ``cornerSubPix`` window of each chessboard corner.

    ``floor(0.45 d)`` clipped to 2-12 px, ``d`` the distance in the image to the
    nearest neighbouring corner along a row or a column: the window then only
    sees the four squares that meet at the corner.
    """
    g = np.asarray(image_points, np.float64).reshape(rows, cols, 2)
    d = np.full((rows, cols), np.inf)
    dx = np.linalg.norm(np.diff(g, axis=1), axis=2)
    dy = np.linalg.norm(np.diff(g, axis=0), axis=2)
    d[:, :-1] = np.minimum(d[:, :-1], dx)
    d[:, 1:] = np.minimum(d[:, 1:], dx)
    d[:-1, :] = np.minimum(d[:-1, :], dy)
    d[1:, :] = np.minimum(d[1:, :], dy)
    return np.clip(np.floor(0.45 * d), 2, 12).astype(int).ravel()


def subpix_windows(image_points: np.ndarray, marker_corners: np.ndarray) -> np.ndarray:
    """Half-size (px) of the ``cornerSubPix`` window of each ChArUco corner.

    The window must stay inside the white margin ``(square - marker) / 2``
    around the markers, or the markers' own edges pull the corner off the
    saddle point. The nearest marker corner to a ChArUco corner lies on the
    diagonal, a distance ``d = margin * sqrt(2)`` away (foreshortened and
    distorted as the photo shows it), so the half-size is
    ``floor(0.8 d / sqrt(2))``, clipped to 2-15 px.
    """
    if len(marker_corners) == 0:
        return np.full(len(image_points), 2, int)
    mc = marker_corners.reshape(-1, 2)
    d = np.linalg.norm(image_points[:, None] - mc[None], axis=2).min(axis=1)
    return np.clip(np.floor(0.8 * d / np.sqrt(2)), 2, 15).astype(int)


def refine_corners(gray, image_points, windows) -> np.ndarray:
    """``cv2.cornerSubPix`` with a window per corner; a corner that runs off keeps its place."""
    out = np.array(image_points, np.float64)
    for w in np.unique(windows):
        sel = np.flatnonzero(windows == w)
        pts = out[sel].reshape(-1, 1, 2).astype(np.float32)
        pts = cv2.cornerSubPix(gray, pts, (int(w), int(w)), (-1, -1), _SUBPIX_CRITERIA)
        new = pts.reshape(-1, 2).astype(np.float64)
        keep = np.linalg.norm(new - out[sel], axis=1) <= w
        out[sel[keep]] = new[keep]
    return out


def _charuco_detectors(board):
    strict = cv2.aruco.CharucoDetector(board)
    params = cv2.aruco.CharucoParameters()
    params.checkMarkers = False
    return strict, cv2.aruco.CharucoDetector(board, params)


def _detect_charuco(gray, spec, min_corners, refine) -> TargetDetection:
    board = make_board(spec)
    strict, loose = _charuco_detectors(board)
    ch_corners, ch_ids, m_corners, m_ids = strict.detectBoard(gray)
    checked = True
    if (ch_ids is None or len(ch_ids) == 0) and m_ids is not None and len(m_ids) >= 2:
        # The layout check rejects strongly distorted views (fisheye edges):
        # accept them unchecked; `checked` lets the caller tell a wrong spec.
        ch_corners, ch_ids, m_corners, m_ids = loose.detectBoard(gray)
        checked = False
    m_ids = np.zeros(0, int) if m_ids is None else np.asarray(m_ids, int).ravel()
    m_corners = (np.zeros((0, 4, 2)) if m_corners is None or len(m_corners) == 0
                 else np.asarray(m_corners, np.float64).reshape(-1, 4, 2))
    kw = dict(marker_ids=m_ids, marker_corners=m_corners, layout_checked=checked)
    if len(m_ids) == 0:
        return _empty(f"{NO_MARKERS} (dictionary {spec.dictionary})", **kw)
    if ch_ids is None or len(ch_ids) == 0:
        return _empty(f"{NOT_FOUND} ({len(m_ids)} markers but no ChArUco corners)", **kw)
    ids = np.asarray(ch_ids, int).ravel()
    img = np.asarray(ch_corners, np.float64).reshape(-1, 2)
    obj = board_corners(spec)[ids]
    if refine:
        img = refine_corners(gray, img, subpix_windows(img, m_corners))
    return _check(obj, img, ids, spec, min_corners, **kw)


def orient_chessboard(det: TargetDetection, spec: TargetSpec, near_px) -> TargetDetection:
    """Reorder a chessboard's corners so that corner 0 is the one nearest `near_px`.

    A chessboard is symmetric under a half turn (and a quarter turn when it
    has as many inner corners along x as along y), so the detector's corner 0
    may be either end. The candidates are the orderings the symmetries give;
    the one whose corner 0 is nearest the hint wins.
    """
    if spec.kind != "chessboard" or not det.ok:
        return det
    cols, rows = spec.inner_corners
    grid = det.image_points.reshape(rows, cols, 2)
    cands = [grid, grid[::-1, ::-1]]
    if cols == rows:
        cands += [np.rot90(grid, 1, axes=(0, 1)), np.rot90(grid, 3, axes=(0, 1))]
    near = np.asarray(near_px, np.float64).ravel()
    best = min(cands, key=lambda g: float(np.linalg.norm(g[0, 0] - near)))
    return replace(det, image_points=np.ascontiguousarray(best).reshape(-1, 2))


def likely_cause(detections: list[TargetDetection], spec: TargetSpec) -> str | None:
    """Explain why no photo shows the target, from what *was* seen.

    Returns a sentence naming the manifest field that is probably wrong, or
    ``None`` when some photo is usable.
    """
    if any(d.ok for d in detections) or not detections:
        return None
    if spec.kind == "chessboard":
        cols, rows = spec.inner_corners
        return (f"no photo shows a chessboard with {cols}x{rows} inner corners: check 'squares' "
                f"(squares, not inner corners: {spec.squares[0]}x{spec.squares[1]}) and 'kind'")
    n_board = int(np.prod(np.asarray(spec.squares)) // 2)
    seen = np.concatenate([d.marker_ids for d in detections]) if detections else np.zeros(0)
    if len(seen) == 0:
        return (f"no ArUco marker of {spec.dictionary} in any photo: check 'dictionary' "
                f"(and 'kind'; the target must be in view)")
    if seen.max() >= n_board:
        return (f"marker ids up to {int(seen.max())} are seen but a {spec.squares[0]}x"
                f"{spec.squares[1]} board has ids 0-{n_board - 1}: check 'squares'")
    return (f"markers of {spec.dictionary} are seen but too few ChArUco corners: check "
            f"'squares', 'square_mm' / 'marker_mm' (their ratio) and that the board uses "
            f"OpenCV's >= 4.7 layout")
