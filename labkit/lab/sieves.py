"""The U.S. standard sieve series (ASTM E11) and parsing of sieve designations.

Public API
----------
- :class:`Sieve` -- one sieve: ``opening_mm``, ``designation`` (``"No. 16"``, ``"3/8 in"``),
  ``standard_designation`` (``"1.18 mm"``); the pan is ``Sieve.PAN`` (opening 0).
- :data:`E11_SIEVES` -- the series, coarsest first, from ``data/astm_e11.csv``.
- :func:`parse_sieve` -- ``"No. 16"``, ``"No.16"``, ``"#16"``, ``"3/8 in"``, ``"1 1/2 in"``,
  ``"1.18 mm"``, ``"1.18"``, ``"425 um"``, ``"No. 16 (1.18 mm)"``, ``"pan"`` -> :class:`Sieve`.
- :func:`sieve_by_opening` -- the E11 sieve of an opening in mm.

A bare number is an opening in millimetres (``"16"`` is the 16 mm sieve, not No. 16). An
opening must be an E11 opening within :data:`OPENING_RTOL`; otherwise the error names the
nearest standard sieve.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from fractions import Fraction
from importlib import resources

from labkit.errors import InputError

__all__ = ["Sieve", "E11_SIEVES", "parse_sieve", "sieve_by_opening", "OPENING_RTOL"]

#: Relative tolerance when matching a written opening to an E11 opening. Tight enough that
#: 0.42 mm (1.2 % off) is not taken for 0.425 mm, loose enough for "0.0750".
OPENING_RTOL = 0.005


@dataclass(frozen=True, order=True)
class Sieve:
    """One test sieve.

    Attributes
    ----------
    opening_mm : float
        Nominal opening, mm (0 for the pan).
    designation : str
        Alternative designation of ASTM E11 (``"No. 16"``, ``"3/8 in"``), or ``"pan"``.
    standard_designation : str
        Standard designation of ASTM E11 (``"1.18 mm"``, ``"425 um"``), or ``"pan"``.
    """

    opening_mm: float
    designation: str
    standard_designation: str

    @property
    def is_pan(self) -> bool:
        """True for the bottom pan."""
        return self.opening_mm == 0.0

    def to_dict(self) -> dict:
        return {"opening_mm": self.opening_mm, "designation": self.designation,
                "standard_designation": self.standard_designation}


Sieve.PAN = Sieve(0.0, "pan", "pan")


def _load_series() -> tuple[Sieve, ...]:
    text = resources.files("labkit.lab").joinpath("data/astm_e11.csv").read_text("utf-8")
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    rows = csv.DictReader(io.StringIO("\n".join(lines)))
    out = [Sieve(float(r["opening_mm"]), r["alternative_designation"],
                 r["standard_designation"]) for r in rows]
    return tuple(sorted(out, key=lambda s: -s.opening_mm))


#: The ASTM E11 series, coarsest first.
E11_SIEVES: tuple[Sieve, ...] = _load_series()

_PAN_WORDS = {"pan", "bottom pan", "receiver", "receiver pan"}
_NUMBER_RE = re.compile(r"^(?:no\.?|#|n°)\s*(\d+(?:\s+1/2)?)$")
_INCH_RE = re.compile(r'^(.+?)\s*(?:in\.?|inch|inches|")$')
_BOTH_RE = re.compile(r"^([^()]+?)\s*\(([^()]+)\)$")
_MM_RE = re.compile(r"^(\d+(?:\.\d*)?|\.\d+)\s*(mm|um|µm|μm)?$")


def _inch_value(text: str) -> float | None:
    """'1 1/2' / '1-1/2' / '3/8' / '0.530' -> inches, or None."""
    text = text.strip().replace("-", " ")
    try:
        return float(sum(Fraction(part) for part in text.split()))
    except (ValueError, ZeroDivisionError):
        return None


_BY_NUMBER = {s.designation[4:].strip(): s for s in E11_SIEVES
              if s.designation.startswith("No. ")}
_BY_INCH = [(_inch_value(s.designation[:-3]), s) for s in E11_SIEVES
            if s.designation.endswith(" in")]


def sieve_by_opening(opening_mm: float) -> Sieve | None:
    """The E11 sieve whose opening is ``opening_mm`` within :data:`OPENING_RTOL`, else None.

    Examples
    --------
    >>> sieve_by_opening(0.425).designation
    'No. 40'
    >>> sieve_by_opening(0.42) is None
    True
    """
    for s in E11_SIEVES:
        if abs(opening_mm - s.opening_mm) <= OPENING_RTOL * s.opening_mm:
            return s
    return None


def _nearest(opening_mm: float) -> Sieve:
    return min(E11_SIEVES, key=lambda s: abs(opening_mm - s.opening_mm) / s.opening_mm)


def parse_sieve(text, *, file=None, row=None, field="sieve") -> Sieve:
    """Parse a sieve designation or opening into an ASTM E11 :class:`Sieve`.

    Parameters
    ----------
    text : str or float
        ``"No. 16"``, ``"No.16"``, ``"#16"``, ``"3/8 in"``, ``"1 1/2 in"``, ``'3/8"'``,
        ``"1.18 mm"``, ``"1.18"`` (mm), ``"425 um"``, ``"pan"``; or a number (mm).
    file, row, field
        Where the value came from, for the error message.

    Returns
    -------
    Sieve

    Raises
    ------
    InputError
        Unknown designation, or an opening that is not in the E11 series.

    Examples
    --------
    >>> parse_sieve("No. 16").opening_mm, parse_sieve("#200").opening_mm
    (1.18, 0.075)
    >>> parse_sieve("3/8 in").opening_mm, parse_sieve("1.18").designation
    (9.5, 'No. 16')
    >>> parse_sieve("Pan").is_pan
    True
    """
    if isinstance(text, bool):
        raise InputError(f"expected a sieve designation, got {text!r}", file=file, row=row,
                         field=field)
    if isinstance(text, (int, float)):
        raw = repr(float(text))
    else:
        raw = str(text)
    norm = " ".join(raw.strip().lower().split())
    expected = ("expected a U.S. sieve number ('No. 16', '#16'), inches ('3/8 in'), an ASTM E11 "
                "opening ('1.18 mm', '1.18', '425 um') or 'pan'")
    if norm in _PAN_WORDS:
        return Sieve.PAN
    both = _BOTH_RE.match(norm)
    if both:
        # "No. 16 (1.18 mm)": both halves must name the same sieve.
        a = parse_sieve(both.group(1), file=file, row=row, field=field)
        b = parse_sieve(both.group(2), file=file, row=row, field=field)
        if a != b:
            raise InputError(f"sieve {raw!r}: {a.designation} is {a.standard_designation}, "
                             f"not {b.standard_designation}", file=file, row=row, field=field)
        return a
    m = _NUMBER_RE.match(norm)
    if m:
        key = " ".join(m.group(1).split())
        if key in _BY_NUMBER:
            return _BY_NUMBER[key]
        raise InputError(f"unknown sieve {raw!r}: no U.S. standard sieve No. {key} in ASTM E11",
                         file=file, row=row, field=field)
    m = _INCH_RE.match(norm)
    if m:
        value = _inch_value(m.group(1))
        if value is not None and value > 0:
            for v, s in _BY_INCH:
                if abs(v - value) <= OPENING_RTOL * v:
                    return s
            raise InputError(f"unknown sieve {raw!r}: {value:g} in is not an ASTM E11 "
                             "inch designation", file=file, row=row, field=field)
    m = _MM_RE.match(norm)
    if m:
        value = float(m.group(1))
        if m.group(2) not in (None, "mm"):
            value /= 1000.0
        if value > 0:
            s = sieve_by_opening(value)
            if s is not None:
                return s
            near = _nearest(value)
            raise InputError(
                f"unknown sieve {raw!r}: {value:g} mm is not an ASTM E11 opening (nearest: "
                f"{near.standard_designation}, {near.designation})",
                file=file, row=row, field=field)
    raise InputError(f"unknown sieve designation {raw!r}: {expected}", file=file, row=row,
                     field=field)
