"""The next test to run: conditions that would tell two candidate effects apart.

When the diagnosis cannot separate two candidates (they are confusable: on the tests
measured, one reproduces what the other fitted), or names one that explains only part of
the residual, more rows of the same kind will not help; rows at other conditions may. For
each pair, :func:`propose_tests` runs the model at conditions not yet measured, built from
the levels the measured rows already use (every combination of the columns the model
reads), once with each effect at the strength the diagnosis fitted, and ranks the
conditions by the expected evidence a measurement there adds for one effect over the
other: ``gain = (angle_a - angle_b)^2 / (s_meas^2 + 2 s_model^2)``, the chi-square by which
a measurement there favours the right effect (``s_meas`` the rows' measurement sd,
``s_model`` the standard error of a seed mean). A gain of 4 is a 2-sigma separation.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from labkit.errors import InputError
from labkit.validation.diagnose import Diagnosis
from labkit.validation.fit import Calibration, Predictor
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["TestProposal", "propose_tests", "proposals_table", "pairs_to_separate",
           "MAX_LEVELS", "MIN_GAIN"]

#: A numeric column with more distinct values than this contributes its minimum, median
#: and maximum to the candidate conditions, not every value.
MAX_LEVELS = 6
#: Least expected evidence (chi-square) of a proposal: below one standard deviation of
#: separation a measurement there would not tell the pair apart, so it is not proposed
#: (on the DEM drum the second-best condition for cohesion against rolling resistance
#: separated them by 0.1 deg, gain 0.0).
MIN_GAIN = 1.0


@dataclass(frozen=True)
class TestProposal:
    """One condition to measure and what it would tell.

    ``angles_deg`` maps each effect of ``pair`` to the model's angle there with that effect
    at its diagnosed strength (deg); ``gain`` is the expected chi-square separation.
    """

    conditions: dict
    pair: tuple
    angles_deg: dict
    difference_deg: float
    sd_deg: float
    gain: float

    def line(self) -> str:
        cond = ", ".join(f"{k} = {v}" for k, v in self.conditions.items())
        a, b = self.pair
        return (f"measure at {cond}: {a} gives {self.angles_deg[a]:.1f} deg, {b} "
                f"{self.angles_deg[b]:.1f} deg (difference {self.difference_deg:+.1f} deg, "
                f"{abs(self.difference_deg) / self.sd_deg:.1f} sd; expected evidence "
                f"{self.gain:.1f} in chi-square)")

    def to_dict(self) -> dict:
        return {"conditions": self.conditions, "pair": list(self.pair),
                "angles_deg": self.angles_deg, "difference_deg": self.difference_deg,
                "sd_deg": self.sd_deg, "gain": self.gain}


def proposals_table(proposals: Sequence[TestProposal]) -> pd.DataFrame:
    """One row per proposal: its conditions, the pair, each effect's angle there (deg), the
    difference and its sd (deg), and the expected gain (``next_tests.csv``)."""
    return pd.DataFrame([{**t.conditions, "pair": " vs ".join(t.pair),
                          **{f"angle_{k}_deg": v for k, v in t.angles_deg.items()},
                          "difference_deg": t.difference_deg, "sd_deg": t.sd_deg,
                          "gain": t.gain} for t in proposals])


def pairs_to_separate(diagnosis: Diagnosis) -> list[tuple[str, str]]:
    """The candidate pairs worth separating: the confusable pairs; for a "partly explained"
    verdict with none, the named effect and the next plausible candidate."""
    pairs = [(c.a, c.b) for c in diagnosis.confusions]
    if not pairs and diagnosis.verdict == "partly explained" and diagnosis.best:
        nxt = next((c.name for c in diagnosis.ranking
                    if c.name != diagnosis.best and c.plausible), None)
        if nxt:
            pairs.append((diagnosis.best, nxt))
    return pairs


def _effect_config(row: dict, combo: dict, model: ModelFile, c, params: dict, strength):
    """The run config of one row ``combo`` with candidate ``c`` on: the calibrated
    parameters from ``params`` (labels, per level where a parameter acts per column) and
    its strength ``strength`` (number or level -> number; None: from ``params`` where
    they hold it, as a re-fit with the effect does, else the probe). None where ``params``
    has no value for the row's level."""
    cfg = dict(row)
    for p in model.calibrate:
        lab = f"{p.name}[{combo.get(p.per)}]" if p.per else p.name
        if lab not in params:
            return None
        cfg[p.name] = params[lab]
    s = strength
    if isinstance(s, dict):
        lv = str(combo.get(c.per))
        s = s.get(lv, float(np.mean(list(s.values()))) if s else c.probe)
    if s is None:
        lab = f"{c.param}[{combo.get(c.per)}]" if c.per else c.param
        s = params.get(lab)
    cfg.update(c.enable)
    # a linear strength outside the candidate's physical range (a negative surface
    # energy) is no state the model can run: the nearest one it can
    s = float(c.probe if s is None else s)
    cfg[c.param] = min(max(s, c.lower), c.upper)
    return cfg


def _used_columns(model: ModelFile, table: MeasurementTable) -> list[str]:
    used = set(model.columns) | set(model.lookup)
    used |= {p.per for p in model.calibrate if p.per}
    used |= {c.per for c in model.candidates if c.per}
    return [c for c in table.covariates if c in used]


