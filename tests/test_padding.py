"""Batch arrays in padded buffers (ppcrl.engine.padding), born that way in build_batch."""

import numpy as np
import pytest

from ppcrl.bench.harness import _paper
from ppcrl.engine import driver
from ppcrl.engine.batch import build_batch
from ppcrl.engine.padding import is_padded, padded, padded_empty, padded_full


@pytest.mark.parametrize("n", [1, 7, 8, 64, 1024, 4096])
def test_rows_are_an_odd_number_of_cache_lines_apart(n: int) -> None:
    a = padded_empty((3, n))
    assert a.shape == (3, n)
    assert a.strides[0] % 64 == 0 and (a.strides[0] // 64) % 2 == 1
    assert a.strides[0] > n * 8  # padded
    assert is_padded(a) and not is_padded(np.empty((3, n)))


def test_padded_copies_values_and_types() -> None:
    a = np.arange(12, dtype=np.int64).reshape(3, 4)
    p = padded(a)
    assert p.dtype == np.int64 and np.array_equal(p, a) and is_padded(p)
    f = padded_full((2, 5), -1.5)
    assert np.all(f == -1.5) and is_padded(f)


def test_build_batch_allocates_padded_so_run_batch_copies_nothing() -> None:
    b = build_batch([_paper(0.05)] * 3)
    before = [id(a) for a in (*b.params[:5], *b.state, *b.acc)]
    for a in (*b.params[:5], *b.acc, *(s for s in b.state if s.ndim > 1)):
        assert is_padded(a)
    driver.pad_batch(b)
    assert [id(a) for a in (*b.params[:5], *b.state, *b.acc)] == before
