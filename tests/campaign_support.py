"""What the campaign tests share: bit-for-bit comparison of result tables."""

from __future__ import annotations

import numpy as np


def assert_bit_identical(a, b) -> None:
    """Two result tables with the same columns and the same bits in every value (NaN included)."""
    assert a.column_names == b.column_names
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = a.column(name).to_numpy(), b.column(name).to_numpy()
        assert x.dtype == y.dtype, name
        if x.dtype.kind == "f":
            x, y = x.view(np.uint64), y.view(np.uint64)
        assert np.array_equal(x, y), name
