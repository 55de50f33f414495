"""Lab sheets (CSV or XLSX) for the sieve and pycnometer tests, read and validated.

Public API
----------
- :func:`read_table` -- any CSV/XLSX sheet -> :class:`Table` (normalised header, text cells,
  spreadsheet row numbers).
- :func:`read_sieve_sheet` -- long format, one row per sieve -> :class:`SieveSheet` of
  :class:`SieveTest` (one per sample).
- :func:`read_pycnometer_sheet` -- one row per trial -> :class:`PycnometerSheet` of
  :class:`PycnometerSample` holding :class:`PycnometerTrial`.

Sheet format
------------
The first row is the header; lines before it that start with ``#`` are comments (the shipped
samples say there how they were constructed). Column names carry their unit: masses in grams
(``retained_g``; ``_kg`` is accepted and converted, but one sheet uses one unit), temperatures in
deg C (``temperature_c``). Commas, semicolons (then ``1,18`` is read as 1.18) or tabs separate
the cells of a CSV sheet. A header like ``Retained (g)`` is read as ``retained_g``. A column
without its unit (``retained``) or with mixed units is an error, as is anything else a lab
sheet can get wrong: every error is an :class:`~labkit.errors.InputError` naming the file, the
data row (1 = first row under the header, as a spreadsheet user counts) and the column.

Sieve sheet columns: ``sample``, ``sieve`` (see :func:`labkit.lab.sieves.parse_sieve`),
``retained_g``; optional ``initial_dry_mass_g`` (oven-dry mass before washing, repeated per
sample or given once), ``washed_dry_mass_g`` (oven-dry mass after washing over No. 200, the
mass put on the sieves), ``fines_type`` (USCS symbol of the fines: ML, MH, CL, CH, CL-ML) or
``liquid_limit_percent`` and ``plasticity_index_percent``.

Pycnometer sheet columns: ``sample``, ``trial``, ``dry_soil_g`` (W_s), ``flask_water_g`` (W_fw),
``flask_soil_water_g`` (W_fs), ``temperature_c``.
"""

from __future__ import annotations

import csv
import io
import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from labkit.errors import InputError
from labkit.lab.sieves import Sieve, parse_sieve

__all__ = [
    "Table", "read_table", "SieveTest", "SieveSheet", "read_sieve_sheet",
    "PycnometerTrial", "PycnometerSample", "PycnometerSheet", "read_pycnometer_sheet",
    "FINES_TYPES",
]

#: Accepted USCS symbols for the type of fines (ASTM D2487-17 Table 1, fine-grained groups).
FINES_TYPES = ("ML", "MH", "CL", "CH", "CL-ML")

_MASS_UNITS = {"g": 1.0, "kg": 1000.0}
_DECIMAL_COMMA = re.compile(r"^\s*(-?\d+),(\d+)\s*$")
_TEMPERATURE_UNITS = {"c": 1.0, "degc": 1.0}
_PERCENT_UNITS = {"percent": 1.0, "pct": 1.0}


@dataclass(frozen=True)
class Table:
    """A sheet as text: normalised column names and rows of text cells.

    Attributes
    ----------
    path : str
    columns : tuple of str
        Normalised header (lower case, ``_`` for spaces, ``name (g)`` -> ``name_g``).
    rows : tuple of (int, dict)
        Data row number (1 = first row under the header) and ``{column: text}``.
    """

    path: str
    columns: tuple
    rows: tuple


def normalise_header(name: str) -> str:
    """``"Retained (g)"`` -> ``"retained_g"``; ``"Temperature [C]"`` -> ``"temperature_c"``.

    Examples
    --------
    >>> normalise_header(" Retained (g) "), normalise_header("Initial dry-mass g")
    ('retained_g', 'initial_dry_mass_g')
    """
    s = name.strip().lower().replace("°", "deg")
    s = re.sub(r"[\(\[]\s*([^\)\]]*?)\s*[\)\]]", r" \1", s)
    s = re.sub(r"[\s\-/]+", "_", s.strip())
    return re.sub(r"_+", "_", s).strip("_")


