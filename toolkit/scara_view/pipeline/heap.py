"""Freed frame buffers kept for the next frame instead of handed back to the OS (glibc).

A decoded 1920x1440 frame is an 8 MB block. glibc serves a block that large
with ``mmap`` (and unmaps it when freed), or from the heap, whose free top it
hands back to the kernel once it exceeds the trim threshold; either way the
next frame's buffer is fresh memory, which the kernel zeroes page by page (2 MB
at a time under transparent huge pages). A replay decodes on its reader thread
and frees on the main thread, and there glibc's adaptive threshold did not
settle: 150-300 page faults a frame, and runs whose decoding took twice its CPU
time (``python benchmarks/bench_replay.py``; docs/performance.md).

`keep_freed_frames` fixes both thresholds (blocks under 32 MB from the heap,
and the trim threshold above the frames in flight), so that freed frames are
reused: memory stays at the high-water mark of
the frames in flight (a few), plus at most the trim threshold of free heap.
Elsewhere than on glibc it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform

# mallopt(3) parameters
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: glibc's largest mmap threshold on 64-bit systems (HEAP_MAX_SIZE / 2).
MMAP_THRESHOLD_MAX = 32 * 1024 * 1024
#: Free heap kept beyond the frames themselves before glibc trims it.
TRIM_SLACK = 64 * 1024 * 1024

_done: dict[str, int] = {}


def keep_freed_frames(frame_bytes: int, frames_in_flight: int = 4) -> bool:
    """Raise glibc's mmap and trim thresholds so that blocks of `frame_bytes` are reused.

    Parameters
    ----------
    frame_bytes : int
        Size of one decoded frame (``width * height * 3``).
    frames_in_flight : int
        Frames alive at once (decoded ahead, in the pipeline, in the undistorted view).

    Returns
    -------
    bool
        Whether the thresholds are set (False off glibc, or when mallopt refuses).
        Only the first call of a process with the largest frames so far acts.
    """
    trim = TRIM_SLACK + frames_in_flight * int(frame_bytes)
    if _done.get("trim", 0) >= trim:
        return True
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # Blocks under 32 MB (frames up to about 3800x2800) from the heap; larger stay mapped.
    ok = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_MAX)) and bool(mallopt(_M_TRIM_THRESHOLD, trim))
    if ok:
        _done["trim"] = trim
    return ok
