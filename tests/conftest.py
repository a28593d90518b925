"""Shared test fixtures: the real sample files (skipped when absent) and the CLI runner."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import cli as pipeline_cli
from pipeline.config import Balloon

ROOT = Path(__file__).resolve().parents[1]
REAL_SAMPLES = ROOT.parent / "shared" / "real_samples"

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


@pytest.fixture
def cli():
    """The CLI runner as a fixture: ``cli("build-db", "--config", path)``."""
    return run_cli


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
