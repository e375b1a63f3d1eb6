"""Records (bimanual._records): a tuple's fields behind one pointer, read with or without
numba's runtime, the same arrays as the tuple's (not copies), and freed with their record."""

from __future__ import annotations

import gc
import sys

import numpy as np
from numba import njit
from numba.experimental import structref

from bimanual._records import RecordType, define_record


class _PairType(RecordType):
    pass


class _Pair(structref.StructRefProxy):
    pass


define_record(_PairType, _Pair, ("a", "flag", "n"))


@njit(_nrt=False)
def _sum_without_runtime(pair):
    total = 0.0
    for i in range(pair.a.shape[0]):
        total += pair.a[i]
    pair.a[0] = -1.0  # the record's array is the caller's
    return total if pair.flag else -total


@njit(_nrt=True)
def _sum_with_runtime(pair):
    a = pair.a  # a new reference, released at the end: the record keeps its own
    return a.sum() + pair.n


def test_fields_are_read_without_and_with_the_runtime() -> None:
    a = np.arange(5.0)
    pair = _Pair(a, True, 3)
    assert _sum_without_runtime(pair) == 10.0
    assert a[0] == -1.0  # written through the record: the same array
    assert _sum_with_runtime(pair) == 9.0 + 3
    assert _Pair(np.arange(5.0), False, 0) is not None
    assert _sum_without_runtime(_Pair(np.ones(2), False, 0)) == -2.0


def test_a_record_holds_and_releases_its_arrays() -> None:
    a = np.ones(3)
    before = sys.getrefcount(a)
    pair = _Pair(a, True, 1)
    for _ in range(100):
        _sum_with_runtime(pair)  # borrowed or new references: none may leak
    assert sys.getrefcount(a) == before + 1
    del pair
    gc.collect()
    assert sys.getrefcount(a) == before
