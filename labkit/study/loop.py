"""The study's effect loop: add the effect the diagnosis names, re-calibrate, diagnose again.

The ``effect`` step starts from the ``validate`` and ``diagnose`` steps (the base model:
friction alone, calibrated per sand) and, while the diagnosis names a missing effect and
``[model] max_effects`` allows, switches that effect on, starting at the strength the
diagnosis fitted and every other parameter where the last fit left it (the path of
``labkit validate --with``), re-calibrates all of them together and diagnoses what is left.
Each step is recorded (effects, RMSE, bias, chi-square, calibrated values, verdict), so the
report shows the error before and after, and why the loop stopped.

The DEM runs go through the study's run store: the base model's runs and the diagnosis's
signature runs are served from it, so a step costs only the runs at new parameter values.
"""

from __future__ import annotations

import math

__all__ = ["step_record", "interval_text", "not_identifiable", "verdict_text"]

def step_record(label: str, effects, summary: dict, verdict: str | None,
                best: str | None, bounds: dict | None = None, runs: int | None = None) -> dict:
    """One step of the loop's history: what was switched on and how well the model fits.

    ``summary`` holds ``rmse_deg``, ``mae_deg``, ``bias_deg``, ``chi2``, ``dof``,
    ``parameters`` and ``parameter_se`` (a validate step's data or
    :meth:`labkit.validation.Validation.summary`).
    """
    return {"label": label, "effects": list(effects),
            "rmse_deg": summary.get("rmse_deg"), "mae_deg": summary.get("mae_deg"),
            "bias_deg": summary.get("bias_deg"), "chi2": summary.get("chi2"),
            "dof": summary.get("dof"), "parameters": dict(summary.get("parameters") or {}),
            "parameter_se": dict(summary.get("parameter_se") or {}),
            "parameter_bounds": dict(bounds or summary.get("parameter_bounds") or {}),
            "verdict": verdict, "best": best, "runs": runs}


def not_identifiable(value, se, lower, upper, z: float = 1.96) -> bool:
    """True when the 95 % interval ``value +/- z se`` covers the whole allowed range
    ``[lower, upper]``: the measurements do not pin the value down.

    >>> not_identifiable(0.65, 0.4, 0.3, 1.0), not_identifiable(0.65, 0.05, 0.3, 1.0)
    (True, False)
    """
    if value is None or se is None or lower is None or upper is None:
        return False
    if not (math.isfinite(value) and upper > lower):
        return False
    if not math.isfinite(se):
        return True
    return value - z * se <= lower and value + z * se >= upper


def interval_text(value, se, lower=None, upper=None, nd: int = 3) -> str:
    """``value [lo, hi]`` (95 %, clipped to the allowed range), or ``not identifiable``
    when that interval spans the whole range, never a number +/- most of itself.

    >>> interval_text(0.62, 0.02, 0.3, 1.0), interval_text(0.65, 0.5, 0.3, 1.0)
    ('0.620 [0.581, 0.659]', 'not identifiable in [0.3, 1]')
    """
    if value is None or not math.isfinite(value):
        return "not calibrated"
    if not_identifiable(value, se, lower, upper):
        return f"not identifiable in [{lower:g}, {upper:g}]"
    if se is None or not math.isfinite(se):
        return f"{value:.{nd}f}"
    lo, hi = value - 1.96 * se, value + 1.96 * se
    if lower is not None:
        lo = max(lo, lower)
    if upper is not None:
        hi = min(hi, upper)
    return f"{value:.{nd}f} [{lo:.{nd}f}, {hi:.{nd}f}]"


def verdict_text(diagnosis) -> str:
    """The verdict and its message in one line, the verdict named once."""
    m = diagnosis.message
    return m if m.startswith(diagnosis.verdict) else f"{diagnosis.verdict}: {m}"


def comparison_record(comp) -> dict | None:
    """What the report shows of a comparison of re-fits (None: none was run): its
    message, best, the fits not told from it and one row per alternative, as
    ``compare.json`` holds them (:meth:`Comparison.to_dict`)."""
    return None if comp is None else comp.to_dict()


