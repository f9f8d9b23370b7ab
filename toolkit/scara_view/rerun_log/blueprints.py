"""Default layouts, one per use.

* `replay_blueprint` -- one pipeline: raw camera with overlays, undistorted
  frame, world plane, joint angles vs encoders, errors, events.
* `compare_blueprint` -- several pipelines side by side on one timeline: a
  camera view each with only its own overlays, one shared world view and
  plots that overlay every pipeline and the encoders.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

from . import paths


def _camera_view(key: str | None, name: str, image_size=None) -> rrb.Spatial2DView:
    contents = [f"+ /{paths.CAMERA_IMAGE}", f"+ /{paths.CAMERA_CIRCLE}", f"+ /{paths.CAMERA_ENCODER}"]
    contents.append(f"+ /camera/{key}/**" if key else "+ /camera/**")
    bounds = None
    if image_size is not None:
        w, h = image_size
        bounds = rrb.VisualBounds2D(x_range=[-0.5, w - 0.5], y_range=[-0.5, h - 0.5])
    return rrb.Spatial2DView(origin=f"/{paths.CAMERA}", contents=contents, name=name,
                             visual_bounds=bounds)


def _world_view() -> rrb.Spatial3DView:
    # Seen from above and behind the base, like the camera but higher: +y (link 1 at
    # joint1 = 0) points away from the viewer, +x to the right.
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=[0.0, -500.0, 1500.0],
                            look_target=[0.0, 200.0, 0.0], eye_up=[0.0, 0.0, 1.0])
    return rrb.Spatial3DView(origin=f"/{paths.WORLD}", name="world plane (mm)", eye_controls=eye,
                             line_grid=rrb.LineGrid3D(spacing=100.0))


def _plots(keys: Sequence[str]) -> rrb.Vertical:
    return rrb.Vertical(
        rrb.TimeSeriesView(origin="/joints/joint1", name="joint 1 (deg): estimate vs encoder"),
        rrb.TimeSeriesView(origin="/joints/joint2", name="joint 2 (deg): estimate vs encoder"),
        rrb.TimeSeriesView(origin="/errors", contents=["+ /errors/joint1/**", "+ /errors/joint2/**"],
                           name="joint error (deg)"),
        rrb.TimeSeriesView(origin="/errors/tip_mm", name="tip error (mm)"),
    )


def replay_blueprint(key: str, image_size=None) -> rrb.Blueprint:
    """Layout for ``replay`` of one pipeline."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                _camera_view(key, f"camera (raw) - {key}", image_size),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin=f"/{paths.UNDISTORTED}", name="undistorted"),
                    _world_view(),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                _plots([key]),
                rrb.Horizontal(
                    rrb.TimeSeriesView(origin="/status",
                                       name="marker status (2 measured, 1 predicted, 0 lost)"),
                    rrb.TextLogView(origin=f"/{paths.EVENTS}", name="events"),
                ),
                row_shares=[4, 1],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline="frame"),
        collapse_panels=True,
    )


def compare_blueprint(keys: Sequence[str], image_size=None) -> rrb.Blueprint:
    """Layout for ``compare``: a camera view per pipeline, shared world and plots."""
    cams = [_camera_view(k, f"camera - {k}", image_size) for k in keys]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(*cams),
            rrb.Horizontal(
                _world_view(),
                _plots(keys),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/status", name="marker status"),
                    rrb.TextLogView(origin=f"/{paths.EVENTS}", name="events"),
                ),
                column_shares=[2, 3, 2],
            ),
            row_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline="frame"),
        collapse_panels=True,
    )


def blueprint_for(keys: Sequence[str], image_size=None) -> rrb.Blueprint:
    """The replay layout for one pipeline, the side-by-side layout for several."""
    if len(keys) == 1:
        return replay_blueprint(keys[0], image_size)
    return compare_blueprint(keys, image_size)
