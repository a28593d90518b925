"""P_good (Morani et al. 2009, Eqs. 14-16) compiled: one pass per value, no temporaries.

:func:`p_good_values` evaluates, for every (position, time, statistics) value and every
rectangle, the velocity-error bounds of Eq. 14 scaled by Eq. 1, the Gaussian intervals of
Eq. 15 and their products summed over the rectangles (Eq. 16), clipped to [0, 1]. It does
numpy's arithmetic in numpy's order (the same float64 operations, the rectangles summed as
numpy's reduction sums them) and takes the normal distribution function from scipy's own
compiled ``ndtr`` (through its C entry point), so its values are numpy's and scipy's to the
bit: it is only faster (a twelfth of the memory traffic, no (..., zones) arrays).

Arrays are passed as 4-D float64 (any strides: broadcast views are read in place), compiled
once for that type and kept in numba's cache.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from numba import types

from pipeline.constants import R_EARTH_M

_DEG = np.pi / 180.0


def _scipy_ndtr():
    """scipy.special's compiled ndtr(x: double) as a ctypes function (x, 0) -> double."""
    import scipy.special.cython_special as special

    name_of = ctypes.pythonapi.PyCapsule_GetName
    name_of.restype, name_of.argtypes = ctypes.c_char_p, [ctypes.py_object]
    address_of = ctypes.pythonapi.PyCapsule_GetPointer
    address_of.restype, address_of.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    for key, capsule in special.__pyx_capi__.items():
        signature = name_of(capsule)
        if key.removeprefix("__pyx_fuse_").lstrip("0123456789") == "ndtr" and signature in (
            b"double (double, int __pyx_skip_dispatch)",
            b"double (double, int)",
        ):
            c_type = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double, ctypes.c_int)
            return c_type(address_of(capsule, signature))
    raise RuntimeError("scipy.special.cython_special has no ndtr(double) entry point")


NDTR = _scipy_ndtr()

_A4 = types.Array(types.float64, 4, "A", readonly=True)
_SIGNATURE = (
    *(_A4,) * 8,  # lat, lon, t_h, r_e, mean and std east, mean and std north
    types.Array(types.float64, 2, "C", readonly=True),
    types.Array(types.float64, 4, "C"),
    numba.typeof(NDTR),
)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _interval(lo, hi, mean, std, ndtr):
    """Pr{lo <= e <= hi} for e ~ N(mean, std^2) (Eq. 15); std 0: a point mass; NaN: NaN."""
    if std > 0:
        return ndtr((hi - mean) / std, 0) - ndtr((lo - mean) / std, 0)
    if std == 0:
        if np.isnan(lo) or np.isnan(hi) or np.isnan(mean):
            return np.nan
        return 1.0 if lo <= mean <= hi else 0.0
    return np.nan


@numba.njit(_SIGNATURE, cache=True, nogil=True, error_model="numpy")
def _p_good(lat, lon, t_h, r_e, me, se, mn, sn, bounds, out, ndtr):
    n_zones = bounds.shape[0]
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            for k in range(out.shape[2]):
                for m in range(out.shape[3]):
                    t = t_h[i, j, k, m]
                    inv_t = 1.0 / t if t > 0 else np.nan
                    la, lo, re = lat[i, j, k, m], lon[i, j, k, m], r_e[i, j, k, m]
                    total = 0.0
                    for z in range(n_zones):
                        centre = 0.5 * (bounds[z, 2] + bounds[z, 3])
                        half = 0.5 * (bounds[z, 3] - bounds[z, 2])
                        d = centre - lo + 180.0  # wrapped to [-180, 180): % only if outside
                        d = (d if 0.0 <= d < 360.0 else d % 360.0) - 180.0
                        p_east = _interval(
                            re * (d - half) * _DEG * inv_t,
                            re * (d + half) * _DEG * inv_t,
                            me[i, j, k, m],
                            se[i, j, k, m],
                            ndtr,
                        )
                        p_north = _interval(
                            R_EARTH_M * (bounds[z, 0] - la) * _DEG * inv_t,
                            R_EARTH_M * (bounds[z, 1] - la) * _DEG * inv_t,
                            mn[i, j, k, m],
                            sn[i, j, k, m],
                            ndtr,
                        )
                        total = p_east * p_north if z == 0 else total + p_east * p_north
                    out[i, j, k, m] = min(max(total, 0.0), 1.0) if total == total else total


def _as_4d(a: np.ndarray) -> np.ndarray:
    """``a`` viewed with 4 dims (leading ones added; more than 4 merged into the first)."""
    if a.ndim > 4:
        a = np.ascontiguousarray(a).reshape(-1, *a.shape[-3:])
    return a.reshape((1,) * (4 - a.ndim) + a.shape)


def p_good_values(lat, lon, t_h, r_e, me, se, mn, sn, bounds) -> np.ndarray:
    """P_good of every value of the broadcast inputs (Eqs. 14-16): positions lat, lon [deg],
    t_h [s], r_e the parallel's radius at lat [m], the Gaussians' means and stds (east,
    north) [m s-1], bounds (n_zones, 4) [deg]. Returns an array of the inputs' shape."""
    arrays = [a.view() for a in np.broadcast_arrays(lat, lon, t_h, r_e, me, se, mn, sn)]
    for a in arrays:
        a.flags.writeable = False  # the kernel only reads them
    out = np.empty(arrays[0].shape)
    _p_good(*(_as_4d(a) for a in arrays), np.ascontiguousarray(bounds), _as_4d(out), NDTR)
    return out
