"""The fitted velocity-error statistics (Morani et al. 2009 Sec. II): one value object.

Per source (``sounding``, ``fc-LL``, ...) and altitude, the Gaussian mean and standard
deviation of e_east and e_north (Eq. 1) and the number of days behind them. ``centre`` is
the ``[stats] centre`` convention: ``prediction`` centres P_good and every ellipse on the
raw prediction (the paper), ``bias_corrected`` on the prediction shifted by the fitted mean
error. :meth:`VelocityErrorStats.centre_means` is the one place that convention is applied.
"""

from __future__ import annotations

import dataclasses

import numpy as np

PREDICTION, BIAS_CORRECTED = "prediction", "bias_corrected"
CENTRES = (PREDICTION, BIAS_CORRECTED)
"""Values of ``[stats] centre``."""


@dataclasses.dataclass(frozen=True)
class VelocityErrorStats:
    """Means and standard deviations of the velocity error, (source, altitude). [m s-1]

    sources (S,); altitude_m (A,) [m]; mean_east, std_east, mean_north, std_north (S, A)
    [m s-1]; n (S, A) days per fit (or None); centre: ``prediction`` | ``bias_corrected``;
    attrs: the attributes of the file they came from.
    """

    sources: tuple[str, ...]
    altitude_m: np.ndarray
    mean_east: np.ndarray
    std_east: np.ndarray
    mean_north: np.ndarray
    std_north: np.ndarray
    n: np.ndarray | None = None
    centre: str = BIAS_CORRECTED
    attrs: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.centre not in CENTRES:
            raise ValueError(f"centre: expected one of {CENTRES}, got {self.centre!r}")

    @property
    def bias_corrected(self) -> bool:
        """Whether P_good and the ellipses are centred on the bias-corrected prediction."""
        return self.centre == BIAS_CORRECTED

    def with_centre(self, centre: str) -> VelocityErrorStats:
        """The same statistics under another centre convention."""
        return dataclasses.replace(self, centre=centre)

    def select(self, sources) -> VelocityErrorStats:
        """The statistics of ``sources`` (in that order); KeyError naming a missing one."""
        missing = [s for s in sources if s not in self.sources]
        if missing:
            raise KeyError(f"no statistics for {missing} (has {list(self.sources)})")
        i = [self.sources.index(s) for s in sources]
        return dataclasses.replace(
            self,
            sources=tuple(sources),
            mean_east=self.mean_east[i],
            std_east=self.std_east[i],
            mean_north=self.mean_north[i],
            std_north=self.std_north[i],
            n=None if self.n is None else self.n[i],
        )

    def centre_means(self) -> tuple[np.ndarray, np.ndarray]:
        """The mean errors the predictions are shifted by, (east, north) (S, A): the fitted
        means when bias-corrected, zeros when centred on the raw prediction. [m s-1]"""
        if self.bias_corrected:
            return self.mean_east, self.mean_north
        return np.zeros_like(self.mean_east), np.zeros_like(self.mean_north)

    def gaussians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(mean_east, std_east, mean_north, std_north) (S, A) as P_good uses them (Eqs.
        14-16): the means of :meth:`centre_means`. [m s-1]"""
        mean_e, mean_n = self.centre_means()
        return mean_e, self.std_east, mean_n, self.std_north

    def at(self, altitude_m, source: int = 0) -> tuple[np.ndarray, ...]:
        """(mean_east, std_east, mean_north, std_north) of one source, interpolated linearly
        to ``altitude_m`` [m]; NaN outside the altitudes with finite values (means as fitted,
        not centred). [m s-1]"""
        z = np.asarray(altitude_m, dtype=np.float64)
        out = []
        for y in (self.mean_east, self.std_east, self.mean_north, self.std_north):
            row = y[source]
            ok = np.isfinite(row)
            if ok.sum() < 2:
                out.append(np.full(z.shape, np.nan))
                continue
            zs, ys = self.altitude_m[ok], row[ok]
            out.append(np.where((z >= zs[0]) & (z <= zs[-1]), np.interp(z, zs, ys), np.nan))
        return tuple(out)
