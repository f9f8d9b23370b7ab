"""`sweep.plan`: runs are sessions x pipelines x the grid, and each has a stable id."""

from pathlib import Path

import pytest

from scara_view.jobs import resolve_specs
from scara_view.sweep import parse_grid, plan_runs

DEMO = Path(__file__).resolve().parents[2] / "sessions" / "demo"


def test_a_grid_is_a_product_over_the_pipelines_that_take_it(tmp_path):
    specs = resolve_specs(["contour+kalman", "contour+none"], ["paper-pf"])
    grid = [parse_grid("tol_mm=20,40"), parse_grid("gate=4,8")]
    runs = plan_runs([DEMO, tmp_path], specs, grid)
    per_session = [r for r in runs if r.session == str(DEMO.resolve())]
    texts = sorted(r.pipeline for r in per_session)
    # contour+kalman takes both axes (2 x 2); contour+none and paper-pf only tol_mm (2 each)
    assert len(per_session) == 8 and len(runs) == 16
    assert "contour+kalman(gate=4,tol_mm=20)" in texts
    assert "hsv-particle(preset=paper)+none(base=origin,tol_mm=40)" in texts
    assert sum("gate=" in t for t in texts) == 4
    labels = {r.label for r in per_session}
    assert "paper-pf [tol_mm=20]" in labels and "contour+kalman [tol_mm=40,gate=8]" in labels
    assert len({r.id for r in runs}) == len(runs)  # every run its own id


def test_ids_do_not_depend_on_the_order_of_the_command_line():
    a = plan_runs([DEMO], resolve_specs(["contour+kalman", "blob+kalman"]))
    b = plan_runs([DEMO], resolve_specs(["blob+kalman", "contour+kalman"]))
    assert {r.id for r in a} == {r.id for r in b}
    c = plan_runs([DEMO], resolve_specs(["contour+kalman"]), frames="0:5")
    assert c[0].id not in {r.id for r in a}  # other frames, another run


@pytest.mark.parametrize("text, words", [
    ("tol_mm", "KEY=V1,V2"), ("=1,2", "KEY=V1,V2"), ("tol_mm=", "KEY=V1,V2"),
    ("tol_mm=1,1", "twice"),
])
def test_bad_grids(text, words):
    with pytest.raises(ValueError, match=words):
        parse_grid(text)


def test_a_grid_key_no_pipeline_takes_is_an_error():
    with pytest.raises(ValueError, match="no pipeline of this sweep takes") as e:
        plan_runs([DEMO], resolve_specs(["contour+kalman"]), [parse_grid("n_particles=100,200")])
    assert "min_circularity" in str(e.value) and "tol_mm" in str(e.value)
    with pytest.raises(ValueError, match="same option twice"):
        plan_runs([DEMO], resolve_specs(), [parse_grid("tol_mm=1,2"), parse_grid("tol_mm=3")])
