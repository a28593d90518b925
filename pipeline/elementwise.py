"""Elementwise functions for the physics kernels: numpy on arrays, ``math`` on scalars.

The kernels (thermal balances, standard atmospheres, the hot-air model) are written once and
called both on arrays (vectorised over a mesh or a batch) and on one state at a time inside
a time-stepping loop. On a Python float, a numpy ufunc costs about 1 us; these helpers keep
scalars on the float path (about 50 ns) and give the same IEEE results as numpy elsewhere.
"""

from __future__ import annotations

import math

import numpy as np


def as_float(x):
    """A Python (or numpy) float as it is, an int as a float, anything else as a float64 array."""
    if isinstance(x, float):
        return x
    if isinstance(x, int):
        return float(x)
    return np.asarray(x, dtype=np.float64)


def where(condition, a, b):
    """``np.where`` (both branches are evaluated); a or b itself for a scalar condition."""
    if isinstance(condition, bool | np.bool_):
        return a if condition else b
    return np.where(condition, a, b)


def maximum(a, b):
    """``np.maximum``: the larger of a and b, NaN if either is NaN."""
    if isinstance(a, float) and isinstance(b, float):
        if a >= b:
            return a
        return b if b > a else math.nan
    return np.maximum(a, b)


def cbrt(x):
    """Real cube root (``np.cbrt``)."""
    return math.cbrt(x) if isinstance(x, float) else np.cbrt(x)


def exp(x):
    """Exponential (``np.exp``)."""
    return math.exp(x) if isinstance(x, float) else np.exp(x)