def _check_path(path) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputError("file not found", file=p)
    if not p.is_file():
        raise InputError("not a file", file=p)
    return p


def _cell_text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value).strip()


def _csv_lines(p: Path) -> list[list[str]]:
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not a UTF-8 text file (byte {exc.start}): expected a CSV sheet",
                         file=p) from None
    if "\x00" in text:
        raise InputError("contains NUL bytes: expected a CSV text sheet", file=p)
    lines = text.splitlines()
    while lines and (not lines[0].strip() or lines[0].lstrip().startswith("#")):
        lines.pop(0)
    if not lines:
        raise InputError("empty file: expected a header row and data rows", file=p)
    header = lines[0]
    delimiter = max([",", ";", "\t"], key=header.count)
    try:
        rows = [list(r) for r in csv.reader(io.StringIO("\n".join(lines)), delimiter=delimiter)]
    except csv.Error as exc:
        raise InputError(f"malformed CSV: {exc}", file=p) from None
    if delimiter == ";":
        # A semicolon sheet comes from a decimal-comma locale: "1,18" is 1.18.
        rows = [[_DECIMAL_COMMA.sub(r"\1.\2", c) for c in r] for r in rows]
    return rows


def _xlsx_lines(p: Path) -> list[list[str]]:
    import openpyxl
    from openpyxl.utils.exceptions import InvalidFileException

    try:
        wb = openpyxl.load_workbook(p, read_only=True, data_only=True)
    except (zipfile.BadZipFile, InvalidFileException, KeyError, OSError, ValueError,
            TypeError, IndexError, AttributeError) as exc:
        raise InputError(f"not a readable XLSX workbook ({type(exc).__name__})",
                         file=p) from None
    try:
        ws = wb.worksheets[0]
        rows = [[_cell_text(v) for v in row] for row in ws.iter_rows(values_only=True)]
    except Exception as exc:  # openpyxl raises many types on corrupt parts
        raise InputError(f"not a readable XLSX workbook ({type(exc).__name__})",
                         file=p) from None
    finally:
        wb.close()
    while rows and (not any(rows[0]) or rows[0][0].startswith("#")):
        rows.pop(0)
    if not rows:
        raise InputError("empty workbook: expected a header row and data rows", file=p)
    return rows


def read_table(path) -> Table:
    """Read a CSV or XLSX sheet into a :class:`Table` (first worksheet of a workbook).

    Raises
    ------
    InputError
        Missing, empty, undecodable or malformed file; duplicated or blank column names;
        a row with more cells than the header; no data rows.
    """
    p = _check_path(path)
    suffix = p.suffix.lower()
    if suffix in (".csv", ".txt"):
        lines = _csv_lines(p)
    elif suffix in (".xlsx", ".xlsm"):
        lines = _xlsx_lines(p)
    else:
        raise InputError(f"unsupported file type {p.suffix!r}: expected .csv or .xlsx", file=p)
    raw_header = lines[0]
    while raw_header and not str(raw_header[-1]).strip():
        raw_header = raw_header[:-1]
    columns = [normalise_header(h) for h in raw_header]
    if not columns:
        raise InputError("empty header row: expected column names", file=p, row=0)
    seen = set()
    for c in columns:
        if not c:
            raise InputError("blank column name in the header", file=p, row=0)
        if c in seen:
            raise InputError("column name appears twice in the header", file=p, row=0, field=c)
        seen.add(c)
    rows = []
    for n, cells in enumerate(lines[1:], start=1):
        cells = [str(c).strip() for c in cells]
        if not any(cells):
            continue
        extra = cells[len(columns):]
        if any(extra):
            raise InputError(f"{len(cells)} values but the header has {len(columns)} columns",
                             file=p, row=n)
        cells = cells[:len(columns)] + [""] * (len(columns) - len(cells))
        rows.append((n, dict(zip(columns, cells, strict=True))))
    if not rows:
        raise InputError("no data rows under the header", file=p)
    return Table(str(p), tuple(columns), tuple(rows))


