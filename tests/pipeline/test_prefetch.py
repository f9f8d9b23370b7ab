import threading

import pytest

from scara_view.pipeline import replay
from scara_view.pipeline.replay import prefetch
from scara_view.pipeline.threads import KeptThreads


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
    # The reader's thread is kept for the next replay, idle: none is left running a job.
    assert replay.READERS.idle() == len(replay.READERS.threads())


def test_a_later_prefetch_reads_on_the_thread_of_the_earlier_one(monkeypatch):
    # The kept thread keeps its malloc arena, with the memory of the frames it decoded.
    monkeypatch.setattr(replay, "READERS", KeptThreads("scara-view-frames"))
    seen = {list(prefetch(_idents(5)))[0] for _ in range(3)}
    assert len(seen) == 1 and len(replay.READERS.threads()) == 1


def _idents(n):
    for _ in range(n):
        yield threading.get_ident()


def test_a_prefetch_inside_another_ones_consumer_gets_a_thread_of_its_own(monkeypatch):
    # The outer reader is busy (blocked on its full queue): the inner replay must not wait for it.
    monkeypatch.setattr(replay, "READERS", KeptThreads("scara-view-frames"))
    outer, inner = [], []
    for i in prefetch(_idents(6), depth=1):
        outer.append(i)
        if len(outer) == 2:
            inner = list(prefetch(_idents(4), depth=1))
    assert len(outer) == 6 and len(inner) == 4
    assert set(outer).isdisjoint(inner)
