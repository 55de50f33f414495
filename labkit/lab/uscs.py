"""USCS classification of coarse-grained soils (ASTM D2487-17), with the decision path.

Public API
----------
- :func:`classify_coarse` -- group symbol and group name of a gravel or sand from its gravel,
  sand and fines percentages, Cu, Cc and (for 5 % or more fines) the type of the fines.
- :func:`classify_fines` -- ML, MH, CL, CH or CL-ML from the liquid limit and plasticity index
  (plasticity chart, Fig. 4; organic soils are not distinguished).
- :class:`UscsResult` -- ``symbol``, ``name``, ``decision_path`` (one line per step, each
  naming the rule), ``candidates`` when the data cannot decide.

Every threshold is a named constant of :mod:`labkit.lab.rules`. Fine-grained soils (50 % or
more fines) are recognised but not classified: that needs the plasticity chart and the
fine-grained flow chart (Fig. 1 of D2487), outside this module.
"""

from __future__ import annotations

from dataclasses import dataclass

from labkit.lab import rules
from labkit.lab.rules import at_least, at_most

__all__ = ["UscsResult", "classify_coarse", "classify_fines", "CLAUSE"]

CLAUSE = "ASTM D2487-17 Table 1 and Fig. 3 (coarse-grained soils)"


@dataclass(frozen=True)
class UscsResult:
    """A USCS classification and how it was reached.

    Attributes
    ----------
    symbol : str or None
        Group symbol (``"SP"``, ``"SW-SM"``), None when the data cannot decide.
    name : str or None
        Group name (``"Poorly graded sand"``).
    decision_path : tuple of str
        The steps taken, each with the rule and the numbers compared.
    candidates : tuple of str
        The symbols left open when ``symbol`` is None.
    clause : str
    """

    symbol: str | None
    name: str | None
    decision_path: tuple
    candidates: tuple = ()
    clause: str = CLAUSE

    def to_dict(self) -> dict:
        return {"symbol": self.symbol, "name": self.name,
                "decision_path": list(self.decision_path),
                "candidates": list(self.candidates), "clause": self.clause}


def classify_fines(liquid_limit_percent: float, plasticity_index_percent: float):
    """Type of the fines from the plasticity chart (ASTM D2487-17 Fig. 4).

    Parameters
    ----------
    liquid_limit_percent, plasticity_index_percent : float
        LL and PI, percent.

    Returns
    -------
    symbol : str
        ``"ML"``, ``"MH"``, ``"CL"``, ``"CH"`` or ``"CL-ML"``.
    step : str
        The decision, for a decision path.

    Notes
    -----
    A-line: PI_A = 0.73 (LL - 20). Clay (C) when PI > 7 and PI >= PI_A; CL-ML when
    4 <= PI <= 7 and PI >= PI_A; silt (M) otherwise. L/H split at LL = 50. Organic soils
    (OL/OH) need the oven-dried liquid limit and are not distinguished here.

    Examples
    --------
    >>> classify_fines(30, 15)[0], classify_fines(22, 5)[0], classify_fines(60, 10)[0]
    ('CL', 'CL-ML', 'MH')
    """
    ll, pi = float(liquid_limit_percent), float(plasticity_index_percent)
    a_line = rules.A_LINE_SLOPE * (ll - rules.A_LINE_LL_INTERCEPT)
    high = at_least(ll, rules.HIGH_PLASTICITY_LL)
    if at_least(pi, a_line) and pi > rules.CL_ML_PI_MAX:
        sym = "CH" if high else "CL"
    elif at_least(pi, a_line) and at_least(pi, rules.CL_ML_PI_MIN) and not high:
        sym = "CL-ML"
    else:
        sym = "MH" if high else "ML"
    step = (f"fines: LL = {ll:g}, PI = {pi:g}, A-line PI = 0.73(LL-20) = {a_line:.1f} -> {sym} "
            "(D2487 Fig. 4)")
    return sym, step


_FINES_WORD = {"ML": "silt", "MH": "silt", "CL": "clay", "CH": "clay", "CL-ML": "silty clay"}


def _fines_letter(fines_type: str) -> str:
    return "M" if fines_type in ("ML", "MH") else "C"


