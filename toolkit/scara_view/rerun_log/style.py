"""Colours and sizes of the views, in one place.

One colour per pipeline everywhere it appears (camera overlays, tracks, the
world arm, the angle, error and status series); its coasting guesses in a
lighter shade of the same colour. The encoders are light grey (the viewer's
background is dark). Particle clouds keep a weight ramp.
"""

from __future__ import annotations

import numpy as np

PIPELINE_COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
                    (148, 103, 189), (140, 86, 75), (227, 119, 194), (23, 190, 207)]
#: Their names, for view titles that say which line is which (a legend would cover data).
COLOUR_NAMES = ["blue", "orange", "green", "red", "purple", "brown", "pink", "cyan"]
ENCODER_COLOUR = (235, 235, 235)
CANDIDATE_COLOUR = (170, 170, 170)
#: The marker colours of the rig, for what belongs to a marker rather than a pipeline.
MARKER_COLOUR = {"base": (0, 160, 0), "elbow": (0, 255, 120), "tip": (255, 40, 40)}
STATUS_WORD = {"measured": "", "predicted": "predicted", "lost": "lost"}


def lighter(rgb, amount: float = 0.55) -> tuple[int, int, int]:
    """Mix a colour with white (a pipeline's predicted values, joint 2 beside joint 1)."""
    return tuple(int(c + (255 - c) * amount) for c in rgb[:3])


def with_alpha(rgb, alpha: int) -> tuple[int, int, int, int]:
    return (*(int(c) for c in rgb[:3]), int(alpha))


def pipeline_colour(index: int) -> tuple[int, int, int]:
    """The colour of the `index`-th pipeline of a recording."""
    return PIPELINE_COLOURS[index % len(PIPELINE_COLOURS)]


def colour_key(keys) -> str:
    """``paper-kf blue, paper-pf orange``: which colour is which pipeline."""
    return ", ".join(f"{k} {COLOUR_NAMES[i % len(COLOUR_NAMES)]}" for i, k in enumerate(keys))


def status_colour(index: int, status: str):
    """A marker's colour for its status: the pipeline's, lighter when predicted, faded when lost."""
    col = pipeline_colour(index)
    if status == "measured":
        return col
    if status == "predicted":
        return lighter(col, 0.45)
    return with_alpha(lighter(col, 0.3), 170)


def weight_colours(w: np.ndarray) -> np.ndarray:
    """Map weights in [0, 1] to a dark-blue -> yellow ramp (uint8 RGB), for particles."""
    w = np.clip(np.nan_to_num(w), 0, 1)[:, None]
    lo, hi = np.array([40, 20, 120]), np.array([255, 230, 0])
    return (lo + (hi - lo) * w).astype(np.uint8)
