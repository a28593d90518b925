"""verify/report.html: one self-contained page for a mission board (DESIGN 4.7).

Tables as HTML, plots as inline PNG (matplotlib, Agg): the CORP reliability diagrams with
their consistency bands, the ROC curves, the relative economic value against the cost/loss
ratio with the thresholds' operating points, and the ellipse coverage against nominal. No
file beside it and no script: it opens in any browser, offline.
"""

from __future__ import annotations

import base64
import html
import io

import numpy as np
import pandas as pd

from pipeline.outputs import SYNTHETIC_WORLD

SAMPLE_COLOURS = {"history_cv": "#1f77b4", "history_in_sample": "#999999", "campaign": "#d62728"}
SAMPLE_TITLES = {
    "history_cv": "history, out of sample (leave one winter out)",
    "history_in_sample": "history, in sample",
    "campaign": "campaign",
}


def _png(fig) -> str:
    """The figure as an inline <img> (base64 PNG). The figures set their own margins:
    a tight bounding box or layout would cost a second rendering of each."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return f'<img alt="" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode()}">'


def _legend(ax, **kwargs) -> None:
    """A legend when something on ``ax`` has a label (an empty sample draws nothing)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def _pooled(df: pd.DataFrame, sample: str) -> pd.DataFrame:
    if df.empty:
        return df
    return df[(df["sample"] == sample) & (df["lead_h"].astype(str) == "all")]


def reliability_figure(reliability: pd.DataFrame) -> str:
    """CORP curve (step), its consistency band and the diagonal, one panel per sample."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.3), sharey=True)
    for ax, (sample, title) in zip(axes, SAMPLE_TITLES.items(), strict=True):
        r = _pooled(reliability, sample)
        ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls=":")
        if len(r):
            ax.fill_between(r["p"], r["band_lo"], r["band_hi"], step="post", color="#f4c27a",
                            alpha=0.6, label="90 % consistency band (calibrated)")  # fmt: skip
            ax.step(r["p"], r["cep"], where="post", color=SAMPLE_COLOURS[sample], lw=1.8,
                    label="CORP curve (isotonic)")  # fmt: skip
            ax.set_title(f"{title}\nMCB {r['mcb'].iloc[0]:.4f}, p = {r['mcb_pvalue'].iloc[0]:.2f}",
                         fontsize=10)  # fmt: skip
        else:
            ax.set_title(f"{title}\n(no verified pairs)", fontsize=10)
        ax.set_xlabel("P_opt")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
    axes[0].set_ylabel("recalibrated probability (CEP)")
    _legend(axes[0], loc="upper left", fontsize=8)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.12, top=0.86, wspace=0.08)
    return _png(fig)


def roc_value_figure(roc: pd.DataFrame, value: pd.DataFrame, report: pd.DataFrame) -> str:
    """ROC curves of the samples; value of acting on P_opt; value of confirm per lead with
    each threshold's operating point alpha = 1 - threshold."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.3))
    ax = axes[0]
    ax.plot([0, 1], [0, 1], color="k", lw=0.8, ls=":")
    for sample, title in SAMPLE_TITLES.items():
        r = _pooled(roc, sample)
        auc = _pooled(report, sample)
        if len(r) and len(auc) and np.isfinite(auc["auc"].iloc[0]):
            ax.plot(r["pofd"], r["pod"], color=SAMPLE_COLOURS[sample],
                    label=f"{title}: AUC {auc['auc'].iloc[0]:.3f}")  # fmt: skip
    ax.set(xlabel="false-alarm rate", ylabel="hit rate", title="ROC of P_opt (all leads)")
    _legend(ax, fontsize=7, loc="lower right")
    ax = axes[1]
    for sample, title in SAMPLE_TITLES.items():
        v = _pooled(value, sample)
        if len(v):
            ax.plot(v["cost_loss"], v["value_p_opt"], color=SAMPLE_COLOURS[sample], label=title)
    ax.set(xlabel="cost/loss  alpha = scrubbed day / failed launch", ylabel="relative value",
           title="acting on P_opt (launch if P_opt >= 1 - alpha)", ylim=(-0.2, 1),
           xlim=(0, 1))  # fmt: skip
    ax.axhline(0, color="k", lw=0.6)
    _legend(ax, fontsize=7)
    ax = axes[2]
    cv = value[value["sample"] == "history_cv"] if len(value) else value
    if not len(cv):
        cv = value[value["sample"] == "campaign"] if len(value) else value
    leads = [lead for lead in cv["lead_h"].astype(str).unique() if lead != "all"] if len(cv) else []
    cmap = plt.get_cmap("viridis", max(len(leads), 1))
    for i, lead in enumerate(leads):
        v = cv[cv["lead_h"].astype(str) == lead]
        ax.plot(v["cost_loss"], v["value_confirm"], color=cmap(i), lw=1.2, label=f"-{lead} h")
        a = v["threshold_cost_loss"].iloc[0]
        if np.isfinite(a):
            k = int(np.argmin(np.abs(v["cost_loss"].to_numpy() - a)))
            ax.plot([a], [v["value_confirm"].iloc[k]], "o", color=cmap(i), ms=7, mec="k")
    name = cv["sample"].iloc[0] if len(cv) else ""
    ax.set(xlabel="cost/loss  alpha", ylabel="relative value", ylim=(-0.2, 1), xlim=(0, 1),
           title=f"the procedure's confirm per lead ({name});\n"
           "dot: threshold's alpha = 1 - t")  # fmt: skip
    ax.axhline(0, color="k", lw=0.6)
    _legend(ax, fontsize=7, ncol=2)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.12, top=0.86, wspace=0.22)
    return _png(fig)


