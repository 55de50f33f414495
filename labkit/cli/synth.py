"""``labkit synth measurements --truth TRUTH.toml --design DESIGN.csv --noise 0.5
--out meas.csv``: a measurement table from a truth model with a hidden effect.

The DEM is run with the truth model on every design row and Gaussian noise of the given
standard deviation is added; the table holds the design's conditions, ``repose_deg`` and
``repose_sd_deg`` (= the noise, the lab's stated repeatability) and nothing of the truth.
"""

from __future__ import annotations

from pathlib import Path

from labkit.cli._common import emit_json
from labkit.errors import InputError
from labkit.fileio import write_csv

__all__ = ["register", "run", "make_predictor"]


def make_predictor(args):
    """The predictor the truth runs use (the DEM; tests may replace this function)."""
    from labkit.validation.engine import dem_predictor

    store = args.store or str(Path(args.out).parent / "runs.sqlite")
    return dem_predictor(store=store, scheduler=args.scheduler, workers=args.workers,
                         progress=not args.json)


def register(subparsers) -> None:
    p = subparsers.add_parser("synth", help="synthetic lab data from a truth model",
                              description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="what", metavar="WHAT")
    sub.required = True
    m = sub.add_parser("measurements", help="measurement table with a hidden effect")
    m.add_argument("--truth", required=True, metavar="TRUTH",
                   help="truth model file (TOML; same layout as a model file)")
    m.add_argument("--design", required=True, metavar="DESIGN",
                   help="design CSV: conditions only, one row per test")
    m.add_argument("--noise", type=float, default=0.5, metavar="DEG",
                   help="measurement noise standard deviation, deg (default 0.5)")
    m.add_argument("--seed", type=int, default=0, metavar="N",
                   help="seed of the noise generator (default 0)")
    m.add_argument("--store", default=None, metavar="PATH",
                   help="SQLite store of DEM runs (default: runs.sqlite beside --out)")
    m.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address for the runs (default: local processes)")
    m.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: all cores)")
    m.add_argument("--out", required=True, metavar="FILE",
                   help="measurement CSV to write")
    m.add_argument("--json", action="store_true",
                   help="print one JSON document to stdout instead of the human summary")
    m.set_defaults(func=run)


def run(args) -> int:
    from labkit.validation.modelfile import read_model
    from labkit.validation.synth import read_design, synthesize

    if not (args.noise >= 0):
        raise InputError(f"--noise must be >= 0 deg, got {args.noise}", field="--noise")
    truth = read_model(args.truth)
    design = read_design(args.design)
    predict = make_predictor(args)
    table = synthesize(predict, truth, design, noise_deg=args.noise, seed=args.seed)
    path = write_csv(args.out, table)
    if args.json:
        emit_json({"out": str(path), "rows": len(table), "noise_deg": args.noise,
                   "columns": list(table.columns)})
    else:
        print(f"wrote {len(table)} rows to {path} (noise {args.noise:g} deg)")
    return 0
