import csv

import numpy as np

from scara_view.pipeline import Pipeline, parse_pipeline
from scara_view.pipeline.export import EstimateWriter, export_columns


def test_export_follows_the_contract(synth, tmp_path):
    names = synth.manifest.marker_names
    cols = export_columns(names)
    assert cols[:9] == ["frame", "file", "t", "pipeline", "status", "joint1", "joint2",
                        "x_tip_mm", "y_tip_mm"]
    assert cols[9:15] == ["u_base", "v_base", "u_elbow", "v_elbow", "u_tip", "v_tip"]

    p = Pipeline(parse_pipeline("default"), synth.manifest, synth.size, camera=synth.camera,
                 plane=synth.plane)
    out = tmp_path / "est.csv"
    angles = np.radians([10, 90, 10])  # the middle frame is out of view
    with EstimateWriter(out, names) as w:
        for i, a in enumerate(angles):
            w.write(p.step(synth.frame(i, a, 0.2)))
    rows = list(csv.DictReader(out.open()))
    assert [int(r["frame"]) for r in rows] == [0, 1, 2]
    assert rows[0]["status"] == "measured"
    assert abs(float(rows[0]["joint1"]) - angles[0]) < np.radians(0.5)
    assert rows[1]["status"] in ("predicted", "none")
    if rows[1]["status"] == "none":
        assert rows[1]["joint1"] == "" and rows[1]["x_tip_mm"] == ""
    assert rows[1]["status_tip"] != "measured" and rows[1]["reason_tip"]
    # tip position relative to the base, mm
    tip = np.array([float(rows[0]["x_tip_mm"]), float(rows[0]["y_tip_mm"])])
    assert abs(np.linalg.norm(tip) - np.hypot(350 + 260 * np.cos(0.2), 260 * np.sin(0.2))) < 5


def test_a_failed_export_leaves_no_file(tmp_path, synth):
    out = tmp_path / "est.csv"
    try:
        with EstimateWriter(out, synth.manifest.marker_names):
            raise RuntimeError("interrupted")
    except RuntimeError:
        pass
    assert not out.exists() and not list(tmp_path.iterdir())
