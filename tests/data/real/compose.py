"""A desk-arm session from real photos (see README.md beside this file).

The frames are the real 640x480 webcam photo ``stuff.jpg`` (a grey table, a
red lighter) with a real photo of a green circuit board (``board.jpg``)
filling its left side, a real red sphere (a red Smartie from
``smarties.png``, cut out along its own limb) moving as the tip of a
two-link arm would, a small red Smartie that never moves (a red lamp) and
an orange one (a red-ish distractor). No green marker is in view.

The tip's pixel and outline come from a pinhole camera and a plane
homography (the session's calibration): a sphere of `BALL_MM` at each
pose's tip, seen through the pinhole, has an ellipse for its outline (the
cone of rays tangent to the sphere, cut by the image plane), longer along
the radial direction the further it is off the optical axis. The sprite's
disc (clicked by eye at 7x zoom, `SPRITES`) is mapped affinely onto that
ellipse, as a real ball there would be drawn. The truth of a frame is where
the sphere's centre projects (which lies slightly towards the image centre
from the ellipse's own centre, as it does for a real ball).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from scara_view.geometry.camera import CameraModel
from scara_view.geometry.kinematics import forward_kinematics
from scara_view.geometry.marker_size import (
    plane_points_camera,
    sphere_image_diameter,
    sphere_outline_rays,
)
from scara_view.geometry.plane import PlaneHomography, homography_from_pose
from scara_view.session.calibration_files import write_camera, write_plane

HERE = Path(__file__).parent
SIZE = (640, 480)
LINKS = (210.0, 170.0)
BALL_MM = 60.0
#: Red Smarties in smarties.png: centre (u, v) and radius, clicked by eye at 7x zoom.
SPRITES = [((33.8, 228.7), 26.3), ((288.1, 213.3), 26.6)]
ORANGE = ((204.9, 211.0), 25.0)
LAMP_AT, LAMP_D = (575.0, 60.0), 20.0
ORANGE_AT, ORANGE_D = (420.0, 440.0), 44.0
BOARD_W = 170  # the circuit board fills this many columns on the left
#: Joint angles (rad) of the 15 frames: big jumps, as frames seconds apart give.
POSES = np.radians([(-40, 70), (-25, 40), (-5, 55), (10, 80), (25, 35), (35, 10), (20, -30),
                    (0, -55), (-15, -20), (-30, 15), (-45, 45), (-20, 95), (5, 105), (22, 55),
                    (15, 20)])

K = np.array([[560.0, 0.0, 320.0], [0.0, 560.0, 240.0], [0.0, 0.0, 1.0]])
CAMERA = CameraModel("pinhole", K, np.zeros(5), SIZE)


def plane() -> PlaneHomography:
    """The marker plane seen from behind and above the base, looking down at 50 degrees."""
    tilt = np.radians(50.0)
    # camera axes in world: x_c = +x_w, z_c (view) down and forward, y_c = z_c x x_c
    zc = np.array([0.0, np.cos(tilt), -np.sin(tilt)])
    xc = np.array([1.0, 0.0, 0.0])
    yc = np.cross(zc, xc)
    R = np.vstack([xc, yc, zc])
    C = np.array([0.0, -60.0, 470.0])  # camera centre in the world, mm
    return PlaneHomography(homography_from_pose(R, -R @ C))


def truth() -> tuple[np.ndarray, np.ndarray]:
    """Tip pixels ``(15, 2)`` and apparent diameters ``(15,)`` of the poses."""
    pl = plane()
    tips = np.array([forward_kinematics(a, b, LINKS)[1] for a, b in POSES])
    uv = pl.world_to_pixel(CAMERA, tips)
    d = np.array([sphere_image_diameter(CAMERA, p, BALL_MM)
                  for p in plane_points_camera(pl, tips)])
    return uv, d


def outlines() -> list[tuple[np.ndarray, np.ndarray]]:
    """Per pose, the ball's outline through the pinhole as an ellipse: ``(centre, A)``.

    ``A`` (2x2) maps the unit circle onto the ellipse: ``x = centre + A (cos t, sin t)``.
    """
    pl = plane()
    tips = np.array([forward_kinematics(a, b, LINKS)[1] for a, b in POSES])
    out = []
    for p in plane_points_camera(pl, tips):
        pts = CAMERA.rays_to_pixel(sphere_outline_rays(p, BALL_MM / 2.0, 96))
        (cx, cy), (w, h), ang = cv2.fitEllipse(pts.astype(np.float32))
        t = np.radians(ang)
        R = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        out.append((np.array([cx, cy]), R @ np.diag([w / 2.0, h / 2.0])))
    return out


def _paste(canvas, src, centre, radius, at, A):
    """Paste the disc (`centre`, `radius`) of `src` onto the ellipse ``at + A (cos, sin)``."""
    A = np.asarray(A, dtype=np.float64)
    h, w = canvas.shape[:2]
    r_out = int(np.abs(A).sum(axis=1).max()) + 3
    x0, y0 = max(0, int(at[0]) - r_out), max(0, int(at[1]) - r_out)
    x1, y1 = min(w, int(at[0]) + r_out + 1), min(h, int(at[1]) + r_out + 1)
    # source pixel -> unit disc -> ellipse, in the patch's own coordinates
    M = A / radius
    t = np.array([at[0] - x0, at[1] - y0]) - M @ np.asarray(centre, dtype=np.float64)
    warped = cv2.warpAffine(src, np.column_stack([M, t]), (x1 - x0, y1 - y0),
                            flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_REPLICATE).astype(np.float32)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    q = np.linalg.solve(A, np.stack([xx - at[0], yy - at[1]]).reshape(2, -1)).reshape(2, *xx.shape)
    # distance inside the ellipse, in output pixels (the unit-disc radius times the local scale)
    scale = float(np.sqrt(abs(np.linalg.det(A))))
    inside = (1.0 - np.hypot(q[0], q[1])) * scale
    # A 1 px soft edge just inside the source's limb, whose outer pixels hold its white table.
    alpha = np.clip(inside - scale / radius, 0.0, 1.0)[..., None]
    patch = canvas[y0:y1, x0:x1]
    canvas[y0:y1, x0:x1] = (alpha * warped + (1 - alpha) * patch).astype(canvas.dtype)


def _disc(diameter: float) -> np.ndarray:
    return np.eye(2) * (diameter / 2.0)


def background() -> np.ndarray:
    desk = cv2.imread(str(HERE / "stuff.jpg"))
    board = cv2.imread(str(HERE / "board.jpg"))
    img = desk.copy()
    img[:, :BOARD_W] = board[:, 300:300 + BOARD_W]
    smarties = cv2.imread(str(HERE / "smarties.png"))
    (c, r) = SPRITES[0]
    _paste(img, smarties, c, r, LAMP_AT, _disc(LAMP_D))
    _paste(img, smarties, ORANGE[0], ORANGE[1], ORANGE_AT, _disc(ORANGE_D))
    return img


def write_session(root: Path, *, calibrated: bool = True, clicked=(0, 6, 11)) -> Path:
    """Write the session to `root`; annotations.csv holds the tip in frames `clicked`."""
    root = Path(root)
    (root / "frames").mkdir(parents=True, exist_ok=True)
    smarties = cv2.imread(str(HERE / "smarties.png"))
    bg = background()
    uv, d = truth()
    for i, (at, A) in enumerate(outlines()):
        img = bg.copy()
        (c, r) = SPRITES[i % len(SPRITES)]
        _paste(img, smarties, c, r, at, A)
        cv2.imwrite(str(root / "frames" / f"f{i:02d}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 92])
    (root / "session.toml").write_text(MANIFEST)
    rows = ["file,marker,u,v"] + [f"f{i:02d}.jpg,tip,{uv[i, 0]:.1f},{uv[i, 1]:.1f}"
                                  for i in clicked]
    (root / "annotations.csv").write_text("\n".join(rows) + "\n")
    np.savetxt(root / "truth.csv", np.column_stack([np.arange(len(uv)), uv, d]),
               delimiter=",", header="frame,u,v,diameter_px", comments="", fmt="%.3f")
    if calibrated:
        (root / "calibration").mkdir(exist_ok=True)
        write_camera(root / "calibration" / "camera.yaml", CAMERA)
        write_plane(root / "calibration" / "plane.yaml", plane())
    return root


MANIFEST = """\
format = 1

[session]
name = "desk"
description = "real photos: a red ball on a desk arm, a red lamp, a green board beside the table"

[camera]
model = "pinhole"   # a webcam
fps = 0.5           # frames seconds apart

[arm]
link_lengths_mm = [210.0, 170.0]

# The HSV ranges are the contract's example, as a user would first write them.
[[markers]]
name = "base"
role = "base"
diameter_mm = 40.0
hsv_ranges = [[[40, 70, 50], [85, 255, 255]]]

[[markers]]
name = "elbow"
role = "elbow"
diameter_mm = 40.0
hsv_ranges = [[[40, 70, 50], [85, 255, 255]]]

[[markers]]
name = "tip"
role = "tip"
diameter_mm = 40.0   # the ball
hsv_ranges = [[[0, 90, 60], [10, 255, 255]], [[170, 90, 60], [179, 255, 255]]]   # red wraps hue
"""
