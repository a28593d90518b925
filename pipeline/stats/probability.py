"""Probability of reaching the release zone, analytically (Morani 2009, Eqs. 14-18).

A predicted trajectory (lat, lon, t_h per altitude) and the fitted Gaussian velocity errors
of its lead (mean and std of e_east, e_north per altitude, Eq. 1; error = actual minus
predicted) give, per altitude h and rectangle:

- the position errors that would put the balloon on the rectangle's edges (Eq. 14), scaled
  to velocity errors by Eq. 1: dV = R_e dtheta / t_h (east), R_n dlambda / t_h (north), with
  R_e = R_n cos(latitude of the predicted point);
- P_east(h), P_north(h) = Pr{dV_min <= e <= dV_max} from the fitted Gaussians (Eq. 15);
- P_good(h) = sum over rectangles of P_east P_north (Eq. 16; the rectangles do not overlap,
  which the config loader enforces, so the events are exclusive);
- P_hat = max of P_good(h) over h in [h1, h2] (Eq. 18), h1 and h2 included (inputs are
  linearly interpolated in altitude to them when they fall between grid points).

Every function is vectorised over arbitrary leading dims (days x leads x free lifts): the
last axis is altitude. Missing data are not a zero: a NaN position (the trajectory left the
wind data) or NaN statistics at an altitude of [h1, h2] give NaN P_good there, and P_hat is
NaN (unknown) when P_good is NaN at any altitude of the band. Only altitudes the balloon
cannot reach (t_h NaN: above its ceiling) count as P_good = 0.

:func:`p_good_monte_carlo` is the cross-check: velocity errors sampled from the same
Gaussians move the predicted point by e t_h (Eq. 12), and the fraction of samples inside
the zone is counted. Longitudes are compared modulo 360 (zones across the date line work).
"""

from __future__ import annotations

import numpy as np

from pipeline.constants import R_EARTH_M
from pipeline.stats.p_good_kernel import p_good_values
from pipeline.stats.velocity import east_radius_m

_DEG = np.pi / 180.0


def zone_bounds(zones) -> np.ndarray:
    """Rectangles as an (n_zones, 4) array [lat_min, lat_max, lon_min, lon_max] [deg].

    zones: an (n, 4) array, or a sequence of objects with those attributes (config ``Zone``).
    """
    if isinstance(zones, np.ndarray):
        out = np.asarray(zones, dtype=float)
    else:
        out = np.array([[z.lat_min, z.lat_max, z.lon_min, z.lon_max] for z in zones], dtype=float)
    if out.ndim != 2 or out.shape[1] != 4:
        raise ValueError(
            f"zones: expected (n, 4) [lat_min, lat_max, lon_min, lon_max], got {out.shape}"
        )
    return out


def _wrap180(x_deg: np.ndarray) -> np.ndarray:
    return (x_deg + 180.0) % 360.0 - 180.0


