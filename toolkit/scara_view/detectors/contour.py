"""The paper's measurement: colour mask, contours, circular blobs of the right size.

For each marker colour: convert the search window to HSV, threshold it with
the marker's HSV boxes (`colour.hsv_mask`), clean the mask (morphological
opening, which removes speckle, then closing, which bridges small gaps), and
take the external contours. Each blob is regrown into its shaded underside
(`colour.hysteresis_mask` in its own bounding box, option ``grow``) and
filled (which fills the hole a specular highlight leaves). A blob is a
candidate when

* its area is at least ``min_area`` and the diameter of its fitted circle lies
  in ``diameter_px`` (the expected apparent size),
* its *circularity* is at least ``min_circularity``,
* regrown, it does not *run on* to the edge of its own padded bounding box
  (a sphere's shading ends within a few pixels; a patch of a carpet, a
  circuit board or a leaf of the marker's colour goes on); a blob that does
  is regrown once more with the shallower factors ``RUN_ON_RETRY`` (a
  marker touching a darker thing of its hue) before it is turned away, and
* it does not run past an edge of the search window that lies inside the image.

Circularity here is ``sqrt(l_min / l_max) * A / A_hull``: the axis ratio of
the blob's inertia ellipse (second moments) times its solidity. It is 1 for a
disc, 0.5 for a 2:1 ellipse, low for a crescent, and unlike ``4 pi A / P^2``
it is not biased low for small digitised discs (a 20 px disc scores 0.83 on
``4 pi A / P^2``).

Windows larger than 200x200 px (the whole frame at acquisition, and a
tracked marker's window at high resolution) are first thresholded on every
``coarse``-th pixel (`coarse_boxes`); each blob found is then measured as
above in a small full-resolution window around it.

Centre (``centre`` option)
--------------------------
``limb`` (default)
    Starts from ``cv2.fitEllipse`` on the outline, then finds sub-pixel edge
    points on the image's colours along rays (`circle.limb_points`: the
    steepest change from the marker's colour, extrapolated across the limb,
    to the background's), fits a circle by consensus
    (`circle.fit_circle_consensus`, which ignores a stretch of limb lost
    against a dark object) and, when the camera is known, takes the sphere's
    centre through the lens model (`circle.sphere_centre_pixel`). No
    threshold is involved, so it is not pulled towards the lit side of a
    shaded sphere or by JPEG's blurred chroma. When the camera is known,
    the circle is replaced, wherever the lens draws the sphere more than
    0.3 px from a circle (`not_a_circle`), by the sphere's silhouette as the
    lens projects it (`silhouette.fit_sphere_silhouette`: the cone of rays
    tangent to the sphere, fitted by consensus to the edge points' rays), and the blob's
    roundness is judged on the tangent plane of its ray
    (`silhouette.gnomonic`), where a sphere is round at any field angle: at
    70-80 degrees off axis in a 165-degree fisheye the circle fit's centre is
    1.5-10 px off, the cone fit's within 0.2 px. Measured (``tests/detectors``,
    ``benchmarks/bench_detectors.py``): mean 0.04-0.07 px, max 0.1-0.2 px on
    rendered shaded spheres; mean 0.08, max 0.17 px on the simulator's
    1920x1440 fisheye frames.
``circle``
    `circle.fit_circle_robust` on the outline of the (grown) mask: a
    least-squares circle through the limb, ignoring outline points well
    inside the circle (where the mask fell short of the edge).
``centroid``
    The paper's: the centroid of the filled contour (image moments). Use with
    ``grow=None`` for the paper's plain mask: mean 0.6, max 1.9 px on the
    simulator's frames (towards the lit side).
``ellipse``
    ``cv2.fitEllipse`` on the outline.
``enclosing``
    ``cv2.minEnclosingCircle`` of the outline.

Score
-----
``circularity * fill``, with ``fill = min(1, A / (pi R^2))`` the share of the
fitted circle the blob covers: 1 for a full disc seen whole.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..geometry.marker_size import wide_diameter_range
from .base import (
    Detector,
    KnownBlob,
    MarkerObservation,
    SearchHint,
)
from .candidates import (  # noqa: F401  (re-exported: the measurement's steps, by their old name)
    RUN_ON_RETRY,
    Candidate,
    clean_mask,
    drop_mirror_images,
    drop_out_of_view,
    find_candidates,
    observation,
    separate_merged,
    within_size,
)
from .colour import Window
from .limb import NOT_A_CIRCLE_PX, lens_limb, not_a_circle, refine_limb  # noqa: F401
from .search import (  # noqa: F401
    COARSE_MIN_PIXELS,
    FrameCache,
    _requested,
    coarse_boxes,
    coarse_hsv,
    coarse_to_fine,
    windowed_search,
)
from .shape import CENTRE_METHODS, circularity, contour_centre, lens_circularity  # noqa: F401
from .sizes import detector_diameters, union
from .smear import SMEAR_RATIO, edge_is_smeared, motion_smear, refine_blurred  # noqa: F401

#: The paper's image size: its smallest marker area and the blob detector's default
#: working scale are given at this size and scaled with the image.
REFERENCE_SIZE = (1920, 1440)
PAPER_MIN_AREA_PX = 900.0  # the paper's smallest marker blob at 1920x1440
_UNSET = object()


def image_scale(image_size: tuple[int, int]) -> float:
    """Linear scale of an image relative to the reference 1920x1440."""
    return float(np.sqrt(image_size[0] * image_size[1]
                         / (REFERENCE_SIZE[0] * REFERENCE_SIZE[1])))



class ContourDetector(Detector):
    """HSV mask + contours + circular blobs (the paper's Kalman-filter measurement).

    Parameters
    ----------
    markers, image_size, camera
        See `Detector`.
    diameter_px : (float, float), optional
        Accepted apparent marker diameters in pixels for every marker (or the
        flat options ``min_diameter_px``, ``max_diameter_px``, which a
        pipeline spec such as ``contour(min_diameter_px=20)`` can pass).
        Default: each marker's own ``MarkerSpec.diameter_px``, which the
        pipeline fills from the manifest or the calibration (`sizes`), else a
        wide range.
    min_area : float, optional
        Smallest blob area in px^2; default half the smallest disc. The paper
        used 900 px^2 at 1920x1440.
    min_circularity : float
        Smallest circularity of a candidate (1 a disc, 0.5 a 2:1 ellipse);
        default 0.7 (a 1.4:1 ellipse).
    min_diameter_px, max_diameter_px : float, optional
        The smallest and largest apparent marker diameter accepted, pixels.
    centre : {'limb', 'circle', 'centroid', 'ellipse', 'enclosing'}
        Sub-pixel centre method (see the module docstring).
    open_px, close_px : int, optional
        Kernel sizes of the mask cleaning; default scaled with the smallest diameter.
    grow : (float, float) or None
        Factors ``(s, v)`` on the S and V lower bounds of the hysteresis mask
        that recovers the shaded underside (`colour.hysteresis_mask`); default
        ``(0.7, 0.3)``. None uses the plain HSV mask (the paper's).
    coarse : int, optional
        Windows larger than 200x200 px (`COARSE_MIN_PIXELS`) are searched on every
        ``coarse``-th pixel first and each blob found is measured at full
        resolution (`coarse_boxes`); default ``d_min / 6`` (2 at 1920x1440),
        1 searches at full resolution.
    preset : {'paper'}, optional
        The paper's measurement: ``centre='centroid'``, ``grow=None`` (plain
        HSV mask) and ``min_area`` 900 px^2 at 1920x1440, scaled with the
        image area; options given explicitly win.
    separate : bool
        Measure a marker merged with something of its colour from its own
        arc of the blob (`merged`; needs the tracker's prediction), or turn
        it away as ``merged``; default True (False with ``preset='paper'``).
    mirrors : bool
        Drop a candidate that is a ball's mirror image in a glossy surface,
        right under the ball (`reflection.mirror_images`); default True
        (False with ``preset='paper'``).
    """

    name = "contour"
    takes_known = True

    def __init__(self, markers, image_size, camera=None, *, diameter_px=None,
                 min_area: float | None = None, min_circularity: float = 0.7,
                 centre: str | None = None, open_px: int | None = None,
                 close_px: int | None = None, grow=_UNSET, coarse: int | None = None,
                 preset: str | None = None, min_diameter_px: float | None = None,
                 max_diameter_px: float | None = None, separate: bool | None = None,
                 mirrors: bool | None = None, **options):
        super().__init__(markers, image_size, camera, **options)
        if preset not in (None, "paper"):
            raise ValueError(f"unknown contour preset {preset!r}; valid: paper")
        if preset == "paper":
            centre = "centroid" if centre is None else centre
            grow = None if grow is _UNSET else grow
            if min_area is None:
                s = image_scale(self.image_size)
                min_area = PAPER_MIN_AREA_PX * s * s
        if separate is None:
            separate = preset != "paper"
        self.separate = bool(separate)
        self.mirrors = bool(preset != "paper" if mirrors is None else mirrors)
        centre = "limb" if centre is None else centre
        grow = (0.7, 0.3) if grow is _UNSET else grow
        self.preset = preset
        if centre not in CENTRE_METHODS:
            raise ValueError(f"unknown centre method {centre!r}; valid: {', '.join(CENTRE_METHODS)}")
        self.diameters = detector_diameters(self.markers, self.image_size, diameter_px,
                                            min_diameter_px, max_diameter_px)
        self.diameter_px = union(self.diameters.values())
        # Markers whose size nothing bounds (the wide fallback: no diameter_px, no calibration).
        wide = wide_diameter_range(self.image_size)
        self._unsized = {n for n, d in self.diameters.items() if np.allclose(d, wide)}
        if not 0 <= min_circularity <= 1:
            raise ValueError(f"min_circularity must be in [0, 1], got {min_circularity}")
        self.min_area = min_area
        self.min_circularity = float(min_circularity)
        self.centre = centre
        dmin = self.diameter_px[0]
        self.open_px = int(open_px) if open_px is not None else (3 if dmin >= 8 else 0)
        self.close_px = int(close_px) if close_px is not None else max(3, int(dmin / 4) | 1)
        self.grow = None if grow is None else (float(grow[0]), float(grow[1]))
        self.coarse = int(coarse) if coarse is not None else max(1, min(4, int(dmin / 6)))
        self._spec = {m.name: m for m in self.markers}

    def detect(self, frame, hints: Mapping[str, SearchHint] | None = None,
               markers: Sequence[str] | None = None,
               known: Sequence[KnownBlob] = ()) -> dict[str, MarkerObservation]:
        cache = FrameCache(frame.image)
        hints = hints or {}

        def search(win, spec, hint=None):
            h, w = win.shape
            blobs = [] if self.separate else None  # turned away as a whole: merged?
            if self.coarse > 1 and h * w > COARSE_MIN_PIXELS:
                cands, why = self._coarse_to_fine(frame.image, cache, win, spec, known, blobs, hint)
            else:
                cands, why = self._measure(frame.image, cache, win, spec, blobs, hint)
            return (*drop_out_of_view(cands, why, self.camera), blobs or [])

        def observe(name, got):
            cands, why, blobs = got
            if self.separate:
                if name not in hints and name in self._unsized:
                    # Over the whole frame with no size to look for, the blobs turned away as a
                    # whole (not round, too large) stay so: nothing says the marker is in one,
                    # and a textured surface of its colour (a circuit board, a carpet) is
                    # outlines with arcs of every size in the wide range.
                    blobs = []
                sizes = self.marker_radii
                cands, why = separate_merged(
                    frame.image, cands, why, blobs, hints.get(name), self.diameters[name],
                    self.camera, None if sizes is None else (lambda uv: sizes(name, uv)))
            if self.mirrors:
                cands = drop_mirror_images(frame.image, cands)
            return observation(name, *within_size(cands, why, self.diameters[name]))

        return windowed_search(self, hints, markers, search, observe, sized=True)

    def _measure(self, image, cache, win: Window, spec, blobs=None, hint=None
                 ) -> tuple[list[Candidate], str]:
        return find_candidates(
            cache.hsv(win), spec.hsv_ranges, win.offset, diameter_px=self.diameter_px,
            min_area=self.min_area, min_circularity=self.min_circularity, centre=self.centre,
            grow=self.grow, open_px=self.open_px, close_px=self.close_px, image=image,
            interior_edges=win.interior_edges(self.image_size), camera=self.camera,
            blobs=blobs, hint=hint)

    def _coarse_to_fine(self, image, cache, win: Window, spec, known=(), blobs=None, hint=None
                        ) -> tuple[list[Candidate], str]:
        """Large windows: colour blobs found on a subsampled copy, each measured at full
        scale (`search.coarse_to_fine`), but those on a `known` blob."""
        return coarse_to_fine(cache, win, spec.hsv_ranges, self.coarse, self.diameter_px,
                              self.min_area,
                              lambda sub: self._measure(image, cache, sub, spec, blobs, hint),
                              known, large=blobs is not None)


#: The shallower regrowth tried when a blob runs on (a marker touching a darker thing of its hue).
