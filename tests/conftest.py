"""Shared test fixtures and factories: the CLI runners (a subprocess, or in-process), the test
configs (a small valid one, and configs/tiny.toml on its committed world), the analytic-world
factory (canonical analyses and forecasts from functions u(t, z, lat, lon)), the rerun
recording check and the real sample files (skipped when absent). Test modules import their
helpers from here, not from each other."""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import io
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pipeline import cli as pipeline_cli
from pipeline.atmosphere.standard import geopotential_altitude_m, us76
from pipeline.atmosphere.wind_field import to_seconds
from pipeline.config import Balloon
from pipeline.constants import R_DRY_AIR_J_KG_K

ROOT = Path(__file__).resolve().parents[1]
REAL_SAMPLES = Path(os.environ.get("REAL_SAMPLES", ROOT.parent / "shared" / "real_samples"))
"""../shared/real_samples beside the checkout (``REAL_SAMPLES`` names it from a worktree)."""
TINY = ROOT / "configs" / "tiny.toml"
"""The tiny synthetic world's config; its files are committed in :data:`TINY_DATA`."""
TINY_DATA = ROOT / "data_samples" / "tiny"

# rerun writes analytics settings under $HOME: keep tests away from the user's home.
os.environ.setdefault("RERUN_ANALYTICS", "0")


@pytest.fixture(scope="session")
def real_samples() -> Path:
    """../shared/real_samples beside the checkout; the test is skipped where it is absent."""
    if not REAL_SAMPLES.is_dir():
        pytest.skip(f"real sample files not found at {REAL_SAMPLES} (a user's own clone)")
    return REAL_SAMPLES


def run_cli(
    *args: str, cwd: Path | None = None, env: dict | None = None, timeout: float = 600
) -> subprocess.CompletedProcess:
    """Run ``python -m pipeline ARGS`` and return the completed process (text output)."""
    full_env = {**os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "pipeline", *args],
        cwd=cwd or ROOT,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_main(*args: str) -> subprocess.CompletedProcess:
    """``balloon-pipeline ARGS`` in this process (:func:`pipeline.cli.main`): the same parsing,
    dispatch, one-line errors and exit status as :func:`run_cli`, without an interpreter start
    and its imports. For tests where the subprocess is not the point (kills, locks and signals
    need :func:`run_cli`)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = pipeline_cli.main(list(args))
        except SystemExit as exit_:  # argparse's usage errors
            code = exit_.code if isinstance(exit_.code, int) else 1
    return subprocess.CompletedProcess(
        ["balloon-pipeline", *args], code, out.getvalue(), err.getvalue()
    )


def run_forked(
    *args: str, log_dir: Path, cwd: Path | None = None, env: dict | None = None, timeout=600
) -> subprocess.CompletedProcess:
    """``balloon-pipeline ARGS`` in a process of its own forked from a forkserver that has
    imported the pipeline (:class:`tests.paused_cli.CliProcess`): the exit status, stdout and
    stderr of a real process, as :func:`run_cli` gives, without an interpreter start. Its
    output files go to ``log_dir``."""
    from tests.paused_cli import CliProcess

    proc = CliProcess(*args, log_dir=log_dir, env=env, cwd=cwd or ROOT)
    code = proc.wait(timeout)
    return subprocess.CompletedProcess(["balloon-pipeline", *args], code, proc.stdout, proc.stderr)


@pytest.fixture
def cli(tmp_path_factory):
    """The CLI in a process of its own, as a fixture: ``cli("build-db", "--config", path)``
    (:func:`run_forked`; :func:`run_cli` starts ``python -m pipeline`` itself)."""
    logs = tmp_path_factory.mktemp("cli")

    def run(*args: str, cwd: Path | None = None, env: dict | None = None, timeout=600):
        return run_forked(*args, log_dir=logs, cwd=cwd, env=env, timeout=timeout)

    return run


@pytest.fixture(scope="session")
def local_cluster():
    """A dask.distributed LocalCluster on 127.0.0.1 (two worker processes, one thread each),
    started once per xdist worker: the tests that use it share the xdist group
    "dask_cluster" (mark them with it), so it starts once per run."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", host="127.0.0.1"
    ) as cluster:
        yield cluster


