"""`record`: day and campaign recordings read back and checked against their inputs (issue 7).

The stage outputs are built here directly with the DESIGN 4.4 names, so these tests do not
depend on the other stages; the end-to-end checks are in test_nightly.py / test_run_all.py.
"""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from rerun.chunk import RrdReader

from pipeline.config import load_config
from pipeline.constants import R_EARTH_M
from pipeline.errors import DataError, InputError
from pipeline.recording.campaign import running_brier_score
from pipeline.recording.common import recording_content
from pipeline.recording.day import FREE_LIFT_TIMELINE, free_lift_index
from pipeline.report import Reporter
from pipeline.stages import record
from tests.conftest import config_toml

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


def column(path: Path, entity: str, name: str, static: bool = False) -> list:
    out = []
    for c in RrdReader(path).stream().filter(content=entity, is_static=static).to_chunks():
        batch = c.to_record_batch()
        if name in batch.schema.names:
            out += batch.column(name).to_pylist()
    return out


def test_one_recording_per_day_and_the_campaign(recorded):
    cfg, paths = recorded
    names = sorted(p.name for p in paths)
    assert names == sorted([f"{d.isoformat()}.rrd" for d in DAYS] + ["campaign.rrd"])
    assert all(p.parent == cfg.out_dir / "recordings" and p.stat().st_size > 0 for p in paths)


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
        assert rows(day, f"/p_hat/fc-{lead:02d}") == FREE_LIFT.size
    assert rows(day, "/decisions") == len(LEADS_H)
    text = column(day, "/decisions", "TextLog:text")
    assert [t[0].split(":")[0] for t in text] == [f"fc-{x:02d}" for x in LEADS_H]
    assert {"/map/base", "/map/zones", "/space/zone", "/summary", "/info/data"} <= ents


def test_p_hat_values_and_marks(recorded):
    _, paths = recorded
    day = paths[1]  # second day
    values = [v[0] for v in column(day, "/p_hat/fc-18", "Scalars:scalars")]
    np.testing.assert_allclose(values, p_hat_curve(1, 1))
    assert column(day, "/p_hat/fc-18", FREE_LIFT_TIMELINE) == free_lift_index(FREE_LIFT).tolist()
    # f_opt at P_opt, f_bar_min and f_bar_max at p0; fc-30 has no f_bar_max (NaN) -> 2 marks
    marks = [v[0] for v in column(day, "/p_hat/marks/fc-18", "Scalars:scalars")]
    np.testing.assert_allclose(sorted(marks), sorted([0.5, p_hat_curve(1, 1).max(), 0.5]))
    assert rows(day, "/p_hat/marks/fc-30") == 2
    f_opt = FREE_LIFT[p_hat_curve(1, 1).argmax()]
    assert round(f_opt * 1e4) in column(day, "/p_hat/marks/fc-18", FREE_LIFT_TIMELINE)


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


def test_campaign_timeline_and_brier(recorded):
    _, paths = recorded
    camp = paths[-1]
    days = set()
    for lead in LEADS_H:
        assert rows(camp, f"/p_opt/fc-{lead:02d}") == len(DAYS)
        days |= set(column(camp, f"/p_opt/fc-{lead:02d}", "day"))
    assert len(days) == len(DAYS)
    assert rows(camp, "/decisions") == len(DAYS) * len(LEADS_H)
    brier = [v[0] for v in column(camp, "/brier/fc-06", "Scalars:scalars")]
    p = np.array([p_hat_curve(i, 2).max() for i in range(3)])
    o = np.array([1.0, 0.0, 1.0])
    np.testing.assert_allclose(brier, np.cumsum((p - o) ** 2) / np.arange(1, 4))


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


def test_not_synthetic_has_no_banner(tmp_path):
    cfg = load_config(write_outputs(tmp_path, synthetic=False))
    paths = record.run(cfg, Reporter(-1), day=DAYS[0])
    assert "/info/data" not in entities(paths[0])
    assert "SYNTHETIC" not in column(paths[0], "/summary", "TextDocument:text", True)[0][0]


def rerun_cli(*args: str, home: Path) -> subprocess.CompletedProcess:
    """The rerun CLI of this venv with HOME in a scratch folder (analytics settings there)."""
    exe = Path(sys.executable).with_name("rerun")
    env = {**os.environ, "HOME": str(home)}
    return subprocess.run([str(exe), *args], env=env, capture_output=True, text=True, timeout=120)


def verify_recordings(paths, home: Path) -> None:
    """`rerun analytics disable`, then `rerun rrd verify` on every path (exit 0)."""
    rerun_cli("analytics", "disable", home=home)
    done = rerun_cli("rrd", "verify", *map(str, paths), home=home)
    assert done.returncode == 0, done.stderr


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