def _resolve_columns(table: Table, specs: dict) -> tuple[dict, dict]:
    """Map logical names to sheet columns and unit factors.

    ``specs``: ``{base: (kind, required)}`` with kind in text/mass/temperature/percent.
    Returns ``(column_of, factor_of)``.
    """
    units_of_kind = {"mass": _MASS_UNITS, "temperature": _TEMPERATURE_UNITS,
                     "percent": _PERCENT_UNITS}
    example_unit = {"mass": "g", "temperature": "c", "percent": "percent"}
    column_of, factor_of, mass_units = {}, {}, {}
    for base, (kind, required) in specs.items():
        if kind == "text":
            if base in table.columns:
                column_of[base] = base
            elif required:
                raise InputError(f"missing column; the sheet has: {', '.join(table.columns)}",
                                 file=table.path, field=base)
            continue
        units = units_of_kind[kind]
        want = f"{base}_{example_unit[kind]}"
        if base in table.columns:
            raise InputError(f"column has no unit: expected {want!r}", file=table.path,
                             row=0, field=base)
        found = [c for c in table.columns if c.startswith(base + "_")
                 and not any(c.startswith(other + "_") and len(other) > len(base)
                             for other in specs)]
        if len(found) > 1:
            raise InputError(f"column given twice ({', '.join(found)}): keep one",
                             file=table.path, row=0, field=found[1])
        if not found:
            if required:
                raise InputError(f"missing column; the sheet has: {', '.join(table.columns)}",
                                 file=table.path, field=want)
            continue
        col = found[0]
        unit = col[len(base) + 1:]
        if unit not in units:
            raise InputError(f"unit {unit!r} not accepted: expected {want!r} "
                             f"(units: {', '.join(units)})", file=table.path, row=0, field=col)
        if kind == "mass":
            mass_units[col] = unit
        column_of[base] = col
        factor_of[base] = units[unit]
    if len(set(mass_units.values())) > 1:
        desc = ", ".join(f"{c!r}" for c in mass_units)
        raise InputError(f"mixed mass units in the header ({desc}): use one unit, g",
                         file=table.path, row=0, field=list(mass_units)[-1])
    return column_of, factor_of


def _number(text: str, *, file, row, field, minimum=0.0, strict=False, optional=False):
    if text == "":
        if optional:
            return None
        raise InputError("blank: expected a number", file=file, row=row, field=field)
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"expected a number, got {text!r}", file=file, row=row,
                         field=field) from None
    if not math.isfinite(value):
        raise InputError(f"expected a finite number, got {text!r}", file=file, row=row,
                         field=field)
    if value < minimum or (strict and value == minimum):
        op = ">" if strict else ">="
        raise InputError(f"expected a number {op} {minimum:g}, got {text!r}", file=file,
                         row=row, field=field)
    return value


# ----------------------------------------------------------------------------- sieve sheets


