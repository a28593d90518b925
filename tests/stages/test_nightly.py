"""`nightly`: the default day, the output lock, idempotence and interruption (issue 7).

Unit tests of the lock and the default day run alone; the end-to-end tests run the real
command on the tiny world (configs/tiny.toml).
"""

from __future__ import annotations

import datetime as dt
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from rerun.chunk import RrdReader

from pipeline.config import load_config
from pipeline.errors import InputError
from pipeline.lock import LOCK_NAME, LockBusyError, output_lock
from pipeline.recording.common import recording_content
from pipeline.report import Reporter
from pipeline.stages.nightly import covered_days, remove_temporaries
from tests.conftest import TINY, TINY_DATA, config_toml, run_main, shared_folder, tiny_config
from tests.paused_cli import CliProcess

STEPS = ("build-db", "fit-stats", "indices", "optimize", "decide", "record", "verify-decisions")
CONFIG = config_toml(data={"analysis": "a_*.nc", "forecast": "f_*.nc"})


class Collect:
    """A stand-in stream for Reporter that keeps the lines."""

    def __init__(self):
        self.lines: list[str] = []

    def write(self, text: str) -> None:
        self.lines += [t for t in text.splitlines() if t]

    def flush(self) -> None:
        pass


@pytest.fixture
def small_cfg(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CONFIG)
    return load_config(path)


# ------------------------------------------------------------------------------ default day


def test_covered_days_need_every_lead(small_cfg):
    """Launch 06 UTC, leads 30/18/6 h: a day needs runs at 00 UTC D-1, 12 UTC D-1, 00 UTC D."""
    inits = np.arange(
        np.datetime64("2007-01-13T00"), np.datetime64("2007-01-16T13"), np.timedelta64(12, "h")
    )
    steps = np.arange(0, 37, 6).astype("timedelta64[h]")
    days = covered_days(small_cfg, inits, steps)
    assert days.astype("datetime64[D]").tolist() == [dt.date(2007, 1, 15), dt.date(2007, 1, 16)]
    assert covered_days(small_cfg, inits, steps[steps <= np.timedelta64(24, "h")]).size == 0
    assert covered_days(small_cfg, inits[inits != np.datetime64("2007-01-15T12")], steps).size == 1


def test_covered_days_follow_the_coverage_rule(small_cfg):
    """Issue 14 item 6: one rule with pipeline.coverage: "fc-LL" is the latest run at or
    before launch - LL (here daily 00 UTC runs serve every lead) and its steps must cover the
    flight, not only the launch instant."""
    inits = np.arange(
        np.datetime64("2007-01-13T00"), np.datetime64("2007-01-17T01"), np.timedelta64(24, "h")
    )
    steps = np.arange(0, 49, 3).astype("timedelta64[h]")
    days = covered_days(small_cfg, inits, steps, flight_s=2 * 3600.0)
    assert days.astype("datetime64[D]").tolist() == [
        dt.date(2007, 1, 15),
        dt.date(2007, 1, 16),
        dt.date(2007, 1, 17),
    ]
    # fc-30 and fc-18 of a 06 UTC launch are the 00 UTC run of the day before: the launch is
    # at step 30 h, the flight ends at 32 h; steps to 30 h cover the launch, not the flight
    short = covered_days(small_cfg, inits, steps[steps <= np.timedelta64(30, "h")], 2 * 3600.0)
    assert short.size == 0
    assert covered_days(small_cfg, inits, steps, flight_s=20 * 3600.0).size == 0


# ------------------------------------------------------------------------------ the lock


