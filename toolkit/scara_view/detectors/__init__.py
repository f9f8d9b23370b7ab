"""Marker detectors: where each coloured sphere is in a raw frame, or why it is not found.

Modules, one concept each:

* `base` -- the `Detector` interface, `MarkerObservation`, `SearchHint`, miss reasons.
* `colour` -- HSV masks, the Eq. 17 colour likelihood, search windows.
* `circle` -- circle fits and sub-pixel limb points (sub-pixel centres of spheres).
* `silhouette` -- a sphere's outline as a lens draws it (the tangent cone), fitted.
* `sizes` -- the apparent diameters a detector accepts per marker.
* `shape` -- circularity of a blob, on the image or on the tangent plane; outline centres.
* `limb` -- a sphere's centre from the colours at its limb (circle, ellipse or silhouette).
* `smear` -- a sphere smeared by motion: seen by its edge, measured at mid-exposure.
* `merged` -- a marker in one blob with a thing of its colour, measured from its own arc.
* `reflection` -- a sphere's mirror image in a glossy surface under it: never the sphere.
* `candidates` -- a colour blob measured as a candidate: mask, regrowth, size, shape, centre.
* `search` -- search windows, coarse-to-fine for large ones.
* `contour` -- ``contour``: the paper's mask + contour measurement, limb-fit centres.
* `hsv_particle` -- ``hsv-particle``: the paper's HSV particle filter on the raw frame.
* `blob` -- ``blob``: scikit-image LoG / DoG / DoH on the colour likelihood.
* `annotations` -- ``annotations``: the hand-clicked pixels of ``annotations.csv``.
* `synthetic` -- shaded spheres and distractors at known places, for tests.

Detectors are loaded by name: ``scara_view.plugins.load("detector", "contour")``.
"""
