"""Log a calibration run to Rerun: photos, corners, residuals, undistorted views, the plane grid.

Entity tree (all static: a calibration has no time)::

    calibration/summary                         the printed report (markdown)
    calibration/intrinsics/rms                  per-view RMS (bar chart, photo order)
    calibration/intrinsics/{photo}/raw/image    the photo (its own JPEG/PNG bytes)
    calibration/intrinsics/{photo}/raw/corners  detected corners (green used, grey dropped)
    calibration/intrinsics/{photo}/raw/residuals  observed - reprojected, x RESIDUAL_SCALE
    calibration/intrinsics/{photo}/undistorted/image, .../corners
    calibration/plane/raw/image, .../corners, .../residuals
    calibration/plane/raw/target_grid           the target's grid through the fitted plane
    calibration/plane/raw/workspace             a 100 mm world grid over the arm's reach
    calibration/plane/raw/axes                  world +x (red) and +y (green), 100 mm
    calibration/plane/undistorted/image, .../workspace

Rerun puts the centre of the top-left pixel at (0.5, 0.5); OpenCV at (0, 0):
every logged pixel coordinate gets +0.5.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..rerun_log.images import encoded_image
from .run import CalibrationRun, format_report

#: Residual arrows are drawn this many times longer than they are.
RESIDUAL_SCALE = 50.0
_GREEN, _GREY, _RED, _YELLOW, _CYAN = ((40, 220, 80), (150, 150, 150), (240, 60, 60),
                                       (250, 210, 40), (60, 200, 240))
_MEDIA = {".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".png": "image/png"}


def _px(uv) -> np.ndarray:
    return np.asarray(uv, np.float64).reshape(-1, 2) + 0.5


def _entity(name: str) -> str:
    return rr.escape_entity_path_part(Path(name).stem)


def _log_photo(rec, path: Path, entity: str, image=None) -> np.ndarray | None:
    """Log a photo's own bytes when it is a JPEG/PNG; return the decoded BGR image."""
    data = np.fromfile(str(path), np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_COLOR) if image is None else image
    media = _MEDIA.get(path.suffix.lower())
    if media is not None:
        rec.log(entity, encoded_image(data, media), static=True)
    elif img is not None:
        rec.log(entity, rr.Image(img, color_model="BGR").compress(jpeg_quality=90), static=True)
    return img


def _undistorted(rec, camera, img, entity, corners=None, balance=0.5):
    m1, m2, P = camera.undistort_maps(balance=balance)
    und = cv2.remap(img, m1, m2, cv2.INTER_LINEAR)
    rec.log(f"{entity}/image", rr.Image(und, color_model="BGR").compress(jpeg_quality=85),
            static=True)
    if corners is not None and len(corners):
        xy = camera.pixel_to_normalized(corners)
        uv = xy @ P[:2, :2].T + P[:2, 2]
        rec.log(f"{entity}/corners", rr.Points2D(_px(uv), radii=2.0, colors=_GREEN), static=True)
    return P


def _polylines(camera, plane, lines_world):
    """World polylines -> raw-pixel strips (split where they leave the view)."""
    strips = []
    for line in lines_world:
        px = plane.world_to_pixel(camera, line)
        ok = camera.in_view(px)
        run = []
        for p, k in zip(px, ok, strict=True):
            if k:
                run.append(p)
            elif len(run) > 1:
                strips.append(_px(run))
                run = []
            else:
                run = []
        if len(run) > 1:
            strips.append(_px(run))
    return strips


def _grid_lines(x0, x1, y0, y1, step, n=60):
    lines = []
    for x in np.arange(x0, x1 + 1e-9, step):
        lines.append(np.column_stack([np.full(n, x), np.linspace(y0, y1, n)]))
    for y in np.arange(y0, y1 + 1e-9, step):
        lines.append(np.column_stack([np.linspace(x0, x1, n), np.full(n, y)]))
    return lines