def coverage_figure(ellipses: pd.DataFrame) -> str:
    """Observed against nominal coverage per altitude band and lead, with 95 % intervals."""
    import matplotlib.pyplot as plt

    levels = sorted(ellipses["level"].unique()) if len(ellipses) else []
    fig, axes = plt.subplots(1, max(len(levels), 1), figsize=(13, 4.0), squeeze=False)
    e = ellipses[ellipses["sample"] == "history_cv"] if len(ellipses) else ellipses
    bands = list(dict.fromkeys(e["band"])) if len(e) else []
    leads = sorted(e["lead_h"].unique(), reverse=True) if len(e) else []
    cmap = plt.get_cmap("viridis", max(len(leads), 1))
    for ax, lv in zip(axes[0], levels, strict=False):
        for i, lead in enumerate(leads):
            r = e[(e["level"] == lv) & (e["lead_h"] == lead)].set_index("band").reindex(bands)
            x = np.arange(len(bands)) + (i - len(leads) / 2) * 0.1
            ax.errorbar(x, r["coverage"], yerr=[r["coverage"] - r["ci_lo"],
                        r["ci_hi"] - r["coverage"]], fmt="o", ms=3, color=cmap(i),
                        label=f"-{lead} h")  # fmt: skip
        ax.axhline(lv, color="k", lw=0.8, ls="--")
        ax.set_xticks(np.arange(len(bands)), bands, rotation=30, ha="right", fontsize=7)
        ax.set_title(f"nominal {100 * lv:g} %", fontsize=10)
    if levels:
        axes[0][0].set_ylabel("share inside the Eq. (12) ellipse")
        _legend(axes[0][0], fontsize=7, ncol=2)
    fig.suptitle("ellipse coverage, history out of sample (Clopper-Pearson 95 %)", fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.25, top=0.86, wspace=0.2)
    return _png(fig)


def _table(df: pd.DataFrame, digits: int = 3) -> str:
    if df is None or df.empty:
        return "<p><i>(empty)</i></p>"
    return df.to_html(index=False, float_format=lambda x: f"{x:.{digits}f}", na_rep="",
                      border=0, classes="t")  # fmt: skip


