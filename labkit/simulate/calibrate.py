"""Calibrate one model parameter so that the virtual test matches the lab angle of repose.

Algorithm (few DEM runs)
------------------------
1. Bracket: run the two ends of the allowed range; the angle minus the lab angle must change
   sign between them (otherwise the lab angle is out of the model's reach and we say so).
2. Illinois-modified regula falsi (a secant step that keeps the bracket): each step runs the
   new value with all seeds; stop when the mean angle is within ``tol_deg`` of the lab angle
   (default: the standard error of a mean over the seeds), when the bracket is narrower than
   ``xtol``, or after ``max_evals`` evaluations.
3. Surrogate: the line through the final bracket's two evaluations (angle = a + b p) gives
   the calibrated value ``p* = (theta_lab - a) / b`` and the local slope ``b``.

Uncertainty
-----------
``sigma_theta^2 = s_seed^2 / n_seeds + sigma_meas^2`` (pooled seed-to-seed spread of the
model, and the lab measurement's error), ``sigma_p = sigma_theta / |b|``. A flat response
(small ``|b|``) gives a large ``sigma_p``: the angle hardly constrains the parameter. With
three or more evaluations ``b`` is the smaller of the local secant's slope and that of a
least-squares line through all of them (noise can make the last narrow secant arbitrarily
steep), and with one seed per evaluation ``s_seed / sqrt(n_seeds)`` is replaced by the scatter
of the evaluations about that line.

Two parameters, one angle
-------------------------
:func:`calibration_ridge` calibrates parameter A at several fixed values of parameter B (e.g.
sliding friction against rolling resistance). When every pair matches the lab angle within its
uncertainty while A moves by more than its uncertainty, one angle cannot fix both: they trade
off along a ridge, and the statement says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from labkit.errors import InputError
from labkit.simulate.config import ReposeConfig
from labkit.simulate.runner import run_many

__all__ = ["Calibration", "calibrate", "calibrate_config", "calibrate_table",
           "calibration_ridge", "ridge_config", "Ridge", "pfc2d_calibrated", "MEASUREMENT_SD_DEG"]

#: One-sigma error of a lab angle read by drawing lines on a side photo (thesis Section 5.3
#: reads to 0.5 deg and averages two sides); our assumption, stated, not the thesis's.
MEASUREMENT_SD_DEG = 0.5


@dataclass(frozen=True)
class Calibration:
    """Result of one calibration.

    Attributes
    ----------
    param : str
        Dotted parameter name.
    value, sigma : float
        Calibrated value and its one-sigma uncertainty (NaN if not bracketed).
    target_deg : float
        Lab angle matched.
    slope_deg_per_unit : float
        d(angle)/d(param) of the surrogate line near the root.
    sigma_theta_deg : float
        Angle uncertainty used (seed spread and measurement error combined).
    seed_sd_deg : float
        Pooled seed-to-seed standard deviation of the model angle.
    status : {"converged", "max_evals", "not_bracketed"}
    evaluations : tuple of (value, mean_deg, sd_deg, n)
        Every evaluation, in order.
    runs : int
        DEM runs used (evaluations x seeds).
    statement : str
        One line saying what was found.
    """

    param: str
    value: float
    sigma: float
    target_deg: float
    slope_deg_per_unit: float
    sigma_theta_deg: float
    seed_sd_deg: float
    status: str
    evaluations: tuple
    runs: int
    statement: str
    extra: dict = field(default_factory=dict)


#: The keywords of :func:`labkit.simulate.run_many` the calibrations pass on.
RUN_KEYWORDS = ("scheduler", "store", "progress", "workers", "log_dir", "threads")


def _stats(angles):
    a = np.asarray(angles, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return math.nan, math.nan, 0
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else math.nan, int(a.size)


def calibrate(evaluate, target_deg: float, bracket=(0.2, 1.0), *, param: str = "friction",
              measurement_sd_deg: float = MEASUREMENT_SD_DEG, tol_deg: float | None = None,
              xtol: float | None = None, max_evals: int = 6) -> Calibration:
    """Find the parameter value whose model angle equals ``target_deg``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(value) -> sequence of angles`` (deg, one per seed; NaN for a failed pile).
    target_deg : float
        Lab angle of repose, deg.
    bracket : (float, float)
        Range searched; its two ends are evaluated first.
    measurement_sd_deg : float
        One-sigma error of the lab angle, deg.
    tol_deg : float, optional
        Stop when |model - lab| < tol_deg; default the standard error of a seed mean (at least
        0.1 deg).
    xtol : float, optional
        Stop when the bracket is narrower (default 1 % of the initial range).
    max_evals : int
        Most evaluations (each runs every seed), the two bracket ends included.

    Examples
    --------
    A smooth response theta(mu) = 20 + 20 mu with no noise and a lab angle of 35 deg: the root
    is mu = (35 - 20) / 20 = 0.75, the slope 20 deg per unit, so sigma = 0.5 / 20 = 0.025.

    >>> c = calibrate(lambda mu: [20 + 20 * mu] * 3, 35.0, (0.2, 1.0))
    >>> round(c.value, 6), round(c.slope_deg_per_unit, 6), round(c.sigma, 6), c.runs
    (0.75, 20.0, 0.025, 9)
    """
    lo, hi = float(bracket[0]), float(bracket[1])
    if not hi > lo:
        raise InputError(f"bracket must be (low, high) with high > low, got {bracket}",
                         field="bracket")
    if max_evals < 2:
        raise InputError("max_evals must be >= 2", field="max_evals")
    xtol = 0.01 * (hi - lo) if xtol is None else float(xtol)
    evals = []

    def ev(x):
        m, s, n = _stats(evaluate(x))
        evals.append((float(x), m, s, n))
        return m - target_deg

    def pooled_sd():
        num = sum((n - 1) * s * s for _, _, s, n in evals if n > 1 and np.isfinite(s))
        den = sum(n - 1 for _, _, s, n in evals if n > 1 and np.isfinite(s))
        return math.sqrt(num / den) if den else 0.0

    def n_seeds():
        ns = [n for *_, n in evals if n]
        return max(1, int(np.median(ns))) if ns else 1

    f_lo, f_hi = ev(lo), ev(hi)
    status = "max_evals"
    if not (np.isfinite(f_lo) and np.isfinite(f_hi)) or f_lo * f_hi > 0:
        sd = pooled_sd()
        near = lo if abs(f_lo) <= abs(f_hi) else hi
        reach = (f"{evals[0][1]:.1f} deg at {param} = {lo:g} and {evals[1][1]:.1f} deg at "
                 f"{hi:g}")
        stmt = (f"the lab angle {target_deg:.1f} deg is not between the model's {reach}: "
                f"{param} is not calibrated in [{lo:g}, {hi:g}] (nearest end {near:g})")
        return Calibration(param, math.nan, math.nan, float(target_deg), math.nan,
                           math.hypot(sd / math.sqrt(n_seeds()), measurement_sd_deg), sd,
                           "not_bracketed", tuple(evals), sum(e[3] for e in evals), stmt,
                           {"bracket": (lo, hi)})
    a, fa, b, fb = lo, f_lo, hi, f_hi      # a < b; fa, fb of opposite signs
    kept = None

    def close_enough():
        sd = pooled_sd()
        tol = tol_deg if tol_deg is not None else max(0.1, sd / math.sqrt(n_seeds()))
        return min(abs(e[1] - target_deg) for e in evals if np.isfinite(e[1])) < tol

    while True:
        if close_enough() or b - a < xtol:
            status = "converged"
            break
        if len(evals) >= max_evals:
            break
        x = a - fa * (b - a) / (fb - fa)
        x = min(max(x, a + 0.05 * (b - a)), b - 0.05 * (b - a))
        fx = ev(x)
        if not np.isfinite(fx):
            break
        if fx * fa > 0:            # root in [x, b]
            a, fa = x, fx
            if kept == "b":
                fb *= 0.5          # Illinois: halve an end kept twice so the bracket shrinks
            kept = "b"
        else:                      # root in [a, x]
            b, fb = x, fx
            if kept == "a":
                fa *= 0.5
            kept = "a"

    # surrogate: the line through the final bracket's two ends (real values, not the
    # Illinois-halved ones); the root of that line is the calibrated value
    real = {x: m for x, m, _, n in evals if n and np.isfinite(m)}
    xa, xb = (a, b) if a in real and b in real else (lo, hi)
    slope = (real[xb] - real[xa]) / (xb - xa)
    icpt = real[xa] - slope * xa
    overall = (f_hi - f_lo) / (hi - lo)
    if slope * overall <= 0:
        # noise turned the local line over: fall back to the bracket's secant
        slope = overall
        icpt = evals[0][1] - slope * lo
    value = (target_deg - icpt) / slope
    value = min(max(value, lo), hi)
    sd = pooled_sd()
    sig_model = sd / math.sqrt(n_seeds())
    noise = f"seed spread {sd:.2f} deg over {n_seeds()} seeds"
    pts = np.array([(x, m) for x, m, _, n in evals if n and np.isfinite(m)])
    if len(pts) >= 3 and np.ptp(pts[:, 0]) > 0:
        # the sensitivity also from a least-squares line through every evaluation: a noisy
        # model can make the last, narrow bracket's secant arbitrarily steep (and sigma
        # arbitrarily small); the smaller of the two slopes is the honest one
        coef = np.polyfit(pts[:, 0], pts[:, 1], 1)
        resid = pts[:, 1] - np.polyval(coef, pts[:, 0])
        s_res = math.sqrt(float(np.sum(resid ** 2)) / (len(pts) - 2)) if len(pts) > 2 else 0.0
        if coef[0] * slope <= 0:
            slope = 0.0
        elif abs(coef[0]) < abs(slope):
            slope = float(coef[0])
        if not any(n > 1 and np.isfinite(sv) for _, _, sv, n in evals):
            # one seed per evaluation: the scatter about the line is the model's noise
            sig_model = s_res
            noise = f"model scatter {s_res:.2f} deg about the fitted line (1 seed per run)"
    sig_theta = math.hypot(sig_model, measurement_sd_deg)
    sigma = sig_theta / abs(slope) if slope else math.inf
    stmt = (f"{param} = {value:.3f} +/- {sigma:.3f} matches {target_deg:.1f} deg "
            f"(slope {slope:.1f} deg per unit, angle sigma {sig_theta:.2f} deg from {noise}"
            f" and measurement {measurement_sd_deg:.2f} deg;"
            f" {len(evals)} evaluations, {status})")
    if not slope:
        stmt += "; the angle does not respond measurably to this parameter here"
    return Calibration(param, float(value), float(sigma), float(target_deg), float(slope),
                       float(sig_theta), float(sd), status, tuple(evals),
                       sum(e[3] for e in evals), stmt, {"bracket": (lo, hi)})


def _evaluator(config: ReposeConfig, param: str, seeds, run_kwargs):
    def evaluate(value):
        runs = run_many([config.with_params({param: float(value)})], seeds, **run_kwargs)
        return [r.mean_deg for r in runs]
    return evaluate


def calibrate_config(config: ReposeConfig, target_deg: float, param: str = "friction",
                     bracket=(0.2, 1.0), seeds=3, **kwargs) -> Calibration:
    """:func:`calibrate` with the DEM: ``config`` with ``param`` set, run over ``seeds``.

    Keywords ``scheduler, store, progress, workers, log_dir, threads`` go to
    :func:`~labkit.simulate.run_many`; the others to :func:`calibrate`.
    """
    config.get(param)  # validates the name
    run_kw = {k: kwargs.pop(k) for k in RUN_KEYWORDS if k in kwargs}
    run_kw.setdefault("progress", False)
    return calibrate(_evaluator(config, param, seeds, run_kw), target_deg, bracket,
                     param=param, **kwargs)


def pfc2d_calibrated() -> pd.DataFrame:
    """The thesis's calibrated PFC2D friction (Tables 8.2, 8.3)."""
    import csv
    from importlib import resources

    with resources.files("labkit.simulate").joinpath(
            "data/calibrated_friction_pfc2d.csv").open() as fh:
        df = pd.DataFrame(list(csv.DictReader(fh)))
    for c in ("friction", "repose_lab_deg"):
        df[c] = df[c].astype(float)
    return df


