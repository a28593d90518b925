"""`inspect`: what the readers make of each file; bad files give one line and exit 2."""

from __future__ import annotations

import re

import pytest

from pipeline.errors import DataError
from pipeline.io import inspect
from pipeline.io.writers import write_era5_analysis, write_forecast
from pipeline.report import Reporter
from tests.conftest import ROOT, run_main
from tests.io.test_writers import canonical_analysis, canonical_forecast

# the module's fixtures build one world: its tests stay on one xdist worker (make test)
pytestmark = pytest.mark.xdist_group("inspect")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("inspect")
    analysis = write_era5_analysis(canonical_analysis(), folder / "era5.nc", lon_0_360=True)
    forecast = write_forecast(
        canonical_forecast().assign_attrs(synthetic=0), folder / "fc.nc", style="cfgrib"
    )
    (folder / "notes.nc").write_text("not data\n")
    return {"analysis": analysis, "forecast": forecast, "bad": folder / "notes.nc"}


def config_with_site(tmp_path, lat, lon):
    text = (ROOT / "configs" / "default.toml").read_text()
    text = re.sub(r"(?m)^lat = .*$", f"lat = {lat}", text, count=1)
    text = re.sub(r"(?m)^lon = .*$", f"lon = {lon}", text, count=1)
    path = tmp_path / "site.toml"
    path.write_text(text)
    return path


def test_describes_analysis_and_forecast(files, capsys):
    assert inspect.run([str(files["analysis"]), str(files["forecast"])], Reporter()) == []
    out = capsys.readouterr().out
    assert f"{files['analysis']}: analysis SYNTHETIC" in out
    assert "generating parameters: " in out and "seed=0" in out
    assert "u [m s-1] from 'u' [m s**-1]" in out and "zg [m] from 'z' [m**2 s**-2]" in out
    assert "levels [hPa]: 6 (1000, 850, 500, 250, 100, 30)" in out
    assert "region: lat 40..43.5 step 0.5 (8), lon -4..3.5 step 0.5 (16)" in out
    assert "times: 4, 2024-03-01T00:00 .. 2024-03-01T18:00, every 6 h" in out
    assert f"{files['forecast']}: forecast\n" in out
    assert "init times: 4, 2024-03-01T00:00 .. 2024-03-01T18:00, every 6 h" in out
    assert "steps [h]: 3 (0, 6, 12)" in out


def test_region_check_with_config(files, tmp_path, capsys):
    inspect.run(
        [str(files["analysis"])], Reporter(), config_path=str(config_with_site(tmp_path, 41.0, 2.0))
    )
    assert "launch base Arbatax (synthetic world) (41, 2): inside the region" in (
        capsys.readouterr().out
    )
    with pytest.raises(
        DataError,
        match=r"era5\.nc: region lat 40\.\.43\.5, lon -4\.\.3\.5 "
        r"does not contain the launch base \(lat 39\.93",
    ):
        inspect.run(
            [str(files["analysis"])],
            Reporter(),
            config_path=str(config_with_site(tmp_path, 39.93, 9.7)),
        )


def test_cli_good_file_exit_0(files):
    proc = run_main("inspect", str(files["forecast"]))
    assert proc.returncode == 0, proc.stderr
    assert "forecast" in proc.stdout


def test_cli_bad_file_exit_2_one_line(files):
    proc = run_main("inspect", str(files["bad"]))
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(
        f"error: {files['bad']}: not a file of a kind read here "
        "(neither netCDF (CDF/HDF5 header) nor GRIB); the readers read gridded analyses"
    )
    assert "University of Wyoming TEXT:LIST" in line and "BUFR" in line


def test_cli_several_files_describes_good_lists_bad(files, tmp_path):
    missing_glob = str(tmp_path / "nothing_*.nc")
    proc = run_main("inspect", str(files["analysis"]), str(files["bad"]), missing_glob)
    assert proc.returncode == 2
    assert "analysis SYNTHETIC" in proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert lines[0] == f"error: {missing_glob}: no files match this glob"
    assert lines[1].startswith(f"error: {files['bad']}: not a file of a kind read here")
    assert lines[-1] == "error: inspect: 2 of 3 inputs are not usable (errors above)"


def test_cli_region_outside_launch_base_exit_2(files, tmp_path):
    cfg = config_with_site(tmp_path, 60.0, 2.0)
    proc = run_main("inspect", str(files["analysis"]), "--config", str(cfg))
    assert proc.returncode == 2
    assert "does not contain the launch base (lat 60, lon 2)" in proc.stderr


def test_real_samples(real_samples, capsys):
    with pytest.raises(DataError, match=r"2 of 6 inputs are not usable"):
        inspect.run(sorted(str(p) for p in real_samples.glob("[eg]*/*")), Reporter())
    captured = capsys.readouterr()
    assert "met-accf-pl.nc: analysis" in captured.out
    assert "GFS_test.nc: analysis" in captured.out
    assert "pl_regular_ll.grib: forecast" in captured.out
    assert "tuv_pl.nc: missing variable zg" in captured.err  # t, u, v only
