"""Pipelines: a detector + tracker pair, association by the arm's geometry, and joint angles."""

from .estimate import MEASURED, NONE, PREDICTED, FrameEstimate, MarkerEstimate
from .run import Pipeline
from .spec import PRESETS, PipelineSpec, parse_pipeline

__all__ = [
    "MEASURED",
    "NONE",
    "PREDICTED",
    "PRESETS",
    "FrameEstimate",
    "MarkerEstimate",
    "Pipeline",
    "PipelineSpec",
    "parse_pipeline",
]
