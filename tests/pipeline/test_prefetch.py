import threading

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


def test_a_consumer_that_stops_early_stops_the_reader():
    # Stopped near the end, the reader's last puts must see the stop too: a reader
    # blocked on a full queue would outlive close() (its join gives up, it stays alive).
    gen = prefetch(iter(range(40)), depth=2)
    for i in gen:
        if i == 37:
            break
    gen.close()
    assert not any(t.name == "scara-view-frames" and t.is_alive() for t in threading.enumerate())
