"""Elbow and tip chosen together: a green sphere on the elbow's circle loses to the real elbow."""

import numpy as np

from scara_view.detectors.synthetic import GREEN_BGR, RED_BGR, Sphere, render_frame
from scara_view.geometry.kinematics import forward_kinematics
from scara_view.pipeline import Pipeline, parse_pipeline
from scara_view.pipeline.association import Constraint, candidates_world, choose
from scara_view.session.frames import Frame


def _frame_with_a_decoy(synth, j1, j2, decoy_j1):
    """The arm at (j1, j2) and a green sphere where the elbow would be at `decoy_j1`."""
    uv = synth.true_pixels(j1, j2)
    X = synth.rig.marker_positions(j1, j2)[:, :2]
    spheres = [Sphere(tuple(uv[i]), synth.radius_px(X[i]), c)
               for i, c in enumerate((GREEN_BGR, GREEN_BGR, RED_BGR))]
    decoy_w = forward_kinematics(decoy_j1, 0.0, synth.manifest.link_lengths_mm)[0]
    decoy_uv = synth.plane.world_to_pixel(synth.camera, decoy_w)
    spheres.append(Sphere(tuple(decoy_uv), synth.radius_px(decoy_w), GREEN_BGR))
    img = render_frame(synth.size, spheres, seed=3)
    return Frame(0, "f0.png", 0.0, img), uv, decoy_uv


def test_a_decoy_on_the_elbows_circle_is_not_the_elbow(synth):
    j1, j2 = 0.1, 0.5
    frame, uv, decoy_uv = _frame_with_a_decoy(synth, j1, j2, decoy_j1=-0.5)
    p = Pipeline(parse_pipeline("default"), synth.manifest, synth.size, camera=synth.camera,
                 plane=synth.plane)
    est = p.step(frame)
    # The premise: on its own circle, the decoy is as good an elbow as the real one.
    raw = p.detector.detect(frame, None, ["elbow"])["elbow"]
    world = candidates_world(synth.camera, synth.plane, raw)
    near = [np.linalg.norm(raw.candidates - t, axis=1).min() for t in (uv[1], decoy_uv)]
    assert max(near) < 2  # both seen as candidates
    r = np.abs(np.linalg.norm(world, axis=1) - 350.0)
    assert (r[np.linalg.norm(world, axis=1) > 100] < 5).sum() >= 2  # both on the circle
    alone = choose(raw, world, Constraint(np.zeros(2), 350.0, p.tol))
    assert alone.found
    # The pair decides: the elbow whose tip fits.
    assert est.status == "measured"
    assert np.linalg.norm(est.markers["elbow"].uv - uv[1]) < 2
    assert np.linalg.norm(est.markers["tip"].uv - uv[2]) < 2
    assert abs(np.degrees(est.joint1 - j1)) < 0.3 and abs(np.degrees(est.joint2 - j2)) < 0.3


def test_a_tip_within_reach_but_off_a_wrong_elbow_points_at_the_elbow(synth):
    # Only the decoy is visible as a green sphere off the base: it is taken for the elbow,
    # and the real tip is within the arm's reach but not 260 mm from it.
    j1, j2 = 0.1, 0.5
    uv = synth.true_pixels(j1, j2)
    X = synth.rig.marker_positions(j1, j2)[:, :2]
    decoy_w = forward_kinematics(-0.9, 0.0, synth.manifest.link_lengths_mm)[0]
    decoy_uv = synth.plane.world_to_pixel(synth.camera, decoy_w)
    spheres = [Sphere(tuple(uv[0]), synth.radius_px(X[0]), GREEN_BGR),
               Sphere(tuple(decoy_uv), synth.radius_px(decoy_w), GREEN_BGR),
               Sphere(tuple(uv[2]), synth.radius_px(X[2]), RED_BGR)]
    frame = Frame(0, "f0.png", 0.0, render_frame(synth.size, spheres, seed=4))
    p = Pipeline(parse_pipeline("default"), synth.manifest, synth.size, camera=synth.camera,
                 plane=synth.plane)
    est = p.step(frame)
    assert np.linalg.norm(est.markers["elbow"].uv - decoy_uv) < 2
    reason = est.markers["tip"].reason
    assert reason.startswith("rejected-geometry") and "the elbow may be on something else" in reason
