"""Marker detectors: where each coloured sphere is in a raw frame, or why it is not found.

Modules, one concept each:

* `base` -- the `Detector` interface, `MarkerObservation`, `SearchHint`, miss reasons.
* `colour` -- HSV masks, the Eq. 17 colour likelihood, search windows.
* `circle` -- circle fits and sub-pixel limb points (sub-pixel centres of spheres).
* `contour` -- ``contour``: the paper's mask + contour measurement, limb-fit centres.
* `hsv_particle` -- ``hsv-particle``: the paper's HSV particle filter on the raw frame.
* `blob` -- ``blob``: scikit-image LoG / DoG / DoH on the colour likelihood.
* `annotations` -- ``annotations``: the hand-clicked pixels of ``annotations.csv``.
* `synthetic` -- shaded spheres and distractors at known places, for tests.

Detectors are loaded by name: ``scara_view.plugins.load("detector", "contour")``.
"""
