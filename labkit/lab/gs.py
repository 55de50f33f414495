"""Specific gravity of soil solids by water pycnometer (ASTM D854, thesis eq. 2.3).

Public API
----------
- :func:`specific_gravity` -- the trials of one sample -> :class:`GsResult` (G_s at 20 deg C per
  trial and their mean, spread, acceptance).
- :func:`analyse_pycnometer_sheet` -- a sheet path -> list of :class:`GsResult`.
- :func:`gs_at_test_temperature` -- G_t = W_s / (W_s + W_fw - W_fs).
- :func:`water_density` -- density of water, kg/m^3, from ``data/water_density.csv``
  (Kell 1975), linear between the 0.1 deg C rows, 15-30 deg C.
- :func:`temperature_coefficient` -- K = rho_w(T) / rho_w(20 deg C) (ASTM D854).
- :func:`particle_density` -- rho_s = G_s(20 C) rho_w(20 C), kg/m^3 (what a DEM model needs).

Acceptance: the trials agree when (max - min) / mean <= 2 % (thesis Section 3.6.2) and, where
stricter, max - min <= 0.02 (ASTM D854-14 single-operator d2s for a sand); both are constants
of :mod:`labkit.lab.rules`. One trial cannot show agreement: ``accepted`` is then False.
"""

from __future__ import annotations

import bisect
import csv
import io
import statistics
from dataclasses import dataclass
from importlib import resources

from labkit.errors import InputError
from labkit.lab import rules
from labkit.lab.sheets import (  # PycnometerTrial: used by the doctests
    PycnometerSample,
    PycnometerTrial,  # noqa: F401
    read_pycnometer_sheet,
)

__all__ = ["GsResult", "GsTrial", "specific_gravity", "analyse_pycnometer_sheet",
           "gs_at_test_temperature", "water_density", "temperature_coefficient",
           "particle_density", "WATER_TABLE_RANGE_C", "METHOD"]

METHOD = ("water pycnometer, G_t = W_s / (W_s + W_fw - W_fs) (thesis eq. 2.3, ASTM D854), "
          "G_20 = K G_t with K = rho_w(T) / rho_w(20 C) (Kell 1975 water density)")
CLAUSES = ("ASTM D854-14 (Method B, oven-dry specimens; temperature coefficient K)",
           "thesis Section 3.6.2 step 7 (trials within 2 %)",
           "ASTM D854-14 Section 13 Table 3 (single-operator d2s 0.02, sand)")


def _load_water_table():
    text = resources.files("labkit.lab").joinpath("data/water_density.csv").read_text("utf-8")
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    rows = list(csv.DictReader(io.StringIO("\n".join(lines))))
    return ([float(r["temperature_c"]) for r in rows], [float(r["density_kg_m3"]) for r in rows])


_T, _RHO = _load_water_table()
#: Temperatures covered by the water-density table, deg C.
WATER_TABLE_RANGE_C = (_T[0], _T[-1])


def water_density(temperature_c: float, *, file=None, row=None,
                  field="temperature_c") -> float:
    """Density of pure air-free water, kg/m^3 (Kell 1975 table, linear between rows).

    Raises
    ------
    InputError
        Temperature outside the table (15-30 deg C).

    Examples
    --------
    Half-way between the 20.0 and 20.1 rows (998.204 and 998.183):

    >>> round(water_density(20.0), 3), round(water_density(20.05), 4)
    (998.204, 998.1935)
    """
    t = float(temperature_c)
    lo, hi = WATER_TABLE_RANGE_C
    if not (lo <= t <= hi):
        raise InputError(f"temperature {t:g} deg C is outside the water-density table "
                         f"({lo:g}-{hi:g} deg C, ASTM D854 Table 2 range)", file=file, row=row,
                         field=field)
    i = bisect.bisect_left(_T, t)
    if _T[i] == t:
        return _RHO[i]
    w = (t - _T[i - 1]) / (_T[i] - _T[i - 1])
    return _RHO[i - 1] + w * (_RHO[i] - _RHO[i - 1])


