"""Validate a model against measurements: calibrate, compare, diagnose (one call).

:func:`validate` is what ``labkit validate`` and ``labkit diagnose`` run; it takes a
predictor, so the same workflow runs on the DEM or on any other model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from labkit.validation.diagnose import Diagnosis, Signature, diagnose, measure_signatures
from labkit.validation.fit import Calibration, Predictor, calibrate, metrics
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["Validation", "validate", "DISAGREE_K", "add_effects"]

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


def validate(predict: Predictor, model: ModelFile, table: MeasurementTable, *,
             run_diagnosis: bool = True, seeds: Sequence[int] | None = None,
             max_iter: int = 6, model_sd_deg: float | None = None,
             signatures_at: str = "calibrated") -> Validation:
    """Calibrate ``model`` on ``table``, then (optionally) diagnose its residuals.

    The effects already switched on are ``model.added`` plus whatever the model file set;
    the remaining ``[[candidates]]`` are the diagnosis's candidates. ``signatures_at`` is
    ``"calibrated"`` (signatures measured at the calibrated values) or ``"start"`` (at the
    model file's start values: the same runs for every data set on one design, so a store
    serves them once). A calibrated parameter left on a bound by the residual
    (:meth:`Calibration.at_bound`) is not projected out in the diagnosis: it cannot absorb
    any more.
    """
    if signatures_at not in ("calibrated", "start"):
        raise ValueError("signatures_at must be 'calibrated' or 'start'")
    cal = calibrate(predict, model, table, seeds=seeds, max_iter=max_iter,
                    model_sd_deg=model_sd_deg)
    diag = None
    sigs: list[Signature] = []
    if run_diagnosis:
        at = cal.param.clip(cal.param.start) if signatures_at == "start" else None
        sigs = measure_signatures(predict, model, table, cal, seeds=seeds, theta=at)
        # a parameter stuck on a bound by the residual cannot absorb a signature along its
        # sensitivity, so it is left out of the projection
        free = ~cal.at_bound()
        diag = diagnose(cal.residual, cal.sigma_total, cal.jacobian[:, free], sigs,
                        table.conditions())
    return Validation(table=table, model=model, calibration=cal,
                      metrics=metrics(table.y, cal.predicted), diagnosis=diag,
                      signatures=tuple(sigs), effects=tuple(model.added))
