"""Hand-annotated marker pixels (``annotations.csv``) served as a detector.

The paper's first input: a person clicked each marker's centre. Replaying
them through the same pipeline as the image detectors puts their angles side
by side. A frame or marker without a row is a miss with reason
``not-annotated``; hints are ignored (a click is not searched for).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .base import NOT_ANNOTATED, Detector, MarkerObservation, SearchHint
from .contour import _requested


class AnnotationDetector(Detector):
    """Markers where ``annotations.csv`` puts them.

    Parameters
    ----------
    markers, image_size, camera
        See `Detector`.
    annotations : dict, optional
        ``{file: {marker: (u, v)}}`` as `Session.annotations` reads it; None
        (no ``annotations.csv``) makes every marker ``not-annotated``.
    """

    name = "annotations"
    #: The pipeline passes the session's annotations as ``annotations=``.
    uses_annotations = True

    def __init__(self, markers, image_size, camera=None, *,
                 annotations: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
                 **options):
        super().__init__(markers, image_size, camera, **options)
        self.annotations = {} if annotations is None else {
            str(f): {str(m): np.asarray(uv, dtype=np.float64).reshape(2) for m, uv in row.items()}
            for f, row in annotations.items()
        }
        self._have_file = annotations is not None

    def detect(self, frame, hints: Mapping[str, SearchHint] | None = None,
               markers: Sequence[str] | None = None) -> dict[str, MarkerObservation]:
        row = self.annotations.get(frame.file)
        out = {}
        for name in _requested(self, markers):
            if not self._have_file:
                out[name] = MarkerObservation.miss(name, f"{NOT_ANNOTATED}: no annotations.csv")
            elif row is None:
                out[name] = MarkerObservation.miss(
                    name, f"{NOT_ANNOTATED}: frame {frame.file} has no rows")
            elif name not in row:
                out[name] = MarkerObservation.miss(
                    name, f"{NOT_ANNOTATED}: no row for {name} in {frame.file}")
            else:
                uv = row[name].copy()
                out[name] = MarkerObservation(
                    marker=name, found=True, uv=uv, score=1.0, candidates=uv[None, :],
                    candidate_scores=np.ones(1))
        return out
