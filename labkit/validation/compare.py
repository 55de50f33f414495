"""Re-fit the model with each of several candidate effects and compare the fits.

A diagnosis ranks candidates by their straight-line signatures at the base calibration.
Where that linearisation is not evidence (a calibration that stopped on a bound or where
the response went flat, :mod:`labkit.validation.diagnose`), or where two candidates are
confusable, the question a lab asks next is which effect, added and fitted, explains the
measurements, and whether these measurements can tell. :func:`compare_effects` answers it
the direct way: each alternative is added on its own, every parameter re-calibrated (the
path of ``labkit validate --with``), and the fits are ranked by BIC,
``-2 ln L + k ln n`` with ``k`` the calibrated parameters (a per-level effect pays for each
level) and ``-2 ln L = chi2 + sum(ln sigma_i^2)``
(:meth:`labkit.validation.fit.Calibration.neg2_log_likelihood`): each fit weighs its rows by
its own seed scatter, and chi-square alone favours a fit whose runs scatter widely.
Alternatives within :data:`TIE_BIC` of the best are reported as not told apart by
these tests, so that a lab measures the conditions that separate them
(:func:`labkit.validation.nexttest.propose_tests` with each alternative at its own fit).

Case: seed 9 R13 of the randomized drum benchmark (rolling resistance at 11 noise sd,
friction ended on its bound 1.5): the diagnosis could not rank, and re-fitted alone
rolling resistance reached chi2 1.72 and cohesion 1.52 on 9 dof (``benchmarks/README.md``,
session 24): a tie, not a finding for cohesion. Seed 10 R12 (rolling resistance at 7.5
sd) is why the likelihood ranks and not chi-square: cohesion re-fitted to 0.024 J/m^2 at
friction 1.48 reached chi2 1.5 with an RMSE of 1.66 deg, rolling resistance chi2 9.0 with
0.70 deg; the cohesive drum's seed scatter had widened its rows' uncertainty.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd
from scipy import stats

from labkit.errors import InputError
from labkit.validation.fit import Predictor
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.workflow import Validation, validate, with_added

__all__ = ["Alternative", "Comparison", "compare_effects", "TIE_BIC", "bic"]

#: BIC difference below which two fits are not told apart: 2 ln(Bayes factor) < 2, "not
#: worth more than a bare mention" (Kass & Raftery 1995, the scale the diagnosis's
#: delta-BIC uses).
TIE_BIC = 2.0


@dataclass(frozen=True)
class Alternative:
    """One candidate added and fitted: its validation and what ranks it."""

    effect: str
    param: str
    validation: Validation
    bic: float
    #: the strength without the effect (a number, or the calibrated value it equals)
    off: float | str = 0.0

    @property
    def chi2(self) -> float:
        return float(self.validation.calibration.chi2)

    @property
    def dof(self) -> int:
        return int(self.validation.calibration.dof)

    @property
    def p_value(self) -> float:
        """Probability of a chi-square this large from the noise alone (the fit's own
        consistency with the measurements)."""
        return float(stats.chi2.sf(self.chi2, max(self.dof, 1)))

    def strength(self) -> dict:
        """The effect's fitted parameter(s) and standard errors: label -> (value, se)."""
        c = self.validation.calibration
        se = dict(zip(c.labels, c.se.tolist(), strict=True))
        return {lab: (float(v), float(se.get(lab, math.nan))) for lab, v in c.params.items()
                if lab == self.param or lab.startswith(self.param + "[")}

    def acts(self, z: float = 1.96) -> bool:
        """Whether the fit shows the effect acting: some fitted strength more than ``z``
        standard errors from its value without the effect (95 %). A fit that puts it at
        "off" within its interval says the model fits as well without it (a base
        calibration short of its minimum, that the re-fit's second start reached)."""
        params = self.validation.calibration.params
        for v, se in self.strength().values():
            off = self.off
            if isinstance(off, str):
                if off not in params:
                    return True     # off is a per-level value: not tested here
                off = params[off]
            if not (math.isfinite(se) and se > 0) or abs(v - float(off)) > z * se:
                return True
        return False

    def row(self) -> dict:
        v, c = self.validation, self.validation.calibration
        return {"effect": self.effect, "chi2": self.chi2, "dof": self.dof,
                "p_value": self.p_value, "bic": self.bic, "rmse_deg": v.metrics["rmse_deg"],
                "bias_deg": v.metrics["bias_deg"], "converged": c.converged,
                "strength": "; ".join(f"{k} = {x:.4g} +- {e:.2g}"
                                      for k, (x, e) in self.strength().items()),
                "parameters": "; ".join(f"{k} = {x:.4g}" for k, x in c.params.items())}


