"""Seeded, stationary, complex autoregressive series: the time evolution of every random field."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter


def seeded_rng(seed: int, *tags: int) -> np.random.Generator:
    """The generator of one random piece of the world: the seed and the piece's tags."""
    return np.random.default_rng(np.random.SeedSequence([seed, *tags]))


def _complex_normal(rng: np.random.Generator, shape: tuple) -> np.ndarray:
    """Circular complex Gaussian with E|z|^2 = 1."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2.0)


def autoregressive_series(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    decorrelation_h: float,
    order: int,
    dt_h: float = 1.0,
) -> np.ndarray:
    """Complex unit-variance stationary series of shape (..., n_times, n_modes) along axis -2.

    Order 1: x_t = r x_{t-1} + sqrt(1 - r^2) xi_t with r = exp(-dt/T), autocorrelation r^k
    (exponential, rough). Order 2: the same filter applied to x, normalised, autocorrelation
    (1 + tau/T) exp(-tau/T) in the continuous limit (smooth in time). The initial states are
    drawn from the stationary joint law (var x = 1, var y = (1 + r^2)/(1 - r^2),
    cov(x, y) = 1/sqrt(1 - r^2)), so the series is stationary from its first value.
    """
    r = np.exp(-dt_h / decorrelation_h)
    c = np.sqrt(1.0 - r * r)
    state = (*shape[:-2], 1, shape[-1])
    x_prev = _complex_normal(rng, state)
    x, _ = lfilter([c], [1.0, -r], _complex_normal(rng, shape), axis=-2, zi=r * x_prev)
    if order == 1:
        return x
    var_y, cov = (1.0 + r * r) / (1.0 - r * r), 1.0 / c
    y_prev = cov * x_prev + np.sqrt(var_y - cov * cov) * _complex_normal(rng, state)
    y, _ = lfilter([c], [1.0, -r], x, axis=-2, zi=r * y_prev)
    return y / np.sqrt(var_y)
