"""``labkit ags``: AGS4 exchange of sieve (GRAG/GRAT) and particle density (LPDN) results.

``labkit ags export --sieve SHEET... --gs SHEET... [--out DIR] [--name FILE]`` analyses the
sheets and writes one AGS4 file, checked with python-ags4's validator.
``labkit ags import FILE.ags [--out DIR] [--json]`` reads GRAG/GRAT/LPDN back and writes
``<file>_ags_gradation.csv`` and ``<file>_ags_density.csv``.
Exit 0 on success, 1 when the written file fails the AGS4 check, 2 on bad input.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from labkit.cli._common import add_common_options, emit_json, expand_sheets, out_dir
from labkit.cli.sieve import CSV_FLOAT
from labkit.errors import InputError
from labkit.fileio import write_csv

__all__ = ["register", "run_export", "run_import"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "ags", help="AGS4 files: export sieve and G_s results (GRAG, GRAT, LPDN) or read them",
        description="Read and write AGS4 (the format labs exchange data in) through "
                    "python-ags4: particle size (GRAG, GRAT) and particle density (LPDN). "
                    "LPDN_PDEN (Mg/m3) = G_s(20 C) x rho_w(20 C) = G_s x 0.998204; GRAG "
                    "fractions on the AGS/ISO boundaries 63, 2 and 0.063 mm.")
    sub = p.add_subparsers(dest="ags_command", metavar="ACTION")
    sub.required = True
    e = sub.add_parser("export", help="analyse sieve/pycnometer sheets and write one AGS4 file")
    e.add_argument("--sieve", nargs="+", default=[], metavar="SHEET",
                   help="sieve sheets (.csv/.xlsx, masses in g) or folders of them")
    e.add_argument("--gs", nargs="+", default=[], metavar="SHEET",
                   help="pycnometer sheets (.csv/.xlsx, masses in g, temperature in deg C)")
    e.add_argument("--name", default="labkit.ags", metavar="FILE",
                   help="name of the AGS4 file inside --out (default: labkit.ags)")
    e.add_argument("--project", default="LABKIT", metavar="ID", help="PROJ_ID (default LABKIT)")
    add_common_options(e)
    e.set_defaults(func=run_export)
    i = sub.add_parser("import", help="read GRAG/GRAT/LPDN from an AGS4 file")
    i.add_argument("file", metavar="FILE.ags", help="AGS4 file")
    add_common_options(i)
    i.set_defaults(func=run_import)


def run_export(args) -> int:
    from labkit.lab.ags import check_ags, write_ags
    from labkit.lab.gs import analyse_pycnometer_sheet
    from labkit.lab.sieve import analyse_sieve_sheet

    if not args.sieve and not args.gs:
        raise InputError("nothing to export: give --sieve and/or --gs sheets")
    sieve_results, gs_results = [], []
    # Everything is read and computed before anything is written.
    for sheet in expand_sheets(args.sieve, column="sieve"):
        sieve_results.extend(analyse_sieve_sheet(sheet))
    for sheet in expand_sheets(args.gs, column="flask_soil_water"):
        gs_results.extend(analyse_pycnometer_sheet(sheet))
    target = out_dir(args) / args.name
    write_ags(target, sieve_results=sieve_results, gs_results=gs_results,
              project_id=args.project)
    errors = check_ags(target)
    summary = {"file": str(target), "gradations": len(sieve_results),
               "particle_densities": len(gs_results), "ags_errors": errors}
    if args.json:
        emit_json(summary)
    else:
        print(f"{target}: {len(sieve_results)} gradations (GRAG/GRAT), {len(gs_results)} "
              f"particle densities (LPDN); AGS4 check: {'ok' if not errors else 'FAILED'}")
    if errors:
        for rule, items in errors.items():
            for item in items:
                print(f"labkit ags: {rule}: line {item.get('line')}: {item.get('desc')}",
                      file=sys.stderr)
        return 1
    return 0


def run_import(args) -> int:
    from labkit.lab.ags import read_ags

    data = read_ags(args.file)
    stem = Path(args.file).stem
    folder = out_dir(args)
    grad_rows = [{"sample": g.sample, "size_mm": s, "percent_finer": p}
                 for g in data.gradations
                 for s, p in zip(g.sizes_mm, g.percent_finer, strict=True)]
    dens_rows = [{"sample": k, "particle_density_mg_m3": v, "gs_20c": data.gs_20c[k]}
                 for k, v in data.particle_density_mg_m3.items()]
    write_csv(folder / f"{stem}_ags_gradation.csv",
              pd.DataFrame(grad_rows, columns=["sample", "size_mm", "percent_finer"]),
              float_format=CSV_FLOAT)
    write_csv(folder / f"{stem}_ags_density.csv",
              pd.DataFrame(dens_rows, columns=["sample", "particle_density_mg_m3", "gs_20c"]),
              float_format=CSV_FLOAT)
    if args.json:
        emit_json({"gradations": [g.to_dict() for g in data.gradations], "grag": data.grag,
                   "particle_density_mg_m3": data.particle_density_mg_m3,
                   "gs_20c": data.gs_20c, "warnings": list(data.warnings)})
    else:
        print(f"{args.file}: {len(data.gradations)} gradations, "
              f"{len(data.particle_density_mg_m3)} particle densities")
        for name, rho in data.particle_density_mg_m3.items():
            print(f"  {name:<12} rho_s {rho:.3f} Mg/m3  G_s(20C) {data.gs_20c[name]:.3f}")
        for g in data.gradations:
            d = {p: g.size_at(p) for p in (10, 60)}
            print(f"  {g.sample:<12} {len(g.sizes_mm)} sieves, D10 "
                  f"{'-' if d[10] is None else f'{d[10]:.3f}'} mm, D60 "
                  f"{'-' if d[60] is None else f'{d[60]:.3f}'} mm")
        for w in data.warnings:
            print(f"  note: {w}")
    return 0