def calibrate_table(base: ReposeConfig, targets, param: str = "friction",
                    bracket=(0.2, 1.0), seeds=3, **kwargs):
    """Calibrate per (sand, grading) against lab angles: Table 8.2 / 8.3 form.

    Parameters
    ----------
    targets : iterable of (sand, grading, lab_deg)
    Returns
    -------
    (DataFrame, list of Calibration)
        Columns: sand, grading, <param>, sigma, lab_deg, model_deg_nearest, runs, status,
        pfc2d_friction (thesis Table 8.2/8.3, for ``param == "friction"``), diff.
    """
    ref = pfc2d_calibrated().set_index(["sand", "grading"])["friction"]
    rows, cals = [], []
    for sand, grading, lab in targets:
        cfg = base.with_params({"sand": sand, "grading": grading})
        cal = calibrate_config(cfg, float(lab), param, bracket, seeds, **dict(kwargs))
        cals.append(cal)
        best = min(cal.evaluations, key=lambda e: abs(e[1] - lab) if np.isfinite(e[1])
                   else math.inf)
        pfc = float(ref.get((sand, grading), math.nan)) if param == "friction" else math.nan
        rows.append({"sand": sand, "grading": grading, param: round(cal.value, 3),
                     "sigma": round(cal.sigma, 3), "lab_deg": float(lab),
                     "model_deg_nearest": round(best[1], 2), "runs": cal.runs,
                     "status": cal.status, "pfc2d_friction": pfc,
                     "diff": round(cal.value - pfc, 3) if np.isfinite(pfc) else math.nan})
    return pd.DataFrame(rows), cals


