"""`scara-view compare --export`: every pipeline's rows in one file, as the contract has them."""

import csv
from pathlib import Path

import pytest
from click.testing import CliRunner

from scara_view.cli.main import cli
from scara_view.pipeline.export import export_columns
from scara_view.session import Session

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"
FRAMES = range(6, 11)  # the tip leaves the view at frame 8


def _run(tmp_path, *args):
    r = CliRunner().invoke(cli, [*args, str(DEMO), "--frames", f"{FRAMES.start}:{FRAMES.stop}",
                                 "--no-images", "--save", str(tmp_path / f"{args[0]}.rrd")])
    assert r.exit_code == 0, r.output
    return r


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    export = out / "cmp.csv"
    r = _run(out, "compare", "--export", str(export))  # paper-kf and paper-pf
    return r, export


def test_compare_exports_one_row_per_frame_and_pipeline(compared):
    r, export = compared
    assert f"wrote {export}  (10 rows)" in r.output
    header, *body = _read(export)
    assert header == export_columns(Session(DEMO).manifest.marker_names)
    rows = [dict(zip(header, x, strict=True)) for x in body]
    # frames in order, none skipped, each frame's pipelines in the order given
    assert [(int(x["frame"]), x["pipeline"]) for x in rows] == [
        (f, p) for f in FRAMES for p in ("paper-kf", "paper-pf")]
    for x in rows:
        assert x["file"] == f"frame_{int(x['frame']):04d}.jpg"
        assert x["status"] in ("measured", "predicted", "none")
        # a value is empty exactly when nothing could be estimated
        values = [x[c] for c in ("joint1", "joint2", "x_tip_mm", "y_tip_mm")]
        assert (values == [""] * 4) if x["status"] == "none" else ("" not in values), x
        if x["status"] == "measured":
            assert all(x[f"status_{m}"] == "measured" for m in ("base", "elbow", "tip")), x
        else:
            assert x["status_tip"] != "measured" and x["reason_tip"], x
    by = {(int(x["frame"]), x["pipeline"]): x["status"] for x in rows}
    assert set(by.values()) == {"measured", "predicted", "none"}
    assert [by[f, p] for f in (6, 7) for p in ("paper-kf", "paper-pf")] == ["measured"] * 4
    assert all(by[f, p] != "measured" for f in (8, 9, 10) for p in ("paper-kf", "paper-pf"))


def test_a_pipeline_gives_the_same_rows_compared_or_alone(compared, tmp_path):
    # One pass over the frames for several pipelines changes nothing for any of them.
    _run(tmp_path, "replay", "-p", "paper-pf", "--export", str(tmp_path / "pf.csv"))
    header, *body = _read(compared[1])
    alone_header, *alone = _read(tmp_path / "pf.csv")
    assert alone_header == header
    assert [x for x in body if x[3] == "paper-pf"] == alone
