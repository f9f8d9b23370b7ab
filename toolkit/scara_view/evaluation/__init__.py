"""Evaluation: errors against the encoders, summaries, gaps and reports."""

from .errors import ErrorStats, joint_errors_deg, tip_error_mm

__all__ = ["ErrorStats", "joint_errors_deg", "tip_error_mm"]
