"""``labkit study DIR``: the whole chain on a study folder, and its HTML report."""

from __future__ import annotations

import sys

from labkit.cli._common import add_common_options, emit_json, out_dir

__all__ = ["register", "run"]


def register(subparsers) -> None:
    from labkit.study.studyfile import PRESETS

    p = subparsers.add_parser(
        "study", help="run the whole chain on a study folder and write its HTML report",
        description="Run sieve -> G_s -> shape -> repose photos -> clumps -> DEM calibration "
                    "-> validate and diagnose on the study described by DIR/study.toml, "
                    "reusing every result already computed in the output folder (a rerun "
                    "after an interruption resumes), and write OUT/report.html (offline, "
                    "figures embedded). A failure in one sand's data (a sheet, a photo, a pour "
                    "the DEM could not finish) is reported on the page; the rest of the study "
                    "completes and the exit code is 1.")
    p.add_argument("dir", metavar="DIR", help="study folder holding study.toml (or the file)")
    p.add_argument("--preset", choices=list(PRESETS), default=None,
                   help="DEM preset: quick (150-200 grains: shows the chain works, its "
                        "angles are not for quoting), standard (500 / 1,000 grains settled "
                        "to rest, 6 seeds a point: the numbers to quote) or paper (the "
                        "thesis's 2000 / 1251 grains); default: the study file's")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="Dask distributed scheduler address (tcp://host:8786) for the DEM "
                        "runs; default: a local process pool on all cores")
    p.add_argument("--only", metavar="STEP", action="append", default=None,
                   help="recompute only this step (repeatable); the others come from the "
                        "cache when present")
    add_common_options(p, default_out="out/study")
    p.set_defaults(func=run)


def run(args) -> int:
    from labkit.study import load_study, run_study

    study = load_study(args.dir)
    out = out_dir(args)
    log = None if args.json else (lambda msg: print(f"labkit study: {msg}", file=sys.stderr,
                                                    flush=True))
    result = run_study(study, out, preset=args.preset, scheduler=args.scheduler, log=log,
                       only=set(args.only) if args.only else None)
    if args.json:
        emit_json(result.summary())
    else:
        print(result.text_summary())
    return 0 if result.complete else 1
