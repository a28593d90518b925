"""`record`: day and campaign recordings read back and checked against their inputs (issue 7).

The stage outputs are built here directly with the DESIGN 4.4 names, so these tests do not
depend on the other stages; the end-to-end checks are in test_nightly.py / test_run_all.py.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from HersheyFonts import HersheyFonts
from rerun.chunk import RrdReader

from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.decision import usable_flags
from pipeline.errors import DataError, InputError
from pipeline.io.products import open_optimize, outcome_text, read_decisions, read_error_stats
from pipeline.recording.campaign import (
    BLOCK,
    CampaignData,
    campaign_range,
    running_brier_score,
    write_campaign_recording,
)
from pipeline.recording.common import recording_content
from pipeline.recording.day import write_day_recording
from pipeline.recording.day.flight import ellipse_rings, map_frame
from pipeline.recording.day.plots import p_hat_frame
from pipeline.recording.day.table import decision_text
from pipeline.recording.geomap import TEXT_PX, TILE_PX, fit_map, text_strokes
from pipeline.recording.hotair import eye_controls
from pipeline.recording.plot2d import nice_ticks
from pipeline.recording.season import panel_frame, record_season, season_panels
from pipeline.report import Reporter
from pipeline.stages import record
from tests.conftest import config_toml, verify_recordings

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("recording")

LEADS_H = (30, 18, 6)
DAYS = [dt.date(2007, 1, 15) + dt.timedelta(days=i) for i in range(3)]
FREE_LIFT = np.linspace(0.06, 0.25, 21)
ALT_M = np.arange(1, 101) * 250.0
T_H_S = ALT_M / 5.0  # 5 m/s climb
STD_EAST, STD_NORTH = 2.0, 1.5  # m/s at every altitude


def recording_config(synthetic: bool) -> str:
    return config_toml(
        data={"analysis": "a_*.nc", "forecast": "f_*.nc", "synthetic": synthetic},
        decision={"p0": 0.5},
        output={"dir": "out"},
    )


def p_hat_curve(day_i: int, lead_i: int) -> np.ndarray:
    """A bell of P_hat over the free-lift grid, different for each day and lead."""
    centre = 0.10 + 0.02 * lead_i + 0.01 * day_i
    return 0.9 * np.exp(-(((FREE_LIFT - centre) / 0.04) ** 2))


def write_outputs(root: Path, synthetic: bool = True) -> Path:
    """A config and small stage outputs with the contract names; returns the config path."""
    cfg_path = root / "test.toml"
    cfg_path.write_text(recording_config(synthetic))
    out = root / "out"
    out.mkdir()
    n_d, n_l, n_a = len(DAYS), len(LEADS_H), ALT_M.size
    launch = np.array([np.datetime64(d.isoformat(), "ns") + np.timedelta64(6, "h") for d in DAYS])
    p_hat = np.array([[p_hat_curve(i, j) for j in range(n_l)] for i in range(n_d)])
    f_opt = FREE_LIFT[p_hat.argmax(axis=-1)]
    frac = ALT_M / ALT_M[-1]
    lat = 39.93 + 0.3 * frac[None, None, :] + 0.01 * np.arange(n_l)[None, :, None]
    lon = 9.70 + 1.5 * frac[None, None, :]
    lat = np.broadcast_to(lat, (n_d, n_l, n_a)).copy()
    lon = np.broadcast_to(lon, (n_d, n_l, n_a)).copy()
    lat[:, 0, -4:] = np.nan  # one prediction left the data near the top
    p_good = np.broadcast_to(np.exp(-(((ALT_M - 20000.0) / 2000.0) ** 2)), (n_d, n_l, n_a))
    dims = ("day", "lead_h", "altitude")
    xr.Dataset(
        {
            "p_hat": (("day", "lead_h", "free_lift"), p_hat),
            "p_good": (dims, p_good),
            "lat_pred": (dims, lat),
            "lon_pred": (dims, lon),
            "t_h": (dims, np.broadcast_to(T_H_S, (n_d, n_l, n_a))),
            "lat_actual": (dims, lat + 0.05),
            "lon_actual": (dims, lon + 0.05),
        },
        coords={"day": launch, "lead_h": list(LEADS_H), "free_lift": FREE_LIFT, "altitude": ALT_M},
        attrs={"synthetic": int(synthetic)},
    ).to_netcdf(out / "optimize.nc")
    sources = ["sounding", *[f"fc-{x:02d}" for x in LEADS_H]]
    shape = (len(sources), n_a)
    xr.Dataset(
        {
            "std_east": (("source", "altitude"), np.full(shape, STD_EAST)),
            "std_north": (("source", "altitude"), np.full(shape, STD_NORTH)),
            "mean_east": (("source", "altitude"), np.zeros(shape)),
            "mean_north": (("source", "altitude"), np.zeros(shape)),
        },
        coords={"source": sources, "altitude": ALT_M},
    ).to_netcdf(out / "error_stats.nc")
    rows = []
    for i, d in enumerate(DAYS):
        for j, lead in enumerate(LEADS_H):
            p = float(p_hat[i, j].max())
            rows.append(
                {
                    "day": f"{d.isoformat()}T06:00:00",
                    "lead_h": lead,
                    "f_opt": f_opt[i, j],
                    "p_opt": p,
                    "m_gas_opt_kg": 1000.0 + 10 * j,
                    "f_bar_min": f_opt[i, j] - 0.03,
                    "f_bar_max": np.nan if j == 0 else f_opt[i, j] + 0.03,
                    "dm_upper_kg": 30.0,
                    "dm_lower_kg": 40.0,
                    "threshold": 0.6,
                    "decision": "confirm" if p >= 0.6 else "board",
                    "actual_success": "failure" if i == 1 else "success",
                    "reason": "",
                    "usable": lead > 6,
                    "run_init": f"{d - dt.timedelta(days=lead // 24 + 1)}T12:00:00Z",
                    "issued_at": f"{d - dt.timedelta(days=lead // 24 + 1)}T18:00:00Z",
                }
            )
    pd.DataFrame(rows).to_csv(out / "decisions.csv", index=False)
    pd.DataFrame(
        {"decision": ["confirm", "board", "stop"], "success": [6, 0, 0], "failure": [3, 0, 0]}
    ).to_csv(out / "campaign.csv", index=False)
    return cfg_path


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    root = tmp_path_factory.mktemp("record")
    cfg = load_config(write_outputs(root))
    paths = record.run(cfg, Reporter(-1))
    return cfg, paths


def rows(path: Path, entity: str, static: bool = False) -> int:
    chunks = RrdReader(path).stream().filter(content=entity, is_static=static).to_chunks()
    return sum(c.num_rows for c in chunks)


def entities(path: Path) -> set[str]:
    return {c.entity_path for c in RrdReader(path).stream().to_chunks()}


def values_of(stream, name: str) -> list:
    """Every value of the column ``name`` in the chunks of a recording's ``stream``."""
    out = []
    for c in stream.to_chunks():
        batch = c.to_record_batch()
        if name in batch.schema.names:
            out += batch.column(name).to_pylist()
    return out


