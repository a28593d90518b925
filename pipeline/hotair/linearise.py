"""Least-squares linearisation of the heat-flux terms, Das et al. Eq. (14), scaled by Eq. (18).

-q_f = a1 z_dot + b1 T_f + c1 T_g and -q_g + g m_g T_g z_dot / T_a = a2 z_dot + b2 T_f + c2 T_g,
fitted without intercept over a simulated manoeuvre (a hover, or the nonlinear flight of a
planned schedule: step 4 of Sec. IV.B).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pipeline.hotair.model import TF, TG, ZDOT, Flight, NonlinearModel


@dataclass(frozen=True)
class RawFluxFit:
    """Coefficients of Eq. (14): a [W per m s-1], b and c [W K-1]; rms residuals [W]."""

    a1: float
    b1: float
    c1: float
    a2: float
    b2: float
    c2: float
    rms_film_w: float
    rms_gas_w: float


@dataclass(frozen=True)
class ScaledParams:
    """Scaled heat-flux parameters of Eq. (18), as in the A matrix of Eq. (16).

    a1 [K m-1], b1 [s-1], c1 [K s-1 m-3], a2 [m2], b2 [m3 K-1 s-1], c2 [s-1].
    """

    a1: float
    b1: float
    c1: float
    a2: float
    b2: float
    c2: float

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def fit_heat_fluxes(model: NonlinearModel, flight: Flight) -> RawFluxFit:
    """Fit Eq. (14) by least squares (no intercept) over the nodes of ``flight``."""
    s = flight.states
    lhs_f, lhs_g = model.flux_targets(s)
    design = np.stack([s[:, ZDOT], s[:, TF], s[:, TG]], axis=1)
    coef, *_ = np.linalg.lstsq(design, np.stack([lhs_f, lhs_g], axis=1), rcond=None)
    resid = np.stack([lhs_f, lhs_g], axis=1) - design @ coef
    rms = np.sqrt(np.mean(resid**2, axis=0))
    (a1, a2), (b1, b2), (c1, c2) = coef
    return RawFluxFit(a1=a1, b1=b1, c1=c1, a2=a2, b2=b2, c2=c2, rms_film_w=rms[0], rms_gas_w=rms[1])


def scale_params(
    model: NonlinearModel, fit: RawFluxFit, reference_pressure_pa: float
) -> ScaledParams:
    """Eq. (18) at the linear model's constant ambient pressure p_a [Pa].

    The "m_g" in a2_bar and b2_bar of the print is the molar mass M_a (docs/HOTAIR_PAPER_NOTES.md).
    """
    r = model.rad.gas_constant_j_mol_k
    m_mol = model.gas.molar_mass_kg_mol
    cp = model.gas.cp_j_kg_k
    mfcf = model.film_mass_kg * model.film.specific_heat_j_kg_k
    b6 = r / (reference_pressure_pa * m_mol * cp)
    return ScaledParams(
        a1=fit.a1 / mfcf,
        b1=fit.b1 / mfcf,
        c1=fit.c1 * reference_pressure_pa * m_mol / (mfcf * model.gas_mass_kg * r),
        a2=fit.a2 * b6,
        b2=fit.b2 * b6,
        c2=fit.c2 / (model.gas_mass_kg * cp),
    )