@dataclass(frozen=True)
class Comparison:
    """The alternatives, best (lowest BIC) first; ``tied``: those within :data:`TIE_BIC`
    of the best, the best included."""

    alternatives: tuple[Alternative, ...]
    tied: tuple[str, ...]
    message: str

    @property
    def best(self) -> str:
        return self.alternatives[0].effect

    def table(self) -> pd.DataFrame:
        df = pd.DataFrame([a.row() for a in self.alternatives])
        df.insert(0, "rank", range(1, len(df) + 1))
        df["delta_bic"] = df["bic"] - df["bic"].iloc[0]
        df["tied_with_best"] = df["effect"].isin(self.tied)
        return df

    def pairs(self) -> list[tuple[str, str]]:
        """The pairs the next tests should separate: the best against each tied one."""
        return [(self.best, t) for t in self.tied if t != self.best]

    def fits(self) -> dict:
        """Each alternative's fitted parameters (labels -> value), for
        :func:`labkit.validation.nexttest.propose_tests`."""
        return {a.effect: dict(a.validation.calibration.params) for a in self.alternatives}

    def to_dict(self) -> dict:
        return {"best": self.best, "tied": list(self.tied), "message": self.message,
                "alternatives": self.table().to_dict(orient="records")}


def bic(cal) -> float:
    """Bayesian information criterion of a calibration: -2 ln L (chi-square plus the sum
    of ln sigma^2, :meth:`Calibration.neg2_log_likelihood`) + k ln n, with k calibrated
    values and n rows."""
    return cal.neg2_log_likelihood() + len(cal.labels) * math.log(len(cal.residual))


def compare_effects(predict: Predictor, model: ModelFile, table: MeasurementTable,
                    effects: Sequence[str], *, starts: dict | None = None,
                    warm: dict | None = None, seeds: Sequence[int] | None = None,
                    max_iter: int = 6) -> Comparison:
    """Add each of ``effects`` alone to ``model``, re-calibrate, and rank the fits by BIC.

    Parameters
    ----------
    predict, model, table
        As for :func:`labkit.validation.validate`; ``model`` holds the effects already
        added (each alternative comes on top of them).
    effects : sequence of str
        At least two candidates of ``model``.
    starts : dict, optional
        Effect -> strength to start from (what a diagnosis fitted); else its probe.
    warm : dict, optional
        Where the other calibrated parameters start (a previous step's values).
    seeds, max_iter
        As for :func:`labkit.validation.validate`.
    """
    names = list(dict.fromkeys(effects))
    if len(names) < 2:
        raise InputError("compare needs at least two effects", field="--compare")
    alts = []
    for name in names:
        m, restart = with_added(model, [name], starts, warm)
        v = validate(predict, m, table, seeds=seeds, max_iter=max_iter,
                     run_diagnosis=False, restart=restart)
        cand = model.candidate(name)
        alts.append(Alternative(effect=name, param=cand.param, validation=v,
                                bic=bic(v.calibration), off=cand.off))
    alts.sort(key=lambda a: a.bic)
    best = alts[0]
    tied = tuple(a.effect for a in alts if a.bic - best.bic < TIE_BIC)
    parts = [f"{a.effect} chi2 {a.chi2:.1f} on {a.dof} dof (p = {a.p_value:.2g}, RMSE "
             f"{a.validation.metrics['rmse_deg']:.2f} deg)" for a in alts]
    msg = "re-fitted with each: " + "; ".join(parts)
    if len(tied) > 1:
        others = ", ".join(t for t in tied if t != best.effect)
        msg += (f". {best.effect} fits best, but {others} fit{'s' if len(tied) == 2 else ''}"
                f" within delta-BIC {TIE_BIC:g} of it: these tests do not tell them apart; "
                "measure where they differ most (next tests)")
    else:
        msg += (f". {best.effect} fits best, by delta-BIC {alts[1].bic - best.bic:.1f} over "
                f"{alts[1].effect}")
    if not best.acts():
        msg += (f"; its strength is within its interval of the value without it: the model "
                f"fits as well without {best.effect}")
    if best.p_value < 0.05:
        msg += (f"; even so its chi-square is above the noise (p = {best.p_value:.2g}): "
                "something else remains")
    return Comparison(alternatives=tuple(alts), tied=tied, message=msg)
