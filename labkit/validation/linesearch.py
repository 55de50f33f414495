"""Non-linear strengths for the diagnosis: a line search where the first-order one extrapolates.

A candidate's signature is measured at one probe strength, so its first-order strength is
a straight line through "off" and the probe. Where the response bends that line misleads:
a base plate whose friction is lowered from the grains' 0.40 to the probe's 0.25 barely
moves a disk bed, and below about 0.1 the bed slides down the drum wall; the straight line
then asks for a base friction of -0.13, or of 22, to reach a residual of -20 deg that the
truth (0.05) gives, and the candidate is dropped as "outside its physical range"
(``benchmarks/README.md``, the diagnosis on random designs, session 12). So, for each
candidate that explains at least :data:`REFINE_EXPLAINED` of the residual to first order
but whose strength on some level lies outside its bounds or beyond :data:`REFINE_RATIO`
probe offsets, :func:`refine_signatures` searches that level's strength within its bounds:

1. the rows' responses known so far (off: 0; the probe; every point run since) are joined
   piecewise linearly in the strength and extended along their end segments;
2. the strength minimising the weighted squared misfit of those rows, ``sum_i
   (t_i - Delta_i(s))^2 / sigma_i^2``, over a grid of the allowed range is run next; the
   target ``t = r - J gamma`` is the residual less what the calibrated parameters absorb
   in the joint least-squares fit with the candidate's current signature;
3. when no point run so far brings the rows detectably nearer their target (the misfit
   falls by less than :data:`SEARCH_GAIN_MIN`, in noise units), the next point is instead
   an end of the allowed range not run yet, the one on the probe's side of "off" first
   (the direction the candidate is declared to act in): the response may be flat where
   it was probed and act only near a bound;
4. it stops when the next point lies within :data:`SEARCH_TOL` of the range from one
   already run, or after :data:`REFINE_EVALS` batches.

The level's signature becomes the chord from "off" to the best point run (the one with the
least misfit), ``Delta_i(s*) / (s* - off_i)``, with its seed standard error, so the
diagnosis's linear algebra reproduces the model where it was actually run; a level whose
best point is a bound of its range and whose fit would go on past it is held at that bound
(:func:`labkit.validation.diagnose.diagnose`). :func:`labkit.validation.workflow.validate`
runs up to two rounds: the chords of one round move the joint fit, which may carry another
level beyond its probe. One batch of
runs per step holds every level searched (their rows are disjoint), on the seeds of the
calibration (common random numbers with "off").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from labkit.errors import ComputationError
from labkit.validation.diagnose import (
    EXTRAPOLATION_RATIO,
    IDENTIFIABLE_MIN,
    Diagnosis,
    Signature,
    off_values,
)
from labkit.validation.fit import Calibration, Predictor, evaluate, run_predictor, seed_se
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["refine_signatures", "REFINE_RATIO", "REFINE_EXPLAINED", "REFINE_EVALS",
           "SEARCH_TOL", "SEARCH_GAIN_MIN"]

#: A level's first-order strength further from "off" than this many probe offsets (or
#: outside its bounds) is searched for (the diagnosis's extrapolation limit).
REFINE_RATIO = EXTRAPOLATION_RATIO
#: Only candidates explaining at least this fraction of the residual to first order are
#: searched (one that explains little cannot be named, whatever its strength).
REFINE_EXPLAINED = 0.5
#: Most batches of runs per candidate.
REFINE_EVALS = 3
#: A point within this fraction of the searched range from one already run is not run.
SEARCH_TOL = 0.02
#: Misfit drop (chi-square, noise units) below which no point run so far counts as nearer
#: the target than "off": about two standard deviations of one row's weighted misfit.
SEARCH_GAIN_MIN = 4.0
#: Grid points over the searched range.
_GRID = 801


def _segments(xs: np.ndarray, ys: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of ``(xs, ys)`` (xs increasing, >= 2 points) at
    ``s``, extended beyond the ends along the end segments."""
    out = np.interp(s, xs, ys)
    lo, hi = s < xs[0], s > xs[-1]
    if lo.any():
        out[lo] = ys[0] + (s[lo] - xs[0]) * (ys[1] - ys[0]) / (xs[1] - xs[0])
    if hi.any():
        out[hi] = ys[-1] + (s[hi] - xs[-1]) * (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])
    return out


def _range(sig: Signature, offs: np.ndarray) -> tuple[float, float]:
    """The searched strengths: the candidate's bounds, an unbounded side cut at eight
    probe offsets from "off"."""
    reach = 8.0 * float(np.max(np.abs(sig.probe - offs)))
    lo = sig.lower if math.isfinite(sig.lower) else float(np.min(offs)) - reach
    hi = sig.upper if math.isfinite(sig.upper) else float(np.max(offs)) + reach
    return float(lo), float(hi)