def _levels(col: pd.Series) -> list:
    vals = sorted(pd.unique(col.dropna()), key=lambda v: (str(type(v)), v))
    if len(vals) > MAX_LEVELS and pd.api.types.is_numeric_dtype(col):
        return sorted({float(col.min()), float(col.median()), float(col.max())})
    return vals


def _key(row: dict) -> str:
    return json.dumps({k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()},
                      sort_keys=True, default=str)


def propose_tests(predict: Predictor, model: ModelFile, table: MeasurementTable,
                  calibration: Calibration, diagnosis: Diagnosis | None, *,
                  pairs: Sequence[tuple[str, str]] | None = None,
                  seeds: Sequence[int] | None = None, n_best: int = 3,
                  max_candidates: int = 16, rng_seed: int = 0,
                  fits: dict | None = None) -> list[TestProposal]:
    """Rank unmeasured conditions by how well a measurement there separates each pair.

    Parameters
    ----------
    predict, model, table, calibration, diagnosis
        What the diagnosis used (:func:`labkit.validation.validate`). Each effect of a
        pair runs at the calibration's parameters and the strength the diagnosis fitted,
        unless ``fits`` is given.
    fits : dict, optional
        Effect -> the parameters (labels -> value) of the model re-fitted with that effect
        (:meth:`labkit.validation.compare.Comparison.fits`): each effect then runs at its
        own fit, friction included. ``diagnosis`` may then be None.
    pairs : sequence of (str, str), optional
        Default :func:`pairs_to_separate` (required without a diagnosis).
    seeds : sequence of int, optional
        Default the calibration's.
    n_best : int
        Proposals kept per pair (at most; none whose gain is below :data:`MIN_GAIN`).
    max_candidates : int
        At most this many candidate conditions are run (a seeded random subset of the
        combinations when there are more): each costs ``2 x seeds`` model runs per pair.

    Returns
    -------
    list of TestProposal
        Best first within each pair, pairs in the order given.
    """
    if pairs is None and diagnosis is None:
        raise ValueError("propose_tests: give pairs when there is no diagnosis")
    pairs = list(pairs_to_separate(diagnosis) if pairs is None else pairs)
    if not pairs:
        return []
    seeds = tuple(calibration.seeds if seeds is None else seeds)
    cols = _used_columns(model, table)
    cond = table.conditions()
    if not cols:
        return []
    seen = {_key({c: r[c] for c in cols}) for r in cond.to_dict("records")}
    combos = [dict(zip(cols, vals, strict=True))
              for vals in itertools.product(*[_levels(cond[c]) for c in cols])]
    combos = [c for c in combos if _key(c) not in seen]
    if len(combos) > max_candidates:
        pick = np.random.default_rng(rng_seed).choice(len(combos), max_candidates,
                                                      replace=False)
        combos = [combos[i] for i in sorted(pick)]
    if not combos:
        return []
    params = calibration.params
    fixed = model.fixed_config()
    cands = {c.name: c for c in model.candidates}
    strengths = diagnosis.strengths() if diagnosis is not None else {}
    s_meas = float(np.median(table.sigma))
    s_model = float(np.median(calibration.model_se)) if len(calibration.model_se) else 0.0
    sd = math.sqrt(s_meas**2 + 2.0 * s_model**2)
    out: list[TestProposal] = []
    for a, b in pairs:
        rows, cfgs = [], {a: [], b: []}
        for combo in combos:
            try:
                row = dict(fixed)
                row.update(model.row_config(combo))
            except InputError:  # a combination the lookups do not know
                continue
            pair_cfgs = [_effect_config(row, combo, model, cands[name],
                                        fits[name] if fits else params,
                                        None if fits else strengths.get(name))
                         for name in (a, b)]
            if any(cfg is None for cfg in pair_cfgs):
                continue
            for name, cfg in zip((a, b), pair_cfgs, strict=True):
                cfgs[name].append(cfg)
            rows.append(combo)
        if not rows:
            continue
        ang = np.asarray(predict(cfgs[a] + cfgs[b], list(seeds)), float).mean(axis=1)
        ang_a, ang_b = ang[:len(rows)], ang[len(rows):]
        props = []
        for combo, x, y in zip(rows, ang_a, ang_b, strict=True):
            d = float(x - y)
            props.append(TestProposal(conditions={k: (v.item() if hasattr(v, "item") else v)
                                                  for k, v in combo.items()},
                                      pair=(a, b), angles_deg={a: float(x), b: float(y)},
                                      difference_deg=d, sd_deg=sd, gain=(d / sd) ** 2))
        props.sort(key=lambda t: -t.gain)
        # conditions that differ only in columns the pair does not respond to give the same
        # difference: keep one of each (the first), so the few proposals differ in kind
        kept, taken = [], set()
        for t in props:
            if t.gain < MIN_GAIN:
                break  # sorted: a measurement here would not tell the pair apart
            tag = round(t.difference_deg / (0.1 * sd))
            if tag in taken:
                continue
            taken.add(tag)
            kept.append(t)
        out += kept[:n_best]
    return out
