"""What a day's recording shows (:class:`DayData`) and the colours and layout it shares."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.outputs import lead_source

EXTRA_ELLIPSE_ALTITUDES_M = (5000.0, 10000.0, 15000.0)
"""Ellipses are drawn at h1, h2 and (the grid altitudes nearest to) these. [m]"""
ACTUAL_COLOR = (230, 40, 40)
ZONE_COLOR = (40, 160, 60)
BASE_COLOR = (235, 235, 235)
NO_DATA_COLOR = (110, 110, 110)
NOTE_COLOR = (170, 170, 170)
TABLE_SHARE = 0.41
"""Height share of the decision table in the left column (the map takes the rest), plus
NOTE_SHARE per line of notes (updates without data) below the table."""
NOTE_SHARE = 0.026
LEFT_COLUMN_PX = (770.0, 890.0)
"""Room for the left column's views in the default layout at 1600x1000 px (window less
the viewer's top bar, borders and tab bars), measured on rendered screenshots."""
PLOT_HEIGHT = 50.0
"""Height of every plot frame in plot units (2-D views keep the aspect ratio)."""


@dataclass(frozen=True)
class WindowTable:
    """The launch window of a day: per hour (H,) and forecast update (L,) the decision and
    P_opt, the update the board acts on per hour (-1: none usable in time) and the best hour
    (the one whose acted-on P_opt is highest), whose flight the recording shows."""

    hours: np.ndarray
    leads_h: np.ndarray
    decision: np.ndarray
    p_opt: np.ndarray
    acting: np.ndarray
    best: int


@dataclass(frozen=True)
class DayData:
    """Everything one day's recording shows; arrays indexed by lead (L), altitude (A), lift (F).

    leads_h : forecast leads, longest first (L,). [h]
    altitude_m : altitude grid (A,). [m]
    lat_pred_deg, lon_pred_deg, t_h_s : predicted trajectory of each lead at its f_opt and
        the time to reach each altitude (L, A); NaN where there is none. [deg, s]
    lat_actual_deg, lon_actual_deg : the actual trajectory (A,). [deg]
    free_lift : free-lift grid (F,) [-]; p_hat : (L, F); p_good : P_good(h) at f_opt (L, A).
    f_opt, p_opt, f_bar_min, f_bar_max, m_gas_opt_kg, dm_upper_kg, dm_lower_kg, threshold :
        the decisions.csv row of each lead (L,), NaN where empty. [-, kg]
    decision : confirm | board | stop | no-data (L,); reason : why, "" if nothing to say (L,).
    usable : 1.0 / 0.0 / NaN (not told): the run was usable before the decision was due (L,).
    acting : index of the update the board acts on, the last one usable in time
        (:func:`pipeline.decision.last_usable`), -1 when none was; the actual
        trajectory is the one flown at its f_opt (the shortest lead's when none was usable).
    run_init, issued_at : each update's run init and init + dissemination delay (L,)
        datetime64[ns], NaT where not told; decision_due : launch - decision_lead_h.
    actual_success : success | failure | unknown | pending (L,).
    stats_altitude_m (S,), std_east_m_s, std_north_m_s : the fitted error std of each lead's
        source (L, S). [m, m s-1]
    mean_east_m_s, mean_north_m_s : the fitted mean errors (L, S), used as the ellipse centre
        when ``bias_corrected`` ([stats] centre). [m s-1]
    zones : (lat_min, lat_max, lon_min, lon_max) rectangles [deg]; h1_m, h2_m [m]; p0.
    """

    day: np.datetime64
    site_name: str
    site_lat_deg: float
    site_lon_deg: float
    zones: tuple[tuple[float, float, float, float], ...]
    h1_m: float
    h2_m: float
    p0: float
    leads_h: np.ndarray
    altitude_m: np.ndarray
    lat_pred_deg: np.ndarray
    lon_pred_deg: np.ndarray
    t_h_s: np.ndarray
    lat_actual_deg: np.ndarray
    lon_actual_deg: np.ndarray
    free_lift: np.ndarray
    p_hat: np.ndarray
    p_good: np.ndarray
    f_opt: np.ndarray
    p_opt: np.ndarray
    f_bar_min: np.ndarray
    f_bar_max: np.ndarray
    m_gas_opt_kg: np.ndarray
    dm_upper_kg: np.ndarray
    dm_lower_kg: np.ndarray
    threshold: np.ndarray
    decision: np.ndarray
    reason: np.ndarray
    usable: np.ndarray
    actual_success: np.ndarray
    stats_altitude_m: np.ndarray
    std_east_m_s: np.ndarray
    std_north_m_s: np.ndarray
    synthetic: bool = False
    mean_east_m_s: np.ndarray | None = None
    mean_north_m_s: np.ndarray | None = None
    bias_corrected: bool = False
    acting: int = -1
    run_init: np.ndarray | None = None
    issued_at: np.ndarray | None = None
    decision_due: np.datetime64 | None = None
    window: WindowTable | None = None
    """The day's launch window when ``[schedule] launch_hours_utc`` is given; the rest of
    the data are those of its best hour."""

    @property
    def lead_names(self) -> list[str]:
        return [lead_source(lead) for lead in self.leads_h]


def lead_colors(n: int) -> np.ndarray:
    """RGB colours from blue (longest lead) to orange (shortest), (n, 3) uint8."""
    frac = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    blue, orange = np.array([40, 90, 220]), np.array([250, 150, 20])
    return np.round(blue + (orange - blue) * frac[:, None]).astype(np.uint8)
