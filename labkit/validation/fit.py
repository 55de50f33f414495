"""Calibration of the model's free parameters against all measurement rows at once.

The model is reached only through a *predictor*, a callable

    ``predict(configs, seeds) -> ndarray of shape (len(configs), len(seeds))``

that returns the predicted angle of repose (deg) of each flat configuration (dotted
names, see :mod:`labkit.validation.modelfile`) for each seed. The DEM predictor is
:func:`labkit.validation.dem.dem_predictor`; tests use exact analytic ones.

Method: weighted Gauss-Newton with finite-difference sensitivities. Every seed is run
at the base point and at each perturbed point (common random numbers), so a
sensitivity is the mean of per-seed differences and its standard error is their spread.
All labels of a per-column parameter are perturbed in one batch because they act on
disjoint rows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from labkit.errors import ComputationError, InputError
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["Predictor", "Parameterization", "Calibration", "calibrate", "evaluate", "run_predictor",
           "metrics", "seed_se", "SeedPool", "config_groups", "shift_detectable", "shift_se",
           "DETECT_SE", "MAX_WIDEN"]

Predictor = Callable[[list[dict], Sequence[int]], np.ndarray]


@dataclass(frozen=True)
class Parameterization:
    """The free parameters of ``model`` laid out as a vector for ``table``'s rows.

    Column ``j`` is parameter ``names[j]`` at label ``levels[j]`` (``None`` for a global
    parameter); ``masks[j]`` marks the rows it acts on.
    """

    names: tuple[str, ...]
    levels: tuple
    masks: np.ndarray          # (p, n) bool
    start: np.ndarray
    step: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    base: tuple                # per row: flat configuration without the free parameters

    @classmethod
    def build(cls, model: ModelFile, table: MeasurementTable) -> Parameterization:
        rows = table.frame.to_dict("records")
        fixed = model.fixed_config()
        base = []
        for i, row in enumerate(rows):
            try:
                cfg = dict(fixed)
                cfg.update(model.row_config(row))
            except InputError as exc:
                raise InputError(exc.message, file=table.source, row=i + 1,
                                 field=exc.field) from None
            base.append(cfg)
        names, levels, masks, start, step, lo, hi = [], [], [], [], [], [], []
        n = len(rows)
        for p in model.calibrate:
            if p.per is None:
                labs = [None]
            else:
                if p.per not in table.frame.columns:
                    raise InputError(f"parameter '{p.name}' is calibrated per '{p.per}' but "
                                     "the measurements have no such column",
                                     file=table.source, field=p.per)
                labs = sorted(table.frame[p.per].astype(str).unique())
            for lab in labs:
                m = (np.ones(n, bool) if lab is None
                     else (table.frame[p.per].astype(str) == lab).to_numpy())
                names.append(p.name)
                levels.append(lab)
                masks.append(m)
                start.append(p.start_for(lab))
                step.append(p.step)
                lo.append(p.lower)
                hi.append(p.upper)
        return cls(names=tuple(names), levels=tuple(levels),
                   masks=np.array(masks, bool).reshape(len(names), n),
                   start=np.array(start, float), step=np.array(step, float),
                   lower=np.array(lo, float), upper=np.array(hi, float), base=tuple(base))

    @property
    def labels(self) -> list[str]:
        """Printable names, ``name[label]`` for per-column parameters."""
        return [n if lv is None else f"{n}[{lv}]" for n, lv in zip(self.names, self.levels,
                                                                  strict=True)]

    def configs(self, theta: np.ndarray, rows=None) -> list[dict]:
        """Flat configuration of each row (or of the rows in ``rows``) at ``theta``."""
        idx = range(len(self.base)) if rows is None else rows
        out = []
        for i in idx:
            cfg = dict(self.base[i])
            for j in range(len(self.names)):
                if self.masks[j, i]:
                    cfg[self.names[j]] = float(theta[j])
            out.append(cfg)
        return out

    def clip(self, theta: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(theta, self.lower), self.upper)

    def groups(self) -> list[np.ndarray]:
        """Column indices that can be perturbed together (same parameter, disjoint rows)."""
        out: dict[str, list[int]] = {}
        for j, n in enumerate(self.names):
            out.setdefault(n, []).append(j)
        return [np.array(v) for v in out.values()]


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate` (angles in deg; residual = measured - predicted).

    ``jacobian[i, j]`` is d(predicted angle of row i)/d(parameter j), deg per unit,
    with its standard error ``jacobian_se`` from the seed-to-seed spread of the
    per-seed differences.
    """

    labels: tuple[str, ...]
    theta: np.ndarray
    se: np.ndarray
    cov: np.ndarray
    runs: np.ndarray            # (n, seeds) predicted angles at theta
    predicted: np.ndarray       # mean over seeds
    spread: np.ndarray          # seed-to-seed standard deviation per row
    model_se: np.ndarray        # standard error of the mean prediction used in the weights
    sigma_total: np.ndarray     # sqrt(measurement sd^2 + model_se^2)
    residual: np.ndarray
    jacobian: np.ndarray
    jacobian_se: np.ndarray
    chi2: float
    dof: int
    iterations: int
    n_runs: int
    converged: bool
    chi2_path: tuple = ()
    warnings: tuple = ()
    seeds: tuple = ()
    param: Parameterization | None = field(default=None, repr=False)

    @property
    def params(self) -> dict:
        """Calibrated value per label."""
        return {lab: float(v) for lab, v in zip(self.labels, self.theta, strict=True)}

    def start_values(self) -> dict:
        """Calibrated values as ``ModelFile.with_start`` takes them (name -> value, or
        name -> {label: value})."""
        out: dict = {}
        for name, lv, v in zip(self.param.names, self.param.levels, self.theta, strict=True):
            if lv is None:
                out[name] = float(v)
            else:
                out.setdefault(name, {})[lv] = float(v)
        return out

    def warm_start_values(self) -> dict:
        """:meth:`start_values` for the next fit (with an effect added): a value the
        residual left stuck on a bound (:meth:`at_bound`, the symptom of what the model
        lacked) goes back to where this fit started it; a fit started in that corner sits
        where the angle no longer follows the parameter."""
        stuck = self.at_bound()
        theta = np.where(stuck, self.param.clip(self.param.start), self.theta)
        out: dict = {}
        for name, lv, v in zip(self.param.names, self.param.levels, theta, strict=True):
            if lv is None:
                out[name] = float(v)
            else:
                out.setdefault(name, {})[lv] = float(v)
        return out

    def neg2_log_likelihood(self) -> float:
        """Gaussian -2 log-likelihood of the fit, ``chi2 + sum(ln sigma_i^2)`` (constant
        dropped): what compares fits whose rows carry different uncertainties. Each fit
        weighs its rows by its own seed scatter, so where the runs scatter widely (grains
        so cohesive the bed sticks and breaks away) chi-square alone is small however far
        the angles lie."""
        return float(self.chi2 + np.sum(np.log(self.sigma_total ** 2)))

    def residual_cov(self) -> np.ndarray:
        """Covariance of the residuals, deg^2: ``sigma_total^2`` on the diagonal and
        ``model_se_i model_se_j`` between rows that share a configuration, whose seed
        means are one draw (:func:`config_groups`); zero between the others.

        >>> c = Calibration(labels=(), theta=np.zeros(0), se=np.zeros(0), cov=np.zeros((0, 0)),
        ...     runs=np.array([[30.0, 31.0], [30.0, 31.0], [29.0, 32.0]]),
        ...     predicted=np.zeros(3), spread=np.zeros(3), model_se=np.full(3, 0.4),
        ...     sigma_total=np.full(3, 0.5), residual=np.zeros(3), jacobian=np.zeros((3, 0)),
        ...     jacobian_se=np.zeros((3, 0)), chi2=0.0, dof=3, iterations=0, n_runs=6,
        ...     converged=True)
        >>> c.residual_cov().round(2).tolist()   # rows 1 and 2 share 0.4 * 0.4
        [[0.25, 0.16, 0.0], [0.16, 0.25, 0.0], [0.0, 0.0, 0.25]]
        """
        g = config_groups(self.runs)
        cov = np.where(g[:, None] == g[None, :], np.outer(self.model_se, self.model_se), 0.0)
        cov[np.diag_indices_from(cov)] = np.asarray(self.sigma_total, float) ** 2
        return cov

    def at_bound(self) -> np.ndarray:
        """Boolean per calibrated value: on a bound, with the residual pushing it further
        out (chi-square would fall beyond the bound: ``J^T W^2 r`` points outward), so it
        cannot absorb any more of the residual in that direction (an active constraint).
        """
        if self.param is None or not len(self.theta):
            return np.zeros(len(self.theta), bool)
        g = (self.jacobian / self.sigma_total[:, None] ** 2).T @ self.residual
        up = np.abs(self.theta - self.param.upper) < 1e-12
        lo = np.abs(self.theta - self.param.lower) < 1e-12
        return (up & (g > 0)) | (lo & (g < 0))

    def table(self) -> pd.DataFrame:
        """One row per calibrated value with its standard error."""
        return pd.DataFrame({"parameter": list(self.labels), "value": self.theta,
                             "se": self.se})


