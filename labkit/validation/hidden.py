"""Hidden-effect check: synthesise data from a truth with an effect the model lacks, then
see whether the diagnosis names it, fits its strength and, once it is added, brings the
error down to the noise.

The check runs on any predictor (the DEM in CI and the benchmarks, an analytic toy in the
unit tests). Cost control for the DEM: the base model's first evaluation, its
sensitivities and the candidates' signatures are taken at the model's start values
(``signatures_at="start"``) and are therefore the same runs for every truth on a design,
so a shared run store computes them once; the truth runs use the model's seeds (common
random numbers, see :mod:`labkit.validation.synth`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from labkit.validation.fit import metrics
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.synth import synthesize
from labkit.validation.workflow import to_compare, validate, with_added

__all__ = ["HiddenCase", "HiddenResult", "run_hidden", "STRENGTH_TOLERANCE",
           "RMSE_FACTOR", "standard_design", "standard_model", "standard_truth",
           "standard_cases", "disk_rows", "CASE_SEEDS", "DRUM_SETUP", "FUNNEL_SETUP",
           "FUNNEL_SEEDS", "FUNNEL_PROBES_2SEEDS", "STANDARD_TRUTH", "STANDARD_MODEL"]

#: Fitted strength must be within this fraction of the truth (issue 8).
STRENGTH_TOLERANCE = 0.30
#: RMSE after adding the effect must be at most this many times the noise (issue 8).
RMSE_FACTOR = 1.5


@dataclass(frozen=True)
class HiddenCase:
    """One truth: ``hidden`` is the candidate it should be diagnosed as (None: no
    effect; ``"unexplained"``: an effect outside the candidates), ``truth_value`` the
    value of that candidate's parameter in the truth (a number, or label -> number);
    ``seeds`` the DEM seeds a row for the truth and the model (None: the model's)."""

    name: str
    truth: ModelFile
    hidden: str | None
    truth_value: float | dict | None = None
    seeds: tuple | None = None


@dataclass(frozen=True)
class HiddenResult:
    case: str
    hidden: str | None
    verdict: str
    best: str | None
    ranking: tuple
    confusable_with_first: tuple
    message: str
    noise_deg: float
    rmse_before: float
    rmse_after: float | None = None
    strength_diagnosed: object = None
    strength_fitted: object = None
    strength_se: object = None
    truth_value: object = None
    follows: str | None = None
    #: per-level candidates an "unexplained" diagnosis suggests trying
    #: (:attr:`labkit.validation.diagnose.Diagnosis.suggested`)
    suggested: tuple = ()
    #: where the diagnosis said its ranking is not evidence (:attr:`Diagnosis.unreached`:
    #: every candidate) or its first candidate is confusable (it and its partners): the
    #: re-fits' best and those not told from it, best first
    #: (:func:`labkit.validation.compare.compare_effects`, ``labkit validate --compare``)
    compared: tuple = ()
    noise_floor_deg: float | None = None
    model_sd_deg: float | None = None
    after_notes: tuple = ()
    failures: tuple = field(default=())
    #: the calibrated base model's angle per row (mean over the seeds, deg) and its
    #: standard error: what the calibration made of the truth
    #: (:func:`labkit.validation.randomized.unabsorbed`)
    base_predicted: np.ndarray | None = field(default=None, compare=False, repr=False)
    base_model_se: np.ndarray | None = field(default=None, compare=False, repr=False)

    @property
    def passed(self) -> bool:
        return not self.failures

    def line(self) -> str:
        s = (f"{self.case:<22s} verdict={self.verdict!r:<20s} ranking={list(self.ranking)}"
             f" RMSE before {self.rmse_before:.2f}")
        if self.model_sd_deg is not None:
            s += f" (base model's seed sd {self.model_sd_deg:.2f})"
        if self.rmse_after is not None:
            s += (f" after {self.rmse_after:.2f} (noise {self.noise_deg:.2f}, floor with "
                  f"seed scatter {self.noise_floor_deg:.2f})")
        if self.truth_value is not None:
            s += (f" strength diagnosed {_fmt(self.strength_diagnosed)} fitted "
                  f"{_fmt(self.strength_fitted)} truth {_fmt(self.truth_value)}")
        if self.follows:
            s += f" follows {self.follows}"
        if not self.passed:
            s += f" [diagnosis: {self.message}]"
        if self.after_notes and not self.passed:
            s += " [re-calibration: " + "; ".join(self.after_notes) + "]"
        return s + ("" if self.passed else "  FAILED: " + "; ".join(self.failures))


def _fmt(v):
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {x:.3g}" for k, x in v.items()) + "}"
    return "-" if v is None else f"{v:.3g}"