def _lock_holder_process(out: Path) -> subprocess.Popen:
    code = (
        "import sys, time; from pipeline.lock import output_lock; "
        "from pipeline.report import Reporter\n"
        f"with output_lock({str(out)!r}, Reporter(-1), wait_s=0):\n"
        "    print('held', flush=True); time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_busy_lock_names_its_holder_and_a_killed_holder_releases_it(tmp_path):
    holder = _lock_holder_process(tmp_path)
    try:
        t0 = time.monotonic()
        with pytest.raises(LockBusyError, match=rf"pid {holder.pid} .*waiting 0.5 s"):
            with output_lock(tmp_path, Reporter(-1), wait_s=0.5):
                pass
        assert 0.5 <= time.monotonic() - t0 < 5
        assert issubclass(LockBusyError, InputError)  # the CLI exits 2
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the kernel dropped the flock; the file still names the killed holder: stale
    stream = Collect()
    with output_lock(tmp_path, Reporter(0, stream=stream), wait_s=0) as path:
        assert json.loads(path.read_text())["pid"] == os.getpid()
    assert any(
        "stale lock" in line and f"pid {holder.pid}" in line and "no longer running" in line
        for line in stream.lines
    )
    assert (tmp_path / LOCK_NAME).read_text() == ""  # a clean exit leaves no holder
    stream = Collect()
    with output_lock(tmp_path, Reporter(0, stream=stream), wait_s=0):
        pass
    assert not any("stale" in line for line in stream.lines)


def test_second_job_waits_for_the_first(tmp_path):
    holder = _lock_holder_process(tmp_path)
    stream = Collect()
    try:
        t0 = time.monotonic()
        os.kill(holder.pid, signal.SIGTERM)  # the holder ends while we wait
        with output_lock(tmp_path, Reporter(0, stream=stream), wait_s=20):
            waited = time.monotonic() - t0
    finally:
        holder.wait()
    assert waited < 20


def test_lock_wait_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("BALLOON_PIPELINE_LOCK_WAIT_S", "soon")
    with pytest.raises(InputError, match="BALLOON_PIPELINE_LOCK_WAIT_S: expected seconds"):
        with output_lock(tmp_path, Reporter(-1)):
            pass


def test_temporaries_of_a_killed_run_are_removed(tmp_path):
    (tmp_path / "recordings").mkdir()
    left = [tmp_path / ".decisions.csv.abc123.tmp", tmp_path / "recordings" / ".x.rrd.q.tmp"]
    for p in left:
        p.write_text("half")
    (tmp_path / "decisions.csv").write_text("whole")
    remove_temporaries(tmp_path, Reporter(-1))
    assert not any(p.exists() for p in left)
    assert (tmp_path / "decisions.csv").read_text() == "whole"


# ------------------------------------------------------------------------------ end to end


def nightly_args(out: Path) -> list[str]:
    return ["nightly", "--config", str(TINY), "--out", str(out)]


def nightly_in_process(out: Path) -> subprocess.CompletedProcess:
    """``nightly`` through :func:`pipeline.cli.main` in this process (no lock contention or
    kill to test)."""
    return run_main(*nightly_args(out))


def start_nightly(out: Path, pause: str | None = None, **env) -> CliProcess:
    """``nightly`` in a process of its own (forked: see tests.paused_cli), its stdout and
    stderr in files beside ``out``; with ``pause``, it sleeps as that step starts."""
    return CliProcess(*nightly_args(out), log_dir=out.parent / "logs", pause=pause, env=env)


def result_files(out: Path) -> list[Path]:
    """The CSV and netCDF outputs (manifest.json holds timings and is left out)."""
    return sorted([*out.glob("*.csv"), *out.glob("*.nc")])


def assert_outputs_open(out: Path) -> None:
    """Every output present reads completely (a killed run leaves no half-written file)."""
    for p in out.glob("*.nc"):
        with xr.open_dataset(p) as ds:
            ds.load()
    for p in out.glob("*.csv"):
        pd.read_csv(p)
    for p in (out / "recordings").glob("*.rrd"):
        assert RrdReader(p).stream().to_chunks()
    if (out / "manifest.json").exists():
        json.loads((out / "manifest.json").read_text())


def assert_same_results(a: Path, b: Path) -> None:
    names_a = [p.name for p in result_files(a)]
    assert names_a == [p.name for p in result_files(b)]
    differ = [n for n in names_a if (a / n).read_bytes() != (b / n).read_bytes()]
    assert not differ, f"not byte-identical: {differ}"
    rec_a = sorted(p.name for p in (a / "recordings").glob("*.rrd"))
    assert rec_a == sorted(p.name for p in (b / "recordings").glob("*.rrd"))
    differ = [
        n
        for n in rec_a
        if recording_content(a / "recordings" / n) != recording_content(b / "recordings" / n)
    ]
    assert not differ, f"recordings with different content: {differ}"


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """One uninterrupted nightly on a fresh output folder (once per test run, shared by the
    xdist workers), and its exit status and output. Read-only."""

    def build(folder: Path) -> None:
        done = nightly_in_process(folder / "out")
        kept = {"returncode": done.returncode, "stdout": done.stdout, "stderr": done.stderr}
        (folder / "done.json").write_text(json.dumps(kept))

    folder = shared_folder(tmp_path_factory, "nightly-reference", build)
    done = json.loads((folder / "done.json").read_text())
    assert done["returncode"] == 0, done["stderr"]
    return folder / "out", subprocess.CompletedProcess(
        nightly_args(folder / "out"), done["returncode"], done["stdout"], done["stderr"]
    )


@pytest.mark.slow
def test_nightly_writes_the_day_and_summary(reference):
    out, done = reference
    for name in (
        "trajectories.nc",
        "error_stats.nc",
        "indices.csv",
        "thresholds.csv",
        "decisions.csv",
        "optimize.nc",
        "campaign.csv",
    ):
        assert (out / name).exists(), name
    manifest = json.loads((out / "manifest.json").read_text())
    entry = manifest["stages"]["nightly"]
    day = dt.date.fromisoformat(entry["day"])
    assert set(entry["stage_timings_s"]) == {"synth", *STEPS}
    assert (out / "recordings" / f"{day}.rrd").exists()
    assert (out / "recordings" / "campaign.rrd").exists()
    cfg = load_config(TINY)
    leads = cfg.schedule.forecast_leads_h
    assert f"nightly {day}" in done.stdout
    for lead in leads:
        assert f"fc-{lead:02d}" in done.stdout
    decisions = pd.read_csv(out / "decisions.csv", parse_dates=["day"])
    assert (decisions["day"].dt.date == day).sum() == len(leads)
    assert (out / LOCK_NAME).read_text() == ""


@pytest.mark.slow
def test_nightly_twice_is_identical(reference, tmp_path):
    out, _ = reference
    again = tmp_path / "out"
    proc = start_nightly(again)  # another process gives the same bytes as the reference's
    assert proc.wait() == 0, proc.stderr
    assert_same_results(out, again)
    before = {p.name: p.read_bytes() for p in result_files(again)}
    done = nightly_in_process(again)  # on its own outputs: incremental, same result
    assert done.returncode == 0, done.stderr
    after = {p.name: p.read_bytes() for p in result_files(again)}
    assert before.keys() == after.keys()
    differ = [n for n in before if before[n] != after[n]]
    assert not differ, f"not byte-identical on a rerun: {differ}"
    assert_same_results(out, again)


def start_paused(out: Path, step: str) -> CliProcess:
    """A nightly that sleeps as ``step`` starts, once it has said so on stderr."""
    proc = start_nightly(out, pause=step)
    if proc.wait_for(f"paused at {step}"):
        return proc
    code = proc.wait()
    raise AssertionError(f"nightly ended (rc {code}) before pausing at {step}: {proc.stderr}")


@pytest.mark.slow
def test_killed_at_every_step_then_completes(reference, tmp_path):
    """kill -9 as each step starts (after the earlier ones finished), and inside two steps."""
    out_ref, _ = reference
    out = tmp_path / "out"
    for step in STEPS:
        proc = start_paused(out, step)
        proc.kill()
        assert proc.wait() == -signal.SIGKILL
        assert_outputs_open(out)
    for step in ("build-db", "optimize"):  # in the middle of a step's work
        proc = start_nightly(out)
        if proc.wait_for(f"] {step}"):
            time.sleep(0.3)
        proc.kill()
        proc.wait()
        assert_outputs_open(out)
    done = nightly_in_process(out)
    assert done.returncode == 0, done.stderr
    assert "stale lock" in done.stderr
    assert not list(out.glob(".*.tmp"))
    assert_same_results(out_ref, out)


@pytest.mark.slow
def test_concurrent_nightly_waits_or_stops(reference, tmp_path):
    out_ref, _ = reference
    out = tmp_path / "out"
    holder = start_paused(out, "indices")
    try:
        busy = start_nightly(out, BALLOON_PIPELINE_LOCK_WAIT_S="0")
        assert busy.wait() == 2
        assert f"pid {holder.pid}" in busy.stderr and "another nightly" in busy.stderr
        waiter = start_nightly(out)
        waiter.wait_for("waiting up to")
    finally:
        holder.kill()
        holder.wait()
    assert waiter.wait() == 0, waiter.stderr
    assert "stale lock" in waiter.stderr
    # two started together: one waits for the other, both finish, nothing is corrupted
    procs = [start_nightly(out) for _ in range(2)]
    codes = [p.wait() for p in procs]
    assert codes == [0, 0], [p.stderr for p in procs]
    assert_same_results(out_ref, out)


def test_nightly_with_stand_in_stages(tmp_path, monkeypatch):
    """nightly.run under the lock: every step once, D's recording, summary, manifest entry."""
    from pipeline.stages import nightly, record, runner
    from tests.recording.test_recording import DAYS, write_outputs

    cfg = load_config(write_outputs(tmp_path))
    calls = []

    class Stage:
        def __init__(self, command):
            self.command = command

        def ensure_world(self, cfg, rep):
            calls.append(self.command)

        def run(self, cfg, rep, **options):
            calls.append(self.command)
            assert (cfg.out_dir / LOCK_NAME).read_text()  # held while the steps run
            if self.command == "record":
                return record.run(cfg, rep, **options)
            return []

    monkeypatch.setattr(runner, "load_stage", Stage)
    stream = Collect()
    paths = nightly.run(cfg, Reporter(0, stream=stream), day=DAYS[1])
    assert calls == ["synth", *STEPS]
    assert [p.name for p in paths] == ["decisions.csv", f"{DAYS[1]}.rrd", "campaign.rrd"]
    assert sorted(p.name for p in (cfg.out_dir / "recordings").glob("*.rrd")) == [
        f"{DAYS[1]}.rrd",
        "campaign.rrd",
    ]
    entry = json.loads((cfg.out_dir / "manifest.json").read_text())["stages"]["nightly"]
    assert entry["day"] == DAYS[1].isoformat()
    assert set(entry["stage_timings_s"]) == {"synth", *STEPS}  # (JSON keys are sorted)
    assert [line.split(":")[0] for line in stream.lines if "] " in line] == [
        f"nightly [{i}/8] {s}" for i, s in enumerate(["synth", *STEPS], 1)
    ]
    assert (cfg.out_dir / LOCK_NAME).read_text() == ""


def test_nightly_summary_lists_every_lead(tmp_path, capsys):
    from pipeline.stages.nightly import summary_text
    from tests.recording.test_recording import DAYS, LEADS_H, write_outputs

    cfg = load_config(write_outputs(tmp_path))
    text = summary_text(cfg, DAYS[0])
    assert text.startswith("SYNTHETIC world - nightly 2007-01-15")
    lines = text.splitlines()[2:-1]
    assert text.splitlines()[-1].startswith("  margins: none where P_opt < p0")
    assert [line.split()[0] for line in lines] == [f"fc-{x:02d}" for x in LEADS_H]
    assert [line.split()[1] for line in lines] == ["confirm", "confirm", "confirm"]
    assert "1000.0" in lines[0] and "1020.0" in lines[2]
    assert all(line.split()[6:8] == ["30.0", "40.0"] for line in lines)
    # the issue time and whether it was in time (fc-06 late), then the outcome
    assert lines[1].split()[-2:] == ["2007-01-14T18:00:00Z", "success"]
    assert lines[2].split()[-3:] == ["2007-01-14T18:00:00Z", "(late)", "success"]


# ------------------------------------------------------------------------------ operational


def _tiny_copy(root: Path, stop_probability: float = 1e-6) -> Path:
    """configs/tiny.toml on a copy of its data under ``root`` (read as real files: no synth)."""
    data = root / "data"
    data.mkdir(exist_ok=True)
    for p in TINY_DATA.glob("*.nc"):
        if not (data / p.name).exists():
            (data / p.name).write_bytes(p.read_bytes())
    return tiny_config(
        root / f"tiny_{stop_probability:g}.toml",
        data={
            "analysis": f"{data}/analysis_*.nc",
            "forecast": f"{data}/forecast_*.nc",
            "synthetic": False,
        },
        decision={"stop_probability": stop_probability},
    )


def _day_rows(out: Path, day: dt.date) -> list[dict]:
    """D's decisions.csv rows as text, column by column."""
    df = pd.read_csv(out / "decisions.csv", dtype=str, keep_default_na=False)
    return df[df["day"].str.startswith(day.isoformat())].to_dict("records")


@pytest.mark.slow
def test_a_future_day_is_pending_then_filled_and_the_decision_kept(tmp_path):
    """Issue 12 item 4 / issue 14: nightly for a day with forecasts but no analyses yet
    decides from forecasts and statistics alone (outcome "pending"); the next nightly, with
    the analyses arrived and a config whose stop_probability would turn every update into
    "stop", fills in the outcome and leaves every issued column byte for byte."""
    from pipeline.stages import nightly

    day = dt.date(2005, 2, 5)
    cfg = load_config(_tiny_copy(tmp_path))
    arrived = tmp_path / "analysis_200502.nc"
    (tmp_path / "data" / "analysis_200502.nc").rename(arrived)  # February not analysed yet
    nightly.run(cfg, Reporter(-1), day=day)
    first = _day_rows(cfg.out_dir, day)
    assert [r["actual_success"] for r in first] == ["pending"] * 6
    assert all(r["decision"] in ("confirm", "board", "stop") and r["p_opt"] for r in first)
    assert [r["usable"] for r in first] == ["True"] * 5 + ["False"]
    arrived.rename(tmp_path / "data" / "analysis_200502.nc")
    strict = load_config(_tiny_copy(tmp_path, stop_probability=0.9999999))
    nightly.run(strict, Reporter(-1), day=day)
    second = _day_rows(cfg.out_dir, day)
    assert {r["actual_success"] for r in second} <= {"success", "failure"}
    assert all(r["outcome_reason"] == "" for r in second)
    keep = [c for c in first[0] if c not in ("actual_success", "outcome_reason")]
    assert [[r[c] for c in keep] for r in second] == [[r[c] for c in keep] for r in first]
    # a day decided for the first time under that config is all "stop": the freeze is real
    nightly.run(strict, Reporter(-1), day=dt.date(2005, 2, 4))
    assert {r["decision"] for r in _day_rows(cfg.out_dir, dt.date(2005, 2, 4))} == {"stop"}


def test_next_launch_day_of_a_nightly_run():
    """`nightly --fetch` without --day decides the next launch: tomorrow's once today's
    launch hour has passed (in UTC, whatever the clock's zone)."""
    from pipeline.config import Schedule
    from pipeline.days import next_launch_day

    sc = Schedule(
        history_start=dt.date(2021, 12, 1),
        history_end=dt.date(2022, 2, 28),
        campaign_start=dt.date(2025, 12, 1),
        campaign_end=dt.date(2026, 2, 28),
        launch_hour_utc=6,
    )
    utc = dt.UTC
    assert next_launch_day(sc, dt.datetime(2026, 1, 9, 20, 0, tzinfo=utc)) == dt.date(2026, 1, 10)
    assert next_launch_day(sc, dt.datetime(2026, 1, 9, 5, 59, tzinfo=utc)) == dt.date(2026, 1, 9)
    assert next_launch_day(sc, dt.datetime(2026, 1, 9, 6, 0, tzinfo=utc)) == dt.date(2026, 1, 10)
    cet = dt.timezone(dt.timedelta(hours=1))  # 06:30 CET is 05:30 UTC: today's launch is ahead
    assert next_launch_day(sc, dt.datetime(2026, 1, 9, 6, 30, tzinfo=cet)) == dt.date(2026, 1, 9)
    # the last day of the year rolls into the next
    assert next_launch_day(sc, dt.datetime(2025, 12, 31, 22, 0, tzinfo=utc)) == dt.date(2026, 1, 1)