def metrics(measured: np.ndarray, predicted: np.ndarray) -> dict:
    """RMSE, MAE and bias (mean of predicted - measured), deg.

    >>> metrics(np.array([30.0, 32.0]), np.array([31.0, 31.0]))
    {'rmse_deg': 1.0, 'mae_deg': 1.0, 'bias_deg': 0.0, 'n': 2}
    """
    d = np.asarray(predicted, float) - np.asarray(measured, float)
    return {"rmse_deg": float(np.sqrt(np.mean(d**2))), "mae_deg": float(np.mean(np.abs(d))),
            "bias_deg": float(np.mean(d)), "n": int(d.size)}


def run_predictor(predict: Predictor, configs: list[dict], seeds) -> np.ndarray:
    out = np.asarray(predict(configs, list(seeds)), float)
    if out.shape != (len(configs), len(seeds)):
        raise ComputationError(f"predictor returned shape {out.shape}, expected "
                               f"{(len(configs), len(seeds))}")
    if not np.all(np.isfinite(out)):
        raise ComputationError("predictor returned a non-finite angle")
    return out


def config_groups(runs: np.ndarray) -> np.ndarray:
    """Group number per row of ``runs`` (rows x seeds): rows whose runs are identical
    share one configuration. The model is deterministic for a given configuration and
    seed, so two rows the model cannot tell apart (differing only in a column it does
    not read) run the same angles; distinct configurations do not repeat a float angle.

    >>> config_groups(np.array([[30.0, 31.0], [29.0, 32.0], [30.0, 31.0]])).tolist()
    [0, 1, 0]
    >>> config_groups(np.array([[np.nan, 31.0], [np.nan, 31.0]])).tolist()
    [0, 1]
    """
    runs = np.asarray(runs, float)
    first: dict[bytes, int] = {}
    # a row with a failed run (NaN) is alone: failures say nothing of the configuration
    return np.array([first.setdefault(row.tobytes() if np.isfinite(row).all() else i,
                                      len(first)) for i, row in enumerate(runs)], int)


