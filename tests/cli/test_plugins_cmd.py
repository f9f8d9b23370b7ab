"""`scara-view plugins`: every detector, tracker and preset, in words a terminal shows."""

from click.testing import CliRunner

from scara_view import plugins
from scara_view.cli.main import cli
from scara_view.pipeline.spec import PRESETS, parse_pipeline


def _sections(output):
    """``{section: {name: rest of the line}}`` from the command's output."""
    out, current = {}, None
    for line in output.splitlines():
        if not line.startswith(" "):
            assert line.endswith(":"), line
            current = out.setdefault(line[:-1], {})
        else:
            name, rest = line.strip().split(None, 1)
            current[name] = rest
    return out


def test_every_plugin_and_preset_is_listed():
    r = CliRunner().invoke(cli, ["plugins"])
    assert r.exit_code == 0, r.output
    got = _sections(r.output)
    assert list(got) == ["detectors", "trackers", "presets"]
    for kind in ("detector", "tracker"):
        listed = got[f"{kind}s"]
        assert list(listed) == plugins.available(kind)
        for name, summary in listed.items():
            first = plugins.load(kind, name).__doc__.strip().splitlines()[0]
            # the docstring's first line, as plain words
            assert summary and "``" not in summary and "docstring" not in summary, summary
            assert summary.split()[0] == first.replace("``", "").split()[0], (name, summary)
    assert list(got["presets"]) == list(PRESETS)
    for name, text in got["presets"].items():
        # what is shown is a pipeline a user can type, and it means the preset
        pipeline, base = text.split(", base ")
        shown, preset = parse_pipeline(pipeline), PRESETS[name]
        assert (shown.detector, shown.detector_options, shown.tracker, shown.tracker_options) == (
            preset.detector, preset.detector_options, preset.tracker, preset.tracker_options)
        assert base == preset.base


def test_a_broken_plugin_does_not_hide_the_others(monkeypatch):
    monkeypatch.setitem(plugins._runtime, "detector", dict(plugins._runtime["detector"]))
    plugins.register("detector", "broken", object)
    real = plugins.load

    def load(kind, name):
        if name == "broken":
            raise ImportError("No module named 'their_package'")
        return real(kind, name)

    monkeypatch.setattr(plugins, "load", load)
    r = CliRunner().invoke(cli, ["plugins"])
    assert r.exit_code == 0, r.output
    detectors = _sections(r.output)["detectors"]
    assert detectors["broken"] == "(cannot be loaded: ImportError: No module named 'their_package')"
    assert set(detectors) == set(plugins.available("detector"))
    assert detectors["contour"].startswith("HSV mask")  # the others are still described

