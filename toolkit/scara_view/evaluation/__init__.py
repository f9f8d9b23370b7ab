"""Evaluation: errors against the encoders, their offsets, summaries, gaps and reports."""

from .encoder_alignment import Alignment, EncoderCurve, aligned_encoder, estimate_alignment
from .errors import ErrorStats, joint_errors_deg, tip_error_mm
from .gaps import CAUSES, Gap, encoder_visibility, find_gaps, trace_gaps
from .report import format_report, report_rows
from .summary import PipelineSummary, format_summary_table, summarize

__all__ = [
    "Alignment",
    "CAUSES",
    "EncoderCurve",
    "ErrorStats",
    "Gap",
    "PipelineSummary",
    "aligned_encoder",
    "encoder_visibility",
    "estimate_alignment",
    "find_gaps",
    "format_report",
    "format_summary_table",
    "joint_errors_deg",
    "report_rows",
    "summarize",
    "tip_error_mm",
    "trace_gaps",
]