def refine_signatures(predict: Predictor, model: ModelFile, table: MeasurementTable,
                      calibration: Calibration,
                      signatures: Sequence[Signature], diagnosis: Diagnosis,
                      jacobian: np.ndarray, *, seeds: Sequence[int] | None = None,
                      theta: np.ndarray | None = None) -> tuple[list[Signature], list[str]]:
    """Search the strengths the first-order diagnosis extrapolates to (module docstring).

    Parameters
    ----------
    predict : Predictor
    model : ModelFile
        The model whose ``candidates`` the signatures belong to.
    table : MeasurementTable
        The measurements (a per-level candidate's labels are its ``per`` column).
    calibration : Calibration
        The base calibration (residuals, uncertainties, runs at its point).
    signatures : sequence of Signature
        As :func:`labkit.validation.diagnose.measure_signatures` measured them.
    diagnosis : Diagnosis
        The first-order diagnosis of those signatures.
    jacobian : (n, p) array
        The calibrated parameters' sensitivities the diagnosis projected out, deg per unit.
    seeds, theta : optional
        Where the signatures were measured (default: the calibration's seeds and point).

    Returns
    -------
    (list of Signature, list of str)
        The signatures, searched ones replaced by their chords (``note`` says from what to
        what), and one line per searched candidate.
    """
    param = calibration.param
    seeds = tuple(calibration.seeds if seeds is None else seeds)
    theta = calibration.theta if theta is None else np.asarray(theta, float)
    at_cal = tuple(seeds) == tuple(calibration.seeds) and np.array_equal(
        theta, calibration.theta)
    off_runs = None
    r = np.asarray(calibration.residual, float)
    sigma = np.asarray(calibration.sigma_total, float)
    n = r.size
    jac = np.asarray(jacobian, float).reshape(n, -1)
    cands = {c.name: c for c in model.candidates}
    out, notes = [], []
    for sig in signatures:
        cr = diagnosis.result(sig.name)
        c = cands.get(sig.name)
        if (c is None or not cr.explained >= REFINE_EXPLAINED
                or cr.identifiability < IDENTIFIABLE_MIN):
            out.append(sig)
            continue
        offs = off_values(c, param, theta, model)
        mat = np.asarray(sig.matrix, float).reshape(n, -1)
        if c.per is None:
            masks = [np.ones(n, bool)]
        else:
            labs = table.frame[c.per].astype(str).to_numpy()
            masks = [labs == str(lv) for lv in sig.levels]
        lo, hi = _range(sig, offs)
        # each level's column is the straight line through "off" and its reference point:
        # the probe, or where an earlier search ran its chord
        ref = [float(x) for x in sig.references()]
        level_off = [float(np.mean(offs[m])) for m in masks]
        # outside the searched range too: an unbounded side is cut at eight probe offsets
        strength = np.asarray(cr.strength, float)
        beyond = ((strength < lo) | (strength > hi)) & (np.asarray(ref) != level_off)
        need = list(np.flatnonzero(sig.extrapolated(strength, level_off) | beyond))
        if not need:
            out.append(sig)
            continue
        if off_runs is None:
            off_runs = calibration.runs if at_cal else evaluate(predict, param, theta, seeds)
        # per level: strengths run and the rows' seed-by-seed changes there (off: 0)
        pts = {k: [(ref[k], mat[masks[k], k:k + 1] * (ref[k] - offs[masks[k]])[:, None]
                    * np.ones((1, len(seeds))))] for k in need}
        grid = np.linspace(lo, hi, _GRID)
        w = 1.0 / sigma**2
        active = list(need)
        toward = float(np.sign(sig.probe - np.mean(offs)))
        failed: list[str] = []
        for _ in range(REFINE_EVALS):
            cur = _chords(mat, masks, pts, offs, need, r, w)
            target = _target(r, sigma, jac, cur)
            nxt = {}
            for k in active:
                m = masks[k]
                s_next = _next_point(pts[k], offs[m], target[m], w[m], grid, lo, hi, toward)
                if s_next is not None:
                    nxt[k] = s_next
            active = list(nxt)
            if not nxt:
                break
            rows = [i for k in nxt for i in np.flatnonzero(masks[k])]
            on = None
            for _try in range(2):
                cfgs = param.configs(theta, rows)
                value = {i: nxt[k] for k in nxt for i in np.flatnonzero(masks[k])}
                for i, cfg in zip(rows, cfgs, strict=True):
                    cfg.update(c.enable)
                    cfg[c.param] = float(value[i])
                try:
                    on = run_predictor(predict, cfgs, seeds)
                    break
                except ComputationError as exc:
                    # the model gives no angle there (a pile spread into a carpet): once
                    # more halfway back to each level's best point so far, then stop
                    at = ", ".join(f"{'' if sig.levels[k] is None else f'{sig.levels[k]}='}"
                                   f"{v:.4g}" for k, v in nxt.items())
                    failed.append(f"{at}: {exc}")
                    nxt = {k: 0.5 * (v + _best_point(pts[k], r[masks[k]], w[masks[k]])[0])
                           for k, v in nxt.items()}
            if on is None:
                break
            pos = {i: j for j, i in enumerate(rows)}
            for k, s_k in nxt.items():
                idx = [pos[i] for i in np.flatnonzero(masks[k])]
                pts[k].append((float(s_k), on[idx] - off_runs[masks[k]]))
        cur = _chords(mat, masks, pts, offs, need, r, w)
        target = _target(r, sigma, jac, cur)
        new_mat = mat.copy()
        new_se = np.asarray(sig.se, float).reshape(n, -1).copy()
        moved = []
        searched = (list(sig.searched) if len(sig.searched) == mat.shape[1]
                    else [math.nan] * mat.shape[1])
        for k in need:
            m = masks[k]
            s_b, d = _best_point(pts[k], target[m], w[m])
            if s_b == ref[k]:
                continue
            chord = d / (s_b - offs[m])[:, None]
            new_mat[m, k] = chord.mean(axis=1)
            searched[k] = float(s_b)
            new_se[m, k] = seed_se(chord)
            lv = sig.levels[k]
            moved.append(f"{'' if lv is None else f'{lv}: '}first order "
                         f"{float(cr.strength[k]):.4g}, searched {s_b:.4g}")
        if not moved:
            out.append(sig)
            continue
        line = (f"{sig.name}: the first-order strength extrapolated beyond "
                f"{REFINE_RATIO:g} probe offsets or its bounds; line search over up to "
                f"{max(len(v) for v in pts.values())} point(s) ({'; '.join(moved)})"
                + (f"; not run: {'; '.join(failed)}" if failed else ""))
        notes.append(line)
        out.append(replace(sig, matrix=new_mat, se=new_se, note=line,
                           searched=tuple(searched)))
    return out, notes