@dataclass(frozen=True)
class Ridge:
    """Calibrations of ``param_a`` at fixed values of ``param_b`` and the verdict."""

    param_a: str
    param_b: str
    table: pd.DataFrame
    trade_off: bool
    statement: str
    calibrations: tuple = ()


def calibration_ridge(evaluate2, target_deg: float, param_a: str, bracket_a, param_b: str,
                      values_b, **kwargs) -> Ridge:
    """Calibrate ``param_a`` at each fixed ``param_b``: the iso-angle ridge.

    ``evaluate2(a, b) -> angles``. ``trade_off`` is True when at least two values of B give a
    calibrated A and those A differ by more than twice their combined uncertainty: one angle
    then cannot fix both parameters.

    Examples
    --------
    theta = 20 + 20 mu + 50 mu_r: at mu_r = 0 the lab 35 deg needs mu = 0.75; at 0.1, 0.5:

    >>> rdg = calibration_ridge(lambda a, b: [20 + 20 * a + 50 * b] * 2, 35.0,
    ...                         "friction", (0.2, 1.0), "mu_r", [0.0, 0.1])
    >>> rdg.table["friction"].round(3).tolist(), rdg.trade_off
    ([0.75, 0.5], True)
    """
    rows, cals = [], []
    for vb in values_b:
        cal = calibrate(lambda a, vb=vb: evaluate2(a, vb), target_deg, bracket_a,
                        param=param_a, **kwargs)
        cals.append(cal)
        rows.append({param_b: float(vb), param_a: cal.value, "sigma": cal.sigma,
                     "status": cal.status, "runs": cal.runs})
    table = pd.DataFrame(rows)
    ok = table[np.isfinite(table[param_a])]
    trade = False
    if len(ok) >= 2:
        i, j = ok[param_a].idxmin(), ok[param_a].idxmax()
        spread = ok.loc[j, param_a] - ok.loc[i, param_a]
        trade = bool(spread > 2 * math.hypot(ok.loc[i, "sigma"], ok.loc[j, "sigma"]))
    if trade:
        pairs = ", ".join(f"({r[param_a]:.3f}, {r[param_b]:g})" for _, r in ok.iterrows())
        stmt = (f"one angle cannot fix two parameters: every pair ({param_a}, {param_b}) = "
                f"{pairs} gives {target_deg:.1f} deg within its uncertainty; {param_a} and "
                f"{param_b} trade off along a ridge. Fix one from another test (or a shape "
                "measurement) before calibrating the other.")
    elif len(ok) >= 2:
        stmt = (f"{param_a} calibrates to the same value within its uncertainty for every "
                f"{param_b} tried: {param_b} has no visible effect on the angle here")
    else:
        stmt = (f"{param_a} could be calibrated for {len(ok)} of {len(table)} values of "
                f"{param_b}; no ridge can be traced")
    out_of_reach = []
    for vb, cal in zip(values_b, cals, strict=True):
        if cal.status == "not_bracketed":
            lo_deg, hi_deg = cal.evaluations[0][1], cal.evaluations[1][1]
            side = ("above" if min(lo_deg, hi_deg) > target_deg else
                    "below" if max(lo_deg, hi_deg) < target_deg else "around")
            out_of_reach.append(f"at {param_b} = {vb:g} the model is {side} {target_deg:.1f} "
                                f"deg over the whole {param_a} range ({lo_deg:.1f} to "
                                f"{hi_deg:.1f} deg)")
    if out_of_reach:
        stmt += "; " + "; ".join(out_of_reach)
        if any("above" in t or "below" in t for t in out_of_reach) and len(ok):
            stmt += (f" -- {param_b} moves the angle as much as the whole {param_a} range: "
                     f"the two trade off, and one angle cannot fix both")
            trade = True
    return Ridge(param_a, param_b, table, trade, stmt, tuple(cals))


def ridge_config(config: ReposeConfig, target_deg: float, param_a: str, bracket_a,
                 param_b: str, values_b, seeds=3, **kwargs) -> Ridge:
    """:func:`calibration_ridge` with the DEM (``run_many`` keywords as in
    :func:`calibrate_config`)."""
    config.get(param_a)
    run_kw = {k: kwargs.pop(k) for k in RUN_KEYWORDS if k in kwargs}
    run_kw.setdefault("progress", False)

    def evaluate2(a, b):
        runs = run_many([config.with_params({param_a: float(a), param_b: float(b)})], seeds,
                        **run_kw)
        return [r.mean_deg for r in runs]

    return calibration_ridge(evaluate2, target_deg, param_a, bracket_a, param_b, values_b,
                             **kwargs)
