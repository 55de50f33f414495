"""``labkit gs``: specific gravity of soil solids from pycnometer sheets.

Writes per sheet, into ``--out``: ``<sheet>_gs_summary.csv`` (one row per sample),
``<sheet>_gs_trials.csv`` (one row per trial) and ``<sheet>_gs.json`` (the objects of
``--json``). Exit 0 when every sheet was read and every sample's trials agree, 1 when trials
disagree (thesis 2 % rule or the ASTM D854 range) or a sample has a single trial (outputs are
still written, ``accepted: false``), 2 when a sheet is bad (nothing written for it).
"""

from __future__ import annotations

import argparse

import pandas as pd

from labkit.cli._common import add_common_options, expand_sheets, process_sheets
from labkit.errors import InputError
from labkit.fileio import write_csv, write_json
from labkit.lab import rules

#: Float format of the CSV tables: 7 significant digits, no binary residue.
CSV_FLOAT = "%.7g"

__all__ = ["register", "run"]

EPILOG = """\
sheet columns (one row per trial):
  sample, trial, dry_soil_g (W_s), flask_water_g (W_fw, flask + water at the trial's
  temperature), flask_soil_water_g (W_fs), temperature_c (15-30 deg C, the water table's range).
G_t = W_s / (W_s + W_fw - W_fs) (thesis eq. 2.3, ASTM D854); G_20 = K G_t, K = rho_w(T)/rho_w(20 C).
exit codes: 0 all sheets read and all samples accepted; 1 trials disagree or a single trial
  (outputs still written); 2 bad input or usage (nothing written for that sheet).
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "gs", help="specific gravity G_s at 20 deg C from pycnometer trials",
        description="Specific gravity of soil solids by water pycnometer (ASTM D854, method B "
                    "as in the thesis): G_s per trial, corrected to 20 deg C, mean per sample, "
                    "spread and acceptance of the trials.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sheets", nargs="+", metavar="SHEET",
                   help="pycnometer sheet (.csv or .xlsx; masses in g, temperature in deg C) "
                        "or a folder (its sheets with a flask_soil_water_g column)")
    p.add_argument("--spread-limit", type=float, metavar="PERCENT",
                   default=rules.GS_SPREAD_LIMIT_PERCENT_THESIS,
                   help="trials agree when (max - min) / mean is at most this, percent "
                        f"(default {rules.GS_SPREAD_LIMIT_PERCENT_THESIS:g}, thesis Section "
                        "3.6.2)")
    p.add_argument("--range-limit", type=float, metavar="GS",
                   default=rules.GS_RANGE_LIMIT_ASTM_D854,
                   help="and when max - min of G_s (dimensionless) is at most this (default "
                        f"{rules.GS_RANGE_LIMIT_ASTM_D854:g}, ASTM D854 single-operator d2s); "
                        "0 or less to skip")
    add_common_options(p)
    p.set_defaults(func=run)


def _summary_row(r) -> dict:
    return {"sample": r.sample, "gs_20c": r.gs_20c, "n_trials": len(r.trials),
            "spread_percent": r.spread_percent, "range_gs": r.range_gs, "std_gs": r.std_gs,
            "particle_density_kg_m3": r.particle_density_kg_m3, "accepted": r.accepted,
            "warnings": "; ".join(r.warnings)}


def print_table(sheet, results) -> None:
    print(f"{sheet}")
    print(f"  {'sample':<12} {'G_s(20C)':>9} {'trials':>6} {'spread%':>8} {'range':>7} "
          f"{'rho_s kg/m3':>12}  check")
    for r in results:
        print(f"  {r.sample:<12} {r.gs_20c:>9.3f} {len(r.trials):>6d} {r.spread_percent:>8.2f} "
              f"{r.range_gs:>7.3f} {r.particle_density_kg_m3:>12.1f}  "
              f"{'ok' if r.accepted else 'FAILED'}")
    for r in results:
        for w in r.warnings:
            print(f"  {r.sample}: note: {w}")


def _write_outputs(folder, stem, results) -> None:
    trials = [{"sample": r.sample, **t.to_dict()} for r in results for t in r.trials]
    write_csv(folder / f"{stem}_gs_summary.csv",
              pd.DataFrame([_summary_row(r) for r in results]), float_format=CSV_FLOAT)
    write_csv(folder / f"{stem}_gs_trials.csv", pd.DataFrame(trials), float_format=CSV_FLOAT)
    write_json(folder / f"{stem}_gs.json", [r.to_dict() for r in results])


def run(args) -> int:
    from labkit.lab.gs import analyse_pycnometer_sheet

    sheets = expand_sheets(args.sheets, column="flask_soil_water")
    if not sheets:
        raise InputError("no .csv or .xlsx sheets found in " + ", ".join(args.sheets))
    range_limit = args.range_limit if args.range_limit and args.range_limit > 0 else None
    return process_sheets(
        "gs", args, sheets,
        analyse=lambda sheet: analyse_pycnometer_sheet(
            sheet, spread_limit_percent=args.spread_limit, range_limit=range_limit),
        write=_write_outputs, print_table=print_table,
        check_message=lambda r: "; ".join(r.warnings))
