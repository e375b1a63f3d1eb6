"""The fuzzy law's packed scheduler: unpacked by field name, a wrong layout fails at pack time."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.control.packing import check_record
from bimanual.fuzzy import read_fis, shipped_fis
from bimanual.fuzzy.inference import FIELD_KINDS, CompiledFIS


def test_field_kinds_describe_a_compiled_system() -> None:
    check_record(read_fis(shipped_fis("paper_dkp")).compile(), FIELD_KINDS)
    assert list(FIELD_KINDS) == list(CompiledFIS._fields)


def test_a_field_stored_otherwise_than_the_unpacker_expects_fails_loudly() -> None:
    f = read_fis(shipped_fis("paper_dkp")).compile()
    wrong = f._replace(weight=f.weight.astype(np.int64))
    with pytest.raises(TypeError, match=r"CompiledFIS\.weight"):
        check_record(wrong, FIELD_KINDS)
    flat = f._replace(in_par=f.in_par.ravel())
    with pytest.raises(TypeError, match=r"CompiledFIS\.in_par"):
        check_record(flat, FIELD_KINDS)