def shared_folder(tmp_path_factory, name: str, build) -> Path:
    """A folder ``build(folder)`` fills once per test run: under the run's base temporary
    folder, which the pytest-xdist workers share, behind a file lock (one worker builds, the
    others wait for it and read). Tests must not write into it."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # basetemp is the worker's: share the run's
        base = base.parent
    folder = base / f"shared-{name}"
    done = folder / ".built"
    with open(base / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        if not done.exists():
            if folder.exists():  # a build that failed in another worker: start again
                import shutil

                shutil.rmtree(folder)
            folder.mkdir()
            build(folder)
            done.touch()
    return folder


VERIFY_CSV_COLUMNS = (
    "altitude_m",
    "t_s",
    "lat_pred",
    "lon_pred",
    "lat_obs",
    "lon_obs",
    "error_m",
    "path_m",
    "e_east",
    "e_north",
    "inside_ellipse",
)
"""The columns `verify-sounding` promises in OUT/verify/<stem>.csv (issue 9)."""


@pytest.fixture
def quick_backoff(monkeypatch):
    """Fetch retries wait 10 ms, not seconds."""
    monkeypatch.setattr("pipeline.fetch.download.BACKOFF_S", 0.01)


# ----------------------------------------------------------------------------- test configs

BASE_CONFIG: dict[str, dict] = {
    "site": {"name": "Test base", "lat": 39.93, "lon": 9.70},
    "schedule": {
        "launch_hour_utc": 6,
        "sounding_lead_h": 6,
        "forecast_leads_h": [30, 18, 6],
        "history_start": "2005-01-01",
        "history_end": "2005-01-31",
        "campaign_start": "2007-01-15",
        "campaign_end": "2007-01-17",
    },
    "data": {"analysis": "data/analysis_*.nc", "forecast": "data/forecast_*.nc"},
    "balloon": {
        "payload_mass_kg": 3000.0,
        "ballast_mass_kg": 300.0,
        "drag_coefficient": 0.3,
        "volume_max_m3": 400000.0,
        "reference_free_lift": 0.12,
        "free_lift_min": 0.06,
        "free_lift_max": 0.25,
    },
    "target": {
        "altitude_min_m": 19000.0,
        "altitude_max_m": 21000.0,
        "zones": [{"lat_min": 39.6, "lat_max": 40.4, "lon_min": 10.6, "lon_max": 11.6}],
    },
}
"""A small valid pipeline config: leads 30, 18, 6 h; January 2005 history; 3 campaign days."""

TEST_BALLOON = Balloon(**BASE_CONFIG["balloon"])
"""The balloon of BASE_CONFIG as the config dataclass, for kernel tests."""

_DATE_KEYS = {"history_start", "history_end", "campaign_start", "campaign_end"}


def _toml_value(key: str, value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(k, v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(key, v) for v in value) + "]"
    if isinstance(value, str) and key not in _DATE_KEYS:
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(value)  # numbers, and dates as TOML local dates


def config_toml(**sections: dict) -> str:
    """TOML text of BASE_CONFIG with each given section's keys updated (None drops a key)."""
    merged = {name: dict(table) for name, table in BASE_CONFIG.items()}
    for name, table in sections.items():
        merged.setdefault(name, {}).update(table)
    lines = []
    for name, table in merged.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {_toml_value(k, v)}" for k, v in table.items() if v is not None]
        lines.append("")
    return "\n".join(lines)


