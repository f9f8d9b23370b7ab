"""Freed frame buffers are reused, not handed back to the OS (pipeline/heap.py)."""


import pytest

from fresh_process import GLIBC, run_probe
from scara_view.pipeline import heap

# Three 1920x1440 frames alive at once (decoded ahead, in the pipeline, in the view), freed,
# ten times over: page faults a round after the first.
PROBE = """
import resource, sys
import numpy as np
from scara_view.pipeline.heap import keep_freed_frames
if sys.argv[1] == "keep":
    assert keep_freed_frames(1920 * 1440 * 3)
def frames():
    alive = [np.ones(1920 * 1440 * 3, np.uint8) for _ in range(3)]
    del alive
frames()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    frames()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / 10)
"""


def _faults(mode: str) -> float:
    return float(run_probe(PROBE, mode))


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_freed_frames_are_reused_instead_of_fresh_memory():
    # glibc's defaults map such blocks anew (or trim them off the heap) each round: the
    # kernel hands out zeroed pages again, about a thousand faults a round here.
    assert _faults("default") > 100
    assert _faults("keep") < 5


def test_it_acts_once_and_does_nothing_off_glibc(monkeypatch):
    monkeypatch.setattr(heap, "_done", {"trim": heap.TRIM_SLACK + 4 * 10**6})
    assert heap.keep_freed_frames(10**6)  # set already for frames this large
    monkeypatch.setattr(heap.platform, "libc_ver", lambda: ("", ""))
    assert heap.keep_freed_frames(10**9) is False  # larger frames, but no glibc