def _rel_ok(fitted, truth) -> bool:
    if isinstance(truth, dict):
        return all(_rel_ok(fitted.get(k, math.nan), v) for k, v in truth.items())
    return abs(fitted - truth) <= STRENGTH_TOLERANCE * abs(truth)


def run_hidden(predict, model: ModelFile, design: pd.DataFrame, case: HiddenCase, *,
               noise_deg: float = 0.5, noise_seed: int = 0,
               seeds: Sequence[int] | None = None, base_iter: int = 1,
               after_iter: int = 3, truth_predict=None,
               signatures_at: str = "start") -> HiddenResult:
    """Synthesise, diagnose, add the named effect, re-calibrate; check issue 8's criteria.

    ``base_iter`` Gauss-Newton steps for the base model (its sensitivities at the start
    values are shared between cases); ``after_iter`` for the model with the effect.
    ``truth_predict`` runs the truth (default ``predict``; e.g. an in-process DEM for an
    effect registered only in this process). ``seeds`` (default: the case's, else the
    model's) are used for the truth and the model alike. ``signatures_at="calibrated"``
    measures the candidates' signatures where the base calibration ends, as ``labkit
    diagnose`` does (more runs: they are no longer shared between truths).
    """
    if seeds is None and case.seeds is not None:
        seeds = tuple(case.seeds)
    meas = synthesize(truth_predict or predict, case.truth, design, noise_deg=noise_deg,
                      seed=noise_seed, seeds=seeds)
    table = MeasurementTable.from_frame(meas, source=f"<synth {case.name}>")
    res = validate(predict, model, table, seeds=seeds, max_iter=base_iter,
                   signatures_at=signatures_at)
    d = res.diagnosis
    ranking = tuple(c.name for c in d.ranking)
    first = ranking[0] if ranking else None
    conf = tuple(d.confusable_with(first)) if first else ()
    failures = []
    rmse0 = res.metrics["rmse_deg"]
    spread = res.calibration.spread
    # the seed sd pooled over rows, as the calibration weighs it (None with one seed)
    model_sd = (math.sqrt(float(np.mean(spread**2))) if spread.size
                and np.isfinite(spread).all() else None)
    out = dict(case=case.name, hidden=case.hidden, verdict=d.verdict, best=d.best,
               ranking=ranking, confusable_with_first=conf, message=d.message,
               noise_deg=noise_deg, rmse_before=rmse0, model_sd_deg=model_sd,
               follows=d.follows["covariate"] if d.follows else None,
               suggested=tuple(d.suggested),
               base_predicted=np.asarray(res.calibration.predicted, float),
               base_model_se=np.asarray(res.calibration.model_se, float))
    # what the verdict tells the user to do where its ranking is not evidence, or where
    # the first candidate is confusable with others: re-fit with each and compare
    names = to_compare(d)
    if len(names) > 1:
        from labkit.validation.compare import compare_effects

        comp = compare_effects(predict, model, table, names, starts=d.strengths(),
                               warm=res.calibration.warm_start_values(), seeds=seeds,
                               max_iter=after_iter)
        out["compared"] = comp.tied
    if case.hidden is None:
        if d.verdict != "no effect needed":
            failures.append(f"expected 'no effect needed', got {d.verdict!r}")
    elif case.hidden == "unexplained":
        if d.verdict != "unexplained":
            failures.append(f"expected 'unexplained', got {d.verdict!r} ({d.best})")
    else:
        if not (first == case.hidden or case.hidden in conf):
            failures.append(f"{case.hidden} not ranked first nor confusable with {first}")
        if d.verdict != "effect":
            failures.append(f"verdict {d.verdict!r}")
        cr = d.result(case.hidden)
        diag = d.strengths()[case.hidden]
        m2, restart = with_added(model, [case.hidden], {case.hidden: diag},
                                 res.calibration.warm_start_values())
        after = validate(predict, m2, table, seeds=seeds, max_iter=after_iter,
                         run_diagnosis=False, restart=restart)
        p = after.calibration.params
        se = dict(zip(after.calibration.labels, after.calibration.se.tolist(), strict=True))
        if cr.levels == (None,):
            fitted = p[cr.param]
            fitted_se = se.get(cr.param, math.nan)
        else:
            fitted = {str(lv): p.get(f"{cr.param}[{lv}]", math.nan) for lv in cr.levels}
            fitted_se = {str(lv): se.get(f"{cr.param}[{lv}]", math.nan) for lv in cr.levels}
        rmse1 = metrics(table.y, after.calibration.predicted)["rmse_deg"]
        # what a perfect model would still show: the noise plus the scatter of the seed
        # means of the truth and of the model (independent when runs decorrelate)
        mse = float(after.calibration.model_se.mean())
        floor = math.sqrt(noise_deg**2 + 2 * mse**2)
        if not _rel_ok(fitted, case.truth_value):
            failures.append(f"fitted strength {_fmt(fitted)} not within "
                            f"{100 * STRENGTH_TOLERANCE:.0f} % of {_fmt(case.truth_value)}")
        if rmse1 > RMSE_FACTOR * noise_deg:
            failures.append(f"RMSE after {rmse1:.2f} > {RMSE_FACTOR} x noise {noise_deg}")
        ac = after.calibration
        notes = (f"{ac.iterations} step(s), chi2 path "
                 + " > ".join(f"{x:.1f}" for x in ac.chi2_path),
                 "fitted " + ", ".join(f"{k}={v:.4g}" for k, v in p.items()), *ac.warnings)
        out.update(rmse_after=rmse1, strength_diagnosed=diag, strength_fitted=fitted,
                   strength_se=fitted_se,
                   truth_value=case.truth_value, noise_floor_deg=floor, after_notes=notes)
    return HiddenResult(**out, failures=tuple(failures))


