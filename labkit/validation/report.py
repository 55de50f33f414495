"""The validation report: HTML with PNG figures and CSV tables in one folder.

Files written (all atomically):

``report.html``          summary, figures, rows that disagree first, diagnosis, step path
``predictions.csv``      measured vs predicted per test, seed spread, residual, z, disagree
``metrics.csv``          RMSE, MAE, bias (predicted - measured), chi2 of this step
``parameters.csv``       calibrated values with standard errors
``validation_diagnosis.csv``, ``.json``  ranked candidates of this step (when diagnosed;
                         ``labkit diagnose`` writes ``diagnosis.csv``/``.json``, which a
                         validation in the same folder leaves alone)
``steps.csv``            the step history (also ``history.json``)
``parity.png``, ``residuals.png``, ``rmse_by_step.png``, ``diagnosis.png``
"""

from __future__ import annotations

import html
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from labkit.fileio import save_figure, write_csv, write_json, write_text  # noqa: E402
from labkit.validation.workflow import DISAGREE_K, Validation  # noqa: E402

__all__ = ["write_report", "parity_figure", "residual_figure", "steps_figure"]


def parity_figure(pred: pd.DataFrame):
    """Measured vs predicted with the measurement sd and the seed spread as error bars."""
    fig, ax = plt.subplots(figsize=(5, 5))
    ok = ~pred["disagree"].to_numpy()
    for mask, colour, label in ((ok, "tab:blue", "agrees"),
                                (~ok, "tab:red", f"disagrees (> {DISAGREE_K:g} sd)")):
        if mask.any():
            ax.errorbar(pred["measured_deg"][mask], pred["predicted_deg"][mask],
                        xerr=pred["measured_sd_deg"][mask],
                        yerr=np.nan_to_num(pred["seed_spread_deg"][mask]),
                        fmt="o", color=colour, ms=5, capsize=2, label=label)
    lo = float(min(pred["measured_deg"].min(), pred["predicted_deg"].min())) - 1
    hi = float(max(pred["measured_deg"].max(), pred["predicted_deg"].max())) + 1
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="1:1")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("measured angle of repose (deg)")
    ax.set_ylabel("predicted angle of repose (deg, mean of seeds)")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    return fig


