"""``labkit sieve``: sieve analysis of lab sheets.

Writes per sheet, into ``--out``: ``<sheet>_sieve_summary.csv`` (one row per sample),
``<sheet>_sieve_gradation.csv`` (one row per sieve), ``<sheet>_gradation.png`` (curves
overlaid) and ``<sheet>_sieve.json`` (the objects of ``--json``). Exit 0 when every sheet was
read and every check passed, 1 when a check of the standard failed (sieving loss beyond the
limit; the files are still written and the JSON says ``accepted: false``), 2 when a sheet is bad
(nothing is written for it; the other sheets are still processed).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from labkit.cli._common import add_common_options, expand_sheets, process_sheets
from labkit.errors import InputError
from labkit.fileio import save_figure, write_csv, write_json
from labkit.lab import rules

#: Float format of the CSV tables: 7 significant digits, no binary residue.
CSV_FLOAT = "%.7g"

__all__ = ["register", "run"]

EPILOG = """\
sheet columns (one row per sieve, coarsest first, pan last):
  sample, sieve ('No. 16', '#16', '3/8 in', '1.18 mm', '1.18', 'pan'), retained_g;
  optional: initial_dry_mass_g (oven-dry, before washing), washed_dry_mass_g (after washing
  over No. 200), fines_type (ML, MH, CL, CH, CL-ML) or liquid_limit_percent and
  plasticity_index_percent (for USCS dual symbols and SM/SC).
exit codes: 0 all sheets read and all checks passed; 1 a check of the standard failed
  (sieving loss beyond --loss-limit; outputs still written); 2 bad input or usage (nothing
  written for that sheet).
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sieve", help="sieve analysis: gradation, D10-D60 (mm), Cu, Cc, fines, USCS",
        description="Sieve analysis of CSV/XLSX lab sheets: percent retained and finer per "
                    "sieve, D10/D30/D50/D60 (mm, log-linear, never extrapolated), Cu, Cc, "
                    "fines (% passing No. 200), USCS group (ASTM D2487), sieving loss.",
        epilog=EPILOG, formatter_class=_raw())
    p.add_argument("sheets", nargs="+", metavar="SHEET",
                   help="sieve sheet (.csv or .xlsx; masses in g) or a folder (its sieve "
                        "sheets: those with a 'sieve' column)")
    p.add_argument("--loss-limit", type=float, metavar="PERCENT",
                   default=rules.SIEVING_LOSS_LIMIT_PERCENT_THESIS,
                   help="flag a sieving loss above this, percent of the initial dry mass "
                        f"(default {rules.SIEVING_LOSS_LIMIT_PERCENT_THESIS:g}, the thesis's "
                        f"rule; ASTM D6913 allows "
                        f"{rules.SIEVING_LOSS_LIMIT_PERCENT_ASTM_D6913:g})")
    p.add_argument("--no-figure", action="store_true",
                   help="do not draw the gradation figure (PNG)")
    add_common_options(p)
    p.set_defaults(func=run)


def _raw():
    import argparse

    return argparse.RawDescriptionHelpFormatter


def _fmt(v, nd=3):
    return "-" if v is None else f"{v:.{nd}f}"


def _summary_row(r) -> dict:
    return {
        "sample": r.sample, "d10_mm": r.d10_mm, "d30_mm": r.d30_mm, "d50_mm": r.d50_mm,
        "d60_mm": r.d60_mm, "cu": r.cu, "cc": r.cc, "gravel_percent": r.gravel_percent,
        "sand_percent": r.sand_percent, "fines_percent": r.fines_percent,
        "uscs_symbol": r.uscs.symbol, "uscs_name": r.uscs.name,
        "initial_dry_mass_g": r.initial_dry_mass_g, "total_retained_g": r.total_retained_g,
        "mass_balance_percent": r.mass_balance_percent,
        "sieving_loss_percent": r.sieving_loss_percent, "accepted": r.accepted,
        "warnings": "; ".join(r.warnings),
    }


def print_table(sheet: Path, results) -> None:
    print(f"{sheet}")
    head = (f"  {'sample':<12} {'D10':>7} {'D30':>7} {'D50':>7} {'D60':>7} {'Cu':>6} {'Cc':>6} "
            f"{'fines%':>7} {'USCS':<7} {'balance%':>9}  check")
    print(head)
    print(f"  {'':<12} {'mm':>7} {'mm':>7} {'mm':>7} {'mm':>7}")
    for r in results:
        check = "ok" if r.accepted else "FAILED"
        print(f"  {r.sample:<12} {_fmt(r.d10_mm)} {_fmt(r.d30_mm)} {_fmt(r.d50_mm)} "
              f"{_fmt(r.d60_mm)} {_fmt(r.cu, 2):>6} {_fmt(r.cc, 2):>6} "
              f"{_fmt(r.fines_percent, 2):>7} {r.uscs.symbol or '?':<7} "
              f"{_fmt(r.mass_balance_percent, 2):>9}  {check}")
    for r in results:
        if r.uscs.name:
            print(f"  {r.sample}: {r.uscs.name}")
        for w in r.warnings:
            print(f"  {r.sample}: note: {w}")


def write_outputs(folder: Path, stem: str, results, figure: bool) -> list[Path]:
    from labkit.lab.figures import plot_gradation

    written = []
    rows = [{"sample": r.sample, **row.to_dict()} for r in results for row in r.rows]
    fig = plot_gradation(results, title=f"Gradation: {stem}") if figure else None
    summary = pd.DataFrame([_summary_row(r) for r in results])
    written.append(write_csv(folder / f"{stem}_sieve_summary.csv", summary,
                             float_format=CSV_FLOAT))
    written.append(write_csv(folder / f"{stem}_sieve_gradation.csv", pd.DataFrame(rows),
                             float_format=CSV_FLOAT))
    written.append(write_json(folder / f"{stem}_sieve.json", [r.to_dict() for r in results]))
    if fig is not None:
        written.append(save_figure(fig, folder / f"{stem}_gradation.png"))
    return written


def run(args) -> int:
    from labkit.lab.sieve import analyse_sieve_sheet

    sheets = expand_sheets(args.sheets, column="sieve")
    if not sheets:
        raise InputError("no .csv or .xlsx sheets found in " + ", ".join(args.sheets))
    return process_sheets(
        "sieve", args, sheets,
        analyse=lambda sheet: analyse_sieve_sheet(
            sheet, sieving_loss_limit_percent=args.loss_limit),
        write=lambda folder, stem, results: write_outputs(folder, stem, results,
                                                          not args.no_figure),
        print_table=print_table,
        check_message=lambda r: "; ".join(w for w in r.warnings if "exceeds" in w))