def _lon_offsets_deg(lon_deg: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Zone longitude edges minus ``lon_deg`` (..., n_zones), taken modulo 360 about the centre."""
    centre = 0.5 * (bounds[:, 2] + bounds[:, 3])
    half = 0.5 * (bounds[:, 3] - bounds[:, 2])
    d = _wrap180(centre - lon_deg[..., None])
    return d - half, d + half


def p_good(
    lat_deg, lon_deg, t_h_s, mean_east, std_east, mean_north, std_north, zones
) -> np.ndarray:
    """P_good(h) = sum over rectangles of P_east(h) P_north(h), Eqs. 14-16.

    lat_deg, lon_deg: predicted position (..., n_alt) [deg]; t_h_s: time since launch
    [s]; mean_*, std_*: fitted velocity-error Gaussians of the lead (actual minus predicted)
    [m s-1]; all broadcast together. zones: see :func:`zone_bounds`. Returns (..., n_alt)
    in [0, 1], NaN where the trajectory or the statistics are missing. The bounds of Eq. 14
    (NaN where t_h <= 0) and the intervals of Eq. 15 (std 0: a point mass at the mean) are
    evaluated value by value in :mod:`pipeline.stats.p_good_kernel`.
    """
    lat, lon, t_h, me, se, mn, sn = (
        np.asarray(a, dtype=float)
        for a in (lat_deg, lon_deg, t_h_s, mean_east, std_east, mean_north, std_north)
    )
    return p_good_values(lat, lon, t_h, east_radius_m(lat), me, se, mn, sn, zone_bounds(zones))


def band_altitudes(altitude_m, h1_m: float, h2_m: float) -> tuple[np.ndarray, ...]:
    """Altitudes of [h1, h2] on which P_hat is evaluated: h1, the grid points inside, h2.

    altitude_m: ascending grid (n_alt,) [m]. Returns (band_m, i0, i1, w): the band
    altitudes and, for each, the grid indices and weight of the linear interpolation
    x_band = (1 - w) x[i0] + w x[i1]. A band (partly) outside the grid is clipped to it.
    """
    alt = np.asarray(altitude_m, dtype=float)
    lo, hi = max(h1_m, alt[0]), min(h2_m, alt[-1])
    if lo > hi:
        raise ValueError(
            f"altitude band [{h1_m}, {h2_m}] m lies outside the grid [{alt[0]}, {alt[-1]}] m"
        )
    band = np.unique(np.concatenate([[lo], alt[(alt > lo) & (alt < hi)], [hi]]))
    i1 = np.clip(np.searchsorted(alt, band, side="left"), 1, max(len(alt) - 1, 1))
    i0 = i1 - 1 if len(alt) > 1 else i1
    span = alt[i1] - alt[i0]
    w = np.divide(band - alt[i0], span, out=np.zeros_like(band), where=span > 0)
    return band, i0, i1, w


def _to_band(x, i0, i1, w) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x[..., i0] * (1.0 - w) + x[..., i1] * w


def _band_inputs(arrays, altitude_m, h1_m, h2_m):
    """The band altitudes and ``arrays`` interpolated to them, broadcast together (each is
    interpolated in its own shape: the statistics and t_h are much smaller than positions)."""
    band, i0, i1, w = band_altitudes(altitude_m, h1_m, h2_m)
    n_alt = np.broadcast_shapes(*(np.shape(a)[-1:] for a in arrays))
    on_band = []
    for a in arrays:
        a = np.asarray(a, dtype=float)
        a = np.broadcast_to(a, (*a.shape[:-1], *n_alt))  # altitude axis of size 1
        on_band.append(_to_band(a, i0, i1, w))
    return band, np.broadcast_arrays(*on_band)


def _max_over_band(p: np.ndarray, t_h_s: np.ndarray, band_m: np.ndarray, return_altitude: bool):
    """max over the band of P_good (...,  n_band): 0 where t_h is NaN (not reachable), NaN if
    any reachable altitude has NaN P_good (missing data); with the altitude of the maximum."""
    if np.isnan(t_h_s).any():
        p = np.where(np.isnan(t_h_s), 0.0, p)
    if not return_altitude:  # the maximum, NaN if any (numpy's max propagates NaN)
        return np.max(p, axis=-1)
    unknown = np.isnan(p).any(axis=-1)
    k = np.argmax(np.where(np.isnan(p), -1.0, p), axis=-1)
    best = np.take_along_axis(p, k[..., None], axis=-1)[..., 0]
    p_hat = np.where(unknown, np.nan, best)
    reached = np.take_along_axis(np.broadcast_to(t_h_s, p.shape), k[..., None], -1)[..., 0]
    return p_hat, np.where(unknown | np.isnan(reached), np.nan, band_m[k])


def p_hat(
    lat_deg,
    lon_deg,
    t_h_s,
    mean_east,
    std_east,
    mean_north,
    std_north,
    zones,
    altitude_m,
    h1_m: float,
    h2_m: float,
    return_altitude: bool = False,
):
    """P_hat = max over h in [h1, h2] of P_good(h), Eq. 18 (a lower bound of Eq. 17).

    Arguments as :func:`p_good` with altitude last, on the grid ``altitude_m`` (n_alt,) [m];
    h1_m, h2_m: the release band [m]. Returns P_hat (...), NaN where data are missing in the
    band (see the module docstring), and, with ``return_altitude``, the altitude of the
    maximum [m] (NaN when P_hat is NaN or no altitude of the band can be reached).
    """
    band, (lat, lon, t_h, me, se, mn, sn) = _band_inputs(
        (lat_deg, lon_deg, t_h_s, mean_east, std_east, mean_north, std_north),
        altitude_m,
        h1_m,
        h2_m,
    )
    return _max_over_band(p_good(lat, lon, t_h, me, se, mn, sn, zones), t_h, band, return_altitude)


def free_lift_grid(
    free_lift_min: float, free_lift_max: float, steps: int, reference_free_lift: float
) -> np.ndarray:
    """``steps`` equally spaced fractional free lifts on [min, max] plus the reference one. [-]"""
    grid = np.linspace(free_lift_min, free_lift_max, steps)
    return np.unique(np.append(grid, reference_free_lift))


_GOLDEN_MEAN = 0.5 * (3.0 - np.sqrt(5.0))
_SQRT_EPS = np.sqrt(2.2e-16)


def minimize_bounded(func, lower, upper, xatol: float = 1e-5, maxfun: int = 500):
    """Minimum of ``func`` on [lower, upper] for many problems at once: Brent's bounded method.

    A vectorised port of scipy's ``minimize_scalar(method="bounded")`` (fminbound): the same
    golden-section and parabolic steps and the same stopping rule, applied element-wise, so
    every problem follows the iterates scipy would take on it alone. lower, upper: bounds,
    arrays (n,) of the n problems; func(x, index) maps x (k,) of the problems ``index`` (k,)
    (positions in 0..n-1) to the values there: each iteration evaluates the problems still
    searching only, the finished ones keep their state.
    Returns (x, func(x)) at the minimum, each (n,).
    """
    a = np.array(lower, dtype=float).reshape(-1)
    b = np.broadcast_to(np.asarray(upper, dtype=float), a.shape).copy()
    xf = a + _GOLDEN_MEAN * (b - a)
    fulc, nfc = xf.copy(), xf.copy()
    rat, e = np.zeros_like(xf), np.zeros_like(xf)
    fx = np.array(func(xf, np.arange(xf.size)), dtype=float)
    ffulc, fnfc = fx.copy(), fx.copy()
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    active = np.abs(xf - xm) > (tol2 - 0.5 * (b - a))
    for _ in range(maxfun - 1):
        if not active.any():
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            p = np.where(q > 0.0, -p, p)
            q = np.abs(q)
            parabolic = (
                (np.abs(e) > tol1)
                & (np.abs(p) < np.abs(0.5 * q * e))
                & (p > q * (a - xf))
                & (p < q * (b - xf))
            )
            rat_p = (p + 0.0) / q
        near_bound = ((xf + rat_p - a) < tol2) | ((b - (xf + rat_p)) < tol2)
        rat_p = np.where(near_bound, tol1 * (np.sign(xm - xf) + ((xm - xf) == 0)), rat_p)
        e_golden = np.where(xf >= xm, a - xf, b - xf)
        e_new = np.where(parabolic, rat, e_golden)
        rat_new = np.where(parabolic, rat_p, _GOLDEN_MEAN * e_golden)
        x = xf + (np.sign(rat_new) + (rat_new == 0)) * np.maximum(np.abs(rat_new), tol1)
        fu = fx.copy()
        searching = np.flatnonzero(active)
        fu[searching] = func(x[searching], searching)
        better = fu <= fx
        a_new = np.where(better, np.where(x >= xf, xf, a), np.where(x < xf, x, a))
        b_new = np.where(better, np.where(x >= xf, b, xf), np.where(x < xf, b, x))
        second = ~better & ((fu <= fnfc) | (nfc == xf))
        third = ~better & ~second & ((fu <= ffulc) | (fulc == xf) | (fulc == nfc))
        shift = better | second  # the old second-best becomes the third
        new_fulc = np.where(shift, nfc, np.where(third, x, fulc))
        new_ffulc = np.where(shift, fnfc, np.where(third, fu, ffulc))
        new_nfc = np.where(better, xf, np.where(second, x, nfc))
        new_fnfc = np.where(better, fx, np.where(second, fu, fnfc))
        new_xf = np.where(better, x, xf)
        new_fx = np.where(better, fu, fx)
        for old, new in (
            (a, a_new),
            (b, b_new),
            (fulc, new_fulc),
            (ffulc, new_ffulc),
            (nfc, new_nfc),
            (fnfc, new_fnfc),
            (xf, new_xf),
            (fx, new_fx),
            (e, e_new),
            (rat, rat_new),
        ):
            np.copyto(old, new, where=active)
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        active &= np.abs(xf - xm) > (tol2 - 0.5 * (b - a))
    return xf, fx


def bisect_crossing(func, x_good, x_bad, level: float, xtol: float = 1e-12):
    """Where ``func`` crosses ``level``, for many problems at once, by bisection.

    x_good, x_bad: bracket ends with func >= level at x_good and func < level at x_bad
    (arrays of the problems' shape); func maps such an array to values. Halves every bracket
    until it is narrower than xtol and returns its midpoint (NaN where an end is NaN).
    """
    good = np.array(x_good, dtype=float)
    bad = np.broadcast_to(np.asarray(x_bad, dtype=float), good.shape).copy()
    width = np.nanmax(np.abs(bad - good), initial=0.0)
    for _ in range(int(np.ceil(np.log2(max(width / xtol, 1.0))))):
        mid = 0.5 * (good + bad)
        above = np.asarray(func(mid), dtype=float) >= level
        good = np.where(above, mid, good)
        bad = np.where(above, bad, mid)
    return 0.5 * (good + bad)


def optimize_free_lift(free_lift, p_hat_grid, p_hat_at, p0: float, fallback_free_lift: float):
    """f_opt, P_opt (Eq. 19) and f_bar_min, f_bar_max where P_hat = p0 (Eq. 23).

    free_lift: ascending grid (F,) [-]; p_hat_grid: P_hat on it (..., F) for every problem
    (day, lead, ...); p_hat_at(x, problems): P_hat of the ``problems`` (k,) (flat indices
    into the leading shape) at free lifts x (k,) inside the grid's range (used between grid
    points only, and only for the problems still being refined).
    The grid maximum is refined by Brent's bounded method on the two neighbouring grid
    intervals (:func:`minimize_bounded`, xatol 1e-7: the iterates of scipy's
    ``minimize_scalar(method="bounded")``), kept only if it improves on the grid value; each
    side of f_opt is searched on the grid for the first point with P_hat < p0 and the
    crossing found by bisection inside that interval (:func:`bisect_crossing`, to 1e-12).
    When P_hat >= p0 up to a bound of the grid, that bound (the structural limit of
    Eqs. 21-22) is returned. f_bar_* are NaN when P_opt < p0. When P_hat is 0 on the whole
    grid, f_opt is ``fallback_free_lift`` (the reference free lift) and P_opt = 0. Free lifts
    whose P_hat is NaN (missing data) are left out of the maximum and count as below p0;
    when P_hat is NaN on the whole grid, f_opt is the fallback and P_opt is NaN.

    Returns (f_opt, p_opt, f_bar_min, f_bar_max), each of the leading shape (...).
    """
    f = np.asarray(free_lift, dtype=float)
    grid = np.asarray(p_hat_grid, dtype=float)
    no_data = np.isnan(grid).all(axis=-1)
    j = np.argmax(np.where(np.isnan(grid), -1.0, grid), axis=-1)
    grid_p = np.take_along_axis(grid, j[..., None], axis=-1)[..., 0]
    found = grid_p > 0.0
    lower, upper = f[np.maximum(j - 1, 0)], f[np.minimum(j + 1, f.size - 1)]
    refine = np.flatnonzero(found & (upper > lower))  # the grid maximum's neighbourhood
    x, neg_p = minimize_bounded(
        lambda x, k: -p_hat_at(x, refine[k]), lower.flat[refine], upper.flat[refine], xatol=1e-7
    )
    better = np.zeros(grid_p.shape, dtype=bool)
    better.flat[refine] = -neg_p > grid_p.flat[refine]
    f_opt, p_opt = np.where(found, f[j], float(fallback_free_lift)), grid_p.copy()
    f_opt[better], p_opt[better] = x[better.flat[refine]], -neg_p[better.flat[refine]]
    p_opt = np.where(found, p_opt, np.where(no_data, np.nan, 0.0))
    ok = found & (p_opt >= p0)
    below = ~(grid >= p0)  # a free lift without data is not acceptable
    index = np.arange(f.size)
    crossings = []
    for side in (-1, 1):
        beyond = below & ((index > j[..., None]) if side > 0 else (index < j[..., None]))
        has = beyond.any(axis=-1)
        r = (
            np.argmax(beyond, axis=-1)
            if side > 0
            else f.size - 1 - np.argmax(beyond[..., ::-1], -1)
        )
        inner = np.clip(r - side, 0, f.size - 1)
        x_in = np.where(inner == j, f_opt, f[inner])
        todo = np.flatnonzero(ok & has)
        root = np.full(f_opt.shape, np.nan)
        root.flat[todo] = bisect_crossing(
            lambda x, todo=todo: p_hat_at(x, todo), x_in.flat[todo], f[r].flat[todo], p0
        )
        bound = f[-1] if side > 0 else f[0]
        crossings.append(np.where(ok, np.where(has, root, bound), np.nan))
    return f_opt, p_opt, crossings[0], crossings[1]


def p_good_monte_carlo(
    lat_deg,
    lon_deg,
    t_h_s,
    mean_east,
    std_east,
    mean_north,
    std_north,
    zones,
    n_samples: int = 100_000,
    seed: int = 0,
    max_elements: int = 4_000_000,
) -> np.ndarray:
    """Monte Carlo estimate of P_good(h): the cross-check of :func:`p_good`.

    Samples e_east ~ N(mean_east, std_east^2) and e_north likewise, independently for every
    point; moves the predicted point by dtheta = e_east t_h / R_e, dlambda = e_north t_h / R_n
    (Eq. 12) and counts the fraction of samples inside any rectangle. Arguments as
    :func:`p_good`; n_samples per point; samples are drawn in chunks of at most
    ``max_elements`` numbers. Returns (..., n_alt); its standard error is <= 0.5/sqrt(n).
    """
    lat, lon, t_h, me, se, mn, sn = np.broadcast_arrays(
        *(
            np.asarray(a, dtype=float)
            for a in (lat_deg, lon_deg, t_h_s, mean_east, std_east, mean_north, std_north)
        )
    )
    bounds = zone_bounds(zones)
    rng = np.random.default_rng(seed)
    inside = np.zeros(lat.shape, dtype=np.int64)
    chunk = max(1, min(n_samples, max_elements // max(lat.size, 1)))
    r_e = east_radius_m(lat)
    done = 0
    while done < n_samples:
        m = min(chunk, n_samples - done)
        e_east = me + se * rng.standard_normal((m, *lat.shape))
        e_north = mn + sn * rng.standard_normal((m, *lat.shape))
        lat_act = lat + e_north * t_h / R_EARTH_M / _DEG
        lon_act = lon + e_east * t_h / r_e / _DEG
        dlon_min, dlon_max = _lon_offsets_deg(lon_act, bounds)
        hit = (
            (bounds[:, 0] <= lat_act[..., None])
            & (lat_act[..., None] <= bounds[:, 1])
            & (dlon_min <= 0.0)
            & (dlon_max >= 0.0)
        ).any(axis=-1)
        inside += hit.sum(axis=0)
        done += m
    valid = ~np.isnan(lat + lon + t_h + me + se + mn + sn) & (t_h > 0)
    return np.where(valid, inside / n_samples, np.nan)


def p_hat_monte_carlo(
    lat_deg,
    lon_deg,
    t_h_s,
    mean_east,
    std_east,
    mean_north,
    std_north,
    zones,
    altitude_m,
    h1_m: float,
    h2_m: float,
    n_samples: int = 10_000,
    seed: int = 0,
) -> np.ndarray:
    """The Monte Carlo counterpart of :func:`p_hat`: max over [h1, h2] of the sampled P_good(h)."""
    band, (lat, lon, t_h, me, se, mn, sn) = _band_inputs(
        (lat_deg, lon_deg, t_h_s, mean_east, std_east, mean_north, std_north),
        altitude_m,
        h1_m,
        h2_m,
    )
    p = p_good_monte_carlo(lat, lon, t_h, me, se, mn, sn, zones, n_samples=n_samples, seed=seed)
    return _max_over_band(p, t_h, band, return_altitude=False)