CSS = """body{font-family:sans-serif;max-width:1350px;margin:auto;color:#222}
h1{font-size:22px} h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ccc}
table.t{border-collapse:collapse;font-size:12px} table.t td,table.t th{padding:2px 7px;
text-align:right;border-bottom:1px solid #eee} .note{color:#555;font-size:13px}
.synthetic{background:#fff3cd;padding:6px 10px;border:1px solid #e0c060}"""


def report_page(
    *, report, reliability, roc, value, indices, ellipses, energy, synthetic: bool, site: str
) -> str:
    """The whole page as HTML text (tables of the stage's CSVs, plots inline)."""
    pooled = report[report["lead_h"] == "all"]
    cv, ins = (pooled[pooled["sample"] == s] for s in ("history_cv", "history_in_sample"))
    gap = ""
    if len(cv) and len(ins) and cv["n"].iloc[0] and ins["n"].iloc[0]:
        gap = (
            f"<p>Out of sample the history's Brier score is {cv['brier'].iloc[0]:.4f} "
            f"[{cv['brier_lo'].iloc[0]:.4f}, {cv['brier_hi'].iloc[0]:.4f}] against "
            f"{ins['brier'].iloc[0]:.4f} in sample: the optimism of fitting on the days "
            f"judged is {cv['brier'].iloc[0] - ins['brier'].iloc[0]:+.4f}.</p>"
        )
    warn = (
        f'<p class="synthetic">{SYNTHETIC_WORLD}: these numbers demonstrate the method; they say '
        "nothing about the real atmosphere.</p>"
        if synthetic
        else ""
    )
    return f"""<!DOCTYPE html><html><head><meta charset="utf-8">
<title>Decision verification: {html.escape(site)}</title><style>{CSS}</style></head><body>
<h1>How far can the board trust P_opt and a "confirm"? {html.escape(site)}</h1>{warn}
<p class="note">P_opt: the probability of reaching the release zone at f_opt (Morani et al.
2009, Eqs. 14-19); outcome: the actual (analysis) trajectory at f_opt in the zone between h1
and h2. Intervals are 95 % week-block bootstrap intervals (days resampled in calendar weeks).
history_cv: each winter's statistics, thresholds and P_opt from the other winters only.</p>
{gap}
<h2>Scores (decision_report.csv)</h2>
<p class="note">Brier = MCB - DSC + UNC (CORP: isotonic recalibration); BSS against the
sample's climatology; AUC: area under the ROC curve. n_confirm_success: confirms that reached
the zone; n_stop_failure: stops that would have failed.</p>
{_table(report)}
<h2>Reliability (CORP) and its consistency bands</h2>
<p class="note">A curve outside the band, and a small p-value of MCB, mean P_opt is not
calibrated: the band is where a calibrated P_opt's curve falls 90 % of the time.</p>
{reliability_figure(reliability)}
<h2>Discrimination and value</h2>
<p class="note">Relative economic value: 1 is a perfect forecast, 0 no better than always
launching or always scrubbing. A threshold t serves boards whose failed launch costs about
1/(1 - t) scrubbed days (alpha = 1 - t).</p>
{roc_value_figure(roc, value, report)}
<h2>The paper's indices with intervals (Table 1, Table 2)</h2>
<p class="note">Hoeffding at 1 - delta (the paper's bound), Clopper-Pearson (exact, 95 %);
thresholds (I1 of fc-LL) with week-block bootstrap intervals (95 %).</p>
{_table(indices)}
<h2>Dispersion ellipses (Eq. 12)</h2>
{coverage_figure(ellipses)}
<p class="note">Energy score of the predicted position at h1 and h2 [km]: the statistical
ellipse (Gaussian of the fitted errors) against the raw forecast (a point); skill = 1 -
ES_ellipse / ES_raw.</p>
{_table(energy)}
</body></html>
"""