@dataclass(frozen=True)
class SieveTest:
    """Raw sieve data of one sample (lab units: g, mm), as read from a sheet.

    Attributes
    ----------
    sample : str
    sieves : tuple of Sieve
        Coarsest first; the pan, when given, last.
    retained_g : tuple of float
        Mass retained on each sieve (and in the pan), g.
    initial_dry_mass_g : float or None
        Oven-dry mass before washing, g; None when not given.
    washed_dry_mass_g : float or None
        Oven-dry mass after washing over No. 200, g; None when not washed or not given.
    fines_type : str or None
        USCS symbol of the fines (for dual symbols and SM/SC).
    liquid_limit_percent, plasticity_index_percent : float or None
        Atterberg limits of the fines, if given instead of ``fines_type``.
    source : str or None
        File the data came from.
    rows : tuple of int
        Data row of each sieve in the file.
    """

    sample: str
    sieves: tuple
    retained_g: tuple
    initial_dry_mass_g: float | None = None
    washed_dry_mass_g: float | None = None
    fines_type: str | None = None
    liquid_limit_percent: float | None = None
    plasticity_index_percent: float | None = None
    source: str | None = None
    rows: tuple = field(default=(), compare=False)

    def to_dict(self) -> dict:
        return {
            "sample": self.sample,
            "sieves": [s.designation for s in self.sieves],
            "openings_mm": [s.opening_mm for s in self.sieves],
            "retained_g": list(self.retained_g),
            "initial_dry_mass_g": self.initial_dry_mass_g,
            "washed_dry_mass_g": self.washed_dry_mass_g,
            "fines_type": self.fines_type,
            "liquid_limit_percent": self.liquid_limit_percent,
            "plasticity_index_percent": self.plasticity_index_percent,
            "source": self.source,
        }


@dataclass(frozen=True)
class SieveSheet:
    """The samples of one sieve sheet, in the order they first appear."""

    path: str
    tests: tuple

    def __iter__(self):
        return iter(self.tests)

    def __len__(self):
        return len(self.tests)


_SIEVE_SPECS = {
    "sample": ("text", True),
    "sieve": ("text", True),
    "retained": ("mass", True),
    "initial_dry_mass": ("mass", False),
    "washed_dry_mass": ("mass", False),
    "fines_type": ("text", False),
    "liquid_limit": ("percent", False),
    "plasticity_index": ("percent", False),
}


def _per_sample_value(rows, col, parse, *, file, sample):
    """A value repeated on a sample's rows (or given on some): all given ones must agree."""
    value, first_row = None, None
    for n, cells in rows:
        text = cells.get(col, "") if col else ""
        if text == "":
            continue
        v = parse(text, n)
        if value is None:
            value, first_row = v, n
        elif v != value:
            raise InputError(f"sample {sample!r} has {text!r} here but {value!r} on row "
                             f"{first_row}: expected one value per sample", file=file, row=n,
                             field=col)
    return value