def column(path: Path, entity: str, name: str, static: bool = False) -> list:
    return values_of(RrdReader(path).stream().filter(content=entity, is_static=static), name)


def test_one_recording_per_day_and_the_campaign(recorded):
    cfg, paths = recorded
    names = sorted(p.name for p in paths)
    assert names == sorted([f"{d.isoformat()}.rrd" for d in DAYS] + ["campaign.rrd"])
    assert all(p.parent == cfg.out_dir / "recordings" and p.stat().st_size > 0 for p in paths)


def blueprint_values(path: Path, component: str) -> list:
    """Values of a component (e.g. "MapZoom:zoom") in the recording's default blueprint."""
    reader = RrdReader(path)
    return values_of(reader.stream(store=reader.blueprints()[0]), component)


def test_day_recording_entities_match_inputs(recorded):
    _, paths = recorded
    day = paths[0]
    ents = entities(day)
    for view in ("map", "space"):
        tracks = {e for e in ents if e.startswith(f"/{view}/predicted/")} | (
            {f"/{view}/actual"} & ents
        )
        assert len(tracks) == len(LEADS_H) + 1  # one trajectory per lead plus the actual
    for lead in LEADS_H:
        strips = column(day, f"/p_hat/curves/fc-{lead:02d}", "LineStrips2D:strips", True)
        assert len(strips[0][0]) == FREE_LIFT.size
    assert {"/map/base", "/map/zones", "/map/grid", "/map/labels", "/space/zone"} <= ents
    text = column(day, "/summary", "TextDocument:text", True)[0][0]
    assert "SYNTHETIC world, not real data" in text
    # one table row per update, in lead order, each with its decision and both margins
    table = [line for line in text.splitlines() if "fc-" in line and line.startswith("| ")]
    names = [line.split("|")[1].strip().removeprefix("**▶ ").strip("*") for line in table]
    assert names == [f"fc-{x:02d}" for x in LEADS_H]
    assert all("+30.0" in line and "+40.0" in line for line in table)