def temperature_coefficient(temperature_c: float, **where) -> float:
    """K = rho_w(T) / rho_w(20 deg C) (ASTM D854), so that G_20 = K G_T.

    Examples
    --------
    >>> round(temperature_coefficient(25.0), 5), temperature_coefficient(20.0)
    (0.99884, 1.0)
    """
    return water_density(temperature_c, **where) / water_density(rules.GS_REFERENCE_TEMPERATURE_C)


def gs_at_test_temperature(dry_soil_g: float, flask_water_g: float,
                           flask_soil_water_g: float) -> float:
    """G_t = W_s / (W_s + W_fw - W_fs) (thesis eq. 2.3; ASTM D854).

    Parameters
    ----------
    dry_soil_g : float
        W_s, oven-dry soil, g.
    flask_water_g : float
        W_fw, flask full of water at the test temperature, g.
    flask_soil_water_g : float
        W_fs, flask with the soil, topped up with water, g.

    Notes
    -----
    W_s + W_fw - W_fs is the mass of the water the solids displace; the quotient is the
    density of the solids relative to water at the test temperature.

    Examples
    --------
    100 g of soil displacing 37.736 g of water: 100 / (100 + 650 - 712.264) = 2.650.

    >>> round(gs_at_test_temperature(100.0, 650.0, 712.264), 3)
    2.65
    """
    return dry_soil_g / (dry_soil_g + flask_water_g - flask_soil_water_g)


def particle_density(gs_20c: float) -> float:
    """Particle density rho_s = G_s(20 C) rho_w(20 C), kg/m^3.

    Examples
    --------
    >>> round(particle_density(2.65), 1)
    2645.2
    """
    return gs_20c * water_density(rules.GS_REFERENCE_TEMPERATURE_C)


@dataclass(frozen=True)
class GsTrial:
    """One trial's result."""

    trial: str
    temperature_c: float
    gs_t: float
    k: float
    gs_20c: float
    inputs: dict

    def to_dict(self) -> dict:
        return {"trial": self.trial, "temperature_c": self.temperature_c, "gs_t": self.gs_t,
                "k": self.k, "gs_20c": self.gs_20c, **self.inputs}


@dataclass(frozen=True)
class GsResult:
    """Specific gravity of one sample, with its provenance. ``to_dict()`` is the JSON object
    of ``labkit gs --json``."""

    sample: str
    gs_20c: float
    trials: tuple
    spread_percent: float
    range_gs: float
    std_gs: float | None
    particle_density_kg_m3: float
    checks: dict
    warnings: tuple
    spread_limit_percent: float
    range_limit: float | None
    method: str = METHOD
    clauses: tuple = CLAUSES
    source: str | None = None

    @property
    def accepted(self) -> bool:
        """True when the trials agree by every applied rule (and there are at least two)."""
        return all(self.checks.values())

    def to_dict(self) -> dict:
        return {
            "sample": self.sample, "source": self.source, "gs_20c": self.gs_20c,
            "n_trials": len(self.trials), "trials": [t.to_dict() for t in self.trials],
            "spread_percent": self.spread_percent, "range_gs": self.range_gs,
            "std_gs": self.std_gs, "particle_density_kg_m3": self.particle_density_kg_m3,
            "spread_limit_percent": self.spread_limit_percent, "range_limit": self.range_limit,
            "checks": dict(self.checks), "accepted": self.accepted,
            "warnings": list(self.warnings), "method": self.method,
            "clauses": list(self.clauses),
        }