def log_calibration(rec: rr.RecordingStream, run: CalibrationRun) -> None:
    """Log everything a `CalibrationRun` found and fitted (see the module notes)."""
    rec.log("calibration/summary",
            rr.TextDocument("```\n" + format_report(run) + "\n```", media_type="text/markdown"),
            static=True)
    res = run.intrinsics
    if res is not None:
        fits = {f.name: f for f in res.views}
        rec.log("calibration/intrinsics/rms",
                rr.BarChart([fits[p.name].rms_px if p.name in fits else 0.0 for p in run.photos]),
                static=True)
        for path in run.photos:
            base = f"calibration/intrinsics/{_entity(path.name)}"
            img = _log_photo(rec, path, f"{base}/raw/image")
            fit = fits.get(path.name)
            det = run.detections.get(path.name)
            if fit is None:
                reason = det.reason if det is not None else "not read"
                if det is not None and len(det.marker_corners):
                    rec.log(f"{base}/raw/markers", rr.LineStrips2D(
                        [_px(np.vstack([c, c[:1]])) for c in det.marker_corners],
                        colors=_GREY, labels=reason), static=True)
                rec.log(f"{base}/raw/status", rr.TextDocument(f"left out: {reason}"),
                        static=True)
                continue
            uv = fit.view.image_points
            colors = np.where((fit.corner_used & fit.used)[:, None], _GREEN, _GREY)
            rec.log(f"{base}/raw/corners", rr.Points2D(_px(uv), radii=2.5, colors=colors),
                    static=True)
            rep = fit.reprojected()
            rec.log(f"{base}/raw/residuals", rr.Arrows2D(
                origins=_px(rep), vectors=(uv - rep) * RESIDUAL_SCALE, colors=_YELLOW,
                radii=1.0), static=True)
            label = f"RMS {fit.rms_px:.3f} px" + ("" if fit.used else f" - {fit.reason}")
            rec.log(f"{base}/raw/status", rr.TextDocument(label), static=True)
            if img is not None:
                _undistorted(rec, res.camera, img, f"{base}/undistorted", uv)
    pres = run.plane
    if pres is not None and run.plane_photo is not None:
        cam = run.camera
        base = "calibration/plane"
        img = _log_photo(rec, run.plane_photo, f"{base}/raw/image")
        uv = pres.image_points
        rec.log(f"{base}/raw/corners", rr.Points2D(
            _px(uv), radii=2.5, colors=np.where(pres.inliers[:, None], _GREEN, _RED)),
            static=True)
        rec.log(f"{base}/raw/residuals", rr.Arrows2D(
            origins=_px(uv - pres.residuals_px), vectors=pres.residuals_px * RESIDUAL_SCALE,
            colors=_YELLOW, radii=1.0), static=True)
        spec = run.session.manifest.plane_target
        w = pres.world_points
        # the target's grid: its corner rows and columns, world mm, target plane
        pitch = spec.square_mm
        bx = np.unique(np.round(run.plane_detection.object_points[:, 0], 6))
        by = np.unique(np.round(run.plane_detection.object_points[:, 1], 6))
        from .plane import board_to_world_points

        lines = []
        for x in bx:
            b = np.column_stack([np.full(40, x), np.linspace(by.min(), by.max(), 40)])
            lines.append(board_to_world_points(spec.board_to_world, b))
        for y in by:
            b = np.column_stack([np.linspace(bx.min(), bx.max(), 40), np.full(40, y)])
            lines.append(board_to_world_points(spec.board_to_world, b))
        strips = _polylines(cam, pres.target_plane, lines)
        if strips:
            rec.log(f"{base}/raw/target_grid", rr.LineStrips2D(strips, colors=_CYAN, radii=0.8),
                    static=True)
        reach = float(sum(run.session.manifest.link_lengths_mm))
        ws = [ln[np.hypot(ln[:, 0], ln[:, 1]) <= reach + 1e-6]
              for ln in _grid_lines(-reach, reach, -reach, reach, 100.0, 120)]
        theta = np.linspace(0, 2 * np.pi, 240)
        ws.append(np.column_stack([reach * np.cos(theta), reach * np.sin(theta)]))
        strips = _polylines(cam, pres.plane, [ln for ln in ws if len(ln) > 1])
        if strips:
            rec.log(f"{base}/raw/workspace", rr.LineStrips2D(strips, colors=(200, 200, 255, 120),
                                                            radii=0.6), static=True)
        axes = _polylines(cam, pres.plane, [np.column_stack([np.linspace(0, 100, 20),
                                                             np.zeros(20)]),
                                            np.column_stack([np.zeros(20),
                                                             np.linspace(0, 100, 20)])])
        if len(axes) == 2:
            rec.log(f"{base}/raw/axes", rr.LineStrips2D(axes, colors=[_RED, _GREEN], radii=2.0,
                                                       labels=["+x", "+y"]), static=True)
        rec.log(f"{base}/raw/status", rr.TextDocument(
            f"RMS {pres.rms_mm:.3f} mm over {int(pres.inliers.sum())} corners; "
            f"{len(w)} found, pitch {pitch:g} mm"), static=True)
        if img is not None:
            _undistorted(rec, cam, img, f"{base}/undistorted", uv)


def blueprint(run: CalibrationRun) -> rrb.Blueprint:
    """The default layout: the plane photo, the intrinsics photos in a grid, the report."""
    left = []
    if run.plane is not None:
        left = [rrb.Tabs(rrb.Spatial2DView(origin="calibration/plane/raw", name="plane"),
                         rrb.Spatial2DView(origin="calibration/plane/undistorted",
                                           name="plane undistorted"))]
    photos = []
    if run.intrinsics is not None:
        photos = [rrb.Spatial2DView(origin=f"calibration/intrinsics/{_entity(p.name)}/raw",
                                    name=p.stem) for p in run.photos]
    und = []
    if run.intrinsics is not None:
        und = [rrb.Spatial2DView(origin=f"calibration/intrinsics/{_entity(p.name)}/undistorted",
                                 name=p.stem) for p in run.photos
               if p.name in {f.name for f in run.intrinsics.views}]
    middle = []
    if photos:
        middle = [rrb.Tabs(rrb.Grid(*photos, name="intrinsics photos"),
                           rrb.Grid(*und, name="undistorted"))]
    right = [rrb.TextDocumentView(origin="calibration/summary", name="report")]
    if run.intrinsics is not None:
        right.append(rrb.BarChartView(origin="calibration/intrinsics/rms",
                                      name="RMS per photo (px)"))
    return rrb.Blueprint(rrb.Horizontal(*left, *middle, rrb.Vertical(*right),
                                        column_shares=[2] * len(left) + [2] * len(middle) + [1]),
                         collapse_panels=True)