def _plot_x(points, frame) -> np.ndarray:
    """Plot units back to the data's x (percent for P_hat)."""
    x0, x1 = frame.x_lim
    return x0 + np.asarray(points)[:, 0] / frame.width * (x1 - x0)


def test_p_hat_axis_reads_free_lift_in_percent(recorded):
    """The curve sits over its free lift in percent, the ticks say so, the legend is right
    of the frame and the view's bounds hold the whole frame with its labels."""
    cfg, paths = recorded
    day = paths[1]  # second day
    curve = np.array(column(day, "/p_hat/curves/fc-18", "LineStrips2D:strips", True)[0][0])
    frame = p_hat_frame(FREE_LIFT)
    assert frame.x_lim == pytest.approx((6.0, 25.0))
    np.testing.assert_allclose(_plot_x(curve, frame), 100 * FREE_LIFT, atol=1e-9)
    np.testing.assert_allclose(-curve[:, 1] / frame.height, p_hat_curve(1, 1))
    # the f_opt dot: at 100 f_opt percent and P_opt
    dot = np.array(column(day, "/p_hat/f_opt/fc-18", "Points2D:positions", True)[0])
    f_opt = FREE_LIFT[p_hat_curve(1, 1).argmax()]
    assert _plot_x(dot, frame)[0] == pytest.approx(100 * f_opt)
    # tick labels read "10 %" ... and stand at those percents
    ticks = column(day, "/p_hat/ticks", "Points2D:labels", True)[0]
    where = np.array(column(day, "/p_hat/ticks", "Points2D:positions", True)[0])
    pct = [(t, x) for t, x in zip(ticks, _plot_x(where, frame), strict=True) if t.endswith(" %")]
    assert [t for t, _ in pct] == ["10 %", "15 %", "20 %", "25 %"]
    np.testing.assert_allclose([x for _, x in pct], [10, 15, 20, 25])
    # legend right of every curve point; bounds hold frame, labels and legend
    legend = np.array(column(day, "/p_hat/legend", "Points2D:positions", True)[0])
    assert legend[:, 0].min() > curve[:, 0].max()
    (bounds,) = [
        b for b in blueprint_values(day, "VisualBounds2D:range") if b[0]["x_range"][1] > 100
    ]
    x_range, y_range = bounds[0]["x_range"], bounds[0]["y_range"]
    assert x_range[0] < where[:, 0].min() and x_range[1] > legend[:, 0].max()
    assert y_range[0] < where[:, 1].min() and y_range[1] > where[:, 1].max()


def test_nice_ticks():
    np.testing.assert_allclose(nice_ticks(6.0, 20.0, 8), [6, 8, 10, 12, 14, 16, 18, 20])
    np.testing.assert_allclose(nice_ticks(0.0, 1.0, 5), [0, 0.25, 0.5, 0.75, 1.0])
    assert str(nice_ticks(0.0, 4.0, 5)[0]) == "0.0"  # not "-0.0"


def first_day_data(cfg):
    """What the record stage gathers for the first campaign day."""
    decisions = read_decisions(cfg.out_dir / "decisions.csv")
    stats = read_error_stats(cfg.out_dir / "error_stats.nc", record.lead_sources(decisions))
    with open_optimize(cfg.out_dir / "optimize.nc") as opt:
        return record.day_data(cfg, DAYS[0], decisions, opt, stats)


def test_map_opens_on_the_flight(recorded):
    """The blueprint's zoom shows the whole flight (zone, tracks, ellipses) in the map view,
    not much more, and the grid spans exactly the framed extent (the viewer centres on it)."""
    cfg, paths = recorded
    data = first_day_data(cfg)
    rings, _ = ellipse_rings(data)
    frame = map_frame(data, rings)
    (zoom,) = blueprint_values(paths[0], "MapZoom:zoom")
    assert zoom[0] == pytest.approx(frame.zoom)
    (lat0, lat1), (lon0, lon1) = frame.visible()
    flight = np.vstack(
        [np.concatenate(rings[i]) for i in range(len(LEADS_H))]
        + [
            np.stack([data.lat_pred_deg.ravel(), data.lon_pred_deg.ravel()], axis=-1),
            np.array([[39.93, 9.70]]),
        ]
    )
    flight = flight[np.isfinite(flight).all(axis=1)]
    assert flight[:, 0].min() > lat0 and flight[:, 0].max() < lat1
    assert flight[:, 1].min() > lon0 and flight[:, 1].max() < lon1
    # and fills it: half a zoom level closer, the flight no longer fits
    (a0, a1), (b0, b1) = dataclasses.replace(frame, zoom=frame.zoom + 0.5).visible()
    inside = (flight[:, 0].min() > a0) & (flight[:, 0].max() < a1)
    assert not (inside & (flight[:, 1].min() > b0) & (flight[:, 1].max() < b1))
    lines = column(paths[0], "/map/grid", "GeoLineStrings:line_strings", True)[0]
    grid = np.vstack([np.array(line) for line in lines])
    np.testing.assert_allclose(grid.min(axis=0), [frame.lat_lim[0], frame.lon_lim[0]])
    np.testing.assert_allclose(grid.max(axis=0), [frame.lat_lim[1], frame.lon_lim[1]])
    labels = np.vstack(
        [
            np.array(s)
            for s in column(paths[0], "/map/labels", "GeoLineStrings:line_strings", True)[0]
        ]
    )
    assert labels[:, 0].min() >= frame.lat_lim[0] and labels[:, 1].max() <= frame.lon_lim[1]


