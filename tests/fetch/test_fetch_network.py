"""One real day from each public archive (`pytest -m network`; skipped by default and in CI):
the fetched files must open through the readers and hold the site."""

from __future__ import annotations

import datetime as dt

import pytest

from pipeline.cli import main
from pipeline.fetch.cds import key_location
from pipeline.io.readers import check_region, open_analysis, open_forecast
from tests.conftest import tiny_config

pytestmark = pytest.mark.network

RECENT = dt.date.today() - dt.timedelta(days=2)  # data.ecmwf.int keeps the last few days


def _fetch(tmp_path, what, day, **fetch_keys):
    data = {
        "analysis": str(tmp_path / "d/analysis_*.nc"),
        "forecast": str(tmp_path / "d/forecast_*.nc"),
        "synthetic": False,
    }
    extra = {}
    if fetch_keys.get("forecast") == "ecmwf-open":  # its top level is 50 hPa (about 20.6 km)
        extra = {
            "stats": {"altitude_top_m": 20000.0},
            "target": {"altitude_min_m": 18000.0, "altitude_max_m": 19500.0},
        }
    cfg = tiny_config(tmp_path / "net.toml", data=data, fetch=fetch_keys, **extra)
    assert main(["fetch", "--config", str(cfg), "--what", what, "--day", str(day)]) == 0
    return tmp_path / "d"


def test_gfs_one_day(tmp_path):
    d = _fetch(tmp_path, "forecast", RECENT, forecast="gfs", analysis="none")
    check_region(open_forecast(str(d / "forecast_*.nc")), 39.93, 9.70, d)


def test_ecmwf_open_one_day(tmp_path):
    d = _fetch(tmp_path, "forecast", RECENT, forecast="ecmwf-open", analysis="none")
    check_region(open_forecast(str(d / "forecast_*.nc")), 39.93, 9.70, d)


def test_arco_one_day(tmp_path):
    pytest.importorskip("gcsfs")
    d = _fetch(tmp_path, "analysis", dt.date(2022, 1, 15), analysis="arco", forecast="none")
    check_region(open_analysis(str(d / "analysis_*.nc")), 39.93, 9.70, d)


def test_cds_one_day(tmp_path):
    if key_location() is None:
        pytest.skip("no CDS API key (~/.cdsapirc or CDSAPI_URL/CDSAPI_KEY)")
    d = _fetch(tmp_path, "analysis", dt.date(2022, 1, 15), analysis="cds", forecast="none")
    check_region(open_analysis(str(d / "analysis_*.nc")), 39.93, 9.70, d)
