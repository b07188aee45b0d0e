"""Comparing sweep tables in tests."""

from __future__ import annotations

from typing import Any

import numpy as np


def same_rows(a: Any, b: Any) -> bool:
    """Two sweep tables hold the same rows (NaN equal to NaN, bit for bit otherwise)."""
    if a.schema != b.schema or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a.column(name).to_numpy(zero_copy_only=False), b.column(name).to_numpy(
            zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not np.array_equal(x, y):
            return False
    return True
