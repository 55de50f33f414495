"""A randomized benchmark of the diagnosis: designs and truths drawn at random.

The standard hidden-effect check (:mod:`labkit.validation.hidden`) holds five cases on one
design the project chose. Here each case draws its own design (8-16 rows; the factors a
:class:`World` offers, each kept or dropped at random, so designs confound factors as real
ones do; numeric and categorical covariates that no effect reads), its own truth (grain
friction, and one registry effect at a random strength, none, or a term outside the
registry), synthesises the measurements, diagnoses, adds the named effect and re-fits
(:func:`labkit.validation.hidden.run_hidden`), and records what a methodologist asks:

- the rate of naming a wrong effect with strong evidence (a verdict "effect" or "partly
  explained" whose effect is neither the truth nor confusable with it), over every case;
- for single-effect cases whose effect moves the angles by at least 2 noise sd beyond a
  shift common to every row (which the calibrated friction absorbs; RMS over the rows,
  measured on the model: truth with and without the effect, same seeds), the rate of
  the right effect ranked first (or flagged confusable with the first), and of its re-fitted
  strength within 30 % of the truth; the same two rates beside them over the cases whose
  calibrated base model misses the truth's own angles by at least 2 noise sd beyond the
  seed means' scatter (:func:`unabsorbed`: what the diagnosis can see at all);
- the distribution of RMSE-after / noise;
- the rate, over those same cases, of a verdict ("effect" or "partly explained") that names
  the truth: what a user who reads only the verdict would add.

The world (factors, model, truths) is data: :func:`toy_world`-style worlds for an analytic
model are built by the caller; :func:`drum_world` is the DEM drum of the standard check.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from labkit.validation.fit import seed_se
from labkit.validation.hidden import HiddenCase, _rel_ok, run_hidden
from labkit.validation.modelfile import ModelFile
from labkit.validation.workflow import MAX_ITER

__all__ = ["World", "draw_case", "run_randomized", "summarize", "drum_world",
           "unabsorbed", "TARGETS"]

#: The issue's targets: wrong effect with strong evidence in at most 5 % of cases; right
#: effect first (or confusable with the first) in at least 90 % of the single-effect cases
#: whose effect moves the angles by >= 2 noise sd; re-fitted strength within 30 % in at
#: least 80 % of those.
TARGETS = {"wrong_strong_max": 0.05, "right_first_min": 0.90, "strength_ok_min": 0.80}


@dataclass(frozen=True)
class World:
    """What a randomized case may draw.

    Attributes
    ----------
    factors : dict
        Column -> levels a design may vary (at least two of them are kept per case).
    model : ModelFile
        The base model diagnosed (friction calibrated, the registry's candidates).
    truth : callable
        ``truth(effect, strength, friction, design, rng) -> (ModelFile, truth_value)``;
        ``effect`` is a candidate name, ``None`` (no effect) or ``"outside"`` (a term
        outside the registry); ``truth_value`` is what the re-fit must recover (a number,
        or {level: number} for a per-level effect).
    strengths : dict
        Effect name -> (low, high) of its drawn strength (``"outside"`` too, when the
        world has such a term).
    friction : tuple
        Range of the true grain friction.
    derived : callable, optional
        ``derived(row) -> dict`` of columns that follow from the factors (e.g. d50 from a
        sieve range).
    unused : dict
        Covariate name -> ``draw(rng) -> value``: recorded columns that no effect reads.
    outside : bool
        Whether the world can draw a term outside the registry.
    """

    factors: dict
    model: ModelFile
    truth: Callable
    strengths: dict
    friction: tuple = (0.4, 0.8)
    derived: Callable | None = None
    unused: dict = field(default_factory=dict)
    outside: bool = True


def draw_case(world: World, rng: np.random.Generator, index: int
              ) -> tuple[pd.DataFrame, HiddenCase, dict]:
    """One random design and truth; returns ``(design, case, info)``."""
    names = list(world.factors)
    keep = [f for f in names if rng.random() < 0.75]
    while len(keep) < min(2, len(names)):
        keep.append(names[int(rng.integers(len(names)))])
        keep = list(dict.fromkeys(keep))
    n = int(rng.integers(8, 17))
    fixed = {f: world.factors[f][int(rng.integers(len(world.factors[f])))] for f in names}
    rows = []
    for i in range(n):
        row = dict(fixed)
        for f in keep:
            levels = world.factors[f]
            # every level appears before any repeats, then at random
            row[f] = levels[i % len(levels)] if i < len(levels) else \
                levels[int(rng.integers(len(levels)))]
        for c, draw in world.unused.items():
            row[c] = draw(rng)
        row["test_id"] = f"R{index}-{i + 1}"
        rows.append(row)
    design = pd.DataFrame(rows)
    for f in keep:  # independent permutations so kept factors are not locked together
        design[f] = rng.permutation(design[f].to_numpy())
    if world.derived is not None:
        extra = pd.DataFrame([world.derived(r) for r in design.to_dict("records")])
        for c in extra.columns:
            design[c] = extra[c].to_numpy()
    kinds = [None, *(k for k in world.strengths if k != "outside")] + \
        (["outside"] if world.outside else [])
    effect = kinds[int(rng.integers(len(kinds)))]
    lo, hi = world.strengths.get(effect, (0.0, 0.0))
    strength = float(rng.uniform(lo, hi)) if effect in world.strengths else None
    friction = float(rng.uniform(*world.friction))
    truth, value = world.truth(effect, strength, friction, design, rng)
    hidden = "unexplained" if effect == "outside" else effect
    case = HiddenCase(f"R{index}", truth, hidden, value)
    info = {"case": f"R{index}", "effect": effect, "strength": strength,
            "friction": friction, "rows": n, "factors": ",".join(keep)}
    return design, case, info


def _effect_size(predict, case: HiddenCase, design: pd.DataFrame, world: World,
                 seeds) -> tuple[float, float, np.ndarray | None, np.ndarray | None]:
    """RMS over the rows of the angle change the truth's effect makes, and of what is left
    of it after a common shift (which the calibrated friction absorbs), deg; and the
    truth's own angles per row with their standard errors over the seeds (None without an
    effect)."""
    if case.hidden is None:
        return 0.0, 0.0, None, None
    from labkit.validation.fit import Parameterization
    from labkit.validation.measurements import MeasurementTable

    t = design.copy()
    t["repose_deg"] = 30.0
    table = MeasurementTable.from_frame(t)
    on = case.truth
    off, _ = world.truth(None, None, float(on.setup.get("friction", 0.5)), design,
                         np.random.default_rng(0))
    a = np.asarray(predict(Parameterization.build(on, table).base, list(seeds)), float)
    b = np.asarray(predict(Parameterization.build(off, table).base, list(seeds)), float)
    d = a.mean(axis=1) - b.mean(axis=1)
    se = seed_se(a)
    return (float(np.sqrt(np.mean(d**2))), float(np.sqrt(np.mean((d - d.mean()) ** 2))),
            a.mean(axis=1), se)


def unabsorbed(truth, truth_se, predicted, model_se) -> float:
    """RMS over the rows (deg) of what the calibrated base model misses of the truth's own
    (noise-free) angles, less what the seed scatter of both accounts for.

    An effect the base calibration absorbs (friction re-calibrated until the model without
    the effect draws the truth's angles, linearly or not), or one smaller than the scatter
    of the seed means the diagnosis sees, leaves nothing here and is invisible to any
    diagnosis of these tests, however far it moves the angles at the truth's friction. Case
    R3 of the randomized drum benchmark's seed 11 drew cohesion at 3.8 noise sd beyond a
    common shift (a measure that counts the two seeds' scatter as effect); the calibrated
    base model missed the truth's own angles by 0.80 deg RMS, while the seed means' scatter
    of both accounts for 0.81 (benchmarks/README.md, session 27). The seed means' variances
    are subtracted from the mean square (clipped at 0).

    Examples
    --------
    >>> # the calibrated model 1 deg off on two of four rows, seed scatter left aside
    >>> unabsorbed([30, 31, 32, 33], [0, 0, 0, 0], [30, 31, 33, 34], [0, 0, 0, 0])
    0.7071067811865476
    >>> # a misfit the seeds' own scatter accounts for is no misfit
    >>> unabsorbed([30, 31], [0.3, 0.3], [30.3, 30.7], [0.3, 0.3])
    0.0
    """
    t = np.asarray(truth, float)
    m = np.asarray(predicted, float)
    var = np.asarray(truth_se, float) ** 2 + np.asarray(model_se, float) ** 2
    ms = float(np.mean((t - m) ** 2) - np.mean(var))
    return math.sqrt(ms) if ms > 0 else 0.0


def run_randomized(predict, world: World, n_cases: int, *, seed: int = 0,
                   noise_deg: float = 0.5, seeds=(1, 2), base_iter: int = MAX_ITER,
                   after_iter: int = MAX_ITER, truth_predict=None, progress=None,
                   signatures_at: str = "calibrated", only=None) -> pd.DataFrame:
    """Run ``n_cases`` random cases; one row per case (see :func:`summarize`).

    By default every step takes the users' path: the candidates' signatures where the base
    calibration ends (``signatures_at="calibrated"``, as ``labkit diagnose``; "start" as the
    CI checks of :func:`labkit.validation.hidden.run_hidden`), and as many Gauss-Newton steps
    for the base model (``base_iter``) and for the model with the effect (``after_iter``) as
    ``labkit diagnose`` and ``labkit validate --with`` take (:data:`MAX_ITER`; the benchmark
    took 2 and 4 until 2026-12-18, and re-fits still improving after 4 steps were scored as
    failures a user would not have seen).

    ``only`` (case numbers, 1-based) runs just those cases: the others are still drawn, so
    a case replayed alone gets the design, truth and noise it had in the whole run."""
    rng = np.random.default_rng(seed)
    only = None if only is None else {int(k) for k in only}
    out = []
    for k in range(n_cases):
        design, case, info = draw_case(world, rng, k + 1)
        if only is not None and k + 1 not in only:
            continue
        tp = truth_predict or predict
        size, beyond, truth_deg, truth_se = _effect_size(tp, case, design, world, seeds)
        res = run_hidden(predict, world.model, design, case, noise_deg=noise_deg,
                         noise_seed=seed * 1000 + k, seeds=seeds, base_iter=base_iter,
                         after_iter=after_iter, truth_predict=truth_predict,
                         signatures_at=signatures_at)
        named = res.best if res.verdict in ("effect", "partly explained") else None
        truth = case.hidden if case.hidden not in (None, "unexplained") else None
        wrong = named is not None and named != truth and \
            (truth is None or truth not in res.confusable_with_first)
        first_ok = truth is not None and bool(res.ranking) and \
            (res.ranking[0] == truth or truth in res.confusable_with_first)
        fitted = getattr(res, "strength_fitted", None)
        strength_ok = covered = None
        if truth is not None and fitted is not None:
            strength_ok = bool(_rel_ok(fitted, case.truth_value))
            covered = _covers(fitted, res.strength_se, case.truth_value)
        left = unabsorbed(truth_deg, truth_se, res.base_predicted, res.base_model_se) \
            if truth_deg is not None and res.base_predicted is not None else 0.0
        row = {**info, "size_deg": size, "size_sd": size / noise_deg,
               "beyond_shift_sd": beyond / noise_deg,
               # what the calibrated base model misses of the truth's own angles
               "unabsorbed_sd": left / noise_deg,
               "verdict": res.verdict, "best": res.best,
               "ranked_first": res.ranking[0] if res.ranking else None,
               "confusable": ",".join(res.confusable_with_first),
               "wrong_strong": bool(wrong), "right_first": first_ok,
               # the verdict itself names the truth (or one confusable with it): what a
               # user reading only the verdict would add
               "right_named": truth is not None and named is not None and
               (named == truth or truth in res.confusable_with_first),
               # an "unexplained" verdict that suggests the truth: what the study's effect
               # loop (workflow.effect_loop) tries next
               "suggested": ",".join(res.suggested),
               "right_suggested": truth is not None and named is None and
               truth in res.suggested,
               # where the ranking is not evidence or the first is confusable: the re-fits
               # compared (labkit validate --compare), the best and those tied with it
               "compared": ",".join(res.compared),
               "right_compared": truth is not None and truth in res.compared,
               "compared_best_right": truth is not None and bool(res.compared) and
               res.compared[0] == truth,
               "strength_fitted": _fmt(fitted), "truth_value": _fmt(case.truth_value),
               "strength_ok": strength_ok, "truth_in_95ci": covered,
               "rmse_before": res.rmse_before,
               "rmse_after": getattr(res, "rmse_after", None), "follows": res.follows,
               "passed": res.passed, "failures": "; ".join(res.failures)}
        row["rmse_after_over_noise"] = (row["rmse_after"] / noise_deg
                                        if row["rmse_after"] is not None else None)
        out.append(row)
        if progress is not None:
            progress(k + 1, n_cases, row)
    return pd.DataFrame(out)


def _fmt(v):
    if isinstance(v, dict):
        return ";".join(f"{k}={x:.4g}" for k, x in v.items())
    return None if v is None else float(v)


def _covers(fitted, se, truth) -> bool:
    """Whether the truth lies in the re-fit's 95 % interval (every level the truth sets)."""
    if isinstance(truth, dict):
        return all(_covers(fitted.get(k, math.nan), (se or {}).get(k, math.nan), v)
                   for k, v in truth.items())
    if se is None or not math.isfinite(se) or not math.isfinite(fitted):
        return False
    return abs(fitted - truth) <= 1.96 * se


def summarize(results: pd.DataFrame, *, noise_deg: float = 0.5) -> dict:
    """The benchmark's statistics, with the targets and whether each is met."""
    n = len(results)
    single = results[results["effect"].isin([e for e in results["effect"].unique()
                                             if e not in (None, "outside")])
                     & results["effect"].notna()]
    # "moves the angles by >= 2 noise sd": what is left after a common shift, since the
    # calibrated friction absorbs a shift shared by every row (a base-plate effect on a
    # design with one plate is invisible however large)
    big = single[single["beyond_shift_sd"] >= 2.0]
    wrong = float(results["wrong_strong"].mean()) if n else math.nan
    right = float(big["right_first"].mean()) if len(big) else math.nan
    sok = big["strength_ok"].dropna()
    strength = float(sok.astype(bool).mean()) if len(sok) else math.nan
    named = float(big["right_named"].mean()) if len(big) and "right_named" in big else \
        math.nan
    # named by the verdict, or suggested by an "unexplained" one: what the study's loop adds
    sugg = float((big["right_named"] | big["right_suggested"]).mean()) \
        if len(big) and "right_suggested" in big else math.nan
    # what the user holds after the re-fits the verdict asks for: where they were compared,
    # the truth best or not told from the best; elsewhere, named or suggested
    if len(big) and "right_compared" in big:
        ran = big["compared"].astype(str).str.len() > 0
        comp = float(((ran & big["right_compared"])
                      | (~ran & (big["right_named"] | big["right_suggested"]))).mean())
        comp_best = float(big.loc[ran, "compared_best_right"].mean()) if ran.any() \
            else math.nan
        comp_n = int(ran.sum())
    else:
        comp, comp_best, comp_n = math.nan, math.nan, 0
    # the same two rates over the cases whose calibrated base model misses the truth's own
    # angles by >= 2 noise sd (:func:`unabsorbed`): what any diagnosis of the calibrated
    # model could see. Reported beside the target's denominator above, not instead of it
    if "unabsorbed_sd" in single:
        vis = single[single["unabsorbed_sd"] >= 2.0]
        right_vis = float(vis["right_first"].mean()) if len(vis) else math.nan
        sv = vis["strength_ok"].dropna()
        strength_vis = float(sv.astype(bool).mean()) if len(sv) else math.nan
    else:
        vis, right_vis, strength_vis = single.iloc[:0], math.nan, math.nan
    cov = big["truth_in_95ci"].dropna()
    coverage = float(cov.astype(bool).mean()) if len(cov) else math.nan
    ratio = results["rmse_after_over_noise"].dropna().astype(float)
    none = results[results["effect"].isna()]
    outside = results[results["effect"] == "outside"]
    return {
        "cases": n, "single_effect_cases": len(single), "cases_effect_ge_2sd": len(big),
        "wrong_strong_rate": wrong,
        "right_first_rate": right, "right_named_rate": named,
        "right_named_or_suggested_rate": sugg,
        "right_after_compare_rate": comp,
        "compared_cases": comp_n, "compared_best_right_rate": comp_best,
        "strength_within_30pct_rate": strength,
        "cases_unabsorbed_ge_2sd": len(vis),
        "right_first_rate_unabsorbed": right_vis,
        "strength_within_30pct_rate_unabsorbed": strength_vis,
        "truth_in_95ci_rate": coverage,
        "rmse_after_over_noise_median": float(ratio.median()) if len(ratio) else math.nan,
        "rmse_after_over_noise_p90": float(ratio.quantile(0.9)) if len(ratio) else math.nan,
        "no_effect_cases": len(none),
        "no_effect_said_none": float((none["verdict"] == "no effect needed").mean())
        if len(none) else math.nan,
        "outside_cases": len(outside),
        "outside_said_unexplained": float((outside["verdict"] == "unexplained").mean())
        if len(outside) else math.nan,
        "targets": TARGETS,
        "met": {"wrong_strong": wrong <= TARGETS["wrong_strong_max"],
                "right_first": right >= TARGETS["right_first_min"]
                if right == right else None,
                "strength": strength >= TARGETS["strength_ok_min"]
                if strength == strength else None},
    }


def drum_world(setup: dict | None = None, seeds=(1, 2)) -> World:
    """The DEM drum of the standard check, with random designs: disks or two-ball clumps,
    glass / rubber / steel base plate, two sieve ranges; a humidity percentage and an
    operator recorded that no effect reads. No term outside the registry (the DEM knows
    only registered effects)."""
    from labkit.validation.hidden import (
        D50_MM,
        DRUM_SETUP,
        SIEVE_RANGES,
        standard_model,
        standard_truth,
    )

    setup = dict(DRUM_SETUP if setup is None else setup)
    model = standard_model(setup, seeds=seeds, friction_start=0.4,
                           probes={"cohesion": 3e-3})

    def truth(effect, strength, friction, design, rng):
        if effect == "rolling_resistance":
            return standard_truth(setup, friction=friction, seeds=seeds,
                                  effects={"rolling_resistance": {"mu_r": strength}}), \
                strength
        if effect == "cohesion":
            return standard_truth(setup, friction=friction, seeds=seeds,
                                  effects={"cohesion": {"surface_energy": strength}}), \
                strength
        if effect == "base_friction":
            mats = sorted(design["base_material"].astype(str).unique())
            mat = mats[int(rng.integers(len(mats)))]
            lk = {"base_material": {m: ({"base_friction": strength} if m == mat else {})
                                    for m in mats}}
            return standard_truth(setup, friction=friction, seeds=seeds, lookup=lk), \
                {mat: strength}
        return standard_truth(setup, friction=friction, seeds=seeds), None

    return World(
        factors={"balls_per_clump": [1, 2], "base_material": ["glass", "rubber", "steel"],
                 "sieve_range": list(SIEVE_RANGES)},
        model=model, truth=truth,
        strengths={"rolling_resistance": (0.05, 0.3), "base_friction": (0.05, 0.3),
                   "cohesion": (1e-3, 6e-3)},
        friction=(0.4, 0.7),
        derived=lambda r: {"d50_mm": D50_MM[r["sieve_range"]]},
        unused={"humidity_percent": lambda g: round(float(g.uniform(20, 80)), 1),
                "operator": lambda g: "AB"[int(g.integers(2))]},
        outside=False)
