"""``labkit calibrate``: the model parameter that matches the lab angle of repose.

Per sand (or for all sands together with ``--pooled``), bracket the parameter, refine by
secant steps, and report the value with its uncertainty in the form of thesis Tables 8.2/8.3,
beside the thesis's PFC2D value. ``--ridge NAME=V1,V2`` calibrates at several values of a
second parameter and says whether one angle can fix both.
"""

from __future__ import annotations

import json
import math
import time

from labkit.cli._common import add_common_options, emit_json, out_dir
from labkit.cli.dem import (
    add_model_options,
    add_run_options,
    config_from_args,
    parse_value,
    run_kwargs,
)
from labkit.errors import InputError

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "calibrate", help="calibrate a DEM parameter against the lab angle of repose",
        description="Find the value of a model parameter (friction by default; any dotted "
                    "name, e.g. effects.rolling_resistance.mu_r) whose virtual test matches "
                    "the lab angle, with an uncertainty from the seed-to-seed spread and the "
                    "measurement error, in few DEM runs (bracket, then secant steps). Writes "
                    "calibration.csv in the form of thesis Tables 8.2/8.3 with the PFC2D "
                    "value beside ours, and runs.sqlite (reruns resume).")
    p.add_argument("--sands", nargs="+", default=None,
                   help="sands (default all five)")
    p.add_argument("--grading", choices=["uniform", "well"], default="uniform",
                   help="grading whose lab angles are matched (default uniform)")
    p.add_argument("--param", default="friction",
                   help="dotted name of the parameter to calibrate (default friction)")
    p.add_argument("--bracket", nargs=2, type=float, default=[0.2, 1.0], metavar=("LO", "HI"),
                   help="range searched (default 0.2 1.0)")
    p.add_argument("--target-deg", type=float, default=None,
                   help="lab angle to match, deg (default: thesis Table 5.1 per sand)")
    p.add_argument("--measurement-sd-deg", type=float, default=0.5,
                   help="one-sigma error of the lab angle, deg (default 0.5)")
    p.add_argument("--max-evals", type=int, default=5,
                   help="most evaluations per sand, each over all seeds (default 5)")
    p.add_argument("--pooled", action="store_true",
                   help="one value for all the sands together (matches the mean lab angle "
                        "with the mean model angle)")
    p.add_argument("--ridge", metavar="NAME=V1,V2", default=None,
                   help="also calibrate at these values of a second parameter and state "
                        "whether one angle fixes both (e.g. "
                        "effects.rolling_resistance.mu_r=0,0.05,0.1)")
    add_model_options(p, sand_many=True)
    add_run_options(p)
    add_common_options(p, default_out="out/calibrate")
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np
    import pandas as pd

    from labkit.fileio import write_csv, write_json
    from labkit.simulate import SANDS, lab_angles, run_many
    from labkit.simulate.calibrate import (
        calibrate,
        calibrate_table,
        pfc2d_calibrated,
        ridge_config,
    )

    lo, hi = args.bracket
    if not hi > lo:
        raise InputError("--bracket needs LO < HI", field="--bracket")
    base = config_from_args(args)
    base.get(args.param)
    out = out_dir(args)
    run_kw = run_kwargs(args, out)
    run_kw["progress"] = False
    lab = lab_angles().set_index(["sand", "grading"])["repose_deg"]
    sands = args.sands or list(SANDS)
    targets = []
    for sand in sands:
        t = args.target_deg if args.target_deg is not None else float(
            lab.get((sand, args.grading), math.nan))
        if not math.isfinite(t):
            raise InputError(f"no lab angle for {sand} {args.grading}; give --target-deg",
                             field="--sands")
        targets.append((sand, args.grading, t))
    cal_kw = {"measurement_sd_deg": args.measurement_sd_deg, "max_evals": args.max_evals}
    t0 = time.perf_counter()
    statements = []
    if args.pooled:
        cfgs = [base.with_params({"sand": s, "grading": g}) for s, g, _ in targets]
        target = float(np.mean([t for *_, t in targets]))

        def evaluate(value):
            runs = run_many([c.with_params({args.param: float(value)}) for c in cfgs],
                            args.seeds, **run_kw)
            a = np.array([r.mean_deg for r in runs]).reshape(len(cfgs), -1)
            return list(np.nanmean(a, axis=0))       # per seed: mean over the sands

        cal = calibrate(evaluate, target, (lo, hi), param=args.param, **cal_kw)
        table = pd.DataFrame([{"sand": "all", "grading": args.grading,
                               args.param: round(cal.value, 3), "sigma": round(cal.sigma, 3),
                               "lab_deg": round(target, 2), "runs": cal.runs * len(cfgs),
                               "status": cal.status}])
        cals = [cal]
    else:
        table, cals = calibrate_table(base, targets, args.param, (lo, hi), args.seeds,
                                      **run_kw, **cal_kw)
    statements += [f"{s}: {c.statement}" for (s, _, _), c in zip(targets, cals, strict=False)]
    ridge_doc = None
    if args.ridge:
        if "=" not in args.ridge:
            raise InputError("expected NAME=V1,V2,...", field="--ridge")
        name, values = args.ridge.split("=", 1)
        vals = [float(parse_value(v)) for v in values.split(",") if v.strip()]
        sand, grading, target = targets[0]
        rdg = ridge_config(base.with_params({"sand": sand, "grading": grading}), target,
                           args.param, (lo, hi), name.strip(), vals, args.seeds, **run_kw,
                           **cal_kw)
        write_csv(out / "ridge.csv", rdg.table)
        statements.append(f"ridge ({sand}): {rdg.statement}")
        ridge_doc = {"sand": sand, "table": json.loads(rdg.table.to_json(orient="records")),
                     "trade_off": rdg.trade_off, "statement": rdg.statement}
    wall = time.perf_counter() - t0
    write_csv(out / "calibration.csv", table)
    doc = {"param": args.param, "grading": args.grading,
           "table": json.loads(table.to_json(orient="records")), "statements": statements,
           "ridge": ridge_doc, "wall_s": wall,
           "pfc2d": json.loads(pfc2d_calibrated().to_json(orient="records"))
           if args.param == "friction" else None}
    write_json(out / "calibration.json", doc)
    if args.json:
        emit_json(doc)
    else:
        with pd.option_context("display.width", 160, "display.max_columns", 20):
            print(f"Calibrated {args.param} ({args.grading} graded; thesis Table "
                  f"{'8.2' if args.grading == 'uniform' else '8.3'} form)")
            print(table.to_string(index=False))
        for s in statements:
            print(f"- {s}")
        print(f"{wall:.1f} s; wrote {out}/calibration.csv")
    ok = all(c.status != "not_bracketed" for c in cals)
    return 0 if ok else 1
