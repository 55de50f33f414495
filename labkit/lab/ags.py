"""AGS4 exchange of particle size (GRAG, GRAT) and particle density (LPDN), via python-ags4.

Public API
----------
- :func:`write_ags` -- sieve and G_s results -> an AGS4 (edition 4.1.1) file with the PROJ,
  TRAN, UNIT, TYPE, ABBR, LOCA, SAMP, GRAG, GRAT and LPDN groups.
- :func:`read_ags` -- an AGS4 file -> :class:`AgsData`: one :class:`~labkit.lab.sieve.Gradation`
  per GRAG/GRAT specimen and the particle densities and G_s of LPDN.
- :func:`check_ags` -- the errors python-ags4's checker finds (empty dict: valid).

Conventions
-----------
- A labkit sample becomes one location and one sample: ``LOCA_ID`` = sample name,
  ``SAMP_TOP`` = 0.00 m, ``SAMP_REF`` = "1", ``SAMP_TYPE`` = "B" (bulk), ``SAMP_ID`` = sample
  name, ``SPEC_DPTH`` = 0.00 m (lab sheets carry no depths); ``SPEC_REF`` = the stem of the
  sheet the result came from, so one sand on two sieve sheets gives two specimens. Read back,
  a specimen is named ``LOCA_ID/SPEC_REF`` (``Sile/sieve_uniform``).
- GRAG's fractions use the AGS4 dictionary's boundaries (BS EN ISO 14688-1): cobbles > 63 mm,
  gravel 63-2 mm, sand 2 mm-63 um, fines < 63 um. They are read off the sieve curve at 63, 2
  and 0.063 mm by the same log-linear interpolation as D_p, and left blank (with a remark)
  where the sieves do not reach them. USCS (ASTM D2487) uses 75, 4.75 and 0.075 mm instead;
  its class goes in GRAG_REM. GRAG_SILT/GRAG_CLAY stay blank (no sedimentation test).
- GRAT_PERP is the percent finer at GRAT_SIZE (mm), rounded to 0.1 % (AGS type 0DP would lose
  the resolution a uniform sand needs, so the value is written as text of one decimal).
- LPDN_PDEN (Mg/m^3) = G_s(20 C) x rho_w(20 C) = G_s x 0.998204 (Kell 1975); reading converts
  back with the same factor. A ``#`` prefix (assumed value) is read and flagged.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field

import pandas as pd

from labkit.errors import InputError
from labkit.fileio import atomic_path
from labkit.lab import rules
from labkit.lab.gs import water_density
from labkit.lab.sieve import Gradation

__all__ = ["write_ags", "read_ags", "check_ags", "AgsData", "RHO_W20_MG_M3",
           "ISO_BOUNDARIES_MM"]

#: Density of water at 20 deg C, Mg/m^3 (= g/mL), the G_s <-> particle density factor.
RHO_W20_MG_M3 = water_density(rules.GS_REFERENCE_TEMPERATURE_C) / 1000.0
#: AGS4 GRAG fraction boundaries (cobbles/gravel, gravel/sand, sand/fines), mm.
ISO_BOUNDARIES_MM = (63.0, 2.0, 0.063)

_KEYS = ["LOCA_ID", "SAMP_TOP", "SAMP_REF", "SAMP_TYPE", "SAMP_ID", "SPEC_REF", "SPEC_DPTH"]
_KEY_UNIT = ["", "m", "", "", "", "", "m"]
_KEY_TYPE = ["ID", "2DP", "X", "PA", "ID", "X", "2DP"]


def _table(headings, units, types, rows):
    cols = ["HEADING"] + headings
    data = [["UNIT"] + units, ["TYPE"] + types] + [["DATA"] + [str(v) for v in r] for r in rows]
    return pd.DataFrame(data, columns=cols)


def _spec(result) -> str:
    """SPEC_REF of a result: the stem of the sheet it came from (so one sample tested on two
    sheets gives two specimens), "1" when unknown."""
    from pathlib import Path

    return Path(result.source).stem if getattr(result, "source", None) else "1"


def _keys(sample, spec="1"):
    return [sample, "0.00", "1", "B", sample, spec, "0.00"]


def _fmt(v, nd):
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{nd}f}"


def _sf(v, n=3):
    """AGS ``nSF``: n significant figures, trailing zeros kept (2 -> '2.00')."""
    if v is None or not math.isfinite(v):
        return ""
    if v == 0:
        return f"{0:.{n - 1}f}"
    decimals = n - 1 - math.floor(math.log10(abs(v)))
    if decimals <= 0:
        return f"{round(v, decimals):.0f}"
    return f"{v:.{decimals}f}"


def write_ags(path, *, sieve_results=(), gs_results=(), project_id: str = "LABKIT",
              producer: str = "labkit", date: str | None = None):
    """Write sieve (GRAG/GRAT) and G_s (LPDN) results to an AGS4 file, atomically.

    Parameters
    ----------
    path : str or Path
        Output ``.ags`` file.
    sieve_results : sequence of SieveResult
    gs_results : sequence of GsResult
    project_id, producer : str
        PROJ_ID and TRAN_PROD.
    date : str, optional
        TRAN_DATE (yyyy-mm-dd); today if not given.

    Returns
    -------
    Path
    """
    from python_ags4 import AGS4

    sieve_results, gs_results = list(sieve_results), list(gs_results)
    samples = []
    for r in sieve_results + gs_results:
        if r.sample not in samples:
            samples.append(r.sample)
    date = date or _dt.date.today().isoformat()
    tables = {
        "PROJ": _table(["PROJ_ID", "PROJ_NAME"], ["", ""], ["ID", "X"],
                       [[project_id, "labkit lab results"]]),
        "TRAN": _table(["TRAN_ISNO", "TRAN_DATE", "TRAN_PROD", "TRAN_STAT", "TRAN_AGS",
                        "TRAN_RECV", "TRAN_DLIM", "TRAN_RCON"],
                       ["", "yyyy-mm-dd", "", "", "", "", "", ""],
                       ["X", "DT", "X", "X", "X", "X", "X", "X"],
                       [["1", date, producer, "Draft", "4.1.1", "-", "|", "+"]]),
    }
    units = {"", "m", "mm", "%", "Mg/m3", "ml", "yyyy-mm-dd"}
    tables["UNIT"] = _table(["UNIT_UNIT", "UNIT_DESC"], ["", ""], ["X", "X"],
                            [[u, {"m": "metre", "mm": "millimetre", "%": "percentage",
                                  "Mg/m3": "megagram per cubic metre", "ml": "millilitre",
                                  "yyyy-mm-dd": "date", "": "no unit"}[u]]
                             for u in sorted(units) if u])
    tables["TYPE"] = _table(
        ["TYPE_TYPE", "TYPE_DESC"], ["", ""], ["X", "X"],
        [[t, d] for t, d in [("0DP", "Value; 0 decimal places"), ("1DP", "Value; 1 decimal place"),
                             ("2DP", "Value; 2 decimal places"), ("3SF", "Value; 3 significant "
                             "figures"), ("1SF", "Value; 1 significant figure"),
                             ("DT", "Date time"), ("ID", "Unique identifier"),
                             ("PA", "Text listed in ABBR Group"), ("X", "Text"),
                             ("XN", "Text or numeric")]])
    abbr_rows = [["SAMP_TYPE", "B", "Bulk disturbed sample"]]
    if sieve_results:
        abbr_rows += [["GRAT_TYPE", "DS", "Dry sieve"], ["GRAT_TYPE", "WS", "Wet sieve"]]
    if gs_results:
        abbr_rows += [["LPDN_TYPE", "SMALL PYK", "Small pyknometer"]]
    tables["ABBR"] = _table(["ABBR_HDNG", "ABBR_CODE", "ABBR_DESC"], ["", "", ""],
                            ["X", "X", "X"], abbr_rows)
    tables["LOCA"] = _table(["LOCA_ID"], [""], ["ID"], [[s] for s in samples])
    tables["SAMP"] = _table(_KEYS[:5], _KEY_UNIT[:5], _KEY_TYPE[:5],
                            [_keys(s)[:5] for s in samples])
    if sieve_results:
        grag_rows, grat_rows = [], []
        for r in sieve_results:
            g = r.gradation
            p63, p2, p0063 = (g.percent_finer_at(b) for b in ISO_BOUNDARIES_MM)
            vcre = None if p63 is None else 100.0 - p63
            grav = None if (p63 is None or p2 is None) else p63 - p2
            sand = None if (p2 is None or p0063 is None) else p2 - p0063
            fines_txt = (f"{_fmt(r.fines_percent, 1)} %" if r.fines_percent is not None
                         else "not measured")
            remark = (f"USCS (ASTM D2487) {r.uscs.symbol or 'not decided'}; USCS fines "
                      f"(<0.075 mm) {fines_txt}. Fractions at "
                      "63/2/0.063 mm read off the sieve curve (log-linear)")
            if p0063 is None:
                remark += "; 0.063 mm not reached by the sieves: sand and fines blank"
            grag_rows.append(_keys(r.sample, _spec(r)) + [
                _sf(r.cu, 3), _fmt(vcre, 1), _fmt(grav, 1), _fmt(sand, 1), _fmt(p0063, 1),
                remark, "ASTM D6913 sieve analysis (labkit)", _sf(r.cc, 3)])
            kind = "WS" if r.washed_dry_mass_g is not None else "DS"
            for size, perp in zip(g.sizes_mm, g.percent_finer, strict=True):
                grat_rows.append(_keys(r.sample, _spec(r))
                                 + [_sf(size, 3), f"{perp:.1f}", kind, ""])
        tables["GRAG"] = _table(
            _KEYS + ["GRAG_UC", "GRAG_VCRE", "GRAG_GRAV", "GRAG_SAND", "GRAG_FINE",
                     "GRAG_REM", "GRAG_METH", "GRAG_CC"],
            _KEY_UNIT + ["", "%", "%", "%", "%", "", "", ""],
            _KEY_TYPE + ["3SF", "1DP", "1DP", "1DP", "1DP", "X", "X", "3SF"], grag_rows)
        tables["GRAT"] = _table(_KEYS + ["GRAT_SIZE", "GRAT_PERP", "GRAT_TYPE", "GRAT_REM"],
                                _KEY_UNIT + ["mm", "%", "", ""],
                                _KEY_TYPE + ["3SF", "1DP", "PA", "X"], grat_rows)
    if gs_results:
        rows = []
        for r in gs_results:
            pden = r.gs_20c * RHO_W20_MG_M3
            rows.append(_keys(r.sample, _spec(r)) + [
                f"{pden:.3f}", "SMALL PYK",
                f"ASTM D854 water pycnometer; G_s(20 C) = {r.gs_20c:.3f}; PDEN = G_s x "
                f"rho_w(20 C) = G_s x {RHO_W20_MG_M3:.6f} Mg/m3; {len(r.trials)} trials, "
                f"spread {r.spread_percent:.2f} %", "ASTM D854 (labkit)", "500"])
        tables["LPDN"] = _table(_KEYS + ["LPDN_PDEN", "LPDN_TYPE", "LPDN_REM", "LPDN_METH",
                                         "LPDN_PVOL"],
                                _KEY_UNIT + ["Mg/m3", "", "", "", "ml"],
                                _KEY_TYPE + ["XN", "PA", "X", "X", "0DP"], rows)
    for group in ("GRAG", "LPDN"):
        if group in tables:
            keys = [tuple(r) for r in tables[group][_KEYS].values[2:]]
            dup = {k for k in keys if keys.count(k) > 1}
            if dup:
                k = sorted(dup)[0]
                raise InputError(f"{group}: sample {k[0]!r} of sheet {k[5]!r} given twice: "
                                 "AGS4 keys must be unique", field="sample")
    headings = {k: list(v.columns) for k, v in tables.items()}
    with atomic_path(path) as tmp:
        AGS4.dataframe_to_AGS4(tables, headings, str(tmp), warnings=False)
    from pathlib import Path

    return Path(path)


def check_ags(path, dictionary: str = "4.1.1") -> dict:
    """Errors found by python-ags4's checker (``{}`` when the file is valid; the checker's
    informational 'Summary of data' and FYI entries are dropped)."""
    import contextlib
    import io

    from python_ags4 import AGS4

    # The checker prints notes on stdout; keep stdout clean for --json.
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        errors = AGS4.check_file(str(path), standard_AGS4_dictionary=dictionary)
    return {k: v for k, v in errors.items()
            if k not in ("Metadata", "Summary of data", "FYI", "Warnings")}


@dataclass(frozen=True)
class AgsData:
    """What :func:`read_ags` found.

    Attributes
    ----------
    gradations : tuple of Gradation
        One per GRAG specimen (sample name = LOCA_ID, or LOCA_ID/SAMP_ID/SPEC_REF when those
        differ), sizes coarsest first.
    grag : dict
        ``{sample: {"cu": ..., "cc": ..., "gravel_percent": ..., ...}}`` as written in GRAG.
    particle_density_mg_m3 : dict
        ``{sample: rho_s}`` from LPDN_PDEN.
    gs_20c : dict
        ``{sample: rho_s / rho_w(20 C)}``.
    warnings : tuple of str
    """

    gradations: tuple
    grag: dict
    particle_density_mg_m3: dict
    gs_20c: dict
    warnings: tuple = field(default=())


def _num(text, *, path, group, heading, row):
    t = str(text).strip()
    if t == "":
        return None, False
    assumed = t.startswith("#")
    try:
        return float(t.lstrip("#")), assumed
    except ValueError:
        raise InputError(f"{group}.{heading}: expected a number, got {t!r}", file=path,
                         row=row, field=heading) from None


def _name(rec):
    """LOCA_ID, then SAMP_ID when it differs, then SPEC_REF when not "1", joined by '/'."""
    loca, samp, spec = (str(rec.get(k, "")) for k in ("LOCA_ID", "SAMP_ID", "SPEC_REF"))
    parts = [loca]
    if samp not in ("", loca):
        parts.append(samp)
    if spec not in ("", "1"):
        parts.append(spec)
    return "/".join(parts)


def read_ags(path) -> AgsData:
    """Read GRAG, GRAT and LPDN from an AGS4 file.

    Raises
    ------
    InputError
        Unreadable file, a group without its key fields, or non-numeric values.
    """
    from python_ags4 import AGS4

    try:
        tables, _ = AGS4.AGS4_to_dataframe(str(path))
    except FileNotFoundError:
        raise InputError("file not found", file=path) from None
    except Exception as exc:  # python-ags4 raises assorted errors on malformed files
        raise InputError(f"not a readable AGS4 file ({type(exc).__name__}: {exc})",
                         file=path) from None
    warnings = []

    def data_rows(group, needed):
        if group not in tables:
            return []
        df = tables[group]
        missing = [h for h in needed if h not in df.columns]
        if missing:
            raise InputError(f"group {group} lacks {', '.join(missing)}", file=path,
                             field=missing[0])
        return [(i + 1, rec) for i, rec in enumerate(df.to_dict("records"))
                if rec.get("HEADING") == "DATA"]

    curves: dict[str, list] = {}
    for n, rec in data_rows("GRAT", ["LOCA_ID", "GRAT_SIZE", "GRAT_PERP"]):
        size, _ = _num(rec["GRAT_SIZE"], path=path, group="GRAT", heading="GRAT_SIZE", row=n)
        perp, _ = _num(rec["GRAT_PERP"], path=path, group="GRAT", heading="GRAT_PERP", row=n)
        if size is None or perp is None:
            continue
        curves.setdefault(_name(rec), []).append((size, perp))
    gradations = []
    for name, pts in curves.items():
        pts.sort(key=lambda p: -p[0])
        gradations.append(Gradation(name, tuple(p[0] for p in pts), tuple(p[1] for p in pts)))
    grag = {}
    for n, rec in data_rows("GRAG", ["LOCA_ID"]):
        out = {}
        for heading, key in (("GRAG_UC", "cu"), ("GRAG_CC", "cc"), ("GRAG_VCRE", "cobbles_percent"),
                             ("GRAG_GRAV", "gravel_percent"), ("GRAG_SAND", "sand_percent"),
                             ("GRAG_FINE", "fines_percent")):
            if heading in rec:
                out[key] = _num(rec[heading], path=path, group="GRAG", heading=heading, row=n)[0]
        out["remark"] = rec.get("GRAG_REM", "")
        grag[_name(rec)] = out
    pden, gs = {}, {}
    for n, rec in data_rows("LPDN", ["LOCA_ID", "LPDN_PDEN"]):
        value, assumed = _num(rec["LPDN_PDEN"], path=path, group="LPDN", heading="LPDN_PDEN",
                              row=n)
        if value is None:
            continue
        name = _name(rec)
        if assumed:
            warnings.append(f"{name}: LPDN_PDEN {value:g} is marked '#' (assumed value)")
        pden[name] = value
        gs[name] = value / RHO_W20_MG_M3
    return AgsData(tuple(gradations), grag, pden, gs, tuple(warnings))