def _effect_run(ctx, target, upstream, workdir):
    from labkit.study.model_steps import (
        _settings,
        _validation_robust,
        parameter_bounds,
        prediction_rows,
    )
    from labkit.validation import effect_loop

    val = upstream["validate"]
    # the base model once more, served by the store: the loop needs its calibration and
    # diagnosis as objects (the diagnose step's data are their JSON)
    first, predict, _ = _validation_robust(ctx, upstream, workdir, diagnose=True)
    # the preset's Gauss-Newton steps for a re-fit (DEM_SETTINGS): it stops earlier when
    # chi-square stops falling, and says so when it did not converge
    max_iter = _settings(ctx)["refit_iter"]
    runs = [predict.stats().get("runs_new", 0)]

    pending = [0]            # a comparison's runs count towards the step it chose

    def refit(effects, starts, warm):
        sub = workdir / ("step_" + "_".join(effects))
        sub.mkdir(parents=True, exist_ok=True)
        res, pr, _ = _validation_robust(ctx, upstream, sub, diagnose=True, effects=effects,
                                        starts=starts, warm=warm, max_iter=max_iter)
        runs.append(pr.stats().get("runs_new", 0) + pending[0])
        pending[0] = 0
        return res

    def compare(effects, names, starts, warm):
        # the diagnosis's first candidate is confusable with others, or its ranking is no
        # evidence: each is re-fitted alone and the best fit is the one added
        sub = workdir / ("compare_" + "_".join((*effects, *names)))
        sub.mkdir(parents=True, exist_ok=True)
        comp, pr, _ = _validation_robust(ctx, upstream, sub, diagnose=False, effects=effects,
                                         starts=starts, warm=warm, max_iter=max_iter,
                                         compare=names)
        pending[0] += pr.stats().get("runs_new", 0)
        return comp

    loop = effect_loop(refit, first, max_effects=ctx.study.model.max_effects, compare=compare)
    history = []
    for k, res in enumerate((first, *loop.steps)):
        summ, cal, d = res.summary(), res.calibration, res.diagnosis
        rec = step_record("base" if k == 0 else "+" + " +".join(loop.effects[:k]),
                          loop.effects[:k], summ, verdict_text(d), d.best,
                          bounds=parameter_bounds(cal), runs=runs[k])
        rec.update(iterations=cal.iterations, converged=bool(cal.converged),
                   chi2_path=[float(x) for x in cal.chi2_path], warnings=list(cal.warnings),
                   note=None if cal.converged or k == 0 else
                   f"re-calibration stopped after {cal.iterations} step(s) unconverged",
                   compared=comparison_record(loop.comparisons[k - 1]) if k else None)
        history.append(rec)
    rows_after = prediction_rows(loop.steps[-1], upstream) if loop.steps else val["rows"]
    figures = _figures(ctx, workdir, history, val.get("rows", []), rows_after)
    # a comparison that stopped the loop (no re-fit beat the model without it)
    last_cmp = (comparison_record(loop.comparisons[-1])
                if len(loop.comparisons) > len(loop.steps) else None)
    return {"history": history, "added": list(loop.effects), "stopped": loop.stopped,
            "stopped_comparison": last_cmp,
            "rows_before": val.get("rows", []), "rows_after": rows_after,
            "final": history[-1], "max_effects": ctx.study.model.max_effects,
            "figures": figures}


def _figures(ctx, workdir, history, before, after) -> list[dict]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from labkit.fileio import save_figure
    from labkit.study.lab_steps import _rel

    out = []
    fig, ax = plt.subplots(figsize=(4.8, 3.2))
    x = list(range(len(history)))
    ax.plot(x, [h["rmse_deg"] for h in history], "o-", label="RMSE")
    ax.plot(x, [abs(h["bias_deg"] or 0.0) for h in history], "s--", label="|bias|")
    sd = getattr(ctx.study, "repeatability_deg", None)
    if sd:
        # what a model right to the measurement noise would show
        ax.axhline(sd, color="k", lw=0.8, ls=":", label=f"lab repeatability {sd:g} deg")
    ax.set_xticks(x, [h["label"] for h in history], fontsize=8)
    ax.set_ylabel("model - lab (deg)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    path = save_figure(fig, workdir / "error_by_step.png", dpi=90)
    out.append({"path": _rel(ctx, path), "caption": "Error of the model at each step of the "
                "loop (base: friction alone)"})
    pts = [(b, a) for b in before for a in after
           if (a["sand"], a["grading"]) == (b["sand"], b["grading"])]
    if len(history) > 1 and pts:
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        ax.scatter([b["measured_deg"] for b, _ in pts], [b["predicted_deg"] for b, _ in pts],
                   marker="x", color="0.5", label=history[0]["label"])
        ax.scatter([a["measured_deg"] for _, a in pts], [a["predicted_deg"] for _, a in pts],
                   marker="o", label=history[-1]["label"])
        for b, a in pts:
            ax.annotate("", (a["measured_deg"], a["predicted_deg"]),
                        (b["measured_deg"], b["predicted_deg"]),
                        arrowprops={"arrowstyle": "->", "color": "0.7", "lw": 0.6})
        vals = [v for b, a in pts for v in (b["measured_deg"], b["predicted_deg"],
                                           a["predicted_deg"]) if v is not None]
        lo, hi = min(vals) - 2, max(vals) + 2
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel("measured angle (deg)")
        ax.set_ylabel("model angle (deg)")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
        path = save_figure(fig, workdir / "parity_before_after.png", dpi=90)
        out.append({"path": _rel(ctx, path), "caption": "Model against measurement before "
                    "(crosses) and after (circles) the effect was added"})
    return out