def write_config(path: Path, **sections: dict) -> Path:
    """Write :func:`config_toml` to ``path`` (a file name; parents are created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(config_toml(**sections))
    return path


def tiny_config(path: Path, **sections: dict) -> Path:
    """configs/tiny.toml with absolute data paths, the output in ``path.parent / "out"`` and
    each given section's keys replaced, written to ``path``."""
    table = tomllib.loads(TINY.read_text())
    table["data"] = {
        "analysis": str(TINY_DATA / "analysis_*.nc"),
        "forecast": str(TINY_DATA / "forecast_*.nc"),
        "synthetic": True,
    }
    table["output"] = {"dir": str(path.parent / "out")}
    for name, keys in sections.items():
        table.setdefault(name, {}).update(keys)
    lines = []
    for name, keys in table.items():
        lines.append(f"[{name}]")
        lines += [
            f"{k} = {_toml_value(k, str(v) if isinstance(v, dt.date) else v)}"
            for k, v in keys.items()
        ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


# ----------------------------------------------------------------------------- analytic worlds

LEVELS_PA = np.array(
    [
        105000,
        100000,
        92500,
        85000,
        70000,
        50000,
        40000,
        30000,
        25000,
        20000,
        15000,
        10000,
        7000,
        5000,
        3000,
        2000,
    ],
    dtype=np.float64,
)
"""Test levels, bottom to top; 1050 hPa (about -330 m) keeps sea level above the lowest."""

T0 = np.datetime64("2005-01-10T00", "ns")


def level_altitudes_m(levels_pa=LEVELS_PA) -> np.ndarray:
    """Geometric altitude of pressure levels in the US76 atmosphere [m] (below sea level:
    isothermal at 288.15 K)."""
    z = np.linspace(0.0, 40000.0, 40001)
    above = np.interp(-np.log(levels_pa), -np.log(us76(z)[1]), z)
    below = -R_DRY_AIR_J_KG_K * 288.15 / 9.80665 * np.log(levels_pa / 101325.0)
    return np.where(levels_pa > 101325.0, below, above)


def analysis_world(
    u_fn,
    v_fn,
    times=None,
    lat=None,
    lon=None,
    levels_pa=LEVELS_PA,
    height_fn=None,
    temperature_fn=None,
) -> xr.Dataset:
    """Canonical analysis with u = u_fn(t_s, z_m, lat, lon), v likewise (SI, degrees).

    Level heights are the US76 ones (plus ``height_fn(t_s, lat, lon, z)`` if given), stored as
    geopotential height; temperature US76 at the level's height unless ``temperature_fn``.
    """
    times = T0 + np.arange(12) * np.timedelta64(1, "h") if times is None else times
    lat = np.arange(36.0, 44.01, 0.5) if lat is None else lat
    lon = np.arange(5.0, 15.01, 0.5) if lon is None else lon
    t_s, z, la, lo = np.meshgrid(
        to_seconds(times), level_altitudes_m(levels_pa), lat, lon, indexing="ij"
    )
    if height_fn is not None:
        z = z + height_fn(t_s, la, lo, z)
    temp = us76(z)[0] if temperature_fn is None else temperature_fn(z)
    dims = ("time", "level", "lat", "lon")
    return xr.Dataset(
        {
            "u": (dims, np.broadcast_to(u_fn(t_s, z, la, lo), z.shape).astype(np.float32)),
            "v": (dims, np.broadcast_to(v_fn(t_s, z, la, lo), z.shape).astype(np.float32)),
            "t": (dims, np.broadcast_to(temp, z.shape).astype(np.float32)),
            "zg": (dims, geopotential_altitude_m(z).astype(np.float32)),
        },
        coords={"time": times, "level": levels_pa, "lat": lat, "lon": lon},
    )


def perfect_forecast(analysis: xr.Dataset, inits, steps_h) -> xr.Dataset:
    """Canonical forecast holding the analysis values at each valid time (init + step)."""
    inits = np.asarray(inits, dtype="datetime64[ns]")
    steps = np.asarray(steps_h, dtype=np.int64) * np.timedelta64(1, "h")
    valid = inits[:, None] + steps[None, :]
    parts = analysis.sel(time=valid.ravel())
    out = {}
    for k in ("u", "v", "t", "zg"):
        a = parts[k].values.reshape(valid.shape + parts[k].shape[1:])
        out[k] = (("init", "step", "level", "lat", "lon"), a)
    return xr.Dataset(
        out,
        coords={
            "init": inits,
            "step": steps,
            "level": analysis.level,
            "lat": analysis.lat,
            "lon": analysis.lon,
        },
    )


# ----------------------------------------------------------------------------- recordings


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


def assert_same_trajectories(got_out: Path, want_out: Path, shift, atol_deg: float) -> None:
    """trajectories.nc under ``got_out`` equals the one under ``want_out``: the same six days
    moved by ``shift`` (timedelta64), lat and lon within ``atol_deg``."""
    with (
        xr.open_dataset(got_out / "trajectories.nc") as got,
        xr.open_dataset(want_out / "trajectories.nc") as want,
    ):
        assert got.sizes == want.sizes and got.sizes["day"] == 6
        np.testing.assert_array_equal(got["day"].values, want["day"].values + shift)
        for name in ("lat", "lon"):
            np.testing.assert_allclose(got[name].values, want[name].values, atol=atol_deg, rtol=0)