# ---------------------------------------------------------------- the standard DEM check
#: Conditions of the standard design: a 2^(4-1) fractional factorial (8 tests) in which
#: shape, base plate, grain size and humidity vary independently (humidity = the product
#: of the other three factors, so every main effect is orthogonal to the others). The
#: fine class (No.30-No.50) gets its time step from the engine's cap (0.3 of the critical
#: step, which scales with the smallest member radius).
SIEVE_RANGES = {
    "No.16-No.40": {"grading": "uniform"},
    "No.30-No.50": {"grading": "custom", "gradation": [[0.30, 0.60, 1.0]]},
}
D50_MM = {"No.16-No.40": 0.8, "No.30-No.50": 0.45}
#: The two grain shapes of the design: plain disks and two-ball clumps (sphericity 0.80).
#: Rolling resistance acts far more on the disks, which roll freely, than on the clumps,
#: whose shape already resists rolling; and a disk costs half a two-ball clump.
BALLS_PER_CLUMP = (1, 2)

#: The virtual test of the standard check: 150 grains in a rotating drum (the dynamic angle
#: of repose as the bed's tilt, ``geometry="drum"``) at Fr 0.1, one measured turn after 0.3
#: of spin-up, soft Hertz contacts (E = 3e5 Pa: the drum has no drop, its grains meet at a
#: few cm/s, so overlaps stay below a tenth of a radius) and no local damping. Why a drum: a
#: 150-grain 2D heap's angle scatters by 3-6 deg from seed to seed (its flanks end wherever
#: the last avalanche stopped; measured on the quick funnel pour), and runs at different
#: parameters do not stay correlated, so no affordable number of seeds brings the model's
#: per-row noise below the 0.5 deg of the measurements; the drum's angle is a time average
#: over many avalanches of one run (seed-to-seed sd 0.25-0.86 deg, 4 seeds of 6 cases;
#: 0.5-1.5 s a run on one core, disks to two-ball clumps). The angles (about 30-50 deg)
#: are the drum's dynamic angle, not a heap's (benchmarks/README.md, hidden effects).
DRUM_SETUP = {"preset": "quick", "geometry": "drum", "particle_count": 150,
              "drum_froude": 0.1, "drum_turns": 1.0,
              "contact": {"youngs_modulus_pa": 3.0e5, "time_step_s": 5.0e-5,
                          "local_damping": 0.0}}