def read_sieve_sheet(path) -> SieveSheet:
    """Read and validate a sieve sheet (CSV/XLSX, one row per sieve).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    SieveSheet
        One :class:`SieveTest` per sample; masses in g.

    Raises
    ------
    InputError
        Any of: missing/unit-less/mixed-unit columns, non-numeric or negative masses,
        unknown sieve designations, a sieve listed twice or out of order (coarsest first, pan
        last), initial masses that differ within a sample, retained masses above the initial
        (or washed) mass, a zero total mass. The message names file, row and column.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "s.csv"
    >>> _ = p.write_text("sample,sieve,retained_g\\nA,No. 10,0\\nA,No. 40,60\\nA,pan,40\\n")
    >>> t = read_sieve_sheet(p).tests[0]
    >>> t.sample, [s.opening_mm for s in t.sieves], t.retained_g
    ('A', [2.0, 0.425, 0.0], (0.0, 60.0, 40.0))
    """
    table = read_table(path)
    f = table.path
    col, factor = _resolve_columns(table, _SIEVE_SPECS)
    groups: dict[str, list] = {}
    for n, cells in table.rows:
        sample = cells[col["sample"]]
        if sample == "":
            raise InputError("blank: expected a sample name", file=f, row=n, field="sample")
        groups.setdefault(sample, []).append((n, cells))

    tests = []
    for sample, rows in groups.items():
        sieves, retained, row_numbers = [], [], []
        seen: dict[float, int] = {}
        for n, cells in rows:
            s = parse_sieve(cells[col["sieve"]], file=f, row=n, field=col["sieve"])
            if s.opening_mm in seen:
                raise InputError(f"sieve {s.designation} is listed twice for sample {sample!r} "
                                 f"(rows {seen[s.opening_mm]} and {n})", file=f, row=n,
                                 field=col["sieve"])
            if sieves and (sieves[-1].is_pan or s.opening_mm > sieves[-1].opening_mm):
                prev = sieves[-1]
                raise InputError(
                    f"sieve {s.designation} comes after {prev.designation} in sample "
                    f"{sample!r}: expected sieves from coarsest to finest, pan last",
                    file=f, row=n, field=col["sieve"])
            seen[s.opening_mm] = n
            m = _number(cells[col["retained"]], file=f, row=n, field=col["retained"])
            sieves.append(s)
            retained.append(m * factor["retained"])
            row_numbers.append(n)

        def mass(base, _rows=rows, _sample=sample):
            if base not in col:
                return None
            c = col[base]
            v = _per_sample_value(
                _rows, c, lambda t, rn, c=c: _number(t, file=f, row=rn, field=c, strict=True),
                file=f, sample=_sample)
            return None if v is None else v * factor[base]

        initial = mass("initial_dry_mass")
        washed = mass("washed_dry_mass")
        fines_type = None
        if "fines_type" in col:
            c = col["fines_type"]

            def parse_fines(t, n, c=c):
                u = t.strip().upper()
                if u not in FINES_TYPES:
                    raise InputError(f"expected one of {', '.join(FINES_TYPES)}, got {t!r}",
                                     file=f, row=n, field=c)
                return u

            fines_type = _per_sample_value(rows, c, parse_fines, file=f, sample=sample)
        limits = {}
        for base in ("liquid_limit", "plasticity_index"):
            limits[base] = None
            if base in col:
                c = col[base]
                limits[base] = _per_sample_value(
                    rows, c, lambda t, n, c=c: _number(t, file=f, row=n, field=c),
                    file=f, sample=sample)
        if (limits["liquid_limit"] is None) != (limits["plasticity_index"] is None):
            raise InputError(f"sample {sample!r}: give both liquid_limit_percent and "
                             "plasticity_index_percent, or neither", file=f, row=rows[0][0],
                             field=col.get("liquid_limit") or col.get("plasticity_index"))

        if not any(not s.is_pan for s in sieves):
            raise InputError(f"sample {sample!r} has only a pan row: expected at least one sieve",
                             file=f, row=rows[0][0], field=col["sieve"])
        if washed is not None and initial is None:
            raise InputError(f"sample {sample!r} gives washed_dry_mass_g without "
                             "initial_dry_mass_g: expected both", file=f, row=rows[0][0],
                             field=col["washed_dry_mass"])
        if washed is not None and washed > initial:
            raise InputError(f"washed dry mass {washed:g} g exceeds the initial dry mass "
                             f"{initial:g} g of sample {sample!r}", file=f, row=rows[0][0],
                             field=col["washed_dry_mass"])
        limit_mass = washed if washed is not None else initial
        if limit_mass is not None:
            running = 0.0
            for n, m in zip(row_numbers, retained, strict=True):
                running += m
                if running > limit_mass * (1 + 1e-12):
                    which = "washed" if washed is not None else "initial"
                    raise InputError(
                        f"retained masses add up to {running:g} g here, above the {which} dry "
                        f"mass {limit_mass:g} g of sample {sample!r}", file=f, row=n,
                        field=col["retained"])
        if sum(retained) <= 0 and initial is None:
            raise InputError(f"sample {sample!r}: all retained masses are zero and no "
                             "initial_dry_mass_g is given", file=f, row=rows[0][0],
                             field=col["retained"])
        tests.append(SieveTest(
            sample=sample, sieves=tuple(sieves), retained_g=tuple(retained),
            initial_dry_mass_g=initial, washed_dry_mass_g=washed, fines_type=fines_type,
            liquid_limit_percent=limits["liquid_limit"],
            plasticity_index_percent=limits["plasticity_index"], source=f,
            rows=tuple(row_numbers)))
    return SieveSheet(f, tuple(tests))


# ----------------------------------------------------------------------- pycnometer sheets


