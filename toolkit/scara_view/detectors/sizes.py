"""How large each marker may look: from the session, never from the image size alone.

Each marker's accepted apparent diameter ``(min, max)`` in pixels comes from,
in this order:

1. ``manifest``: the marker's ``diameter_px`` in ``session.toml`` (what
   ``scara-view tune`` measured on the rig);
2. ``calibration``: with the camera and the plane, the sphere's image over
   the arm's reachable workspace (`geometry.marker_size.diameter_range_px`);
3. ``wide``: neither known, a wide range (`geometry.marker_size.wide_diameter_range`).

`resolve_markers` fills ``MarkerSpec.diameter_px`` so that every detector
gets a range; `detector_diameters` is what a detector does with it (its
explicit options ``diameter_px``, ``min_diameter_px``, ``max_diameter_px``
still win).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..geometry.marker_size import apparent_radius_px, diameter_range_px, wide_diameter_range
from ..session.manifest import MarkerSpec

SOURCES = ("manifest", "calibration", "wide")


@dataclass(frozen=True)
class SizeRange:
    """A marker's accepted diameters and where they came from (one of `SOURCES`)."""

    lo: float
    hi: float
    source: str

    @property
    def pair(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    def __str__(self) -> str:
        return f"{self.lo:.0f}-{self.hi:.0f} px ({self.source})"


def marker_size(spec: MarkerSpec, image_size, camera=None, plane=None,
                link_lengths_mm=None) -> SizeRange:
    """The accepted diameter range of one marker (manifest > calibration > wide)."""
    if spec.diameter_px is not None:
        return SizeRange(float(spec.diameter_px[0]), float(spec.diameter_px[1]), "manifest")
    if camera is not None and plane is not None and link_lengths_mm is not None:
        rng = diameter_range_px(camera, plane, spec.role, spec.diameter_mm, link_lengths_mm)
        if rng is not None:
            return SizeRange(rng[0], rng[1], "calibration")
    lo, hi = wide_diameter_range(image_size)
    return SizeRange(lo, hi, "wide")


def marker_sizes(markers: Sequence[MarkerSpec], image_size, camera=None, plane=None,
                 link_lengths_mm=None) -> dict[str, SizeRange]:
    """`marker_size` of every marker, by name."""
    return {m.name: marker_size(m, image_size, camera, plane, link_lengths_mm) for m in markers}


def resolve_markers(markers: Sequence[MarkerSpec], image_size, camera=None, plane=None,
                    link_lengths_mm=None) -> tuple[MarkerSpec, ...]:
    """The markers with ``diameter_px`` filled in (manifest > calibration > wide)."""
    sizes = marker_sizes(markers, image_size, camera, plane, link_lengths_mm)
    return tuple(replace(m, diameter_px=sizes[m.name].pair) for m in markers)


def expected_radius(spec: MarkerSpec, uv, camera=None, plane=None) -> float | None:
    """The marker's apparent radius (px) at raw pixel `uv`, from the calibration, or None.

    What `base.SearchHint.marker_radius_px` carries to a detector: the size of
    the sphere to look for where the tracker predicts the marker.
    """
    if camera is None or plane is None or not np.all(np.isfinite(uv)):
        return None
    r = apparent_radius_px(camera, plane, uv, spec.diameter_mm)
    return r if np.isfinite(r) and r > 0 else None


class ExpectedRadii:
    """`expected_radius` through one calibration, each answer kept for the pixels asked again.

    A pipeline asks the same pixels several times a frame: each candidate in every
    association pass (`drop_misfits`, once more for each whole-frame retry), then the
    chosen one where its size is learnt (`SizeScale.add`); each answer projects a
    sphere's outline through the lens (about 0.25 ms). The answer is a function of
    the pixel and the diameter alone, so one kept for the same pixel to the last bit
    is the one `expected_radius` gives. At most `KEEP` answers are kept (then all
    are forgotten): a frame asks a few.
    """

    KEEP = 256

    def __init__(self, camera=None, plane=None):
        self.camera, self.plane = camera, plane
        self._known: dict[tuple[float, bytes], float | None] = {}

    def __call__(self, spec: MarkerSpec, uv) -> float | None:
        uv = np.asarray(uv, dtype=np.float64)
        key = (float(spec.diameter_mm), uv.tobytes())
        if key in self._known:
            return self._known[key]
        r = expected_radius(spec, uv, self.camera, self.plane)
        if len(self._known) >= self.KEEP:
            self._known.clear()
        self._known[key] = r
        return r


#: A candidate whose radius differs from the marker's apparent radius where it lies by more than
#: this share (and `SIZE_SLACK_PX`) is not the marker (`drop_misfits`). Measured markers lie within
#: 0.93-1.15 times it on the simulator's sessions (165-degree and the rig's own lens, 960x720 and
#: 1920x1440); a tomato beside the tip is 1.3-4.6 times it.
SIZE_TOL = 0.3
SIZE_SLACK_PX = 2.0
#: ``MarkerObservation.extra`` key: True where ``candidate_radii`` are rough scales (a particle
#: cluster's spread), not radii measured on the blobs; no size is judged from them.
RADII_ROUGH = "radii_rough"

#: Until the marker's own size has been seen against the calibration's (``scale`` of
#: `drop_misfits` unknown), a candidate is turned away only when it is more than this many times
#: the calibration's size there, or less than its inverse: a ``diameter_mm`` that is not the
#: ball's (the desk photos' 60 mm ball written as 40 mm: 1.4-1.5 times) or a plane that maps
#: distances wrongly (the demo's plane scaled 1.6: 0.6 times) must not turn the marker away
#: before the setup's checks can say so; a tomato twice the tip's size still is.
UNSURE_FACTOR = 2.0


def radius_bounds(expected, scale: float | None = None):
    """The radii (px) a marker of the calibration's apparent radius `expected` may have.

    With its measured `scale` (`SizeScale`): ``expected * scale`` give or take
    ``max(SIZE_TOL`` of it``, SIZE_SLACK_PX)``; before it is known (None), within a
    factor `UNSURE_FACTOR` of `expected`. What `drop_misfits` keeps. `expected`
    may be an array; so are then the bounds ``(lo, hi)``.
    """
    if scale is None:
        return expected / UNSURE_FACTOR, expected * UNSURE_FACTOR
    e = np.asarray(expected, dtype=np.float64) * float(scale)
    slack = np.maximum(SIZE_TOL * e, SIZE_SLACK_PX)
    return e - slack, e + slack


def drop_misfits(obs, spec: MarkerSpec, camera=None, plane=None, scale: float | None = None,
                 expected: Callable | None = None):
    """`obs` without the candidates whose size is not the marker's where they lie.

    Each candidate's radius (``extra["candidate_radii"]``) is compared with the
    marker's apparent radius at its own pixel (`expected_radius`) times
    `scale`, the marker's measured size over the calibration's (`SizeScale`):
    a red blob twice the tip's size there is a tomato, wherever the tip might
    be. With `scale` unknown (None) only a candidate more than `UNSURE_FACTOR`
    times off is turned away. Without a calibration, or radii, `obs` comes
    back as it is, and so it does where the radii are rough (`RADII_ROUGH`).
    When no candidate is left the result is a ``rejected-size`` miss that
    names the sizes. `expected` is ``expected(spec, uv)``, `expected_radius`
    through `camera` and `plane` (an `ExpectedRadii` of them, which keeps its
    answers); default `expected_radius` itself.
    """
    from .base import REJECTED_SIZE, MarkerObservation

    radii = obs.extra.get("candidate_radii")
    cands = np.asarray(obs.candidates, dtype=np.float64).reshape(-1, 2)
    if (camera is None or plane is None or radii is None or len(radii) != len(cands)
            or not len(cands) or obs.extra.get(RADII_ROUGH, False)):
        return obs
    radii = np.asarray(radii, dtype=np.float64)
    if expected is None:
        def expected(spec, uv):
            return expected_radius(spec, uv, camera, plane)
    exp = np.array([expected(spec, c) or np.nan for c in cands])
    lo, hi = radius_bounds(exp, scale)
    off = (radii < lo) | (radii > hi)  # NaN: kept
    if scale is not None:
        exp = exp * float(scale)
    if not off.any():
        return obs
    keep = ~off
    if not keep.any():
        ratio = radii / exp
        what = ("its apparent size where they lie (diameter_mm "
                f"{spec.diameter_mm:g} through the calibration)" if scale is None else
                f"its size where they lie (the calibration's times {scale:.2f}, as measured)")
        return MarkerObservation.miss(
            obs.marker, f"{REJECTED_SIZE}: {len(cands)} candidate(s) {np.nanmin(ratio):.1f}-"
            f"{np.nanmax(ratio):.1f} times {what}", **obs.extra)
    scores = np.asarray(obs.candidate_scores, dtype=np.float64)
    extra = dict(obs.extra)
    for key, value in obs.extra.items():  # per-candidate arrays follow the candidates
        if isinstance(value, np.ndarray) and value.shape[:1] == (len(cands),):
            extra[key] = value[keep]
    best = int(np.flatnonzero(keep)[0])
    return replace(obs, found=True, uv=cands[best].copy(), candidates=cands[keep],
                   candidate_scores=scores[keep] if scores.size == len(cands) else scores,
                   score=float(scores[best]) if scores.size == len(cands) else obs.score,
                   radius_px=float(radii[best]), extra=extra)


class SizeScale:
    """A marker's measured apparent size over the calibration's (`expected_radius`), learnt.

    ``diameter_mm`` may not be the ball's, or the plane may map distances a
    little wrongly: the calibration's size is then off by a factor that is
    the same wherever the marker is. `add` takes the ratio of a measurement
    the arm's geometry confirmed; `value` is the median of the last `keep`
    once `least` are in, else None (unknown).
    """

    def __init__(self, least: int = 3, keep: int = 25):
        self.least, self.keep = int(least), int(keep)
        self._ratios: list[float] = []

    def add(self, radius_px: float, spec: MarkerSpec, uv, camera=None, plane=None,
            expected: Callable | None = None) -> None:
        """Take a measured radius at `uv`; `expected` as for `drop_misfits`."""
        exp = (expected_radius(spec, uv, camera, plane) if expected is None
               else expected(spec, uv))
        if exp is None or not np.isfinite(radius_px) or radius_px <= 0:
            return
        self._ratios = (self._ratios + [float(radius_px) / exp])[-self.keep:]

    @property
    def value(self) -> float | None:
        return float(np.median(self._ratios)) if len(self._ratios) >= self.least else None


def _pair(value, what: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be (min, max) in pixels, got {value!r}") from None
    return lo, hi


def detector_diameters(markers: Sequence[MarkerSpec], image_size, diameter_px=None,
                       min_diameter_px: float | None = None,
                       max_diameter_px: float | None = None) -> dict[str, tuple[float, float]]:
    """Each marker's accepted diameters inside a detector.

    An explicit `diameter_px` option applies to every marker, and
    `min_diameter_px` / `max_diameter_px` replace one end for every marker;
    otherwise each marker's ``MarkerSpec.diameter_px``, or the wide range
    when a marker has none (a detector built outside a pipeline).

    Raises
    ------
    ValueError
        When a range is not ``0 < min < max``.
    """
    out = {}
    explicit = None if diameter_px is None else _pair(diameter_px, "diameter_px")
    wide = wide_diameter_range(image_size)
    for m in markers:
        lo, hi = explicit or (_pair(m.diameter_px, f"{m.name}'s diameter_px")
                              if m.diameter_px is not None else wide)
        lo = float(min_diameter_px) if min_diameter_px is not None else lo
        hi = float(max_diameter_px) if max_diameter_px is not None else hi
        if not 0 < lo < hi:
            raise ValueError(f"marker diameters must be (min, max) with 0 < min < max, got "
                             f"({lo:g}, {hi:g}) px for {m.name}")
        out[m.name] = (lo, hi)
    return out


def union(ranges) -> tuple[float, float]:
    """The smallest range holding all `ranges` (``(min, max)`` pairs)."""
    ranges = list(ranges)
    return (min(r[0] for r in ranges), max(r[1] for r in ranges))
