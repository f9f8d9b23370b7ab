"""Compact growable columns for what a replay keeps per frame.

A replay of a day-long session keeps one record per frame and pipeline for
its summary (`replay.PipelineTrace`). As Python lists of floats, tuples and
strings such a record costs several hundred bytes a frame; these columns keep
numbers in `array.array` buffers (8 bytes a value) and words that repeat
(statuses, reasons) as small integer codes into a table of the distinct
words, so a frame costs about a hundred bytes however long the session.

Each column is a sequence: ``len``, indexing, iteration and ``append`` work
as on the list it replaces, and ``np.asarray`` reads the numbers without a
copy through Python objects.
"""

from __future__ import annotations

from array import array
from collections.abc import Iterator, Sequence

import numpy as np


class FloatPairs(Sequence):
    """``(a, b)`` float pairs, 16 bytes each; ``np.asarray`` gives an ``(n, 2)`` array."""

    def __init__(self, pairs=()):
        self._data = array("d")
        for p in pairs:
            self.append(p)

    def append(self, pair) -> None:
        a, b = pair
        self._data.append(float(a))
        self._data.append(float(b))

    def __len__(self) -> int:
        return len(self._data) // 2

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("pair index out of range")
        return (self._data[2 * i], self._data[2 * i + 1])

    def __iter__(self) -> Iterator[tuple[float, float]]:
        d = self._data
        return ((d[k], d[k + 1]) for k in range(0, len(d), 2))

    def __array__(self, dtype=None, copy=None):
        a = np.frombuffer(self._data, dtype=np.float64).reshape(-1, 2) if len(self._data) \
            else np.empty((0, 2))
        return a.astype(dtype or np.float64, copy=True)


class Words(Sequence):
    """Strings that repeat, kept as codes into the table of distinct ones (4 bytes each).

    With ``width > 1`` each item is a tuple of that many strings (e.g. both
    joints' statuses of a frame).
    """

    def __init__(self, items=(), width: int = 1):
        self.width = int(width)
        self._codes = array("I")
        self._table: list[str] = []
        self._code: dict[str, int] = {}
        for x in items:
            self.append(x)

    def _encode(self, word: str) -> int:
        code = self._code.get(word)
        if code is None:
            code = self._code[word] = len(self._table)
            self._table.append(word)
        return code

    def append(self, item) -> None:
        if self.width == 1:
            self._codes.append(self._encode(str(item)))
        else:
            words = tuple(item)
            if len(words) != self.width:
                raise ValueError(f"expected {self.width} words, got {len(words)}")
            self._codes.extend(self._encode(str(w)) for w in words)

    def __len__(self) -> int:
        return len(self._codes) // self.width

    def _item(self, i: int):
        t, w = self._table, self.width
        if w == 1:
            return t[self._codes[i]]
        return tuple(t[c] for c in self._codes[w * i:w * i + w])

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._item(k) for k in range(*i.indices(len(self)))]
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("word index out of range")
        return self._item(i)

    def __iter__(self):
        return (self._item(k) for k in range(len(self)))

    def __array__(self, dtype=None, copy=None):
        table = np.empty(len(self._table), dtype=object)
        table[:] = self._table
        a = table[np.frombuffer(self._codes, dtype=np.uint32).astype(np.intp)]
        if self.width > 1:
            a = a.reshape(-1, self.width)
        return a if dtype in (None, object) else a.astype(dtype)

    @property
    def distinct(self) -> int:
        """How many distinct words the column holds."""
        return len(self._table)
