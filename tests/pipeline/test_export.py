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
    assert cols[15:17] == ["status_joint1", "status_joint2"]  # ours, after the contract's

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
    assert rows[1]["status_joint2"] == rows[1]["status"]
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


def test_a_lost_tip_leaves_joint1_and_empties_joint2(synth, tmp_path):
    names = synth.manifest.marker_names
    p = Pipeline(parse_pipeline("default"), synth.manifest, synth.size, camera=synth.camera,
                 plane=synth.plane)
    out = tmp_path / "est.csv"
    with EstimateWriter(out, names) as w:
        for i in range(3):
            w.write(p.step(synth.frame(i, 0.3, 0.2)))
        for i in range(3, 12):  # the tip hidden long enough for the tracker to drop it
            w.write(p.step(synth.frame(i, 0.3, 0.2, hide=("tip",))))
    last = list(csv.DictReader(out.open()))[-1]
    assert last["status"] == "none" and last["status_joint2"] == "none"
    assert last["joint2"] == "" and last["x_tip_mm"] == ""
    assert last["status_joint1"] == "measured"
    assert abs(np.degrees(float(last["joint1"]) - 0.3)) < 0.2


def test_joint_status_columns_do_not_clash_with_a_marker_named_joint1():
    cols = export_columns(["joint1", "joint2", "end"])
    assert len(cols) == len(set(cols))
    assert "joint1_status" in cols and "status_joint1" in cols  # the marker's own column
