"""Pipeline specifications: a detector + tracker pair, by name or preset.

A pipeline is written ``detector+tracker`` (``contour+kalman``), each part
optionally with options in brackets, comma separated:
``contour(min_area=400)+kalman(preset=paper)``. The pipeline-level options
``base=`` and ``tol_mm=`` may stand in either bracket.
Presets name the paper's two pipelines and the project's default.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

BASE_MODES = ("fixed", "detected", "origin")


@dataclass(frozen=True)
class PipelineSpec:
    """What one pipeline is made of.

    Attributes
    ----------
    name : str
        Shown in exports and in Rerun (``contour+kalman``).
    detector, tracker : str
        Registered plugin names.
    detector_options, tracker_options : dict
        Passed to the plugin constructors.
    base : {'fixed', 'detected', 'origin'}
        How the base marker is located: ``fixed`` averages its detections
        (it never moves) and falls back to the world origin; ``detected``
        uses each frame's detection; ``origin`` takes the world origin of
        the calibration (the paper's assumption).
    tol_mm : float or None
        How far (mm) a candidate may lie from where the arm's geometry puts
        its marker; None: ``max(20 mm, 6 % of L1)``. Raise it for a rough
        calibration.
    """

    name: str
    detector: str
    tracker: str
    detector_options: dict = field(default_factory=dict)
    tracker_options: dict = field(default_factory=dict)
    base: str = "fixed"
    tol_mm: float | None = None

    @property
    def key(self) -> str:
        """The name as an entity-path part (``contour-kalman``)."""
        return re.sub(r"[^A-Za-z0-9_-]+", "-", self.name).strip("-")

    def text(self, **pipeline_options) -> str:
        """This pipeline written out in full, for ``-p``, with pipeline-level options changed.

        A preset comes back as the detector and tracker it stands for, so a
        hint can tell a user how to change one option of the very pipeline
        they ran.

        Examples
        --------
        >>> PRESETS["paper-pf"].text(tol_mm=60)
        'hsv-particle(preset=paper)+none(base=origin,tol_mm=60)'
        """
        tracker_opts = dict(self.tracker_options)
        level = {"base": self.base, "tol_mm": self.tol_mm, **pipeline_options}
        if level["base"] != "fixed":
            tracker_opts["base"] = level["base"]
        if level["tol_mm"] is not None:
            tol = float(level["tol_mm"])
            tracker_opts["tol_mm"] = int(tol) if tol.is_integer() else tol

        def part(name, opts):
            inner = ",".join(f"{k}={v}" for k, v in opts.items())
            return f"{name}({inner})" if inner else name

        return f"{part(self.detector, self.detector_options)}+{part(self.tracker, tracker_opts)}"


PRESETS: dict[str, PipelineSpec] = {
    # The paper's Kalman pipeline: plain HSV masks, circular contours >= 900 px^2 (at 1920x1440),
    # their centroid; A = I4, Q = 0.1 I4, R = 0.1 I2; the base assumed fixed.
    "paper-kf": PipelineSpec("paper-kf", "contour", "kalman", detector_options={"preset": "paper"},
                             tracker_options={"preset": "paper"}, base="origin"),
    # The paper's particle-filter pipeline: Eq. 17 weights, one round per frame, weighted mean;
    # the particle filter is its own tracker.
    "paper-pf": PipelineSpec("paper-pf", "hsv-particle", "none", detector_options={"preset": "paper"},
                             base="origin"),
    # The project's default: sub-pixel contour centres (the silhouette through the lens where it
    # is not a circle), a constant-velocity Kalman filter per marker with its gate. It measures a
    # marker on its own (a tip with no base or elbow in view), with or without a calibration, and
    # its angles do not take a plane's error (docs/accuracy.md says why it stays the default).
    "default": PipelineSpec("contour+kalman", "contour", "kalman", base="fixed"),
    # The joint-space UKF: a little more accurate on a calibrated rig whose base and elbow are in
    # view and whose plane is right (refined); it needs the calibration.
    "joints": PipelineSpec("contour+joints", "contour", "joints", base="fixed"),
}


def _parse_options(text: str, where: str) -> dict:
    opts: dict = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        if "=" not in part:
            raise ValueError(f"option {part!r} in {where} must be name=value")
        k, v = (s.strip() for s in part.split("=", 1))
        opts[k] = _value(v)
    return opts


def _value(v: str):
    low = v.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    for cast in (int, float):
        try:
            return cast(v)
        except ValueError:
            pass
    return v


_PART = re.compile(r"^\s*([A-Za-z0-9_.-]+)\s*(?:\((.*)\))?\s*$")


def parse_pipeline(text: str) -> PipelineSpec:
    """Parse a preset name or ``detector[(opts)]+tracker[(opts)]``.

    Examples
    --------
    >>> parse_pipeline("contour+kalman(preset=paper)").tracker_options
    {'preset': 'paper'}
    >>> parse_pipeline("paper-pf").detector
    'hsv-particle'
    """
    text = text.strip()
    if text in PRESETS:
        return PRESETS[text]
    if "+" not in text:
        raise ValueError(
            f"pipeline {text!r} is neither a preset ({', '.join(PRESETS)}) "
            "nor detector+tracker (e.g. contour+kalman)"
        )
    det, trk = text.split("+", 1)
    parts = []
    for part in (det, trk):
        m = _PART.match(part)
        if not m:
            raise ValueError(f"cannot read {part!r} in pipeline {text!r}")
        parts.append((m.group(1), _parse_options(m.group(2) or "", text)))
    (dname, dopts), (tname, topts) = parts
    # Pipeline-level options may stand with either part.
    base = topts.pop("base", dopts.pop("base", "fixed"))
    if base not in BASE_MODES:
        raise ValueError(f"base={base!r} in {text!r}: must be one of {', '.join(BASE_MODES)}")
    tol = topts.pop("tol_mm", dopts.pop("tol_mm", None))
    if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float)) or tol <= 0):
        raise ValueError(f"tol_mm={tol!r} in {text!r}: must be a positive number of millimetres")
    return PipelineSpec(text, dname, tname, dopts, topts, base,
                        None if tol is None else float(tol))
