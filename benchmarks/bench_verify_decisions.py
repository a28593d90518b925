"""`verify-decisions` on the default world (goal: under 60 s on 2 cores), and its week-block
bootstrap vectorised over resamples against the same bootstrap resample by resample.

The stage runs on the outputs of `make run` (run here first when they are absent). The
baseline of the second line draws the blocks of each resample, gathers their pairs and
scores them (Brier, BSS, ROC AUC by Mann-Whitney), one resample at a time, in the same run.
"""

import time
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

from pipeline.config import load_config
from pipeline.io.products import outcome_value, read_decisions_csv
from pipeline.outputs import DECISIONS_CV_NAME
from pipeline.report import Reporter
from pipeline.verification.decision_scores import (
    BOOTSTRAP_RESAMPLES,
    block_draws,
    scores_with_intervals,
    week_blocks,
)

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "default.toml"


def bootstrap_one_by_one(p, o, days, n_resamples: int, seed: int = 0) -> np.ndarray:
    """(B, 3) Brier, BSS and AUC of each week-block resample, computed one at a time."""
    group, draws = block_draws(week_blocks(days), n_resamples, seed)
    members = [np.flatnonzero(group == k) for k in range(draws.shape[1])]
    out = np.empty((n_resamples, 3))
    for b in range(n_resamples):
        idx = np.concatenate([np.tile(members[k], int(c)) for k, c in enumerate(draws[b]) if c])
        pb, ob = p[idx], o[idx]
        bs = np.mean((pb - ob) ** 2)
        base = ob.mean()
        auc = mannwhitneyu(pb[ob == 1], pb[ob == 0]).statistic / ((ob == 1).sum() * (ob == 0).sum())
        out[b] = bs, 1 - bs / (base * (1 - base)), auc
    return out


def main():
    from pipeline.stages import run_all, verify_decisions

    cfg = load_config(CONFIG)
    rep = Reporter(-1)
    if not (cfg.out_dir / DECISIONS_CV_NAME).exists():
        run_all.run(cfg, rep)
    t0 = time.perf_counter()
    verify_decisions.run(cfg, rep)
    t_stage = time.perf_counter() - t0
    df = read_decisions_csv(cfg.out_dir / DECISIONS_CV_NAME, ["p_opt"])
    p, o = df["p_opt"].to_numpy(float), outcome_value(df["actual_success"])
    keep = np.isfinite(p) & np.isfinite(o)
    p, o, days = p[keep], o[keep], df["day"].to_numpy("datetime64[ns]")[keep]
    t0 = time.perf_counter()
    scores_with_intervals(p, o, days)
    t_vec = time.perf_counter() - t0
    t0 = time.perf_counter()
    bootstrap_one_by_one(p, o, days, BOOTSTRAP_RESAMPLES)
    t_loop = time.perf_counter() - t0
    print(
        f"bench verify_decisions_default_world: {t_stage:.1f} s for the stage (goal < 60 s); "
        f"week-block bootstrap of {p.size} pairs x {BOOTSTRAP_RESAMPLES} resamples "
        f"{t_vec * 1e3:.0f} ms (x{t_loop / t_vec:.1f} vs resample by resample, "
        f"{t_loop * 1e3:.0f} ms)"
    )
