"""Config loader: unknown keys, wrong types and impossible values give one line naming the key."""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

import pytest

from pipeline.config import load_config
from pipeline.days import altitude_grid, campaign_days, history_days, source_names
from pipeline.errors import ConfigError

from .conftest import ROOT, config_toml

BASE = config_toml(
    schedule={
        "launch_hour_utc": None,  # defaults are tested below
        "sounding_lead_h": None,
        "forecast_leads_h": [66, 54, 42, 30, 18, 6],
        "history_start": "2004-12-01",
        "season_months": [12, 1],
        "campaign_end": "2007-01-20",
    }
)


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def replace(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def test_valid_config_loads_with_defaults(tmp_path):
    cfg = load_config(write(tmp_path, BASE))
    assert cfg.site.lat == pytest.approx(39.93)
    assert cfg.schedule.launch_hour_utc == 6
    assert cfg.schedule.sounding_lead_h == 6
    assert cfg.balloon.model == "steady"
    assert cfg.stats.altitude_step_m == 250.0
    assert cfg.compute.scheduler == "in-process"
    assert cfg.target.zones[0].lon_max == 11.6
    assert len(cfg.sha256) == 64
    assert cfg.resolve("x.nc") == tmp_path / "x.nc"


def test_days_and_grid(tmp_path):
    cfg = load_config(write(tmp_path, BASE))
    hist = history_days(cfg)
    assert len(hist) == 31 + 31
    assert str(hist[0]).startswith("2004-12-01T06:00")
    assert len(campaign_days(cfg)) == 6
    assert source_names(cfg.schedule)[:2] == ["sounding", "fc-66"]
    assert source_names(cfg.schedule)[-2:] == ["fc-06", "actual"]
    grid = altitude_grid(cfg.stats)
    assert grid[0] == 250.0 and grid[-1] == 25000.0 and len(grid) == 100


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        ("lat = 39.93", "lat = 95.0", r"site\.lat: expected a latitude in \[-90, 90\]"),
        (
            "free_lift_min = 0.06",
            "free_lift_min = 0.3",
            r"balloon\.free_lift_min: expected < free_lift_max",
        ),
        (
            "altitude_min_m = 19000.0",
            "altitude_min_m = 22000.0",
            r"target\.altitude_min_m: expected <= altitude_max_m",
        ),
        (
            "lat_min = 39.6, lat_max = 40.4",
            "lat_min = 40.6, lat_max = 40.4",
            r"target\.zones\[0\]\.lat_min: expected < lat_max",
        ),
        (
            "lon_min = 10.6, lon_max = 11.6",
            "lon_min = 10.6, lon_max = 10.6",
            r"target\.zones\[0\]\.lon_min: expected < lon_max",
        ),
        (
            "[66, 54, 42, 30, 18, 6]",
            "[66, 54, -6]",
            r"schedule\.forecast_leads_h\[2\]: expected a positive lead",
        ),
        (
            "history_end = 2005-01-31",
            "history_end = 2004-11-30",
            r"schedule\.history_end: expected on or after history_start",
        ),
        (
            "campaign_end = 2007-01-20",
            "campaign_end = 2007-01-10",
            r"schedule\.campaign_end: expected on or after campaign_start",
        ),
        (
            "payload_mass_kg = 3000.0",
            'payload_mass_kg = "heavy"',
            r"balloon\.payload_mass_kg: expected a number, got 'heavy'",
        ),
        (
            "payload_mass_kg = 3000.0",
            "payload_mass_kg = -1.0",
            r"balloon\.payload_mass_kg: expected > 0",
        ),
        (
            "reference_free_lift = 0.12",
            "reference_free_lift = 0.5",
            r"balloon\.reference_free_lift: expected within",
        ),
        (
            "[balloon]",
            '[balloon]\nmodel = "rocket"',
            r"balloon\.model: expected one of 'steady', 'thermal'",
        ),
        ("[balloon]", "[balloon]\ncolour = 1", r"balloon\.colour: unknown key"),
        ("[site]", "[sites]\n[site]", r"sites: unknown key"),
        (
            "history_start = 2004-12-01",
            'history_start = "first of December"',
            r"schedule\.history_start: expected a date",
        ),
        (
            "zones = [{ lat_min = 39.6",
            "zones = [{ lat_min = 39.8, lat_max = 40.0, lon_min = 10.8, lon_max = 11.0 },"
            " { lat_min = 39.6",
            r"target\.zones\[1\]: expected a rectangle not overlapping target\.zones\[0\]",
        ),
    ],
)
def test_bad_values_name_the_key(tmp_path, old, new, pattern):
    path = write(tmp_path, replace(BASE, old, new))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    assert re.search(pattern, msg), msg


def test_missing_key_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match=r"balloon\.drag_coefficient: missing"):
        load_config(write(tmp_path, replace(BASE, "drag_coefficient = 0.3\n", "")))
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, BASE + "\n[[[broken"))
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "absent.toml")


def test_bad_config_is_exit_2_with_one_line(tmp_path, cli):
    path = write(tmp_path, replace(BASE, "lat = 39.93", "lat = -91.0"))
    proc = cli("fit-stats", "--config", str(path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "site.lat" in lines[0] and "Traceback" not in proc.stderr


def test_shipped_configs_load():
    for path in sorted((ROOT / "configs").glob("*.toml")):
        if path.name == "das2003.toml":
            continue  # the hot-air planner's own schema (tests/hotair/test_hotair*.py)
        cfg = load_config(path)
        assert cfg.schedule.history_start < cfg.schedule.campaign_start
        assert isinstance(cfg.schedule.campaign_end, dt.date)