#: The funnel version of the standard check: the lab's own test, as the ``standard`` preset
#: pours it (:mod:`labkit.simulate.config`: 500 grains, Hertz E = 5e6 Pa, the time step
#: capped at 0.3 of the critical step of the smallest member, so the fine class runs a
#: shorter one, 20 mm drop or 1.5 pile heights, local damping 0.2, settled to rest at
#: KE < 1e-5 of the PE released, flanks fitted over 10-90 %), on the design's disks and
#: two-ball clumps. Measured on one core (``benchmarks/README.md``, "The hidden-effect check
#: on the funnel"): over the 36 configurations the 8-seed benchmark ran (the base model at
#: five frictions and the candidates' probes, 288 runs), the seed-to-seed sd pooled by the
#: design's shape and sieve class was 1.28 / 1.15 deg (disks / two-ball clumps, No.16-No.40)
#: and 2.28 / 2.86 deg (No.30-No.50), 2.02 deg over all; a run took 7.8 s on average (median
#: 6.4; 13-18 s where a low base friction lets the pile spread). A seed's pile does not
#: keep its deviation when the friction changes (friction 0.4 against 0.5, 8 seeds, the four
#: base configurations: correlation -0.53 to 0.57, paired differences 1.5-3.7 deg), so
#: common random numbers do not help. Settling to 1e-4 instead cost 22-26 % less a run on
#: three of the four base configurations (3 % more on the fourth) at about the same sd
#: (1.55 / 1.55 / 1.12 / 2.44 deg against 1.55 / 1.16 / 1.16 / 2.41, seeds 1-8 at friction
#: 0.5) but stands 0.05-0.76 deg steeper, not at rest: kept at rest, the preset users
#: calibrate with.
FUNNEL_SETUP = {"preset": "standard"}
#: Seeds a row of the funnel check. The RMSE criterion (1.5 x 0.5 deg = 0.75) is what a
#: perfect model shows when the truth's and the model's seed means (independent: see above)
#: each scatter by sqrt((0.75^2 - 0.5^2) / 2) = 0.395 deg on average over the rows, i.e.
#: 2.02^2 / 0.395^2 = 26.2, 27 seeds a row at the measured pooled sd. That is about 28
#: runs a seed for the case without a hidden effect (224 new runs at 8 seeds): 756 runs,
#: about 1.6 h on one core, before any effect case's re-calibration. The benchmark ran
#: 8 seeds (``--seeds``); what it showed and what the rest would cost is in
#: benchmarks/README.md.
FUNNEL_SEEDS = tuple(range(1, 28))
#: The candidates' probes for the funnel check at two seeds a row: where the noise rule
#: (:func:`labkit.validation.diagnose.measure_signatures`, a probe moved twice as far from
#: "off" while its shift is lost in the seed scatter) takes the standard model's probes
#: (:func:`standard_model`'s defaults, cohesion from ``STANDARD_MODEL``) on the funnel's
#: 1.4 deg scatter (rolling resistance 0.1 -> 0.2, base friction 0.25 -> 0.1 from the start
#: friction 0.4, cohesion 3e-3 -> 6e-3). Starting there runs the same
#: signatures without the probes that are lost in the scatter: the CI case gives the same
#: verdict, ranking and figures in 195 instead of 226 s (2026-12-24, benchmarks/README.md).
FUNNEL_PROBES_2SEEDS = {"rolling_resistance": 0.2, "base_friction": 0.1, "cohesion": 6e-3}

#: The truths of the standard check (``standard_cases`` keywords): grain friction 0.5,
#: where the drum's angle still follows it (measured: 41.9, 43.0, 44.0 deg at 0.4, 0.5,
#: 0.7); each hidden effect moves some rows' angles by several degrees.
STANDARD_TRUTH = {"friction": 0.5, "rolling": 0.2, "base_glass": 0.15, "cohesion": 5e-3}
#: Seeds a row of the cases that need more than the standard two (``standard_cases``'s
#: ``case_seeds``). A cohesive bed moves in clusters: its seed-to-seed sd, pooled over the
#: 8 rows, was 0.79 deg against 0.58 deg for the base model (4 seeds). With 2 seeds the
#: re-calibration ended at friction 0.480, surface energy 0.00549 (truth 0.5, 0.005) with an
#: RMSE of 1.07 deg (a perfect model would show 0.74 deg at that seed noise; the criterion
#: is 0.75); with 4 it ended at 0.512, 0.00500 with 0.53 deg (benchmarks/README.md).
CASE_SEEDS = {"cohesion": (1, 2, 3, 4)}
#: The base model's friction start and the candidates' probes (``standard_model``).
STANDARD_MODEL = {"friction_start": 0.4, "probes": {"cohesion": 3e-3}}


