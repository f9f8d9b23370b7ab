"""`scara-view plugins`: every detector, tracker, option and preset, in words a terminal shows."""

import inspect

from click.testing import CliRunner

from scara_view import plugins
from scara_view.cli.main import cli
from scara_view.pipeline.spec import PRESETS, parse_pipeline


def _parse(output):
    """``{section: {entry: (summary, {option: default})}}``; a section's own options under ''."""
    sections, current, entry = {}, None, None
    for line in output.splitlines():
        if not line.strip():
            continue
        if not line.startswith(" "):  # "detectors:", "presets (--preset NAME):"
            assert line.endswith(":"), line
            current = sections.setdefault(line.split(" (")[0].rstrip(":"), {})
            entry = current.setdefault("", ("", {}))
        elif line[2] != " ":  # "  name   summary"
            name, _, rest = line.strip().partition(" ")
            entry = current[name] = (rest.strip(), {})
        elif line[6] != " " and "=" in line.split()[0]:  # "      option=default   doc"
            opt, default = line.split()[0].split("=", 1)
            entry[1][opt] = default
        # deeper lines continue a wrapped description; "(no options)" lists none
    return sections


def _signature_default(value) -> str:
    if value is None:
        return "auto"
    if isinstance(value, bool):
        return str(value).lower()
    return str(value) if isinstance(value, (int, float, str)) else "auto"


def test_every_plugin_option_and_preset_is_listed():
    r = CliRunner().invoke(cli, ["plugins"])
    assert r.exit_code == 0, r.output
    assert "``" not in r.output and "docstring" not in r.output  # plain words on a terminal
    got = _parse(r.output)
    assert list(got) == ["detectors", "trackers", "pipeline options", "presets"]
    for kind in ("detector", "tracker"):
        listed = {k: v for k, v in got[f"{kind}s"].items() if k}
        assert list(listed) == plugins.available(kind)
        for name, (summary, options) in listed.items():
            cls = plugins.load(kind, name)
            first = inspect.getdoc(cls).splitlines()[0]
            assert summary.split()[:2] == first.replace("``", "").split()[:2], (name, summary)
            # the options are the constructor's keywords, with the defaults it has
            params = {p.name: p.default for p in inspect.signature(cls.__init__).parameters.values()
                      if p.kind == p.KEYWORD_ONLY and p.name != "annotations"}
            assert list(options) == list(params), name
            for opt, shown in options.items():
                assert shown == _signature_default(params[opt]), (name, opt, params[opt])
    level = got["pipeline options"][""][1]
    assert level == {"base": parse_pipeline("contour+kalman").base, "tol_mm": "auto"}
    presets = {k: v[0] for k, v in got["presets"].items() if k}
    assert list(presets) == list(PRESETS)
    for name, text in presets.items():
        # what is shown is a pipeline a user can type, and it means the preset
        shown, preset = parse_pipeline(text), PRESETS[name]
        fields = ("detector", "detector_options", "tracker", "tracker_options", "base", "tol_mm")
        assert [getattr(shown, f) for f in fields] == [getattr(preset, f) for f in fields], name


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
    detectors = {k: v for k, v in _parse(r.output)["detectors"].items() if k}
    assert detectors["broken"][0] == ("(cannot be loaded: ImportError: No module named "
                                      "'their_package')")
    assert set(detectors) == set(plugins.available("detector"))
    assert detectors["contour"][0].startswith("HSV mask")  # the others are still described
    assert "min_circularity" in detectors["contour"][1]