def test_no_data_update_in_the_day_recording(recorded, tmp_path):
    """A no-data update: its row says so with its reason, no curve, its legend entry greyed."""
    cfg, _ = recorded
    data = first_day_data(cfg)
    nan = np.full(data.p_hat.shape[1], np.nan)
    data = dataclasses.replace(
        data,
        decision=np.array(["no-data", "board", "confirm"]),
        reason=np.array(["fc-30 run not disseminated before 03:00 UTC", "", ""]),
        usable=np.array([0.0, 1.0, 1.0]),
        p_opt=np.array([np.nan, *data.p_opt[1:]]),
        p_hat=np.vstack([nan, data.p_hat[1:]]),
        lat_pred_deg=np.vstack([np.full(ALT_M.size, np.nan), data.lat_pred_deg[1:]]),
        actual_success=np.array(["unknown", "pending", "success"]),
    )
    path = write_day_recording(data, tmp_path / "day.rrd")
    text = column(path, "/summary", "TextDocument:text", True)[0][0]
    row = next(line for line in text.splitlines() if line.startswith("| fc-30"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2:6] == ["**NO**", "-", "0.600", "**NO-DATA**"] and cells[-1] == "unknown"
    assert data.f_opt[0] > 0 and cells[6:8] == ["-", "-"]  # a fallback f_opt is no proposal
    assert "fc-30 no-data: fc-30 run not disseminated before 03:00 UTC" in text
    assert "/p_hat/curves/fc-30" not in entities(path)
    assert "/map/predicted/fc-30" not in entities(path)
    assert column(path, "/p_hat/legend", "Points2D:labels", True)[0][:3] == [
        "fc-30 no data",
        "fc-18",
        "fc-06",
    ]


def test_trajectory_drops_the_altitudes_it_did_not_reach(recorded):
    _, paths = recorded
    strips = column(paths[0], "/map/predicted/fc-30", "GeoLineStrings:line_strings", True)
    assert len(strips[0][0]) == ALT_M.size - 4
    strips = column(paths[0], "/space/predicted/fc-06", "LineStrips3D:strips", True)
    up_km = np.array(strips[0][0])[:, 2]
    np.testing.assert_allclose(up_km, ALT_M / 1e3)


def test_ellipses_follow_eq12(recorded):
    """Semi-axes 3.4393 sigma_e t_h / R (99.73 %), at h1, h2 and three more altitudes."""
    _, paths = recorded
    rings = column(paths[0], "/map/ellipses/fc-06", "GeoLineStrings:radii", True)
    assert rings  # styled
    outlines = column(paths[0], "/map/ellipses/fc-06", "GeoLineStrings:line_strings", True)[0]
    assert len(outlines) == 5  # 5, 10, 15 km, h1 = 19 km, h2 = 21 km
    ring = np.array(outlines[3])  # h1 = 19 km
    t_h = 19000.0 / 5.0
    half_lat_deg = np.ptp(ring[:, 0]) / 2
    assert half_lat_deg == pytest.approx(np.rad2deg(3.4393 * STD_NORTH * t_h / R_EARTH_M), rel=1e-3)
    rings_3d = column(paths[0], "/space/ellipses/fc-06", "LineStrips3D:strips", True)[0]
    np.testing.assert_allclose([r[0][2] for r in rings_3d], [5, 10, 15, 19, 21])
    # Eq. 12 uses R_e at the predicted latitude; the local frame is scaled at the base's
    lat_pred = 39.93 + 0.3 * 19000.0 / ALT_M[-1] + 0.02
    scale = np.cos(np.radians(lat_pred)) / np.cos(np.radians(39.93))
    east_km = np.ptp(np.array(rings_3d[3])[:, 0]) / 2
    assert east_km == pytest.approx(3.4393 * STD_EAST * t_h / 1e3 / scale, rel=1e-4)


def states(path: Path, entity: str) -> list:
    """(day, state) of a lane, the clears between the days' blocks left out."""
    out = []
    for c in RrdReader(path).stream().filter(content=entity, is_static=False).to_chunks():
        batch = c.to_record_batch().to_pylist()
        out += [(r["day"], r["StateChange:state"]) for r in batch]
    return sorted((d, s[0]) for d, s in out if s)


def test_campaign_timeline_and_brier(recorded):
    _, paths = recorded
    camp = paths[-1]
    days = set()
    for lead in LEADS_H:
        assert rows(camp, f"/p_opt/fc-{lead:02d}") == len(DAYS)
        days |= set(column(camp, f"/p_opt/fc-{lead:02d}", "day"))
        # one block a day: the state at launch, cleared BLOCK later
        assert rows(camp, f"/decision/fc-{lead:02d}") == 2 * len(DAYS)
    assert len(days) == len(DAYS)
    assert [s for _, s in states(camp, "/outcome/fc-06")] == ["success", "failure", "success"]
    assert rows(camp, "/decisions") == len(DAYS) * len(LEADS_H)
    brier = [v[0] for v in column(camp, "/brier/fc-06", "Scalars:scalars")]
    p = np.array([p_hat_curve(i, 2).max() for i in range(3)])
    o = np.array([1.0, 0.0, 1.0])
    np.testing.assert_allclose(brier, np.cumsum((p - o) ** 2) / np.arange(1, 4))


def test_campaign_views_open_on_the_whole_campaign(recorded):
    """Every time axis of the blueprint spans the first launch to past the last day's block."""
    _, paths = recorded
    ranges = blueprint_values(paths[-1], "TimeAxis:view_range")
    assert len(ranges) == 4  # two lane views, two plots
    first = np.datetime64(f"{DAYS[0]}T06:00", "ns").astype(np.int64)
    last = (np.datetime64(f"{DAYS[-1]}T06:00", "ns") + BLOCK).astype(np.int64)
    for (r,) in ranges:  # absolute times [ns]
        assert r["start"] < first and r["end"] > last
    start, end = campaign_range(np.array([np.datetime64("2007-01-15T06:00", "ns")] * 2))
    assert end - start > np.timedelta64(1, "D")  # one day is still a range, not a point


def campaign_with_gaps() -> CampaignData:
    """Three days, two leads: a no-data update, unknown and pending outcomes."""
    days = np.datetime64("2007-01-15T06:00", "ns") + np.arange(3) * np.timedelta64(1, "D")
    return CampaignData(
        days=days,
        leads_h=np.array([30, 6]),
        p_opt=np.array([[0.7, 0.9], [np.nan, 0.2], [0.4, 0.6]]),
        threshold=np.full((3, 2), 0.5),
        decision=np.array([["confirm", "confirm"], ["no-data", "stop"], ["board", "confirm"]]),
        reason=np.array([["", ""], ["fc-30 run missing from the archive", ""], ["", ""]]),
        actual_success=np.array(
            [["success", "failure"], ["unknown", "unknown"], ["pending", "pending"]]
        ),
        post_flight=pd.DataFrame(
            {"update": ["last"], "decision": ["confirm"], "match_rate": [0.5], "synthetic": [1]}
        ),
        synthetic=False,
    )


def test_no_data_and_unknown_outcomes_in_the_campaign(tmp_path):
    data = campaign_with_gaps()
    path = write_campaign_recording(data, tmp_path / "campaign.rrd")
    lane = states(path, "/decision/fc-30")
    assert [s for _, s in lane] == ["confirm", "no-data", "board"]
    assert np.datetime64(lane[1][0], "ns") == data.days[1]
    assert [s for _, s in states(path, "/outcome/fc-06")] == ["failure", "unknown", "pending"]
    # the no-data day leaves a gap in P_opt (NaN breaks the line) and is logged with why
    p_opt = [v[0] for v in column(path, "/p_opt/fc-30", "Scalars:scalars")]
    assert np.isnan(p_opt[1]) and p_opt[0] == 0.7
    log = column(path, "/decisions", "TextLog:text")
    assert "fc-30: no-data  P_opt=- threshold=0.500  outcome=unknown  (fc-30 run missing" in (
        " ".join(t[0] for t in log)
    )
    summary = column(path, "/summary", "TextDocument:text", True)[0][0]
    assert "2007-01-16 fc-30: fc-30 run missing from the archive" in summary
    assert "| fc-30 | 0.500 | 1 | 1 | 0 | 1 | 1 | 0 | 1 | 1 |" in summary
    assert "real data" in summary and "SYNTHETIC" not in summary
    # Brier on known outcomes only: fc-06 has one (day 1, failure, P_opt 0.9)
    brier = [v[0] for v in column(path, "/brier/fc-06", "Scalars:scalars")]
    np.testing.assert_allclose(brier, [0.81, 0.81, 0.81])


def test_running_brier_score_skips_unknown_outcomes():
    p = np.array([[0.8, 0.1], [0.6, np.nan], [0.3, 0.2]])
    o = np.array([[1.0, 0.0], [np.nan, 1.0], [0.0, 0.0]])
    bs = running_brier_score(p, o)
    np.testing.assert_allclose(bs[:, 0], [0.04, 0.04, (0.04 + 0.09) / 2])
    np.testing.assert_allclose(bs[:, 1], [0.01, 0.01, (0.01 + 0.04) / 2])
    assert np.isnan(running_brier_score([np.nan], [1.0])[0])


def test_same_inputs_same_content(recorded, tmp_path):
    cfg, paths = recorded
    # record the same outputs into a second folder and compare content (not bytes: rerun
    # gives every chunk a fresh id)
    out2 = tmp_path / "out"
    out2.mkdir()
    for name in ("decisions.csv", "optimize.nc", "error_stats.nc", "campaign.csv"):
        (out2 / name).write_bytes((cfg.out_dir / name).read_bytes())
    paths2 = record.run(cfg.with_out(out2), Reporter(-1))
    for a, b in zip(paths, paths2, strict=True):
        assert recording_content(a) == recording_content(b)
    assert (
        RrdReader(paths[0]).recordings()[0].recording_id
        == RrdReader(paths2[0]).recordings()[0].recording_id
    )


def test_one_day_only(recorded, tmp_path):
    cfg, _ = recorded
    out2 = tmp_path / "out"
    out2.mkdir()
    for name in ("decisions.csv", "optimize.nc", "error_stats.nc", "campaign.csv"):
        (out2 / name).write_bytes((cfg.out_dir / name).read_bytes())
    paths = record.run(cfg.with_out(out2), Reporter(-1), day=DAYS[2])
    assert [p.name for p in paths] == [f"{DAYS[2].isoformat()}.rrd", "campaign.rrd"]
    with pytest.raises(InputError, match="2007-03-01 has no decisions"):
        record.run(cfg.with_out(out2), Reporter(-1), day=dt.date(2007, 3, 1))


def test_missing_trajectory_variable_is_a_data_error(recorded, tmp_path):
    cfg, _ = recorded
    out2 = tmp_path / "out"
    out2.mkdir()
    for name in ("decisions.csv", "error_stats.nc", "campaign.csv"):
        (out2 / name).write_bytes((cfg.out_dir / name).read_bytes())
    with xr.open_dataset(cfg.out_dir / "optimize.nc") as ds:
        ds.drop_vars("lat_pred").to_netcdf(out2 / "optimize.nc")
    with pytest.raises(DataError, match="optimize.nc: variable lat_pred"):
        record.run(cfg.with_out(out2), Reporter(-1))


def test_not_synthetic_is_labelled_real(tmp_path):
    cfg = load_config(write_outputs(tmp_path, synthetic=False))
    paths = record.run(cfg, Reporter(-1), day=DAYS[0])
    text = column(paths[0], "/summary", "TextDocument:text", True)[0][0]
    assert "SYNTHETIC" not in text and "real data" in text


def test_outcome_words_of_decisions():
    """actual_success: the contract's words, the older booleans, empty cells (io.products)."""
    labels = outcome_text(pd.Series([True, "False", "pending", "unknown", None, "1"]))
    assert labels.tolist() == ["success", "failure", "pending", "unknown", "", "success"]


def test_rrd_verify_passes(recorded, tmp_path):
    _, paths = recorded
    verify_recordings(paths, tmp_path / "home")


def test_day_missing_from_optimize_is_a_data_error(recorded, tmp_path):
    cfg, _ = recorded
    out2 = tmp_path / "out"
    out2.mkdir()
    for name in ("decisions.csv", "error_stats.nc", "campaign.csv"):
        (out2 / name).write_bytes((cfg.out_dir / name).read_bytes())
    with xr.open_dataset(cfg.out_dir / "optimize.nc") as ds:
        ds.isel(day=[0, 1]).to_netcdf(out2 / "optimize.nc")
    with pytest.raises(DataError, match="day 2007-01-17 .* missing; rerun optimize"):
        record.run(cfg.with_out(out2), Reporter(-1))


def test_map_text_is_text_px_high_on_screen():
    """The strokes of a capital are TEXT_PX high in Web Mercator pixels at the frame's zoom,
    and as wide as the font draws them (latitudes scaled by cos(lat), Mercator conformal)."""
    frame = fit_map([39.0, 40.5], [9.0, 11.5], (770.0, 520.0))
    pts = np.concatenate(text_strokes("H", 40.0, 10.0, frame))
    px_per_rad = TILE_PX * 2.0**frame.zoom / (2 * np.pi)
    merc = np.log(np.tan(np.pi / 4 + np.radians(pts[:, 0]) / 2))
    height_px = np.ptp(merc) * px_per_rad
    width_px = np.ptp(np.radians(pts[:, 1])) * px_per_rad
    assert height_px == pytest.approx(TEXT_PX, rel=0.01)
    font = HersheyFonts()
    font.load_default_font("futural")
    font = np.concatenate([np.array(s) for s in font.strokes_for_text("H")])
    assert width_px / height_px == pytest.approx(np.ptp(font[:, 0]) / np.ptp(font[:, 1]), rel=0.01)


def test_day_says_which_update_the_board_acts_on(recorded):
    """The fixture's fc-06 run is issued after the decision was due (usable False): the board
    acts on fc-18, the last usable update; its row is marked, the line above the table gives
    its run and issue time from decisions.csv, fc-06 reads NO, and the actual trajectory is
    the one flown at fc-18's f_opt (its lat is fc-18's prediction + 0.05 deg here)."""
    cfg, paths = recorded
    text = column(paths[0], "/summary", "TextDocument:text", True)[0][0]
    decision = decision_text(str(first_day_data(cfg).decision[1]))
    assert (
        f"▶ **The board acts on fc-18: {decision}** (run 2007-01-14 12 UTC, issued "
        "2007-01-14 18:00 UTC; the last update usable before the decision due 2007-01-15 "
        "03:00 UTC)"
    ) in text
    table = {
        cells[0]: cells
        for line in text.splitlines()
        if line.startswith("| ")
        for cells in [[c.strip() for c in line.strip("|").split("|")]]
    }
    assert table["**▶ fc-18**"][1:3] == ["01-14 18:00", "yes"]
    assert table["fc-06"][2] == "**NO**" and table["fc-30"][2] == "yes"
    actual = np.array(column(paths[0], "/map/actual", "GeoLineStrings:line_strings", True)[0][0])
    np.testing.assert_allclose(
        actual[0],
        [39.93 + 0.3 * ALT_M[0] / ALT_M[-1] + 0.01 + 0.05, 9.75 + 1.5 * ALT_M[0] / ALT_M[-1]],
    )


def test_day_without_a_usable_update_says_so(recorded, tmp_path):
    cfg, _ = recorded
    data = dataclasses.replace(first_day_data(cfg), acting=-1, usable=np.zeros(len(LEADS_H)))
    text = column(
        write_day_recording(data, tmp_path / "d.rrd"), "/summary", "TextDocument:text", True
    )[0][0]
    assert "No update was usable before the decision due 2007-01-15 03:00 UTC" in text
    assert "▶" not in text


def test_usable_flags_read_the_csv_as_written():
    df = pd.DataFrame({"usable": [True, False, "True", "false", np.nan]})
    np.testing.assert_array_equal(usable_flags(df), [True, False, True, False, False])
    assert usable_flags(pd.DataFrame({"x": [1]})) is None


def test_campaign_lane_of_the_update_the_board_acts_on(recorded, tmp_path):
    """The last_usable lane holds, per day, the decision and outcome of the acting update
    (fc-18 in the fixture, whose fc-06 is never usable); a day without one has no block."""
    _, paths = recorded
    assert states(paths[-1], "/decision/last_usable") == states(paths[-1], "/decision/fc-18")
    assert states(paths[-1], "/outcome/last_usable") == states(paths[-1], "/outcome/fc-18")
    data = dataclasses.replace(campaign_with_gaps(), acting=np.array([1, 0, -1]))
    path = write_campaign_recording(data, tmp_path / "campaign.rrd")
    assert [s for _, s in states(path, "/decision/last_usable")] == ["confirm", "no-data"]
    summary = column(path, "/summary", "TextDocument:text", True)[0][0]
    assert "| last_usable | - | 1 | 0 | 0 | 1 | 0 | 1 | 1 | 0 |" in summary


def season_dataset() -> xr.Dataset:
    """A two-source season summary whose std and position errors grow with altitude."""
    alt = np.arange(1, 41) * 500.0
    grow = alt / alt[-1]
    two = ("source", "altitude")
    fields = {
        "n": (two, np.tile(np.where(alt > 15000, 6, 7), (2, 1))),
        "n_cut": (two, np.tile(np.where(alt > 15000, 1, 0), (2, 1))),
        "e_east_std": (two, np.stack([1.1 * grow, 6.3 * grow])),
        "e_north_std": (two, np.stack([0.5 * grow, 2.0 * grow])),
        "e_east_bias": (two, np.stack([0.2 * grow, -2.7 * grow])),
        "e_north_bias": (two, np.stack([0.1 * grow, 1.3 * grow])),
        "dx_east_std_m": (two, np.stack([2e3 * grow, 23.4e3 * grow])),
        "dx_north_std_m": (two, np.stack([1e3 * grow, 9e3 * grow])),
        "dx_east_bias_m": (two, np.stack([0.3e3 * grow, -11.2e3 * grow])),
        "dx_north_bias_m": (two, np.stack([0.1e3 * grow, 4e3 * grow])),
        "inside_share": (
            ("source", "altitude", "level"),
            np.broadcast_to([0.4, 0.8, 0.95], (2, alt.size, 3)).copy(),
        ),
    }
    return xr.Dataset(
        fields,
        coords={"source": ["analysis", "fc-66"], "altitude": alt, "level": [0.5, 0.9, 0.9973]},
        attrs={"soundings": 7},
    )


def test_season_recording_opens_on_every_curve(tmp_path):
    """Each profile plot's x range holds its curves (round limits at or above the largest
    value on the ticks: 6.3 m/s -> 7.5, 23.4 km -> 30, bias +-11.2 km -> +-15, 7 -> 7.5), the view
    bounds hold the frame, and nothing sits on a timeline (no time panel, no '#12 000')."""
    ds = season_dataset()
    path = record_season(ds, tmp_path / "verify-season.rrd")
    panels = {p.entity: p for p in season_panels(ds)}
    assert panels["velocity_std"].x_lim == (0.0, 7.5)
    assert panels["position_std"].x_lim == (0.0, 30.0)
    assert panels["position_bias"].x_lim == (-15.0, 15.0)
    assert panels["count"].x_lim == (0.0, 7.5)
    for name, panel in panels.items():
        frame = panel_frame(panel, 20.0)
        strips = column(path, f"/{name}/curves/fc-66", "LineStrips2D:strips", True)[0]
        x = np.concatenate([np.asarray(s)[:, 0] for s in strips])
        assert 0.0 <= x.min() and x.max() <= frame.width + 1e-9, name
        assert len(strips) == len(panel.widths)
    assert not [c for c in RrdReader(path).stream().to_chunks() if not c.is_static]
    bounds = blueprint_values(path, "VisualBounds2D:range")
    assert len(bounds) == 6


def test_hotair_view_looks_at_every_trajectory():
    """The 3-D eye looks at the centre of the nonlinear flights, the linear solutions (stored
    relative to the target, so shifted back by it) and the target, in km: x 0..4, y 0..2,
    z 12..14.5 (the linear one 500 m higher) -> (2, 1, 13.25), from 1.1 extents away."""
    target = np.array([1000.0, 2000.0, 13000.0])
    flown = np.array([[0.0, 0.0, 12000.0], [4000.0, 2000.0, 14000.0]])
    pad = np.zeros((2, 3))
    run = SimpleNamespace(
        problem=SimpleNamespace(target_xyz_m=target),
        flight=SimpleNamespace(states=np.hstack([flown, pad])),
        solution=SimpleNamespace(states=np.hstack([flown - target + [0.0, 0.0, 500.0], pad])),
    )
    eye = eye_controls(SimpleNamespace(runs=[run]))
    look = np.array(eye.look_target.as_arrow_array().to_pylist()[0])
    np.testing.assert_allclose(look, [2.0, 1.0, 13.25])
    position = np.array(eye.position.as_arrow_array().to_pylist()[0])
    extent = np.linalg.norm([4.0, 2.0, 2.5])
    np.testing.assert_allclose(np.linalg.norm(position - look), 1.1 * extent, rtol=1e-6)
    assert position[2] > look[2]  # from above
