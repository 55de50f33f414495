"""Measurements with a hidden effect: run a *truth* model on a design, add noise.

The table written holds the design's conditions, the noisy angle ``repose_deg`` and the
stated lab repeatability ``repose_sd_deg`` (the noise level, which a lab would know);
nothing of the truth (its effects, parameters, noise-free angles or seeds) is written.

Common random numbers: the truth runs use the truth file's ``seeds``. When these are
the seeds of the model being validated, seed-to-seed scatter largely cancels between
truth and model, so a small design tests the diagnosis rather than the DEM's scatter.
This is a device of the synthetic check only (a real lab's grains are not seeded).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from labkit.errors import InputError
from labkit.validation.fit import Predictor, run_predictor
from labkit.validation.measurements import RESERVED_COLUMNS, MeasurementTable
from labkit.validation.modelfile import ModelFile

__all__ = ["read_design", "truth_configs", "synthesize"]


def read_design(path) -> pd.DataFrame:
    """Read a design CSV: one row per test, condition columns only."""
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", file=path)
    try:
        frame = pd.read_csv(path, skipinitialspace=True, comment="#")
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(f"not a readable CSV table ({exc})", file=path) from None
    return check_design(frame, source=path)


def check_design(frame: pd.DataFrame, source="<memory>") -> pd.DataFrame:
    """Validate a design (conditions as in a measurement table, no measured angles)."""
    bad = [c for c in frame.columns if c in ("repose_deg", "repose_sd_deg")]
    if bad:
        raise InputError("a design lists conditions only; it must not hold measured "
                         "angles", file=source, field=bad[0])
    probe = frame.copy()
    probe["repose_deg"] = 30.0
    MeasurementTable.from_frame(probe, source=source)
    return frame.reset_index(drop=True)


def truth_configs(truth: ModelFile, design: pd.DataFrame) -> list[dict]:
    """Flat configuration per design row: set-up, effects, lookups, and the ``start``
    of each ``[[calibrate]]`` entry as the true value."""
    fixed = truth.fixed_config()
    out = []
    for i, row in enumerate(design.to_dict("records")):
        cfg = dict(fixed)
        try:
            cfg.update(truth.row_config(row))
        except InputError as exc:
            raise InputError(exc.message, file=truth.source, row=i + 1,
                             field=exc.field) from None
        for p in truth.calibrate:
            cfg[p.name] = p.start_for(row.get(p.per) if p.per else None)
        out.append(cfg)
    return out


def synthesize(predict: Predictor, truth: ModelFile, design: pd.DataFrame, *,
               noise_deg: float, seed: int = 0,
               seeds: Sequence[int] | None = None) -> pd.DataFrame:
    """A measurement table from the truth model plus Gaussian noise.

    Parameters
    ----------
    predict : Predictor
        ``predict(configs, seeds) -> (n, seeds)`` angles, deg.
    truth : ModelFile
        The truth model (its effects on, its values).
    design : DataFrame
        Conditions, one row per test.
    noise_deg : float
        Standard deviation of the measurement noise, deg (>= 0); written as
        ``repose_sd_deg`` (the lab's stated repeatability).
    seed : int
        Seed of the noise generator (numpy PCG64).
    seeds : sequence of int, optional
        DEM seeds averaged per row (the truth file's ``seeds`` by default).

    Returns
    -------
    DataFrame
        The design's columns, ``repose_deg`` (rounded to 0.01 deg) and ``repose_sd_deg``.
    """
    if not (isinstance(noise_deg, (int, float)) and noise_deg >= 0):
        raise InputError(f"noise must be a number >= 0 deg, got {noise_deg!r}",
                         field="noise")
    design = check_design(design)
    seeds = tuple(truth.seeds if seeds is None else seeds)
    clean = run_predictor(predict, truth_configs(truth, design), seeds).mean(axis=1)
    rng = np.random.default_rng(seed)
    noisy = clean + rng.normal(0.0, float(noise_deg), size=clean.size)
    out = design.copy()
    for col in RESERVED_COLUMNS:
        if col in out.columns and col not in ("test_id", "notes"):
            out = out.drop(columns=col)
    out["repose_deg"] = np.round(noisy, 2)
    out["repose_sd_deg"] = max(float(noise_deg), 0.01)
    return out
