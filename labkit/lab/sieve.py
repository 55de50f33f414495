"""Sieve analysis: gradation, characteristic sizes, Cu, Cc, fines, sieving loss and USCS.

Public API
----------
- :func:`sieve_analysis` -- one sample (a :class:`~labkit.lab.sheets.SieveTest`, or sieves and
  retained masses) -> :class:`SieveResult`.
- :func:`analyse_sieve_sheet` -- a sheet path -> list of :class:`SieveResult`.
- :class:`Gradation` -- percent finer against size (mm), with :meth:`Gradation.size_at` and
  :meth:`Gradation.percent_finer_at`. This is what DEM sample generation takes: sizes in mm,
  coarsest first, and the percent (by mass) finer than each.
- :func:`characteristic_size` -- D_p by log-linear interpolation.

Lab units (g, mm, percent) throughout, as on the sheet; ``Gradation.sizes_m`` gives SI.

Conventions
-----------
Percent finer is taken against the oven-dry mass before washing (``initial_dry_mass_g``), so
material washed through No. 200 and the pan count as fines and every sieve's percent finer is
``100 (M0 - cumulative retained) / M0``. Without an initial mass the sum of the retained masses
(pan included) is used and the mass balance is not checked (a warning says so). The sieving
loss is ``M_sieved - (sum retained + pan)`` as a percent of M0, where M_sieved is the washed dry
mass if given, else M0; it is flagged beyond ``sieving_loss_limit_percent`` (default 1 %, the
thesis's rule, Section 3.4.2; ASTM D6913 allows 2 %: both are constants of
:mod:`labkit.lab.rules`). Characteristic sizes are never extrapolated: a D_p that the sieves do
not bracket is ``None`` with the reason in ``null_reasons``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from labkit.errors import InputError
from labkit.lab import rules
from labkit.lab.sheets import SieveTest, read_sieve_sheet
from labkit.lab.sieves import Sieve, parse_sieve
from labkit.lab.uscs import UscsResult, classify_coarse, classify_fines

__all__ = ["Gradation", "SieveResult", "SieveRow", "sieve_analysis", "analyse_sieve_sheet",
           "characteristic_size", "METHOD"]

METHOD = ("sieve analysis, percent finer against the oven-dry mass before washing; D_p by "
          "log-linear interpolation between bracketing sieves (no extrapolation)")
CLAUSES = ("ASTM D6913/D6913M-17 (sieve analysis)", "ASTM E11 (sieve series)",
           "ASTM D2487-17 (USCS)", "thesis Section 3.4.2 (1 % sieving loss rule)")


def characteristic_size(sizes_mm, percent_finer, percent: float):
    """D_p: the size at which the gradation reaches ``percent`` finer (log-linear).

    Parameters
    ----------
    sizes_mm : sequence of float
        Sieve openings, mm, coarsest first (no pan).
    percent_finer : sequence of float
        Percent finer at each opening (non-increasing down the list).
    percent : float
        p in D_p, percent.

    Returns
    -------
    size_mm : float or None
    reason : str or None
        Why the size is None (outside the sieves: never extrapolated).

    Notes
    -----
    Between the bracketing sieves d_1 < d_2 with P_1 < p <= P_2:
    log D_p = log d_1 + (log d_2 - log d_1) (p - P_1) / (P_2 - P_1).
    D_p is the smallest size where the curve reaches p; on a flat stretch (no material between
    two sieves) that is the finer sieve's size where P equals p there.

    Examples
    --------
    Half-way in percent between No. 40 (0.425 mm, 0 %) and No. 16 (1.18 mm, 100 %) is the
    geometric mean, sqrt(0.425 * 1.18) = 0.7082 mm:

    >>> round(characteristic_size([1.18, 0.425], [100.0, 0.0], 50)[0], 4)
    0.7082
    >>> characteristic_size([1.18, 0.425], [100.0, 20.0], 10)[1]
    'D10 is below the finest sieve (0.425 mm, 20.0 % finer): not extrapolated'
    """
    sizes = list(sizes_mm)[::-1]
    finer = list(percent_finer)[::-1]
    label = f"D{percent:g}"
    if not sizes:
        return None, f"{label}: no sieves"
    if finer[0] > percent:
        return None, (f"{label} is below the finest sieve ({sizes[0]:g} mm, {finer[0]:.1f} % "
                      "finer): not extrapolated")
    for i, p in enumerate(finer):
        if p >= percent:
            if i == 0 or p == percent or p == finer[i - 1]:
                return float(sizes[i]), None
            frac = (percent - finer[i - 1]) / (p - finer[i - 1])
            lo, hi = math.log(sizes[i - 1]), math.log(sizes[i])
            return float(math.exp(lo + frac * (hi - lo))), None
    return None, (f"{label} is above the largest sieve ({sizes[-1]:g} mm, {finer[-1]:.1f} % "
                  "finer): not extrapolated")


@dataclass(frozen=True)
class Gradation:
    """Percent finer (by dry mass) against sieve opening.

    Attributes
    ----------
    sample : str
    sizes_mm : tuple of float
        Openings, coarsest first, pan excluded.
    percent_finer : tuple of float
        Percent finer at each opening, 0-100, non-increasing.
    """

    sample: str
    sizes_mm: tuple
    percent_finer: tuple

    @property
    def sizes_m(self) -> tuple:
        """Openings in metres (SI)."""
        return tuple(s / 1000.0 for s in self.sizes_mm)

    @property
    def mass_fractions(self) -> tuple:
        """Fraction of the mass between consecutive sieves, (coarser, finer], as a tuple of
        ``(upper_mm, lower_mm, fraction)``; the last bin is everything below the finest sieve
        (lower size 0)."""
        out = []
        sizes = list(self.sizes_mm) + [0.0]
        finer = list(self.percent_finer) + [0.0]
        for i in range(len(self.sizes_mm)):
            out.append((sizes[i], sizes[i + 1], (finer[i] - finer[i + 1]) / 100.0))
        return tuple(out)

    def size_at(self, percent: float):
        """D_p, mm, or None (see :func:`characteristic_size`)."""
        return characteristic_size(self.sizes_mm, self.percent_finer, percent)[0]

    def percent_finer_at(self, size_mm: float):
        """Percent finer at ``size_mm`` (log-linear between sieves), or None outside the sieves.

        Outside the sieves the answer is still exact when the curve is already at 100 %
        (above the top sieve) or 0 % (below the finest sieve).

        Examples
        --------
        >>> g = Gradation("A", (2.0, 1.18, 0.425), (100.0, 90.0, 10.0))
        >>> g.percent_finer_at(4.75), g.percent_finer_at(1.18), g.percent_finer_at(0.1)
        (100.0, 90.0, None)
        """
        sizes, finer = self.sizes_mm, self.percent_finer
        if size_mm >= sizes[0]:
            return float(finer[0]) if (size_mm == sizes[0] or finer[0] >= 100.0) else None
        if size_mm <= sizes[-1]:
            return float(finer[-1]) if (size_mm == sizes[-1] or finer[-1] <= 0.0) else None
        for i in range(len(sizes) - 1):
            hi, lo = sizes[i], sizes[i + 1]
            if lo <= size_mm <= hi:
                frac = math.log(size_mm / lo) / math.log(hi / lo)
                return float(finer[i + 1] + frac * (finer[i] - finer[i + 1]))
        return None  # pragma: no cover - sizes are sorted

    def to_dict(self) -> dict:
        return {"sample": self.sample, "sizes_mm": list(self.sizes_mm),
                "percent_finer": list(self.percent_finer)}


@dataclass(frozen=True)
class SieveRow:
    """One line of the gradation table."""

    designation: str
    opening_mm: float
    retained_g: float
    percent_retained: float
    cumulative_percent_retained: float
    percent_finer: float | None  # None for the pan

    def to_dict(self) -> dict:
        return {"sieve": self.designation, "opening_mm": self.opening_mm,
                "retained_g": self.retained_g, "percent_retained": self.percent_retained,
                "cumulative_percent_retained": self.cumulative_percent_retained,
                "percent_finer": self.percent_finer}


@dataclass(frozen=True)
class SieveResult:
    """Result of the sieve analysis of one sample, with its provenance.

    ``to_dict()`` gives the JSON object of ``labkit sieve --json``.
    """

    sample: str
    gradation: Gradation
    rows: tuple
    d10_mm: float | None
    d30_mm: float | None
    d50_mm: float | None
    d60_mm: float | None
    cu: float | None
    cc: float | None
    gravel_percent: float | None
    sand_percent: float | None
    fines_percent: float | None
    uscs: UscsResult
    initial_dry_mass_g: float | None
    washed_dry_mass_g: float | None
    total_retained_g: float
    reference_mass_g: float
    mass_balance_percent: float | None
    sieving_loss_percent: float | None
    wash_loss_percent: float | None
    sieving_loss_limit_percent: float
    checks: dict
    warnings: tuple
    null_reasons: dict
    inputs: dict
    method: str = METHOD
    clauses: tuple = CLAUSES
    fines_type: str | None = None
    source: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def accepted(self) -> bool:
        """True when every check of the standard that could be made passed."""
        return all(v for v in self.checks.values() if v is not None)

    @property
    def uscs_symbol(self):
        return self.uscs.symbol

    @property
    def uscs_name(self):
        return self.uscs.name

    def to_dict(self) -> dict:
        return {
            "sample": self.sample,
            "source": self.source,
            "d10_mm": self.d10_mm, "d30_mm": self.d30_mm, "d50_mm": self.d50_mm,
            "d60_mm": self.d60_mm, "cu": self.cu, "cc": self.cc,
            "gravel_percent": self.gravel_percent, "sand_percent": self.sand_percent,
            "fines_percent": self.fines_percent,
            "uscs_symbol": self.uscs.symbol, "uscs_name": self.uscs.name,
            "uscs_decision_path": list(self.uscs.decision_path),
            "uscs_candidates": list(self.uscs.candidates),
            "fines_type": self.fines_type,
            "initial_dry_mass_g": self.initial_dry_mass_g,
            "washed_dry_mass_g": self.washed_dry_mass_g,
            "total_retained_g": self.total_retained_g,
            "reference_mass_g": self.reference_mass_g,
            "mass_balance_percent": self.mass_balance_percent,
            "sieving_loss_percent": self.sieving_loss_percent,
            "wash_loss_percent": self.wash_loss_percent,
            "sieving_loss_limit_percent": self.sieving_loss_limit_percent,
            "checks": dict(self.checks),
            "accepted": self.accepted,
            "warnings": list(self.warnings),
            "null_reasons": dict(self.null_reasons),
            "sieves": [r.to_dict() for r in self.rows],
            "gradation": self.gradation.to_dict(),
            "method": self.method,
            "clauses": list(self.clauses),
            "inputs": self.inputs,
        }


def _as_test(test_or_sieves, retained_g, *, initial_dry_mass_g, washed_dry_mass_g, sample,
             fines_type) -> SieveTest:
    if isinstance(test_or_sieves, SieveTest):
        return test_or_sieves
    if retained_g is None:
        raise InputError("retained_g is required with a list of sieves", field="retained_g")
    sieves = [s if isinstance(s, Sieve) else parse_sieve(s) for s in test_or_sieves]
    retained = [float(m) for m in retained_g]
    if len(sieves) != len(retained):
        raise InputError(f"{len(sieves)} sieves but {len(retained)} retained masses",
                         field="retained_g")
    for i, m in enumerate(retained):
        if not math.isfinite(m) or m < 0:
            raise InputError(f"expected a mass >= 0 g, got {m!r}", row=i + 1,
                             field="retained_g")
    for i in range(1, len(sieves)):
        a, b = sieves[i - 1], sieves[i]
        if a.is_pan or b.opening_mm >= a.opening_mm:
            raise InputError(f"sieve {b.designation} after {a.designation}: expected sieves "
                             "coarsest first, each once, pan last", row=i + 1, field="sieve")
    if not any(not s.is_pan for s in sieves):
        raise InputError("expected at least one sieve", field="sieve")
    for name, v in (("initial_dry_mass_g", initial_dry_mass_g),
                    ("washed_dry_mass_g", washed_dry_mass_g)):
        if v is not None and (not math.isfinite(v) or v <= 0):
            raise InputError(f"expected a mass > 0 g, got {v!r}", field=name)
    if washed_dry_mass_g is not None and initial_dry_mass_g is None:
        raise InputError("washed_dry_mass_g needs initial_dry_mass_g", field="washed_dry_mass_g")
    if washed_dry_mass_g is not None and washed_dry_mass_g > initial_dry_mass_g:
        raise InputError("washed dry mass exceeds the initial dry mass",
                         field="washed_dry_mass_g")
    limit = washed_dry_mass_g if washed_dry_mass_g is not None else initial_dry_mass_g
    if limit is not None and sum(retained) > limit * (1 + 1e-12):
        raise InputError(f"retained masses add up to {sum(retained):g} g, above the dry mass "
                         f"{limit:g} g", field="retained_g")
    if limit is None and sum(retained) <= 0:
        raise InputError("all retained masses are zero and no initial dry mass is given",
                         field="retained_g")
    return SieveTest(sample=sample, sieves=tuple(sieves), retained_g=tuple(retained),
                     initial_dry_mass_g=initial_dry_mass_g, washed_dry_mass_g=washed_dry_mass_g,
                     fines_type=fines_type)


def sieve_analysis(test_or_sieves, retained_g=None, *, initial_dry_mass_g=None,
                   washed_dry_mass_g=None, sample: str = "sample", fines_type: str | None = None,
                   sieving_loss_limit_percent: float = rules.SIEVING_LOSS_LIMIT_PERCENT_THESIS,
                   ) -> SieveResult:
    """Sieve analysis of one sample.

    Parameters
    ----------
    test_or_sieves : SieveTest or sequence of (str or Sieve)
        A sample read by :func:`~labkit.lab.sheets.read_sieve_sheet`, or the sieves (coarsest
        first, ``"pan"`` last if weighed), e.g. ``["No. 16", "No. 40", "pan"]``.
    retained_g : sequence of float, optional
        Mass retained on each sieve, g (with a list of sieves).
    initial_dry_mass_g : float, optional
        Oven-dry mass before washing, g. Without it: sum of retained masses, no balance check.
    washed_dry_mass_g : float, optional
        Oven-dry mass after washing over No. 200 (what went on the sieves), g.
    sample : str
    fines_type : {"ML", "MH", "CL", "CH", "CL-ML"}, optional
        Type of the fines for USCS dual symbols (overrides the test's).
    sieving_loss_limit_percent : float
        Flag limit of the sieving loss, percent of the initial mass (default 1 %, thesis
        Section 3.4.2; ASTM D6913 uses 2 %).

    Returns
    -------
    SieveResult

    Raises
    ------
    InputError
        Inconsistent arrays, negative masses, unordered sieves, retained above the dry mass.

    Notes
    -----
    Percent retained r_i = 100 m_i / M0, percent finer P_i = 100 - sum_{j<=i} r_j;
    Cu = D60 / D10, Cc = D30^2 / (D10 D60) (thesis eqs. 2.1, 2.2); fines = P(No. 200).

    Examples
    --------
    A sand of 500 g with 100 g on No. 10, 150 g on No. 40, 200 g on No. 200 and 50 g in the
    pan: percent finer 80, 50 and 10 at 2.0, 0.425 and 0.075 mm, so D10 = 0.075 mm, fines 10 %.

    >>> r = sieve_analysis(["No. 10", "No. 40", "No. 200", "pan"], [100, 150, 200, 50],
    ...                    initial_dry_mass_g=500)
    >>> [row.percent_finer for row in r.rows]
    [80.0, 50.0, 10.0, None]
    >>> r.d10_mm, r.d50_mm, r.fines_percent
    (0.075, 0.425, 10.0)
    """
    test = _as_test(test_or_sieves, retained_g, initial_dry_mass_g=initial_dry_mass_g,
                    washed_dry_mass_g=washed_dry_mass_g, sample=sample, fines_type=fines_type)
    if fines_type is None:
        fines_type = test.fines_type
    warnings = []
    null_reasons = {}
    total = float(sum(test.retained_g))
    initial = test.initial_dry_mass_g
    washed = test.washed_dry_mass_g
    has_pan = any(s.is_pan for s in test.sieves)
    if not has_pan:
        warnings.append("no pan row: pan mass taken as 0 g (it then counts in the sieving loss)")
    if initial is None:
        m0 = total
        warnings.append(f"no initial_dry_mass_g: percent finer against the sum of retained "
                        f"masses ({total:g} g); mass-balance check skipped")
        mass_balance = sieving_loss = wash_loss = None
        checks = {"sieving_loss": None}
    else:
        m0 = float(initial)
        sieved = float(washed) if washed is not None else m0
        loss_g = sieved - total
        sieving_loss = 100.0 * loss_g / m0
        mass_balance = 100.0 - sieving_loss
        wash_loss = 100.0 * (m0 - sieved) / m0 if washed is not None else None
        ok = sieving_loss <= sieving_loss_limit_percent + rules.COMPARISON_RTOL
        checks = {"sieving_loss": ok}
        if not ok:
            warnings.append(
                f"sieving loss {sieving_loss:.2f} % of the initial mass exceeds the "
                f"{sieving_loss_limit_percent:g} % limit (thesis Section 3.4.2; ASTM D6913: "
                f"{rules.SIEVING_LOSS_LIMIT_PERCENT_ASTM_D6913:g} %): repeat the sieving")

    rows, sizes, finer = [], [], []
    cumulative = 0.0
    for s, m in zip(test.sieves, test.retained_g, strict=True):
        r = 100.0 * m / m0
        cumulative += r
        # Clamp the rounding residue so the pan's cumulative is never 100.0000000001.
        cumulative_c = min(cumulative, 100.0)
        if s.is_pan:
            rows.append(SieveRow("pan", 0.0, m, r, cumulative_c, None))
        else:
            p = max(0.0, 100.0 - cumulative_c)
            rows.append(SieveRow(s.designation, s.opening_mm, m, r, cumulative_c, p))
            sizes.append(s.opening_mm)
            finer.append(p)
    grad = Gradation(test.sample, tuple(sizes), tuple(finer))

    ds = {}
    for p in (10, 30, 50, 60):
        value, reason = characteristic_size(sizes, finer, p)
        ds[p] = value
        if reason:
            null_reasons[f"d{p}_mm"] = reason
    cu = cc = None
    if ds[10] is not None and ds[60] is not None:
        cu = ds[60] / ds[10]
        if ds[30] is not None:
            cc = ds[30] ** 2 / (ds[10] * ds[60])
    else:
        null_reasons["cu"] = null_reasons["cc"] = "needs D10 and D60"

    fines = grad.percent_finer_at(rules.FINES_BOUNDARY_MM)
    if fines is None:
        null_reasons["fines_percent"] = ("percent finer at No. 200 (0.075 mm) not determined: "
                                         "the sieves do not reach it")
    elif not any(abs(s - rules.FINES_BOUNDARY_MM) < 1e-12 for s in sizes) and \
            0.0 < fines < 100.0:
        warnings.append("no No. 200 sieve: fines interpolated log-linearly between sieves")
    p_gravel = grad.percent_finer_at(rules.GRAVEL_SAND_BOUNDARY_MM)
    if p_gravel is not None and not any(abs(s - rules.GRAVEL_SAND_BOUNDARY_MM) < 1e-12
                                        for s in sizes) and 0.0 < p_gravel < 100.0:
        warnings.append("no No. 4 sieve: gravel/sand split interpolated log-linearly")
    p_cobble = grad.percent_finer_at(rules.COBBLE_BOUNDARY_MM)
    gravel = sand = None
    if p_gravel is None or p_cobble is None:
        null_reasons["gravel_percent"] = null_reasons["sand_percent"] = (
            "percent finer at No. 4 (4.75 mm) or 75 mm not determined by the sieves")
    if p_cobble is not None and p_cobble < 100.0:
        warnings.append(f"{100 - p_cobble:.1f} % coarser than 75 mm: D2487 classifies the "
                        "minus-75 mm fraction; cobbles are outside its scope")
    if p_gravel is not None and p_cobble is not None and fines is not None:
        gravel = p_cobble - p_gravel
        sand = p_gravel - fines

    liquid_limit = test.liquid_limit_percent
    plasticity = test.plasticity_index_percent
    fines_step = None
    if fines_type is None and liquid_limit is not None and plasticity is not None:
        fines_type, fines_step = classify_fines(liquid_limit, plasticity)
    if p_cobble is not None and p_cobble <= 0.0:
        uscs = UscsResult(None, None, ("all material coarser than 75 mm: outside D2487",))
    elif fines is None and p_gravel is not None and p_cobble is not None and finer and \
            sizes[-1] < rules.GRAVEL_SAND_BOUNDARY_MM:
        uscs = _classify_bounded_fines(p_cobble, p_gravel, sizes[-1], finer[-1], cu, cc,
                                       fines_type)
        if uscs.symbol is not None:
            warnings.append(f"no No. 200 sieve: fines not measured, at most {finer[-1]:.3g} % "
                            f"(passing the finest sieve, {sizes[-1]:g} mm); the USCS class "
                            "is the same for any fines in that range")
    elif fines is None or gravel is None:
        uscs = UscsResult(None, None, ("gravel, sand or fines percentage not determined by the "
                                       "sieves: no USCS class",))
    else:
        # Percentages of the minus-75 mm material (D2487 1.2).
        base = p_cobble / 100.0
        uscs = classify_coarse(fines_percent=fines / base, gravel_percent=gravel / base,
                               sand_percent=sand / base, cu=cu, cc=cc, fines_type=fines_type)
        if fines_step:
            uscs = UscsResult(uscs.symbol, uscs.name, (fines_step,) + uscs.decision_path,
                              uscs.candidates)
    if uscs.symbol is None:
        warnings.append("USCS class not decided: " + uscs.decision_path[-1])

    return SieveResult(
        sample=test.sample, gradation=grad, rows=tuple(rows),
        d10_mm=ds[10], d30_mm=ds[30], d50_mm=ds[50], d60_mm=ds[60], cu=cu, cc=cc,
        gravel_percent=gravel, sand_percent=sand, fines_percent=fines, uscs=uscs,
        initial_dry_mass_g=initial, washed_dry_mass_g=washed, total_retained_g=total,
        reference_mass_g=m0, mass_balance_percent=mass_balance, sieving_loss_percent=sieving_loss,
        wash_loss_percent=wash_loss, sieving_loss_limit_percent=float(sieving_loss_limit_percent),
        checks=checks, warnings=tuple(warnings), null_reasons=null_reasons,
        inputs=test.to_dict(), fines_type=fines_type, source=test.source)


def _classify_bounded_fines(p_cobble, p_gravel, finest_mm, finest_finer, cu, cc, fines_type):
    """USCS class when fines are only bounded: 0 <= fines <= percent passing the finest
    sieve (coarser than No. 200). Decided only when both ends of the range give the same
    symbol and name (D2487's limits are steps, so the class is constant between them when
    it is the same at both ends and no limit lies inside: checked at the limits too)."""
    base = p_cobble / 100.0
    gravel = (p_cobble - p_gravel) / base
    trials = [0.0, float(finest_finer)] + [lim for lim in (
        rules.CLEAN_FINES_MAX_PERCENT, rules.DUAL_FINES_MAX_PERCENT,
        rules.COARSE_FINES_MAX_PERCENT) if 0.0 < lim < finest_finer]
    out = []
    for f in trials:
        out.append(classify_coarse(fines_percent=f / base, gravel_percent=gravel,
                                   sand_percent=(p_gravel - f) / base, cu=cu, cc=cc,
                                   fines_type=fines_type))
    if any(u.symbol is None for u in out) or len({(u.symbol, u.name) for u in out}) != 1:
        return UscsResult(None, None, (
            f"fines not measured (no No. 200 sieve): between 0 and {finest_finer:.3g} % "
            f"(passing {finest_mm:g} mm), and the class changes within that range: no USCS "
            "class",))
    hi = out[1]
    path = (f"fines not measured (no No. 200 sieve): at most {finest_finer:.3g} % (passing "
            f"{finest_mm:g} mm); the class below holds for any fines from 0 to that bound",)
    return UscsResult(hi.symbol, hi.name, path + tuple(hi.decision_path), hi.candidates)


def analyse_sieve_sheet(path, **kwargs) -> list[SieveResult]:
    """Read a sieve sheet and analyse every sample (keywords go to :func:`sieve_analysis`)."""
    return [sieve_analysis(t, **kwargs) for t in read_sieve_sheet(path)]