class SeedPool:
    """Seed-to-seed variance pooled over every distinct configuration a fit has run.

    One evaluation's spread rests on few degrees of freedom: a 13-row design with two
    distinct configurations and two seeds gives 2, and its seed sd read 0.23 deg there
    while the same configurations' seed means jumped by 0.85 deg (sd) between frictions
    0.40-0.56 (randomized drum benchmark, seed 13 case R6). Every evaluation the fit makes
    (start, finite differences, trials) is a fresh draw of the same scatter, so each
    distinct row of runs adds its ``seeds - 1`` degrees of freedom once; rows that share a
    configuration share their runs and count once.
    """

    def __init__(self):
        self._seen: set[bytes] = set()
        self.ss = 0.0
        self.dof = 0

    def add(self, runs: np.ndarray) -> None:
        """Add the distinct rows of ``runs`` (rows x seeds, deg) not added before."""
        runs = np.asarray(runs, float)
        if runs.ndim != 2 or runs.shape[1] < 2:
            return
        for row in runs:
            key = row.tobytes()
            if key in self._seen or not np.isfinite(row).all():
                continue
            self._seen.add(key)
            self.ss += float(np.sum((row - row.mean()) ** 2))
            self.dof += runs.shape[1] - 1

    @property
    def sd(self) -> float | None:
        """Pooled seed sd of one run, deg (None before any degree of freedom)."""
        return math.sqrt(self.ss / self.dof) if self.dof else None


