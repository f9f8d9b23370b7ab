"""Simulator of the paper's SCARA rig: renders sessions (and their truth) by ray casting.

Public API::

    from scara_view import simulate
    scene = simulate.Scene(size=(480, 360))               # rig + camera + table + lights
    image, truth = scene.render_frame((joint1, joint2))   # BGR uint8, dict of truths
    simulate.write_session("out", experiment="i", n_frames=40, size=(960, 720), seed=1)

Modules: `rig` (geometry, camera pose and intrinsics), `raycast` (per-pixel rays,
ray-object hits), `objects` (spheres, capsules, leaves), `render` (shading,
compositing, textures), `sensor` (blur, noise, 8 bits), `scene` (the arm scene),
`boards` (calibration photos), `trajectories` (the experiments), `distractors`,
`writer` (the session folder).
"""

from .boards import board_texture, intrinsics_poses, plane_board_pose, render_board_photo
from .render import Lighting, Material
from .rig import Rig, camera_model
from .scene import MARKERS, Scene
from .trajectories import EXPERIMENTS, Motion, encoder_samples, experiment_poses, frame_times
from .writer import (
    HSV_RANGES,
    plane_target,
    rewrite_encoders,
    write_calibration_photos,
    write_session,
)

__all__ = [
    "EXPERIMENTS",
    "HSV_RANGES",
    "Lighting",
    "MARKERS",
    "Material",
    "Motion",
    "Rig",
    "Scene",
    "board_texture",
    "camera_model",
    "encoder_samples",
    "experiment_poses",
    "frame_times",
    "intrinsics_poses",
    "plane_board_pose",
    "plane_target",
    "render_board_photo",
    "rewrite_encoders",
    "write_calibration_photos",
    "write_session",
]