def classify_coarse(*, fines_percent: float, gravel_percent: float, sand_percent: float,
                    cu: float | None = None, cc: float | None = None,
                    fines_type: str | None = None) -> UscsResult:
    """Group symbol and name of a coarse-grained soil per ASTM D2487-17.

    Parameters
    ----------
    fines_percent : float
        Passing No. 200 (0.075 mm), percent of the material passing 75 mm.
    gravel_percent : float
        Passing 75 mm and retained on No. 4 (4.75 mm), percent.
    sand_percent : float
        Passing No. 4 and retained on No. 200, percent.
    cu, cc : float or None
        Cu = D60/D10 and Cc = D30^2/(D10 D60); needed when fines <= 12 %.
    fines_type : {"ML", "MH", "CL", "CH", "CL-ML"} or None
        Needed when fines >= 5 %.

    Returns
    -------
    UscsResult

    Notes
    -----
    Table 1 of D2487: coarse-grained when fines < 50 %; gravel when the gravel fraction is
    larger than the sand fraction, sand otherwise (50 % or more of the coarse fraction passes
    No. 4). Fines < 5 %: clean, GW if Cu >= 4 and 1 <= Cc <= 3 (sand: SW if Cu >= 6 and
    1 <= Cc <= 3), else GP/SP. 5 % to 12 % fines: dual symbol, grading symbol then GM/GC
    (SM/SC) by the type of fines. More than 12 %: GM, GC, GC-GM (SM, SC, SC-SM). "with sand"
    ("with gravel") from 15 % of the other coarse fraction.

    Examples
    --------
    >>> r = classify_coarse(fines_percent=0.4, gravel_percent=0.0, sand_percent=99.6,
    ...                     cu=1.7, cc=0.9)
    >>> r.symbol, r.name
    ('SP', 'Poorly graded sand')
    >>> classify_coarse(fines_percent=8, gravel_percent=20, sand_percent=72, cu=7, cc=2,
    ...                 fines_type="ML").name
    'Well-graded sand with silt and gravel'
    """
    path = []
    if at_least(fines_percent, rules.COARSE_FINES_MAX_PERCENT):
        path.append(f"fines {fines_percent:.1f} % >= {rules.COARSE_FINES_MAX_PERCENT:g} %: "
                    "fine-grained soil (D2487 Table 1); the fine-grained flow chart is not "
                    "implemented")
        return UscsResult(None, None, tuple(path))
    path.append(f"fines {fines_percent:.1f} % < {rules.COARSE_FINES_MAX_PERCENT:g} %: "
                "coarse-grained (D2487 Table 1)")
    is_gravel = gravel_percent > sand_percent
    if is_gravel:
        letter, noun, other, other_pct = "G", "gravel", "sand", sand_percent
        cu_min = rules.GRAVEL_CU_MIN
        path.append(f"gravel {gravel_percent:.1f} % > sand {sand_percent:.1f} %: more than "
                    "half of the coarse fraction retained on No. 4 -> gravel (G)")
    else:
        letter, noun, other, other_pct = "S", "sand", "gravel", gravel_percent
        cu_min = rules.SAND_CU_MIN
        path.append(f"sand {sand_percent:.1f} % >= gravel {gravel_percent:.1f} %: 50 % or "
                    "more of the coarse fraction passes No. 4 -> sand (S)")
    with_other = at_least(other_pct, rules.WITH_OTHER_FRACTION_MIN_PERCENT)
    path.append(f"{other} {other_pct:.1f} % {'>=' if with_other else '<'} "
                f"{rules.WITH_OTHER_FRACTION_MIN_PERCENT:g} %: "
                f"{'with ' + other if with_other else 'no ' + repr('with ' + other)} "
                "in the name (D2487 Fig. 3)")

    clean = fines_percent < rules.CLEAN_FINES_MAX_PERCENT - rules.COMPARISON_RTOL
    dual = not clean and at_most(fines_percent, rules.DUAL_FINES_MAX_PERCENT)

    grading = None
    if clean or dual:
        if cu is None or cc is None:
            path.append("Cu or Cc unknown (D10, D30 or D60 not reached by the sieves): grading "
                        "cannot be decided")
            cands = ((f"{letter}W", f"{letter}P") if clean else
                     tuple(f"{letter}{g}-{letter}{f}" for g in "WP" for f in "MC"))
            return UscsResult(None, None, tuple(path), cands)
        cu_ok = at_least(cu, cu_min)
        cc_ok = at_least(cc, rules.CC_MIN) and at_most(cc, rules.CC_MAX)
        grading = "W" if (cu_ok and cc_ok) else "P"
        path.append(
            f"Cu = {cu:.3g} {'>=' if cu_ok else '<'} {cu_min:g} and Cc = {cc:.3g} "
            f"{'within' if cc_ok else 'outside'} [{rules.CC_MIN:g}, {rules.CC_MAX:g}] -> "
            f"{'well' if grading == 'W' else 'poorly'} graded ({letter}{grading}; D2487 "
            "Table 1)")
    graded = {"W": "Well-graded", "P": "Poorly graded"}

    if clean:
        path.append(f"fines {fines_percent:.1f} % < {rules.CLEAN_FINES_MAX_PERCENT:g} %: clean "
                    f"{noun}")
        symbol = f"{letter}{grading}"
        name = f"{graded[grading]} {noun}" + (f" with {other}" if with_other else "")
        return UscsResult(symbol, name, tuple(path))

    if fines_type is None:
        which = "dual symbol" if dual else "M or C"
        path.append(f"fines {fines_percent:.1f} % >= {rules.CLEAN_FINES_MAX_PERCENT:g} %: the "
                    f"{which} needs the type of fines (fines_type or Atterberg limits): "
                    "not given")
        if dual:
            cands = (f"{letter}{grading}-{letter}M", f"{letter}{grading}-{letter}C")
        else:
            cands = (f"{letter}M", f"{letter}C", f"{letter}C-{letter}M")
        return UscsResult(None, None, tuple(path), cands)

    fl = _fines_letter(fines_type)
    word = _FINES_WORD[fines_type]
    if dual:
        path.append(f"{rules.CLEAN_FINES_MAX_PERCENT:g} % <= fines {fines_percent:.1f} % <= "
                    f"{rules.DUAL_FINES_MAX_PERCENT:g} %: dual symbol; fines {fines_type} -> "
                    f"{letter}{fl} (D2487 Table 1 footnotes)")
        symbol = f"{letter}{grading}-{letter}{fl}"
        name = f"{graded[grading]} {noun} with {word}"
        if with_other:
            name += f" and {other}"
        return UscsResult(symbol, name, tuple(path))

    path.append(f"fines {fines_percent:.1f} % > {rules.DUAL_FINES_MAX_PERCENT:g} %: {noun} with "
                f"fines; fines {fines_type}")
    if fines_type == "CL-ML":
        symbol = f"{letter}C-{letter}M"
        name = f"Silty, clayey {noun}"
    elif fl == "M":
        symbol, name = f"{letter}M", f"Silty {noun}"
    else:
        symbol, name = f"{letter}C", f"Clayey {noun}"
    if with_other:
        name += f" with {other}"
    return UscsResult(symbol, name, tuple(path))
