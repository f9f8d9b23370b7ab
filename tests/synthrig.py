"""A small rig whose truth tests know: the simulator's geometry, spheres drawn by detectors.synthetic."""

from __future__ import annotations

import numpy as np
import pytest

from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, Sphere, render_frame
from scara_view.geometry import PlaneHomography
from scara_view.session.frames import Frame
from scara_view.session.handmade import CONTRACT_MANIFEST
from scara_view.session.manifest import load_manifest
from scara_view.simulate.rig import Rig, camera_model

# The contract's own example manifest: the synthetic spheres pass its HSV ranges.
MANIFEST = CONTRACT_MANIFEST


class SyntheticRig:
    """Frames of the rig at given joint angles, with the true marker pixels."""

    def __init__(self, manifest, size=(960, 720)):
        self.manifest = manifest
        self.size = size
        self.rig = Rig()
        self.camera = camera_model("fisheye", size)
        self.plane = PlaneHomography(self.rig.world_to_normalized())

    def true_pixels(self, j1, j2) -> np.ndarray:
        X = self.rig.marker_positions(j1, j2)[:, :2]
        return self.plane.world_to_pixel(self.camera, X)

    def radius_px(self, X) -> float:
        d = np.linalg.norm(np.append(X, 0.0) - self.rig.camera_centre)
        return float(self.camera.K[0, 0] * 12.5 / d)

    def plane_off_base(self, offset_mm) -> PlaneHomography:
        """A plane calibration whose world origin is not the base: the base maps to `offset_mm`.

        As a board laid a little off the arm's axis gives: ``world = contract world + offset``.
        """
        dx, dy = offset_mm
        return PlaneHomography(self.plane.world_to_normalized
                               @ np.array([[1.0, 0.0, -dx], [0.0, 1.0, -dy], [0.0, 0.0, 1.0]]))

    def frame(self, index, j1, j2, t=None, blobs=(), seed=0, hide=(), shift=None) -> Frame:
        """A frame at joint angles `j1`, `j2`; `shift` moves drawn markers (``{"base": (du, dv)}``)."""
        uv = self.true_pixels(j1, j2)
        for k, role in enumerate(("base", "elbow", "tip")):
            uv[k] += np.asarray((shift or {}).get(role, (0.0, 0.0)), dtype=np.float64)
        X = self.rig.marker_positions(j1, j2)[:, :2]
        spheres = [Sphere(tuple(uv[i]), self.radius_px(X[i]), c)
                   for i, c in enumerate((GREEN_BGR, GREEN_BGR, RED_BGR))
                   if self.camera.in_view(uv[i], margin=2)[0]
                   and ("base", "elbow", "tip")[i] not in hide]
        img = render_frame(self.size, spheres, blobs, seed=seed)
        return Frame(index, f"f{index}.png", float(index if t is None else t), img)


def write_manifest(folder):
    """Write the synthetic manifest into `folder` and load it."""
    (folder / "session.toml").write_text(MANIFEST)
    return load_manifest(folder)


@pytest.fixture(scope="session")
def manifest(tmp_path_factory):
    return write_manifest(tmp_path_factory.mktemp("synthetic"))


@pytest.fixture(scope="session")
def synth(manifest):
    return SyntheticRig(manifest)