@dataclass(frozen=True)
class PycnometerTrial:
    """One pycnometer trial (masses in g, temperature in deg C).

    Attributes
    ----------
    trial : str
    dry_soil_g : float
        W_s, oven-dry soil.
    flask_water_g : float
        W_fw, flask filled with de-aired water at the test temperature.
    flask_soil_water_g : float
        W_fs, flask with soil and water.
    temperature_c : float
        Water temperature of the trial.
    source : str or None
    row : int or None
        Data row in the file.
    """

    trial: str
    dry_soil_g: float
    flask_water_g: float
    flask_soil_water_g: float
    temperature_c: float
    source: str | None = None
    row: int | None = None

    def to_dict(self) -> dict:
        return {"trial": self.trial, "dry_soil_g": self.dry_soil_g,
                "flask_water_g": self.flask_water_g,
                "flask_soil_water_g": self.flask_soil_water_g,
                "temperature_c": self.temperature_c}


@dataclass(frozen=True)
class PycnometerSample:
    """The trials of one sample."""

    sample: str
    trials: tuple
    source: str | None = None


@dataclass(frozen=True)
class PycnometerSheet:
    """The samples of one pycnometer sheet, in the order they first appear."""

    path: str
    samples: tuple

    def __iter__(self):
        return iter(self.samples)

    def __len__(self):
        return len(self.samples)


_PYC_SPECS = {
    "sample": ("text", True),
    "trial": ("text", True),
    "dry_soil": ("mass", True),
    "flask_water": ("mass", True),
    "flask_soil_water": ("mass", True),
    "temperature": ("temperature", True),
}


def read_pycnometer_sheet(path) -> PycnometerSheet:
    """Read and validate a pycnometer sheet (CSV/XLSX, one row per trial).

    Only the format is checked here (numbers, signs, units, duplicates); the physics (a G_s
    between 1 and 6, a temperature inside the water-density table) is checked by
    :func:`labkit.lab.gs.specific_gravity`, which names the row too.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "g.csv"
    >>> _ = p.write_text("sample,trial,dry_soil_g,flask_water_g,flask_soil_water_g,"
    ...                  "temperature_c\\nA,1,100,650,712.5,20\\n")
    >>> s = read_pycnometer_sheet(p).samples[0]
    >>> s.sample, s.trials[0].flask_soil_water_g
    ('A', 712.5)
    """
    table = read_table(path)
    f = table.path
    col, factor = _resolve_columns(table, _PYC_SPECS)
    groups: dict[str, list] = {}
    seen: dict[tuple, int] = {}
    for n, cells in table.rows:
        sample = cells[col["sample"]]
        trial = cells[col["trial"]]
        if sample == "":
            raise InputError("blank: expected a sample name", file=f, row=n, field="sample")
        if trial == "":
            raise InputError("blank: expected a trial name or number", file=f, row=n,
                             field="trial")
        if (sample, trial) in seen:
            raise InputError(f"trial {trial!r} of sample {sample!r} appears twice (rows "
                             f"{seen[(sample, trial)]} and {n})", file=f, row=n, field="trial")
        seen[(sample, trial)] = n
        values = {}
        for base in ("dry_soil", "flask_water", "flask_soil_water"):
            c = col[base]
            values[base] = _number(cells[c], file=f, row=n, field=c, strict=True) * factor[base]
        c = col["temperature"]
        temp = _number(cells[c], file=f, row=n, field=c, minimum=-math.inf)
        groups.setdefault(sample, []).append(PycnometerTrial(
            trial=trial, dry_soil_g=values["dry_soil"], flask_water_g=values["flask_water"],
            flask_soil_water_g=values["flask_soil_water"], temperature_c=temp, source=f,
            row=n))
    return PycnometerSheet(f, tuple(PycnometerSample(s, tuple(t), f)
                                    for s, t in groups.items()))


__all__ += ["normalise_header", "Sieve"]
