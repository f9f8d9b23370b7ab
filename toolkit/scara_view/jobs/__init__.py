"""Jobs: what the commands run, as library calls a sweep, a test or a notebook can make.

* `selection` -- which frames (``--frames START:STOP[:STEP]``) and which pipelines.
* `interrupt` -- Ctrl-C / SIGTERM stop a job at a frame boundary instead of killing it.
* `replay_job` -- stream a session through pipelines into a recording and an export,
  and the report rows of what was done.
* `encoder_offsets` -- which encoder offsets a job applies: given, declared, or estimated.
* `summary` -- the lines a command prints after a replay (skipped frames, gaps, hints).
"""

from .encoder_offsets import EncoderOffsets, OffsetRequest
from .interrupt import StopFlag, stop_on_signals
from .replay_job import LogOptions, ReplayJobResult, run_replay_job
from .selection import FrameRange, parse_frame_range, resolve_specs
from .summary import summary_lines

__all__ = [
    "EncoderOffsets",
    "FrameRange",
    "LogOptions",
    "OffsetRequest",
    "ReplayJobResult",
    "StopFlag",
    "parse_frame_range",
    "resolve_specs",
    "run_replay_job",
    "stop_on_signals",
    "summary_lines",
]
