"""`run`: every stage in order, the summary, timings in the manifest (issue 7)."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from rerun.chunk import RrdReader

from pipeline.report import Reporter
from pipeline.stages import runner
from pipeline.stages.runner import graph_steps
from tests.conftest import TINY, run_main, verify_recordings


def test_steps_in_design_order():
    assert [s.name for s in graph_steps()] == [
        "synth",
        "build-db",
        "fit-stats",
        "indices",
        "optimize",
        "decide",
        "record",
        "verify-decisions",
        "climatology",
    ]


def test_steps_run_in_order_with_timings(monkeypatch):
    calls = []

    class Stage:
        def __init__(self, name):
            self.name = name

        def run(self, cfg, rep, **options):
            calls.append((self.name, options))

        def ensure_world(self, cfg, rep):
            calls.append((self.name, "world"))

    monkeypatch.setattr(runner, "load_stage", Stage)
    timings = runner.run_steps(None, Reporter(-1), graph_steps(day="D"), "nightly")
    assert [c[0] for c in calls] == [s.command for s in graph_steps()]
    assert calls[0][1] == "world"
    assert dict(calls)["optimize"] == {"day": "D"} and dict(calls)["record"] == {"day": "D"}
    assert dict(calls)["build-db"] == {}
    assert list(timings) == [s.name for s in graph_steps()]


@pytest.mark.slow
def test_run_on_the_tiny_world(tmp_path):
    out = tmp_path / "out"
    done = run_main("run", "--config", str(TINY), "--out", str(out))  # in this process
    assert done.returncode == 0, done.stderr
    assert "make view" in done.stdout and str(out / "decisions.csv") in done.stdout
    manifest = json.loads((out / "manifest.json").read_text())
    timings = manifest["stages"]["run"]["stage_timings_s"]
    assert set(timings) == {s.name for s in graph_steps()}
    assert all(t >= 0 for t in timings.values())
    decisions = pd.read_csv(out / "decisions.csv", parse_dates=["day"])
    days = sorted(set(decisions["day"].dt.date))
    recordings = sorted((out / "recordings").glob("*.rrd"))
    assert [p.name for p in recordings] == sorted(
        [f"{d}.rrd" for d in days] + ["campaign.rrd", "climatology.rrd", "verification.rrd"]
    )
    assert (out / "climatology.csv").exists() and (out / "climatology.nc").exists()
    report = pd.read_csv(out / "verify" / "decision_report.csv")
    assert set(report["sample"]) == {"history_cv", "history_in_sample", "campaign"}
    # the tiny world's history is one winter: nothing to verify out of sample
    assert (report.loc[report["sample"] == "history_cv", "n"] == 0).all()
    cv = pd.read_csv(out / "decisions_cv.csv")
    assert (cv["decision"] == "no-data").all() and cv["reason"].str.contains("one winter").all()
    assert list(cv.columns) == list(decisions.columns)
    camp = RrdReader(out / "recordings" / "campaign.rrd")
    leads = sorted(decisions["lead_h"].unique(), reverse=True)
    for lead in leads:
        chunks = camp.stream().filter(content=f"/p_opt/fc-{lead:02d}", is_static=False)
        assert sum(c.num_rows for c in chunks.to_chunks()) == len(days)
    verify_recordings(recordings, tmp_path / "home")
