"""Which frames and which pipelines a job runs.

`parse_frame_range` reads the ``--frames`` text shared by every command that
replays; `resolve_specs` turns ``--pipeline`` / ``--preset`` texts into
checked `PipelineSpec` s (plugins loaded, so an unknown name fails before any
frame is decoded).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .. import plugins
from ..pipeline.spec import PipelineSpec, parse_pipeline


@dataclass(frozen=True)
class FrameRange:
    """Frames ``range(start, stop, step)`` of a session, and what the user should be told.

    Attributes
    ----------
    start, stop, step : int
    note : str
        Non-empty when the request was changed to fit the session (a STOP past
        its end); a command prints it.
    """

    start: int
    stop: int
    step: int = 1
    note: str = ""

    def __len__(self) -> int:
        return len(range(self.start, self.stop, self.step))

    @property
    def indices(self) -> range:
        return range(self.start, self.stop, self.step)


def parse_frame_range(text: str | None, n: int) -> FrameRange:
    """Read ``START:STOP[:STEP]`` (either end may be empty) or a single frame ``N``.

    Parameters
    ----------
    text : str or None
        The option's text; None or empty: every frame.
    n : int
        Frames in the session.

    Raises
    ------
    ValueError
        A text that is not a range of this session, with what is valid.

    Examples
    --------
    >>> parse_frame_range("2:5", 10)
    FrameRange(start=2, stop=5, step=1, note='')
    >>> parse_frame_range("7", 10).stop
    8
    >>> parse_frame_range("0:100", 12).note
    '--frames 0:100: the session has 12 frames, so frames 0-11 are replayed'
    """
    if not text:
        return FrameRange(0, n, 1)
    text = text.strip()
    parts = text.split(":")
    if len(parts) == 1:
        try:
            i = int(parts[0])
        except ValueError:
            raise ValueError(f"--frames {text!r}: expected a frame number, START:STOP or "
                             "START:STOP:STEP, e.g. 7, 0:50 or ::2") from None
        if not 0 <= i < n:
            raise ValueError(f"--frames {text!r}: the session has {n} frames (0-{n - 1})")
        return FrameRange(i, i + 1, 1)
    if len(parts) not in (2, 3):
        raise ValueError(f"--frames {text!r}: expected START:STOP or START:STOP:STEP, e.g. 0:50")
    try:
        start = int(parts[0]) if parts[0] else 0
        stop = int(parts[1]) if parts[1] else n
        step = int(parts[2]) if len(parts) == 3 and parts[2] else 1
    except ValueError:
        raise ValueError(f"--frames {text!r}: START, STOP and STEP must be whole numbers") from None
    if start >= n:
        raise ValueError(f"--frames {text!r}: the session has only {n} frames (0-{n - 1})")
    if step < 1 or start < 0 or stop <= start:
        raise ValueError(f"--frames {text!r}: need 0 <= START < STOP and STEP >= 1")
    note = ""
    if stop > n:
        last = range(start, n, step)[-1]
        note = (f"--frames {text}: the session has {n} frames, so frames {start}-{last} "
                "are replayed")
        stop = n
    return FrameRange(start, stop, step, note)


def resolve_specs(pipelines: Sequence[str] = (), presets: Sequence[str] = (),
                  default: Sequence[str] = ("default",)) -> list[PipelineSpec]:
    """Pipeline specs from ``--pipeline`` and ``--preset`` texts (or `default`), checked.

    Raises
    ------
    ValueError
        A text that is not a pipeline, a plugin that is not installed (the
        message lists the installed ones), or the same pipeline twice.
    """
    texts = list(pipelines) + list(presets)
    if not texts:
        texts = list(default)
    specs = []
    for t in texts:
        spec = parse_pipeline(t)
        for kind, name in (("detector", spec.detector), ("tracker", spec.tracker)):
            plugins.load(kind, name)  # raises with the valid names
        specs.append(spec)
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise ValueError(f"the same pipeline is given twice: {', '.join(keys)}")
    return specs
