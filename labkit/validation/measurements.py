"""The measurement table: one row per lab angle-of-repose test.

Columns (lab units, named in the header):

``repose_deg`` (required)
    Measured angle of repose, deg, 0 < value < 90.
``repose_sd_deg`` (optional)
    Its standard uncertainty, deg (from repeats). Where missing, the stated lab
    repeatability is used (:data:`DEFAULT_REPEATABILITY_DEG`, 0.5 deg, unless told).
``test_id`` (optional)
    A label for the row; ``row<N>`` (1-based data row) otherwise.
conditions (any other column)
    ``sand``, ``grading``, ``sieve_sheet``, ``sample_mass_g``, ``drop_height_mm``,
    ``base_material``, ``d50_mm``, ``cu``, ``roundness``, ``sphericity``,
    ``balls_per_clump``... Columns whose name is in :data:`POSITIVE_COLUMNS` must be
    numbers > 0; the rest are kept as read (numbers or labels) and all of them are
    covariates the residuals are examined against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from labkit.errors import InputError

__all__ = ["DEFAULT_REPEATABILITY_DEG", "MeasurementTable", "read_measurements",
           "POSITIVE_COLUMNS", "RESERVED_COLUMNS"]

#: Lab repeatability of one angle-of-repose test when no repeats are given, deg
#: (the spread of the thesis's left/right readings is of this order, Section 5.3).
DEFAULT_REPEATABILITY_DEG = 0.5

#: Condition columns that must hold positive numbers (lab units in the name).
POSITIVE_COLUMNS = ("sample_mass_g", "drop_height_mm", "d50_mm", "d10_mm", "d60_mm", "cu",
                    "balls_per_clump", "n_grains", "specific_gravity")

#: Columns that are the measurement itself, not conditions.
RESERVED_COLUMNS = ("test_id", "repose_deg", "repose_sd_deg", "n_repeats", "notes")


@dataclass(frozen=True)
class MeasurementTable:
    """Validated lab measurements.

    Attributes
    ----------
    frame : pandas.DataFrame
        Conditions plus ``test_id``, ``repose_deg`` and ``repose_sd_deg`` (filled).
    source : str
        File the table came from ("<memory>" otherwise).
    repeatability_deg : float
        Value used where ``repose_sd_deg`` was missing, deg.

    Examples
    --------
    >>> t = MeasurementTable.from_frame(pd.DataFrame(
    ...     {"sand": ["Sile", "Crushed"], "repose_deg": [31.0, 36.5]}))
    >>> t.sigma.tolist(), t.covariates
    ([0.5, 0.5], ['sand'])
    """

    frame: pd.DataFrame
    source: str = "<memory>"
    repeatability_deg: float = DEFAULT_REPEATABILITY_DEG
    _cov: tuple = field(default=(), repr=False)

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, *, source="<memory>",
                   repeatability_deg: float = DEFAULT_REPEATABILITY_DEG) -> MeasurementTable:
        """Validate ``frame`` and fill the defaults; raise :class:`InputError` on bad input."""
        src = str(source)
        if not (isinstance(repeatability_deg, (int, float)) and repeatability_deg > 0):
            raise InputError(f"lab repeatability must be a number > 0 deg, got "
                             f"{repeatability_deg!r}", file=src, field="repose_sd_deg")
        df = frame.copy()
        df.columns = [str(c).strip() for c in df.columns]
        if len(df) == 0:
            raise InputError("the table has no data rows", file=src)
        if "repose_deg" not in df.columns:
            raise InputError("missing column 'repose_deg' (measured angle of repose, deg); "
                             f"columns are {list(df.columns)}", file=src, field="repose_deg")
        dup = [c for c in df.columns if list(df.columns).count(c) > 1]
        if dup:
            raise InputError(f"column '{dup[0]}' appears twice", file=src, field=dup[0])
        df["repose_deg"] = _numbers(df["repose_deg"], src, "repose_deg", lo=0.0, hi=90.0,
                                    required=True)
        if "repose_sd_deg" in df.columns:
            sd = _numbers(df["repose_sd_deg"], src, "repose_sd_deg", lo=0.0, hi=90.0,
                          required=False)
            df["repose_sd_deg"] = sd.fillna(float(repeatability_deg))
        else:
            df["repose_sd_deg"] = float(repeatability_deg)
        for col in POSITIVE_COLUMNS:
            if col in df.columns:
                df[col] = _numbers(df[col], src, col, lo=0.0, hi=math.inf, required=True)
        if "test_id" in df.columns:
            ids = df["test_id"].astype(str).str.strip()
            for i, v in enumerate(ids):
                if v in ("", "nan"):
                    raise InputError("empty test_id", file=src, row=i + 1, field="test_id")
            if ids.duplicated().any():
                i = int(np.flatnonzero(ids.duplicated().to_numpy())[0])
                raise InputError(f"test_id '{ids.iloc[i]}' repeats an earlier row", file=src,
                                 row=i + 1, field="test_id")
            df["test_id"] = ids
        else:
            df.insert(0, "test_id", [f"row{i + 1}" for i in range(len(df))])
        for col in df.columns:
            if col in RESERVED_COLUMNS or col in POSITIVE_COLUMNS:
                continue
            if df[col].dtype == object:
                vals = df[col].astype(str).str.strip()
                bad = [i for i, v in enumerate(vals) if v in ("", "nan")]
                if bad:
                    raise InputError("empty condition (every row needs a value; write "
                                     "'none' if it does not apply)", file=src, row=bad[0] + 1,
                                     field=col)
                df[col] = vals
            elif df[col].isna().any():
                i = int(np.flatnonzero(df[col].isna().to_numpy())[0])
                raise InputError("empty condition", file=src, row=i + 1, field=col)
        df = df.reset_index(drop=True)
        cov = tuple(c for c in df.columns if c not in RESERVED_COLUMNS)
        return cls(frame=df, source=src, repeatability_deg=float(repeatability_deg), _cov=cov)

    @property
    def y(self) -> np.ndarray:
        """Measured angles, deg."""
        return self.frame["repose_deg"].to_numpy(float)

    @property
    def sigma(self) -> np.ndarray:
        """Measurement standard uncertainty per row, deg."""
        return self.frame["repose_sd_deg"].to_numpy(float)

    @property
    def ids(self) -> list[str]:
        """Row labels."""
        return self.frame["test_id"].tolist()

    @property
    def covariates(self) -> list[str]:
        """Condition columns (everything but the measurement columns)."""
        return list(self._cov)

    def conditions(self) -> pd.DataFrame:
        """The condition columns only."""
        return self.frame[self.covariates].copy()

    def __len__(self) -> int:
        return len(self.frame)


def _numbers(col: pd.Series, src: str, name: str, *, lo: float, hi: float,
             required: bool) -> pd.Series:
    vals = pd.to_numeric(col, errors="coerce")
    for i, (raw, v) in enumerate(zip(col.tolist(), vals.tolist(), strict=True)):
        empty = (raw is None or (isinstance(raw, float) and math.isnan(raw))
                 or str(raw).strip() == "")
        if empty:
            if required:
                raise InputError(f"missing value; expected a number in ({lo:g}, {hi:g})",
                                 file=src, row=i + 1, field=name)
            continue
        if not math.isfinite(v) or not (lo < v < hi):
            raise InputError(f"expected a number in ({lo:g}, {hi:g}), got {raw!r}",
                             file=src, row=i + 1, field=name)
    return vals.astype(float)


def read_measurements(path, *, repeatability_deg: float = DEFAULT_REPEATABILITY_DEG
                      ) -> MeasurementTable:
    """Read and validate a measurement CSV.

    Parameters
    ----------
    path : str or Path
        CSV with a header row; see the module docstring for the columns.
    repeatability_deg : float
        Lab repeatability used where ``repose_sd_deg`` is missing, deg.

    Raises
    ------
    InputError
        Missing file, missing ``repose_deg``, or a value out of range (names row/column).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", file=path)
    try:
        frame = pd.read_csv(path, skipinitialspace=True, comment="#")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable CSV table ({exc})", file=path) from None
    return MeasurementTable.from_frame(frame, source=path, repeatability_deg=repeatability_deg)