def residual_figure(pred: pd.DataFrame, covariates: list[str]):
    """Residual (measured - predicted) against every condition column."""
    cols = [c for c in covariates if pred[c].nunique() > 1] or covariates[:1]
    n = max(len(cols), 1)
    ncol = min(3, n)
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(4 * ncol, 3.2 * nrow), squeeze=False)
    r = pred["residual_deg"].to_numpy()
    e = pred["combined_sd_deg"].to_numpy()
    for k, col in enumerate(cols):
        ax = axes[k // ncol][k % ncol]
        x = pred[col]
        if pd.api.types.is_numeric_dtype(x):
            xv = x.to_numpy(float)
            ax.errorbar(xv, r, yerr=e, fmt="o", ms=4, capsize=2)
        else:
            labs = sorted(x.astype(str).unique())
            xv = np.array([labs.index(v) for v in x.astype(str)], float)
            jitter = (np.arange(len(xv)) % 5 - 2) * 0.04
            ax.errorbar(xv + jitter, r, yerr=e, fmt="o", ms=4, capsize=2)
            ax.set_xticks(range(len(labs)))
            ax.set_xticklabels(labs, rotation=30, fontsize=8)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel(col)
        ax.set_ylabel("residual (deg)")
    for k in range(len(cols), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    fig.tight_layout()
    return fig


def steps_figure(steps: list[dict], noise_deg: float):
    """RMSE by step of the history, with the measurement noise for scale."""
    fig, ax = plt.subplots(figsize=(max(4, 1.4 * len(steps) + 2), 3.5))
    labels = [s["label"] for s in steps]
    rmse = [s["rmse_deg"] for s in steps]
    ax.plot(range(len(steps)), rmse, "o-", color="tab:blue", label="RMSE")
    for i, v in enumerate(rmse):
        ax.annotate(f"{v:.2f}", (i, v), textcoords="offset points", xytext=(0, 6),
                    ha="center", fontsize=8)
    ax.axhline(noise_deg, color="tab:gray", ls="--", lw=1,
               label=f"measurement sd {noise_deg:.2f} deg")
    ax.set_xticks(range(len(steps)))
    ax.set_xticklabels(labels, rotation=20, fontsize=8)
    ax.set_ylabel("RMSE (deg)")
    ax.set_ylim(0, max(rmse + [noise_deg]) * 1.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def diagnosis_figure(table: pd.DataFrame):
    """delta-BIC of each candidate (negative: evidence for it)."""
    fig, ax = plt.subplots(figsize=(5, 0.5 * len(table) + 1.5))
    y = np.arange(len(table))[::-1]
    colours = ["tab:green" if v <= -6 else "tab:gray" for v in table["delta_bic"]]
    ax.barh(y, table["delta_bic"], color=colours)
    ax.set_yticks(y)
    ax.set_yticklabels(table["effect"])
    ax.axvline(-6, color="tab:green", ls="--", lw=1, label="strong evidence (-6)")
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("delta-BIC of adding the effect")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _table_html(df: pd.DataFrame, highlight=None) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    rows = []
    for i, row in df.iterrows():
        cls = ' class="bad"' if highlight is not None and bool(highlight.iloc[i]) else ""
        cells = "".join(f"<td>{_fmt(v)}</td>" for v in row.tolist())
        rows.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><tr>{head}</tr>{''.join(rows)}</table>"


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else f"{v:.4g}"
    return html.escape(str(v))


CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:13px}
td,th{border:1px solid #bbb;padding:3px 7px;text-align:right}
th{background:#eee}tr.bad td{background:#fde2e2}
.verdict{font-size:16px;padding:0.6em;background:#eef5ff;border-left:4px solid #36c}
img{max-width:100%}"""


def write_report(out_dir, result: Validation, steps: list[dict], *, title: str,
                 extra: dict | None = None) -> dict:
    """Write the report files of ``result`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    pred = result.predictions()
    files = {}
    files["predictions"] = write_csv(out / "predictions.csv", pred)
    summ = result.summary()
    met = pd.DataFrame([{k: summ[k] for k in ("rmse_deg", "mae_deg", "bias_deg", "n", "chi2",
                                              "dof", "n_disagree")}])
    files["metrics"] = write_csv(out / "metrics.csv", met)
    files["parameters"] = write_csv(out / "parameters.csv", result.calibration.table())
    steps_df = pd.DataFrame([{k: s.get(k) for k in ("step", "label", "rmse_deg", "mae_deg",
                                                     "bias_deg", "chi2", "verdict", "best")}
                             for s in steps])
    files["steps"] = write_csv(out / "steps.csv", steps_df)
    files["parity"] = save_figure(parity_figure(pred), out / "parity.png")
    files["residuals"] = save_figure(residual_figure(pred, result.table.covariates),
                                     out / "residuals.png")
    noise = float(np.median(result.table.sigma))
    files["rmse_by_step"] = save_figure(steps_figure(steps, noise), out / "rmse_by_step.png")
    diag_html = "<p>not run</p>"
    if result.diagnosis is not None:
        d = result.diagnosis
        dt = d.table()
        files["diagnosis"] = write_csv(out / "validation_diagnosis.csv", dt)
        files["diagnosis_json"] = write_json(out / "validation_diagnosis.json", d.to_dict())
        if len(dt):
            files["diagnosis_png"] = save_figure(diagnosis_figure(dt), out / "diagnosis.png")
        conf = "".join(f"<li>{html.escape(c.advice())}</li>" for c in d.confusions)
        assoc = pd.DataFrame(list(d.association))
        diag_html = (f'<p class="verdict">{html.escape(d.message)}</p>'
                     f"<p>Calibrated model: chi2 = {d.chi2:.2f} on {d.dof} degrees of freedom "
                     f"(p = {d.p_value:.3g}).</p>"
                     + (_table_html(dt) if len(dt) else "<p>no candidates</p>")
                     + ('<img src="diagnosis.png">' if len(dt) else "")
                     + (f"<h3>Confusable pairs</h3><ul>{conf}</ul>" if conf else "")
                     + ("<h3>What the residual follows</h3>" + _table_html(assoc)
                        if len(assoc) else ""))
    c = result.calibration
    warn = "".join(f"<li>{html.escape(w)}</li>" for w in c.warnings)
    replaced = list((extra or {}).get("substituted_runs") or [])
    info = "".join(f"<li>{html.escape(str(k))}: {html.escape(str(v))}</li>"
                   for k, v in (extra or {}).items() if k != "substituted_runs")
    if replaced:
        info += ("<li><b>" + str(len(replaced)) + " run(s) replaced by another seed</b> "
                 "(the engine could not finish them or their pile gave no angle; that row's "
                 "seeds are then not shared with the others):<ul>"
                 + "".join(f"<li>{html.escape(r)}</li>" for r in replaced) + "</ul></li>")
    body = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>{CSS}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>Effects on beyond the model file: {html.escape(', '.join(result.effects) or 'none')}.
Seeds per row: {len(c.seeds)} ({', '.join(map(str, c.seeds))}). Residual = measured - predicted;
bias = mean(predicted - measured). A row disagrees when |residual| &gt; {DISAGREE_K:g} x
sqrt(measurement sd^2 + seed standard error^2).</p>
{_table_html(met)}
<h2>Calibrated parameters</h2>{_table_html(c.table())}
<p>Gauss-Newton/Levenberg-Marquardt: {c.iterations} step(s), converged: {c.converged},
{c.n_runs} model runs.</p>{f'<ul>{warn}</ul>' if warn else ''}
<h2>Error by step</h2><img src="rmse_by_step.png">{_table_html(steps_df)}
<h2>Measured against predicted</h2><img src="parity.png">
<h2>Residuals against every condition</h2><img src="residuals.png">
<h2>Rows (disagreeing first)</h2>{_table_html(pred, highlight=pred["disagree"])}
<h2>Diagnosis: which effect is missing</h2>{diag_html}
{f'<h2>Run</h2><ul>{info}</ul>' if info else ''}
</body></html>"""
    files["report"] = write_text(out / "report.html", body)
    return {k: str(v) for k, v in files.items()}