def _model_se(runs: np.ndarray, model_sd: float | None,
              pool: SeedPool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-row seed spread and the standard error of the mean used in the weights.

    The seed variance is pooled: over ``pool`` (every configuration the fit has run) when
    given, else over the distinct rows of ``runs`` (two seeds per row give a poor variance
    each; rows sharing a configuration are one draw). ``model_sd`` is a floor.
    """
    n, s = runs.shape
    if s > 1:
        spread = runs.std(axis=1, ddof=1)
        if pool is None:
            pool = SeedPool()
            pool.add(runs)
        pooled = pool.sd if pool.sd is not None else 0.0
    else:
        spread = np.full(n, np.nan)
        pooled = 0.0 if model_sd is None else float(model_sd)
    if model_sd is not None and s > 1:
        pooled = max(pooled, float(model_sd))
    return spread, np.full(n, pooled / math.sqrt(s))


def evaluate(predict: Predictor, param: Parameterization, theta: np.ndarray, seeds,
             rows=None) -> np.ndarray:
    """Predicted angles (rows x seeds) at ``theta``."""
    return run_predictor(predict, param.configs(theta, rows), seeds)


#: A finite difference (or a signature's probe) must move the mean angle of its rows by at
#: least this many standard errors of that shift (RMS over the rows, :func:`shift_se`);
#: otherwise the step is doubled, at most ``MAX_WIDEN`` times (noisy models: a change
#: buried in the seed scatter is a random sensitivity).
DETECT_SE = 3.0
MAX_WIDEN = 2
#: Trial points per Levenberg-Marquardt step before the fit stops (converged only when the
#: linearised model expects no gain either).
LM_TRIES = 4
#: The line search after an accepted step tries the residual secant's minimum when it lies
#: beyond this many steps, and never further than LINE_SEARCH_MAX steps.
LINE_SEARCH_MIN = 1.3
LINE_SEARCH_MAX = 4.0
#: A step shorter than ``tol`` finite-difference steps ends the fit only when it lowered
#: chi-square by less than this (noise units).
SMALL_STEP_GAIN = 1.0


def seed_se(runs: np.ndarray) -> np.ndarray:
    """Per-row standard error (deg) of the seed mean of ``runs`` (rows x seeds): the
    row's seed sd (``ddof=1``) over ``sqrt(seeds)``; zeros where there is one seed.

    >>> seed_se(np.array([[1.0, 1.2], [0.5, 0.5]])).round(4)   # sd 0.1414 / sqrt(2)
    array([0.1, 0. ])
    """
    runs = np.asarray(runs, float)
    if runs.ndim != 2 or runs.shape[1] < 2:
        return np.zeros(runs.shape[0] if runs.ndim else 0)
    return runs.std(axis=1, ddof=1) / math.sqrt(runs.shape[1])


def shift_se(diff: np.ndarray, noise_se: float | None = None) -> float | None:
    """Standard error (deg) of the row mean shifts of ``diff`` (rows x seeds, perturbed
    minus base runs, same seeds): the seed-to-seed sd of the differences pooled over the
    rows, over ``sqrt(seeds)`` (common random numbers cancel what they can). With one seed,
    ``sqrt(2)`` times ``noise_se`` (the standard error of one seed mean), or None.

    >>> round(shift_se(np.array([[1.0, 1.2], [0.5, 0.3]])), 4)   # sd 0.1414 / sqrt(2)
    0.1
    """
    diff = np.asarray(diff, float)
    if diff.ndim == 2 and diff.shape[1] > 1 and diff.shape[0]:
        return math.sqrt(float(np.mean(diff.var(axis=1, ddof=1))) / diff.shape[1])
    return math.sqrt(2.0) * noise_se if noise_se else None


def shift_detectable(shift: np.ndarray, se: float | None) -> bool:
    """Whether row mean shifts ``shift`` (deg) stand out of their noise: RMS at least
    ``DETECT_SE`` times their standard error ``se`` (None: no estimate, so yes).

    >>> shift_detectable(np.array([0.5, -0.5]), 0.2)       # 0.5 < 3 x 0.2
    False
    >>> shift_detectable(np.array([1.0, 0.9]), 0.2)
    True
    """
    if se is None:
        return True
    rms = float(np.sqrt(np.mean(np.square(shift)))) if np.size(shift) else 0.0
    return rms >= DETECT_SE * se


def _fd_step(theta, step, lower, upper):
    """The finite-difference step from ``theta``: ``+step``, else ``-step``, else as far
    as the bounds leave on the roomier side.

    >>> _fd_step(0.5, 0.1, 0.0, 1.0), _fd_step(0.95, 0.1, 0.0, 1.0), _fd_step(0.3, 0.9, 0.0, 1.0)
    (0.1, -0.1, 0.7)
    """
    if theta + step <= upper:
        return step
    if theta - step >= lower:
        return -step
    return upper - theta if upper - theta >= theta - lower else lower - theta


def _jacobian(predict, param, theta, runs0, seeds, noise_se=None, tried=None):
    """Finite-difference sensitivities (rows x parameters) and their seed errors.

    A group's step is doubled (at most ``MAX_WIDEN`` times a call, to at most half the
    range) while the change it makes is not :func:`shift_detectable`;
    ``param.step`` keeps the widened step for the following iterations. Returns
    ``(jac, jse, runs)``. Every perturbed point run is appended to ``tried`` (a list, when
    given) as ``(theta, rows, runs of those rows)``: they are model evaluations like any
    other, which the fit falls back on (:func:`calibrate`).
    """
    n = len(param.base)
    p = len(param.names)
    jac = np.zeros((n, p))
    jse = np.zeros((n, p))
    count = 0
    for grp in param.groups():
        rows = np.flatnonzero(param.masks[grp].any(axis=0))
        for widen in range(MAX_WIDEN + 1):
            t = theta.copy()
            h = np.empty(len(grp))
            for k, j in enumerate(grp):
                h[k] = _fd_step(theta[j], param.step[j], param.lower[j], param.upper[j])
                t[j] = theta[j] + h[k]
            pert = evaluate(predict, param, t, seeds, rows)
            count += pert.size
            if tried is not None:
                tried.append((t, rows, pert))
            diff = pert - runs0[rows]
            half = [0.5 * (param.upper[j] - param.lower[j]) for j in grp]
            room = any(param.step[j] < hf for j, hf in zip(grp, half, strict=True))
            if (widen == MAX_WIDEN or not room
                    or shift_detectable(diff.mean(axis=1), shift_se(diff, noise_se))):
                break
            for j, hf in zip(grp, half, strict=True):
                param.step[j] = min(2.0 * param.step[j], hf)
        for k, j in enumerate(grp):
            sel = np.flatnonzero(param.masks[j][rows])
            d = (pert[sel] - runs0[rows[sel]]) / h[k]
            jac[rows[sel], j] = d.mean(axis=1)
            jse[rows[sel], j] = seed_se(d)
    return jac, jse, count


def _best_fd_point(points, runs, chi2_of):
    """The finite-difference point of lowest chi-square, when below that of ``runs``, as
    ``(theta, runs, chi2, sigma)``; else None.

    Why: where the angle barely follows a parameter, its finite difference is doubled
    until the step spans much of the range, and the secant over it can point the wrong
    way. Every Gauss-Newton and coordinate trial then goes downhill in the model and up
    in chi-square, while a point already run lies lower. Seed 9 R2 of the randomized
    drum benchmark (no hidden effect, two-ball clumps): from friction 0.4 (chi2 27.3),
    the difference to 0.8 read -0.04 deg and sent every trial towards 0.05, yet the
    point at 0.6 had been run on the way. The truth, 0.63, gives chi2 7.9.
    """
    best = None
    # every point's runs are in the seed pool already (calibrate adds them as the
    # Jacobian returns), so one chi-square of the current point serves them all
    chi2 = chi2_of(runs)[0]
    for t, rows, part in points:
        trial = runs.copy()
        trial[rows] = part
        c, sg = chi2_of(trial)
        if c < chi2 - 1e-9 and (best is None or c < best[2]):
            best = (t.copy(), trial, c, sg)
    return best


def _coordinate_step(predict, param, theta, runs, js, g, seeds, chi2_of):
    """One parameter's own Gauss-Newton step, run on the rows it acts on only: the
    parameters in order of the chi-square their step alone is expected to remove (at
    least one unit), each tried at its full and half step; the first that lowers chi-square
    is taken. ``js`` is the weighted Jacobian in step units and ``g = js^T r``. Returns
    ``((theta, runs, chi2, sigma) or None, runs_done)``: the runs of trials that failed
    count too."""
    col = np.sum(js * js, axis=0)
    expect = np.where(col > 0, g * g / np.where(col > 0, col, 1.0), 0.0)
    done = 0
    for j in np.argsort(-expect):
        if expect[j] < 1.0:
            break
        rows = np.flatnonzero(param.masks[j])
        for frac in (1.0, 0.5):
            t = theta.copy()
            t[j] = theta[j] + frac * g[j] / col[j] * param.step[j]
            t = param.clip(t)
            if t[j] == theta[j]:
                break
            try:
                part = evaluate(predict, param, t, seeds, rows=rows)
            except ComputationError:
                continue
            done += part.size
            trial = runs.copy()
            trial[rows] = part
            chi2_t, sig_t = chi2_of(trial)
            # the trial's runs joined the seed pool: the current point is re-read at it
            if chi2_t < chi2_of(runs)[0] - 1e-9:
                return (t, trial, chi2_t, sig_t), done
    return None, done


def calibrate(predict: Predictor, model: ModelFile, table: MeasurementTable, *,
              seeds: Sequence[int] | None = None, max_iter: int = 6,
              model_sd_deg: float | None = None, tol: float = 0.05) -> Calibration:
    """Fit the model's ``[[calibrate]]`` parameters to all rows (weighted Gauss-Newton).

    Parameters
    ----------
    predict : Predictor
        ``predict(configs, seeds) -> (n, seeds)`` angles, deg.
    model : ModelFile
        Set-up, effects and free parameters (with start, step, bounds).
    table : MeasurementTable
        The measurements (angle, sd, conditions).
    seeds : sequence of int, optional
        Seeds run for every configuration (the model's ``seeds`` by default).
    max_iter : int
        Most Gauss-Newton steps; each costs ``rows x seeds x (1 + parameters)`` runs.
    model_sd_deg : float, optional
        Floor on the seed-to-seed sd of one run, deg (needed with one seed).
    tol : float
        Stop when every step is below ``tol`` times the parameter's finite-difference
        step, or chi-square falls by less than ``tol`` (in noise units).

    Returns
    -------
    Calibration

    Notes
    -----
    Weights are ``1/sigma_i^2`` with ``sigma_i^2 = s_i^2 + s_model^2/S`` (measurement sd
    ``s_i``, seed sd ``s_model`` pooled over every distinct configuration the fit runs,
    :class:`SeedPool`; ``S`` seeds). The step is Levenberg-Marquardt's,
    ``(J^T W^2 J + lambda diag(J^T W^2 J)) dtheta = J^T W^2 r`` (Marquardt 1963,
    doi:10.1137/0111030), clipped to the bounds; when chi-square rises ``lambda`` becomes
    ``max(10 lambda, 1)`` (at most ``LM_TRIES`` tries a step). A trial point where the
    predictor raises :class:`ComputationError` (no angle) is a rejected step too, retried
    the same way, and listed in the warnings. The covariance is
    ``(J^T W^2 J)^-1`` times ``max(1, chi2/dof)`` (the Birge ratio, so an underfitting model
    widens its intervals). The Jacobian reported is the one of the last step (the parameters
    moved by less than its tolerance since). A finite-difference step whose change is lost
    in the seed scatter is doubled first (:func:`shift_detectable`). After an accepted
    step, a line search tries the step length that minimises the residuals' secant (the
    residual taken linear in the length between the start and the step) when that lies
    beyond ``LINE_SEARCH_MIN`` steps (a first-order step runs short where the response
    flattens). The fit reports ``converged`` when a step lowers chi-square by less than
    ``tol``, or changes the parameters by less than ``tol`` and chi-square by less than
    :data:`SMALL_STEP_GAIN`, or when no trial step lowers chi-square and the linearised
    model expects less than one unit of gain; otherwise it says why it stopped.
    """
    seeds = tuple(model.seeds if seeds is None else seeds)
    param = Parameterization.build(model, table)
    y, s_meas = table.y, table.sigma
    n, p = len(y), len(param.names)
    theta = param.clip(param.start.copy())
    runs = evaluate(predict, param, theta, seeds)
    n_runs = runs.size
    warnings: list[str] = []

    # the seed variance pooled over every run of the fit; chi-squares are compared at the
    # pool's current value (each comparison re-reads the current point's)
    pool = SeedPool()

    def chi2_of(r):
        pool.add(r)
        spread, mse = _model_se(r, model_sd_deg, pool)
        sig = np.sqrt(s_meas**2 + mse**2)
        res = y - r.mean(axis=1)
        return float(np.sum((res / sig) ** 2)), sig

    chi2, sig = chi2_of(runs)
    path = [chi2]
    jac = np.zeros((n, p))
    jse = np.zeros((n, p))
    converged = p == 0
    stopped_early = False      # no step lowered chi-square though a gain was expected
    it = 0
    lam = 1e-3
    while p and it < max_iter:
        it += 1
        fd_points: list = []
        jac, jse, cnt = _jacobian(predict, param, theta, runs, seeds,
                                  noise_se=float(_model_se(runs, model_sd_deg, pool)[1][0]),
                                  tried=fd_points)
        n_runs += cnt
        for _t, _rows, part in fd_points:
            pool.add(part)
        chi2, sig = chi2_of(runs)
        jw = jac / sig[:, None]
        rw = (y - runs.mean(axis=1)) / sig
        if np.linalg.matrix_rank(jw) < p:
            dead = [param.labels[j] for j in range(p) if not np.any(jw[:, j])]
            warnings.append("sensitivity matrix is rank deficient"
                            + (f" (no effect of {dead})" if dead else "")
                            + "; parameters along its null space are not determined")
        # Levenberg-Marquardt: parameters scaled by their finite-difference steps so
        # the damping treats them alike; lam grows tenfold after a rejected step.
        js = jw * param.step[None, :]
        jtj = js.T @ js
        g = js.T @ rw
        accepted = False
        for _try in range(LM_TRIES):
            a = jtj + lam * np.diag(np.maximum(np.diag(jtj), 1e-12 * max(jtj.max(), 1e-300)))
            step = np.linalg.lstsq(a, g, rcond=1e-12)[0] * param.step
            t_new = param.clip(theta + step)
            if np.allclose(t_new, theta):
                break
            try:
                runs_new = evaluate(predict, param, t_new, seeds)
            except ComputationError as exc:
                # the model has no angle there (e.g. no pile on a frictionless plate): a
                # rejected step, retried at least halved (lambda >= 1)
                where = ", ".join(f"{lb}={v:.4g}"
                                  for lb, v in zip(param.labels, t_new, strict=True))
                warnings.append(f"step to {where} rejected: {exc}")
                lam = max(lam * 10.0, 1.0)
                continue
            n_runs += runs_new.size
            chi2_new, sig_new = chi2_of(runs_new)
            chi2, sig = chi2_of(runs)
            if chi2_new <= chi2 + 1e-9:
                accepted = True
                lam = max(lam / 10.0, 1e-6)
                break
            # from lambda >= 1 on, each retry shrinks the step (1/2, 1/11, 1/101 of the
            # Gauss-Newton step for a diagonal J^T J): tenfold from 1e-3 would retry
            # three near-identical steps
            lam = max(lam * 10.0, 1.0)
        if not accepted:
            # the joint step failed; one parameter at a time, each on its own rows, may
            # still go down (a per-plate friction on a slipping bed, where the joint step's
            # other components are what the noise rejects)
            moved, cnt = _coordinate_step(predict, param, theta, runs, js, g, seeds,
                                          chi2_of)
            n_runs += cnt
            if moved is None:
                moved = _best_fd_point(fd_points, runs, chi2_of)
                if moved is not None:
                    where = ", ".join(f"{lb}={v:.4g}"
                                      for lb, v in zip(param.labels, moved[0], strict=True))
                    warnings.append(f"no step lowered chi2 {chi2:.1f}; moved to the "
                                    f"finite-difference point {where} (chi2 "
                                    f"{moved[2]:.1f}) and went on")
            if moved is not None:
                theta, runs, chi2, sig = moved
                path.append(chi2)
                lam = 1e-3
                continue
            # no trial lowered chi-square: a minimum only if the linearised model expects
            # no real gain either (less than one unit of chi-square, the noise's scale)
            d_gn = np.linalg.lstsq(jtj, g, rcond=1e-12)[0]
            expect = float(g @ d_gn)
            converged = expect < 1.0
            stopped_early = not converged
            if not converged:
                warnings.append(
                    f"stopped at chi2 {chi2:.1f}: no trial step lowered it although the "
                    f"linearised model expects {expect:.1f} less; the seed scatter at the "
                    "trial points hides the gain (more seeds) or the response is not smooth "
                    "here")
            break
        # line search along the accepted step, by the secant of the residuals: with the
        # residual taken linear in the step length between the start and the step, its
        # least-squares length is -r0.(r1 - r0) / |r1 - r0|^2; when that lies well beyond
        # the step (a first-order step runs short on a response that flattens, e.g. a
        # strength started from the diagnosis's linear estimate), try it (at most
        # LINE_SEARCH_MAX steps long)
        r0 = (y - runs.mean(axis=1)) / sig
        dr = (y - runs_new.mean(axis=1)) / sig - r0
        if float(dr @ dr) > 0:
            alpha = min(-float(r0 @ dr) / float(dr @ dr), LINE_SEARCH_MAX)
            if alpha > LINE_SEARCH_MIN:
                t_ls = param.clip(theta + alpha * (t_new - theta))
                try:
                    runs_ls = evaluate(predict, param, t_ls, seeds)
                except ComputationError:
                    runs_ls = None
                if runs_ls is not None:
                    n_runs += runs_ls.size
                    chi2_ls, sig_ls = chi2_of(runs_ls)
                    chi2_new, sig_new = chi2_of(runs_new)
                    chi2, sig = chi2_of(runs)
                    if chi2_ls < chi2_new:
                        t_new, runs_new, chi2_new, sig_new = t_ls, runs_ls, chi2_ls, sig_ls
        small = np.all(np.abs(t_new - theta) <= tol * param.step)
        gain = chi2 - chi2_new
        theta, runs, chi2, sig = t_new, runs_new, chi2_new, sig_new
        path.append(chi2)
        # a short step that still lowers chi-square by a unit or more is a steep response
        # (a slipping bed), not a minimum: go on
        if gain < tol or (small and gain < SMALL_STEP_GAIN):
            converged = True
            break
    if p and not converged and not stopped_early:
        warnings.append(f"Gauss-Newton stopped after {max_iter} steps before converging")
    spread, mse = _model_se(runs, model_sd_deg, pool)
    sig = np.sqrt(s_meas**2 + mse**2)
    chi2 = float(np.sum(((y - runs.mean(axis=1)) / sig) ** 2))
    dof = n - p
    if p:
        jw = jac / sig[:, None]
        try:
            cov = np.linalg.pinv(jw.T @ jw)
        except np.linalg.LinAlgError:  # pragma: no cover - pinv is robust
            cov = np.full((p, p), np.nan)
        birge = max(1.0, chi2 / dof) if dof > 0 else 1.0
        cov = cov * birge
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
        for j in range(p):
            if abs(theta[j] - param.lower[j]) < 1e-12 or abs(theta[j] - param.upper[j]) < 1e-12:
                warnings.append(f"{param.labels[j]} ended on its bound {theta[j]:g}")
    else:
        cov = np.zeros((0, 0))
        se = np.zeros(0)
    if dof <= 0 and p:
        warnings.append(f"{p} free values for {n} rows: no degrees of freedom left")
    pred = runs.mean(axis=1)
    return Calibration(labels=tuple(param.labels), theta=theta, se=se, cov=cov, runs=runs,
                       predicted=pred, spread=spread, model_se=mse, sigma_total=sig,
                       residual=y - pred, jacobian=jac, jacobian_se=jse, chi2=chi2, dof=dof,
                       iterations=it, n_runs=n_runs, converged=converged,
                       chi2_path=tuple(path), warnings=tuple(warnings), seeds=seeds,
                       param=param)
