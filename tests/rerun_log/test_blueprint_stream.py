"""One blueprint stream for every part of a split recording (`rerun_log.blueprint_stream`)."""

from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from scara_view.rerun_log.blueprints import blueprint_for
from scara_view.rerun_log.sinks import Output, open_recording_files


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads VmRSS (Linux)")
def test_many_parts_do_not_keep_a_blueprint_each(tmp_path):
    """rerun-sdk 0.41 keeps ~1.4 MB of every blueprint sent for good; parts share one stream.

    60 parts sent the public way (``rr.set_sinks(default_blueprint=...)``) grow the
    process by about 85 MB; through `BlueprintSource` by a few.
    """
    import rerun as rr

    path = tmp_path / "r.rrd"
    with open_recording_files(Output(save=path), recording_name="t", default_path=path,
                              blueprint=blueprint_for(["contour+kalman"]), split=True,
                              echo=lambda _: None) as rec:
        for k in range(5):  # warm up: the first parts allocate what every part uses
            rec.stream.log("x", rr.Points2D([[k, k]]))
            rec.next_part()
        before = _rss_mb()
        for k in range(60):
            rec.stream.log("x", rr.Points2D([[k, k]]))
            rec.next_part()
        grew = _rss_mb() - before
    assert grew < 30, f"{grew:.0f} MB for 60 parts"
    last = sorted(tmp_path.glob("r.part*.rrd"))[-1]
    assert RrdReader(last).blueprints()  # and every part still has the layout


def test_another_rerun_sdk_falls_back_to_the_public_call(tmp_path, monkeypatch):
    """Where Rerun's private pieces are not what 0.41 has, the layout still reaches the file."""
    import rerun as rr

    from scara_view.rerun_log.blueprint_stream import BlueprintSource

    def changed(self):
        raise AttributeError("module 'rerun.bindings' has no attribute 'new_blueprint'")

    monkeypatch.setattr(BlueprintSource, "_storage", changed)
    rec = rr.RecordingStream("scara-view")
    src = BlueprintSource("scara-view", blueprint_for(["contour+kalman"]))
    path = tmp_path / "a.rrd"
    src.set_sinks([rr.FileSink(str(path))], rec)
    rec.log("x", rr.Points2D([[1.0, 2.0]]))
    rec.flush()
    rr.set_sinks(rr.FileSink(str(tmp_path / "b.rrd")), recording=rec)  # closes a.rrd
    assert not src._private
    assert RrdReader(path).blueprints()
