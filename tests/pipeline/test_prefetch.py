import threading
import time

import pytest

from scara_view.pipeline.replay import prefetch


def test_order_is_kept_and_nothing_is_dropped():
    assert list(prefetch(iter(range(100)), depth=2)) == list(range(100))


def test_a_reader_error_reaches_the_consumer_after_the_good_frames():
    def frames():
        yield from range(3)
        raise OSError("disk gone")

    got = []
    with pytest.raises(OSError, match="disk gone"):
        for f in prefetch(frames()):
            got.append(f)
    assert got == [0, 1, 2]


def test_a_consumer_that_stops_early_does_not_wait_for_the_reader():
    t0 = time.perf_counter()
    for i in prefetch(iter(range(40)), depth=2):
        if i == 37:
            break
    assert time.perf_counter() - t0 < 2.0  # the reader is told to stop, not waited out
    time.sleep(0.3)
    assert not any(t.name == "scara-view-frames" for t in threading.enumerate())