def standard_design() -> pd.DataFrame:
    """The 8-test design (conditions only)."""
    rows = []
    for bpc in BALLS_PER_CLUMP:
        for mat in ("glass", "rubber"):
            for sieve in ("No.16-No.40", "No.30-No.50"):
                sign = (((bpc == BALLS_PER_CLUMP[1]) == (mat == "rubber"))
                        == (sieve == "No.30-No.50"))
                rows.append({"test_id": f"T{len(rows) + 1}", "balls_per_clump": bpc,
                             "base_material": mat, "sieve_range": sieve,
                             "d50_mm": D50_MM[sieve],
                             "humidity": "humid" if sign else "dry"})
    return pd.DataFrame(rows)


def disk_rows() -> pd.DataFrame:
    """The standard design's four disk rows (``balls_per_clump`` 1): base plate, grain size
    and humidity still vary independently (humidity follows plate x size), at half the
    runs and the cheaper shape; the affordable design of the funnel check in CI."""
    d = standard_design()
    return d[d["balls_per_clump"] == BALLS_PER_CLUMP[0]].reset_index(drop=True)


def standard_model(setup: dict, *, seeds=(1, 2), friction_start=0.5,
                   probes: dict | None = None) -> ModelFile:
    """Base model of the standard check: one global friction; candidates rolling
    resistance, base-plate friction per base material, cohesion, balls per clump."""
    pr = {"rolling_resistance": 0.1, "base_friction": 0.25, "cohesion": 5e-4}
    pr.update(probes or {})
    return ModelFile.from_dict({
        "seeds": list(seeds), "setup": dict(setup),
        "conditions": {"columns": {"balls_per_clump": "balls_per_clump"},
                       "lookup": {"sieve_range": SIEVE_RANGES}},
        "calibrate": [{"name": "friction", "start": friction_start, "step": 0.1,
                       "lower": 0.05, "upper": 1.5}],
        "candidates": [
            {"name": "rolling_resistance", "param": "effects.rolling_resistance.mu_r",
             "off": 0.0, "probe": pr["rolling_resistance"], "lower": 0.0, "upper": 1.0,
             "separate_by": ["balls_per_clump", "sphericity"]},
            {"name": "base_friction", "param": "base_friction", "off": "friction",
             "probe": pr["base_friction"], "per": "base_material", "lower": 0.0,
             "upper": 1.5, "separate_by": ["base_material"]},
            {"name": "cohesion", "param": "effects.cohesion.surface_energy", "off": 0.0,
             "probe": pr["cohesion"], "lower": 0.0, "upper": 0.1,
             "separate_by": ["d50_mm", "sieve_range"]},
        ]})


def standard_truth(setup: dict, *, friction=0.6, seeds=(1, 2), effects=None,
                   lookup=None) -> ModelFile:
    """A truth on the standard design: friction plus the given effects / lookups."""
    lk = {"sieve_range": SIEVE_RANGES}
    lk.update(lookup or {})
    return ModelFile.from_dict({
        "seeds": list(seeds), "setup": {**setup, "friction": friction},
        "effects": effects or {},
        "conditions": {"columns": {"balls_per_clump": "balls_per_clump"}, "lookup": lk}})


def standard_cases(setup: dict, *, seeds=(1, 2), friction=0.6, rolling=0.2,
                   base_glass=0.1, cohesion=1e-3,
                   case_seeds: dict | None = None) -> list[HiddenCase]:
    """No effect, rolling resistance, base-plate friction (glass plate), cohesion.

    ``case_seeds`` maps a case's name to its own seeds (for example
    :data:`CASE_SEEDS`); the other cases run ``seeds``.
    """
    per = dict(case_seeds or {})

    def case(name, hidden, value=None, **kw):
        sd = tuple(per.get(name, seeds))
        truth = standard_truth(setup, friction=friction, seeds=sd, **kw)
        return HiddenCase(name, truth, hidden, value, seeds=sd if name in per else None)

    return [
        case("no hidden effect", None),
        case("rolling_resistance", "rolling_resistance", rolling,
             effects={"rolling_resistance": {"mu_r": rolling}}),
        case("base_friction", "base_friction", {"glass": base_glass},
             lookup={"base_material": {"glass": {"base_friction": base_glass},
                                       "rubber": {}}}),
        case("cohesion", "cohesion", cohesion,
             effects={"cohesion": {"surface_energy": cohesion}}),
    ]