def specific_gravity(trials, *, sample: str | None = None,
                     spread_limit_percent: float = rules.GS_SPREAD_LIMIT_PERCENT_THESIS,
                     range_limit: float | None = rules.GS_RANGE_LIMIT_ASTM_D854) -> GsResult:
    """G_s at 20 deg C of one sample from its pycnometer trials.

    Parameters
    ----------
    trials : PycnometerSample or sequence of PycnometerTrial
        The trials (masses in g, temperatures in deg C).
    sample : str, optional
        Name (taken from a :class:`PycnometerSample` if not given).
    spread_limit_percent : float
        Trials agree when (max - min) / mean * 100 <= this (thesis: 2 %).
    range_limit : float or None
        And when max - min <= this (ASTM D854 d2s, 0.02); None to skip.

    Returns
    -------
    GsResult

    Raises
    ------
    InputError
        No trials; a temperature outside the water table; weights that give a non-physical
        G_s (W_s + W_fw - W_fs <= 0, or G_s outside (1, 6]). Names the file and row.

    Notes
    -----
    G_t = W_s / (W_s + W_fw - W_fs); K = rho_w(T) / rho_w(20 C); G_20 = K G_t; the sample's
    G_s is the mean of the trials' G_20.

    Examples
    --------
    Two trials at 20 C (K = 1): 100 / (100 + 650 - 712.264) = 2.6500 and
    100 / (100 + 650 - 712.000) = 2.6316; mean 2.6408, spread 0.0184 / 2.6408 = 0.70 %.

    >>> t = [PycnometerTrial("1", 100, 650, 712.264, 20), PycnometerTrial("2", 100, 650, 712, 20)]
    >>> r = specific_gravity(t, sample="A")
    >>> round(r.gs_20c, 4), round(r.spread_percent, 2), r.accepted
    (2.6408, 0.7, True)
    """
    source = None
    if isinstance(trials, PycnometerSample):
        sample = trials.sample if sample is None else sample
        source = trials.source
        trials = trials.trials
    trials = tuple(trials)
    sample = "sample" if sample is None else sample
    if not trials:
        raise InputError(f"sample {sample!r} has no trials", field="trial")
    results = []
    for t in trials:
        where = {"file": t.source, "row": t.row}
        source = source or t.source
        k = temperature_coefficient(t.temperature_c, field="temperature_c", **where)
        displaced = t.dry_soil_g + t.flask_water_g - t.flask_soil_water_g
        if displaced <= 0:
            raise InputError(
                f"W_s + W_fw - W_fs = {displaced:g} g <= 0: the soil displaces no water, G_s is "
                "non-physical; check the weights", field="flask_soil_water_g", **where)
        gt = t.dry_soil_g / displaced
        if not (rules.GS_PHYSICAL_MIN < gt <= rules.GS_PHYSICAL_MAX):
            raise InputError(
                f"W_fs = {t.flask_soil_water_g:g} g gives G_s = {gt:.3f}: expected "
                f"{rules.GS_PHYSICAL_MIN:g} < G_s <= {rules.GS_PHYSICAL_MAX:g} for soil solids; "
                "check the weights", field="flask_soil_water_g", **where)
        results.append(GsTrial(t.trial, t.temperature_c, gt, k, k * gt, t.to_dict()))
    values = [r.gs_20c for r in results]
    mean = statistics.fmean(values)
    rng = max(values) - min(values)
    spread = 100.0 * rng / mean
    std = statistics.stdev(values) if len(values) > 1 else None
    warnings = []
    checks = {}
    if len(values) < 2:
        warnings.append("one trial: agreement of trials not shown (thesis Section 3.6.2 asks "
                        "for repeats within 2 %)")
        checks["two_or_more_trials"] = False
    checks["thesis_spread_2_percent"] = spread <= spread_limit_percent + rules.COMPARISON_RTOL
    if not checks["thesis_spread_2_percent"]:
        warnings.append(f"trials spread {spread:.2f} % > {spread_limit_percent:g} % "
                        "(thesis Section 3.6.2): repeat the test")
    if range_limit is not None:
        checks["astm_d854_range"] = rng <= range_limit + rules.COMPARISON_RTOL
        if not checks["astm_d854_range"]:
            warnings.append(f"trials range {rng:.3f} > {range_limit:g} (ASTM D854 "
                            "single-operator d2s)")
    return GsResult(
        sample=sample, gs_20c=mean, trials=tuple(results), spread_percent=spread, range_gs=rng,
        std_gs=std, particle_density_kg_m3=particle_density(mean), checks=checks,
        warnings=tuple(warnings), spread_limit_percent=float(spread_limit_percent),
        range_limit=range_limit, source=source)


def analyse_pycnometer_sheet(path, **kwargs) -> list[GsResult]:
    """Read a pycnometer sheet and compute G_s of every sample."""
    return [specific_gravity(s, **kwargs) for s in read_pycnometer_sheet(path)]
