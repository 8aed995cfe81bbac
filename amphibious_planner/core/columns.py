"""
Row tests of (N, D) arrays with a handful of columns, one column at a time.

numpy reduces ``mask.all(axis=1)`` over 2 or 3 columns about 20x slower than AND-ing the
columns (10 000 x 2: 139 vs 7 us), and such tests run on every cloud point of a cycle.
"""

import numpy as np


def rows_all(mask: np.ndarray) -> np.ndarray:
    """Return ``mask.all(axis=1)`` of an (N, D) bool array, computed column by column."""
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2 or mask.shape[1] == 0:
        return mask.all(axis=-1)
    out = mask[:, 0].copy()
    for k in range(1, mask.shape[1]):
        out &= mask[:, k]
    return out
