"""The compact per-frame columns of a replay's traces behave like the lists they replace."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from scara_view.pipeline.columns import FloatPairs, Words

words = st.sampled_from(["measured", "predicted", "lost", "", "no-colour: 0 px", "é ünïcode"])


@given(st.lists(words, max_size=60))
def test_words_read_back_as_the_list(items):
    w = Words(items)
    assert list(w) == items and len(w) == len(items)
    assert w.distinct == len(set(items))
    if items:
        assert w[0] == items[0] and w[-1] == items[-1] and w[1:3] == items[1:3]
    a = np.asarray(w, dtype=object)
    assert a.shape == (len(items),) and list(a) == items


@given(st.lists(st.tuples(words, words), max_size=40))
def test_word_pairs_read_back_as_tuples(items):
    w = Words(items, width=2)
    assert list(w) == items and len(w) == len(items)
    assert np.asarray(w, dtype=object).reshape(-1, 2).tolist() == [list(p) for p in items]


@given(st.lists(st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)), max_size=40))
def test_float_pairs_keep_every_bit(items):
    f = FloatPairs(items)
    a = np.asarray(f)
    assert a.shape == (len(items), 2)
    np.testing.assert_array_equal(a, np.array(items, dtype=float).reshape(-1, 2))
    back = list(f)
    assert len(back) == len(items) and all(isinstance(p, tuple) and len(p) == 2 for p in back)
    np.testing.assert_array_equal(np.array(back, dtype=float).reshape(-1, 2), a)


def test_a_frame_costs_a_few_bytes_and_repeated_words_are_stored_once():
    w = Words()
    for i in range(10_000):
        w.append("measured" if i % 3 else "lost")
    assert w.distinct == 2 and w._codes.itemsize * len(w._codes) == 40_000


def test_out_of_range_and_wrong_width_are_errors():
    import pytest

    with pytest.raises(IndexError):
        Words(["a"])[1]
    with pytest.raises(IndexError):
        FloatPairs([(1.0, 2.0)])[-2]
    with pytest.raises(ValueError):
        Words(width=2).append(("only one",))
