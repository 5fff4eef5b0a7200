"""Reading the computed values of verification rows back, for the chapters' value tests."""

from __future__ import annotations

import numpy as np


def computed(values):
    """Computed values of a row (``{re, im}`` tables back to complex)."""
    if np.isscalar(values):
        return values
    return np.array([complex(v["re"], v["im"]) if isinstance(v, dict) else v for v in values])


def assert_same_set(a, b, tol=1e-7):
    """``a`` and ``b`` hold the same complex numbers, in any order, to ``tol``."""
    a, b = np.sort_complex(np.asarray(a, complex)), np.sort_complex(np.asarray(b, complex))
    assert a.shape == b.shape, (a, b)
    np.testing.assert_allclose(a, b, atol=tol, rtol=tol)