def _chords(mat, masks, pts, offs, need, r, w) -> np.ndarray:
    """The signature with each searched level's column replaced by the chord to its point
    nearest the residual so far."""
    cur = mat.copy()
    for k in need:
        m = masks[k]
        s_k, d = _best_point(pts[k], r[m], w[m])
        cur[m, k] = d.mean(axis=1) / (s_k - offs[m])
    return cur


def _target(r, sigma, jac, sig_mat) -> np.ndarray:
    """Residual less what the calibrated parameters absorb when fitted jointly with the
    candidate's columns (weighted least squares)."""
    if jac.shape[1] == 0:
        return r
    x = np.hstack([sig_mat, jac]) / sigma[:, None]
    coef, *_ = np.linalg.lstsq(x, r / sigma, rcond=1e-10)
    return r - jac @ coef[sig_mat.shape[1]:]


def _misfit(d_mean, t, w) -> float:
    return float(np.sum(w * (t - d_mean) ** 2))


def _best_point(points, t, w):
    """The point run whose rows' mean change is nearest the target (weighted)."""
    return min(points, key=lambda p: _misfit(p[1].mean(axis=1), t, w))


def _next_point(points, offs, t, w, grid, lo, hi, toward) -> float | None:
    """The next strength to run for one level, or None when the search has converged.

    ``toward`` is the side of "off" the probe lies on (+1 or -1): the direction the
    candidate is declared to act in, explored first when nothing run so far helps."""
    ran = np.array([p[0] for p in points])
    tol = SEARCH_TOL * (hi - lo)
    gain = _misfit(np.zeros_like(t), t, w) - min(_misfit(p[1].mean(axis=1), t, w)
                                                 for p in points)
    # rows' changes against strength, "off" included, along the grid
    xs = np.concatenate([[float(np.mean(offs))], ran])
    order = np.argsort(xs)
    xs = xs[order]
    if np.any(np.diff(xs) <= 0):
        return None
    curves = []
    for i in range(t.size):
        ys = np.concatenate([[0.0], [float(p[1][i].mean()) for p in points]])[order]
        curves.append(_segments(xs, ys, grid))
    pred = np.array(curves)                           # rows x grid
    sse = np.sum(w[:, None] * (t[:, None] - pred) ** 2, axis=0)
    s_next = float(grid[int(np.argmin(sse))])
    if gain < SEARCH_GAIN_MIN:
        # nothing run so far helps: the response may be flat where it was probed and act
        # only near a bound; try the probe's side of the range first, then the other
        ends = [e for e in ((hi, lo) if toward > 0 else (lo, hi))
                if np.min(np.abs(xs - e)) > tol]
        if ends:
            s_next = ends[0]
    if np.min(np.abs(xs - s_next)) <= tol:
        return None
    return s_next
