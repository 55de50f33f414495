"""Validate a model against measurements: calibrate, compare, diagnose (one call).

:func:`validate` is what ``labkit validate`` and ``labkit diagnose`` run; it takes a
predictor, so the same workflow runs on the DEM or on any other model.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from labkit.validation.diagnose import Diagnosis, Signature, diagnose, measure_signatures
from labkit.validation.fit import Calibration, Predictor, calibrate, metrics
from labkit.validation.linesearch import refine_signatures
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["Validation", "validate", "DISAGREE_K", "add_effects", "with_added", "EffectLoop",
           "effect_loop", "second_start", "to_compare"]

#: A row disagrees when |measured - predicted| exceeds this many combined standard
#: uncertainties (measurement sd and the standard error of the seed mean): 2 ~ 95 %.
DISAGREE_K = 2.0


@dataclass(frozen=True)
class Validation:
    """Everything one validation step found."""

    table: MeasurementTable
    model: ModelFile
    calibration: Calibration
    metrics: dict
    diagnosis: Diagnosis | None
    signatures: tuple[Signature, ...]
    effects: tuple[str, ...]

    def predictions(self) -> pd.DataFrame:
        """One row per test, the disagreeing rows first (largest |z| first)."""
        c = self.calibration
        df = self.table.conditions()
        df.insert(0, "test_id", self.table.ids)
        df["measured_deg"] = self.table.y
        df["measured_sd_deg"] = self.table.sigma
        df["predicted_deg"] = c.predicted
        df["seed_spread_deg"] = c.spread
        df["model_se_deg"] = c.model_se
        df["residual_deg"] = c.residual
        df["combined_sd_deg"] = c.sigma_total
        df["z"] = c.residual / c.sigma_total
        df["disagree"] = np.abs(df["z"]) > DISAGREE_K
        order = np.lexsort((-np.abs(df["z"].to_numpy()), ~df["disagree"].to_numpy()))
        return df.iloc[order].reset_index(drop=True)

    def summary(self) -> dict:
        c = self.calibration
        out = {"effects": list(self.effects), **self.metrics,
               "chi2": c.chi2, "dof": c.dof, "parameters": c.params,
               "parameter_se": dict(zip(c.labels, c.se.tolist(), strict=True)),
               "n_disagree": int(self.predictions()["disagree"].sum()),
               "iterations": c.iterations, "converged": c.converged,
               "warnings": list(c.warnings), "seeds": list(c.seeds)}
        if self.diagnosis is not None:
            out["verdict"] = self.diagnosis.verdict
            out["best"] = self.diagnosis.best
            out["message"] = self.diagnosis.message
        return out


def add_effects(model: ModelFile, names: Sequence[str], starts: dict | None = None
                ) -> ModelFile:
    """Switch candidates ``names`` on, each starting at ``starts[name]`` when given (the
    strength a previous diagnosis fitted) or at its probe strength."""
    for name in names:
        model = model.with_effect(name, start=(starts or {}).get(name))
    return model


def with_added(model: ModelFile, names: Sequence[str], starts: dict | None = None,
               warm: dict | None = None) -> tuple[ModelFile, dict]:
    """The path of ``labkit validate --with``: ``model`` with candidates ``names`` switched
    on (:func:`add_effects`) and every calibrated value starting at ``warm`` (a previous
    step's :meth:`Calibration.warm_start_values`), and the model file's own starts, where
    a second fit starts when the warm one does not converge (``validate(restart=...)``)."""
    model = add_effects(model, names, starts)
    restart = model.start_values()
    return model.with_start(warm or {}), restart


#: Most Gauss-Newton steps of a calibration on the users' path (``labkit validate`` and
#: ``labkit diagnose --max-iter``); the randomized benchmark takes the same by default.
MAX_ITER = 6
#: Rounds of line searches of the diagnosis's strengths (``validate(refine=True)``).
REFINE_ROUNDS = 2


def validate(predict: Predictor, model: ModelFile, table: MeasurementTable, *,
             run_diagnosis: bool = True, seeds: Sequence[int] | None = None,
             max_iter: int = MAX_ITER, model_sd_deg: float | None = None,
             signatures_at: str = "calibrated", refine: bool = True,
             restart: dict | None = None) -> Validation:
    """Calibrate ``model`` on ``table``, then (optionally) diagnose its residuals.

    The effects already switched on are ``model.added`` plus whatever the model file set;
    the remaining ``[[candidates]]`` are the diagnosis's candidates. ``signatures_at`` is
    ``"calibrated"`` (signatures measured at the calibrated values) or ``"start"`` (at the
    model file's start values: the same runs for every data set on one design, so a store
    serves them once). A calibrated parameter left on a bound by the residual
    (:meth:`Calibration.at_bound`) is not projected out in the diagnosis: it cannot absorb
    any more. ``refine`` searches a candidate's strength where its first-order estimate
    extrapolates far beyond the probe (:func:`labkit.validation.linesearch.refine_signatures`).
    ``restart`` (start values as :meth:`ModelFile.with_start` takes them; the re-fits with
    an added effect pass the base model's own starts) is where a second calibration starts
    when the first does not converge (:func:`second_start`).
    """
    if signatures_at not in ("calibrated", "start"):
        raise ValueError("signatures_at must be 'calibrated' or 'start'")
    cal = calibrate(predict, model, table, seeds=seeds, max_iter=max_iter,
                    model_sd_deg=model_sd_deg)
    if restart:
        cal = second_start(predict, model, table, cal, restart, seeds=seeds,
                           max_iter=max_iter, model_sd_deg=model_sd_deg)
    diag = None
    sigs: list[Signature] = []
    if run_diagnosis:
        at = cal.param.clip(cal.param.start) if signatures_at == "start" else None
        sigs = measure_signatures(predict, model, table, cal, seeds=seeds, theta=at)
        # a parameter stuck on a bound by the residual cannot absorb a signature along its
        # sensitivity, so it is left out of the projection
        stuck = cal.at_bound()
        jac = cal.jacobian[:, ~stuck]
        conditions = table.conditions()
        diag = diagnose(cal.residual, cal.sigma_total, jac, sigs, conditions,
                        residual_cov=cal.residual_cov())
        for _ in range(REFINE_ROUNDS if refine else 0):
            # where a first-order strength is extrapolated far beyond its probe, search it
            # (labkit.validation.linesearch) and diagnose again on the searched chords; a
            # second round for levels the first round's chords moved in turn
            sigs2, notes = refine_signatures(predict, model, table, cal, sigs, diag, jac,
                                             seeds=seeds, theta=at)
            if not notes:
                break
            sigs = sigs2
            diag = diagnose(cal.residual, cal.sigma_total, jac, sigs, conditions,
                            residual_cov=cal.residual_cov())
        diag = _note_bounds(diag, cal, stuck)
    return Validation(table=table, model=model, calibration=cal,
                      metrics=metrics(table.y, cal.predicted), diagnosis=diag,
                      signatures=tuple(sigs), effects=tuple(model.added))


def _note_bounds(diag: Diagnosis, cal: Calibration, stuck: np.ndarray) -> Diagnosis:
    """The diagnosis with a note for each calibrated value left on a bound with the residual
    pushing it further (:meth:`Calibration.at_bound`), recorded in ``Diagnosis.bound``.

    Such a value was not projected out, so whatever the candidates explain includes what the
    parameter beyond its bound would have: in the analytic toy, friction bounded at 0.6
    against a truth of 0.9 and no effect, the verdict read "partly explained: cohesion, 71 %".
    A lab whose bound is a convention rather than physics should widen it first. ``stuck``
    is ``cal.at_bound()``."""
    if not stuck.any():
        return diag
    labels = cal.param.labels
    names = tuple(labels[i] for i in np.flatnonzero(stuck))
    parts = []
    for i in np.flatnonzero(stuck):
        side = "upper" if abs(cal.theta[i] - cal.param.upper[i]) < 1e-12 else "lower"
        parts.append(f"{labels[i]} ended on its {side} bound {cal.theta[i]:.4g}")
    note = ("; note: " + ", ".join(parts) + " with the residual pushing it further, so "
            "what the candidates explain includes what a value beyond the bound would: "
            "where such a value is physical, widen the bound ([[calibrate]] lower / upper "
            "in the model file) and calibrate again before adding an effect")
    return replace(diag, message=diag.message + note, bound=names)


def second_start(predict: Predictor, model: ModelFile, table: MeasurementTable,
                 cal: Calibration, restart: dict, *, seeds: Sequence[int] | None = None,
                 max_iter: int = MAX_ITER, model_sd_deg: float | None = None) -> Calibration:
    """Calibrate again from ``restart`` when ``cal`` did not converge; keep the more likely
    fit, and say which in its warnings.

    Why: a re-fit with an added effect starts the other parameters where the base model's
    fit left them, and that fit has often pushed them where they stand in for the missing
    effect (in the randomized benchmark's seed 4 R15 and seed 5 R2, cohesion hidden, the
    drum grains' friction at 0.96 and 0.91 where the truth's is 0.51 and 0.61). There the
    angle barely follows friction, the joint step's linear model is wrong, and the fit
    stalls far above a point it could reach: from the base model's start (friction 0.4),
    seed 4 R15 ended at chi2 5.1 with cohesion 0.0047 (truth 0.0058) against 24.7 and
    0.0012 from the warm start.
    The second fit costs as many runs again, so it runs only when the first did not
    converge, not when ``restart`` changes nothing, and not when the first fit's chi-square
    is already at or below its degrees of freedom (residuals no larger than the noise: a
    second fit could lower it only by fitting the noise). The CI's base-plate case
    (tests/labkit/validation/test_hidden_dem.py) stopped after its five steps at chi2 1.8 on
    5 dof; its second fit, 360 drum runs and half the case's wall time, ended at 1.6 and was
    not kept.

    The two are compared by the Gaussian -2 log-likelihood, ``chi2 + sum(ln sigma_i^2)``,
    not by chi-square alone: each fit weighs its rows by its own seed scatter, and where the
    runs scatter widely (a cohesion so strong the bed sticks and breaks away) chi-square is
    small because the weights are, however far the angles lie. Seed 7 R5 of the benchmark:
    a second fit at cohesion 0.070 (truth 0.0025) had the lower chi-square at 5.3 x the
    noise in RMSE, against the first fit's 1.0 x.
    """
    if cal.converged:
        return cal
    alt = model.with_start(restart)
    if alt.start_values() == model.start_values():
        return cal
    if 0 < cal.dof and cal.chi2 <= cal.dof:
        note = (f"chi2 {cal.chi2:.1f} on {cal.dof} dof is already within the noise, so no "
                "second fit was run")
        return replace(cal, warnings=tuple(cal.warnings) + (note,))
    cal2 = calibrate(predict, alt, table, seeds=seeds, max_iter=max_iter,
                     model_sd_deg=model_sd_deg)

    def where(m):
        return ", ".join(f"{k}={v:.4g}" for k, v in m.start_values().items()
                         if not isinstance(v, dict) and k in restart)

    gain = cal.neg2_log_likelihood() - cal2.neg2_log_likelihood()
    keep, other = (cal2, cal) if gain > 0 else (cal, cal2)
    note = (f"the fit from {where(model)} ended at chi2 {cal.chi2:.1f} unconverged; a second "
            f"fit from {where(alt)} ended at chi2 {cal2.chi2:.1f}, -2 log-likelihood "
            f"{-gain:+.1f} against the first: " + ("kept" if keep is cal2 else "not kept"))
    return replace(keep, warnings=tuple(keep.warnings) + (note,),
                   n_runs=keep.n_runs + other.n_runs)


def to_compare(d: Diagnosis) -> list[str]:
    """The candidates a verdict tells the user to re-fit one by one and compare (``labkit
    validate --compare``): every candidate where the ranking is no evidence
    (:attr:`Diagnosis.unreached`), the first with its confusable partners where an effect
    is named; else none."""
    if d.unreached:
        return [c.name for c in d.ranking]
    first = d.ranking[0].name if d.ranking else None
    conf = d.confusable_with(first) if first else []
    if d.verdict in ("effect", "partly explained") and conf:
        return [first, *conf]
    return []


@dataclass(frozen=True)
class EffectLoop:
    """What :func:`effect_loop` did: ``steps`` holds one :class:`Validation` per effect
    added (in order, each with its own diagnosis), ``effects`` their names, ``stopped``
    why the loop ended, ``comparisons`` what the re-fits compared before each step chose
    (one :class:`labkit.validation.compare.Comparison` or None per diagnosis acted on:
    one per step, and one more where a comparison stopped the loop)."""

    steps: tuple[Validation, ...]
    effects: tuple[str, ...]
    stopped: str
    comparisons: tuple = ()


def effect_loop(refit: Callable[[tuple, dict, dict], Validation], first: Validation, *,
                max_effects: int = 1, compare: Callable | None = None) -> EffectLoop:
    """Add the effect each diagnosis names, one at a time, re-calibrating after each.

    Parameters
    ----------
    refit : callable
        ``refit(effects, starts, warm) -> Validation``: the model with ``effects`` switched
        on, each starting at ``starts[name]`` (the strength the diagnosis fitted) and every
        other calibrated parameter at ``warm`` (:meth:`Calibration.warm_start_values` of the
        previous step), calibrated and diagnosed.
    first : Validation
        The base model's validation, with its diagnosis.
    max_effects : int
        Most effects added.
    compare : callable, optional
        ``compare(effects, names, starts, warm) -> Comparison``: each of ``names`` re-fitted
        alone on top of ``effects`` (:func:`labkit.validation.compare.compare_effects`).
        Given, a diagnosis whose first candidate is confusable with others, or whose
        ranking is no evidence (:func:`to_compare`), has the candidates re-fitted and the
        best fit added: only if it shows the effect acting
        (:meth:`~labkit.validation.compare.Alternative.acts`) and, where the ranking was no
        evidence, beats the model without it by delta-BIC
        :data:`~labkit.validation.compare.TIE_BIC`.

    An "unexplained" diagnosis that suggests a per-level candidate acting along the column
    the residual follows (:attr:`Diagnosis.suggested`) has that candidate tried. The loop
    stops when a diagnosis names (or suggests) no effect (its verdict says why), names one
    already added, when ``max_effects`` are in, or when an added effect did not lower the
    chi-square (the step is kept in ``steps`` so the report shows it).
    """
    if first.diagnosis is None:
        raise ValueError("effect_loop needs a validation with its diagnosis")
    steps: list[Validation] = []
    effects: list[str] = []
    comparisons: list = []
    starts: dict = {}
    last = first
    while True:
        d = last.diagnosis
        name, how = (d.best, "names") if d is not None else (None, "")
        warm = last.calibration.warm_start_values()
        names = ([n for n in to_compare(d) if n not in effects]
                 if compare is not None and d is not None else [])
        comp = None
        if len(names) > 1 and len(effects) < max_effects:
            from labkit.validation.compare import TIE_BIC, bic

            comp = compare(tuple(effects), names, d.strengths(), warm)
            best = comp.alternatives[0]
            if name is None:
                # the ranking was no evidence: the best re-fit must earn its parameters
                # against the model without it
                base = bic(last.calibration)
                if not best.bic < base - TIE_BIC:
                    comparisons.append(comp)
                    stopped = (f"the re-fits compared ({comp.message}); none beats the model "
                               f"without it by delta-BIC {TIE_BIC:g} "
                               f"({best.effect} {best.bic - base:+.1f})")
                    break
            if not best.acts():
                comparisons.append(comp)
                stopped = (f"the re-fits compared ({comp.message}); the best, {best.effect}, "
                           "does not show the effect acting")
                break
            name, how = best.effect, "compares best with"
            # the compared fit is where the step starts: its runs are the store's
            warm = best.validation.calibration.warm_start_values()
        if d is not None and name is None:
            # "unexplained", yet a per-level candidate acts along the column the residual
            # follows: its straight line may have missed it, and a re-fit tells (the
            # chi-square test below keeps it only if it helps)
            name = next((s for s in d.suggested if s not in effects), None)
            how = "suggests"
        if name is None:
            verdict = d.verdict if d is not None else "no diagnosis"
            stopped = f"the diagnosis names no effect to add ({verdict})"
            break
        if name in effects:
            stopped = f"the diagnosis names {name} again, already added"
            break
        if len(effects) >= max_effects:
            stopped = (f"the diagnosis {how} {name}; the loop adds at most {max_effects} "
                       "effect(s)")
            break
        effects.append(name)
        comparisons.append(comp)
        starts[name] = d.strengths()[name]
        res = refit(tuple(effects), dict(starts), warm)
        steps.append(res)
        if not res.calibration.chi2 < last.calibration.chi2:
            stopped = (f"adding {name} did not lower the chi-square "
                       f"({last.calibration.chi2:.1f} -> {res.calibration.chi2:.1f})")
            break
        last = res
    return EffectLoop(steps=tuple(steps), effects=tuple(effects), stopped=stopped,
                      comparisons=tuple(comparisons))
