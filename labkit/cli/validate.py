"""``labkit validate MEAS --model MODEL [--with EFFECT] [--compare A,B] [--out DIR] [--json]``.

Runs (or reuses from the store) the DEM for every measurement row, calibrates the model
file's free parameters, diagnoses the residuals against the candidate effects and writes
the HTML report, figures and CSVs. ``--with EFFECT`` switches a candidate on (its
strength becomes a calibrated parameter, starting where the last diagnosis put it) and
the step is added to the history in the output folder. ``--compare A,B`` re-fits with
each effect alone and ranks the fits (:mod:`labkit.validation.compare`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from labkit.cli._common import add_common_options, emit_json, out_dir
from labkit.errors import InputError

__all__ = ["register", "run", "make_predictor", "add_run_options", "load_inputs"]


def make_predictor(args):
    """The predictor the command runs (the DEM; tests may replace this function)."""
    from labkit.validation.engine import dem_predictor

    store = args.store or str(Path(args.out) / "runs.sqlite")
    return dem_predictor(store=store, scheduler=args.scheduler, workers=args.workers,
                         progress=not args.json)


def add_run_options(p) -> None:
    """Options shared by validate and diagnose."""
    p.add_argument("measurements", metavar="MEAS",
                   help="measurement CSV: conditions, repose_deg (deg), optional "
                        "repose_sd_deg (deg)")
    p.add_argument("--model", required=True, metavar="MODEL",
                   help="model file (TOML): set-up, effects, calibrated parameters, "
                        "candidate effects")
    p.add_argument("--repeatability", type=float, default=0.5, metavar="DEG",
                   help="lab repeatability where repose_sd_deg is missing, deg (default 0.5)")
    p.add_argument("--seeds", default=None, metavar="N|LIST",
                   help="DEM seeds per row: N means seeds 0..N-1 (as in labkit dem repose), "
                        "a comma list (1,2,5) those seeds; default: the model file's")
    p.add_argument("--store", default=None, metavar="PATH",
                   help="SQLite store of DEM runs (default OUT/runs.sqlite); runs already "
                        "there are reused")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address for the runs (default: local processes)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: all cores)")
    # labkit.validation.workflow.MAX_ITER (not imported here: 1.3 s; a test ties the two)
    p.add_argument("--max-iter", type=int, default=6, metavar="N",
                   help="most Gauss-Newton steps of the calibration (default 6)")
    add_common_options(p)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validate", help="calibrate a DEM model on lab angles, report the error and "
                         "diagnose the missing effect",
        description=__doc__.split("\n\n")[1])
    add_run_options(p)
    p.add_argument("--with", dest="with_effects", action="append", default=[],
                   metavar="EFFECT",
                   help="switch a candidate effect on and calibrate its strength "
                        "(repeatable; comma lists allowed)")
    p.add_argument("--no-diagnose", action="store_true",
                   help="skip the diagnosis (no signature runs)")
    p.add_argument("--compare", action="append", default=[], metavar="EFFECT",
                   help="re-fit with each of these effects alone (on top of any --with), "
                        "rank the fits by BIC and say whether these tests tell them apart "
                        "(at least two; repeatable; comma lists allowed); writes "
                        "compare.csv and adds no step to the history")
    p.add_argument("--next-tests", type=int, default=3, metavar="N",
                   help="with --compare: where fits are not told apart, propose the N "
                        "unmeasured conditions that separate them best (0: none)")
    p.set_defaults(func=run)


def _seeds(text):
    if text is None:
        return None
    text = str(text).strip()
    try:
        if "," not in text:
            # a count, as everywhere else (labkit dem repose --seeds N)
            n = int(text)
            if n < 1:
                raise InputError(f"--seeds N needs N >= 1, got {n}", field="--seeds")
            return list(range(n))
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise InputError(f"--seeds takes a count N or integers separated by commas, got "
                         f"{text!r}", field="--seeds") from None
    if not seeds or any(s < 0 for s in seeds):
        raise InputError("--seeds needs at least one integer >= 0", field="--seeds")
    return seeds


def load_inputs(args):
    """The measurement table and model file of ``args`` (validated)."""
    from labkit.validation.measurements import read_measurements
    from labkit.validation.modelfile import read_model

    if not (args.repeatability > 0):
        raise InputError(f"--repeatability must be > 0 deg, got {args.repeatability}",
                         field="--repeatability")
    table = read_measurements(args.measurements, repeatability_deg=args.repeatability)
    model = read_model(args.model)
    return table, model


def _effects(values) -> list[str]:
    out = []
    for v in values:
        out += [x.strip() for x in v.split(",") if x.strip()]
    return out


def run(args) -> int:
    from labkit.validation.history import history_step, load_history, record_step, table_hash
    from labkit.validation.modelfile import write_model
    from labkit.validation.report import write_report
    from labkit.validation.workflow import add_effects, validate, with_added

    table, model = load_inputs(args)
    out = out_dir(args)
    th = table_hash(table.frame)
    previous = load_history(out, th)
    effects = _effects(args.with_effects)
    # start each switched-on effect where the last diagnosis put it, and the other
    # parameters where the last step left them (fewer DEM runs to converge)
    starts: dict = {}
    warm: dict = {}
    for s in previous:
        starts.update(s.get("strengths", {}))
        warm.update(s.get("start_values", {}))
    predict = make_predictor(args)
    if args.compare:
        # each alternative warms itself, so that its restart is the model file's starts
        return _compare(args, predict, add_effects(model, effects, starts), table, out,
                        starts, warm)
    # restart: the model file's own starts, where a second fit starts if the warm one does
    # not converge (workflow.second_start)
    model, restart = with_added(model, effects, starts, warm)
    # a model file written by an earlier step (model_used.toml) already lists its added
    # effects: the step is named by all of them
    effects = list(model.added)
    result = validate(predict, model, table, run_diagnosis=not args.no_diagnose,
                      seeds=_seeds(args.seeds), max_iter=args.max_iter, restart=restart)
    summ = result.summary()
    steps = record_step(out, history_step(result, effects), th)
    extra = {"measurements": args.measurements, "model": args.model}
    if hasattr(predict, "stats"):
        extra.update(predict.stats())
    files = write_report(out, result, steps, title=f"Validation of {Path(args.model).name} "
                         f"against {Path(args.measurements).name}", extra=extra)
    files["model_used"] = str(write_model(model.with_start(result.calibration.start_values()),
                                          out / "model_used.toml"))
    if args.json:
        doc = {"summary": summ, "steps": steps, "files": files, **extra}
        if result.diagnosis is not None:
            doc["diagnosis"] = result.diagnosis.to_dict()
        emit_json(doc)
    else:
        print_summary(result, steps, files, replaced=extra.get("substituted_runs") or ())
    return 0


def _compare(args, predict, model, table, out, starts, warm) -> int:
    """``--compare``: each effect re-fitted alone, the fits ranked, next tests where tied."""
    from labkit.fileio import write_csv, write_json
    from labkit.validation.compare import compare_effects
    from labkit.validation.nexttest import proposals_table, propose_tests

    names = _effects(args.compare)
    if args.next_tests < 0:
        raise InputError("--next-tests must be >= 0", field="--next-tests")
    for n in names:
        if n in model.added:
            raise InputError(f"--compare {n}: already switched on (--with or the model "
                             "file); compare effects not yet added", field="--compare")
        model.candidate(n)              # an unknown name: exit 2 before any run
    seeds = _seeds(args.seeds)
    comp = compare_effects(predict, model, table, names, starts=starts, warm=warm,
                           seeds=seeds, max_iter=args.max_iter)
    proposals = []
    if args.next_tests and comp.pairs():
        best = comp.alternatives[0].validation
        proposals = propose_tests(predict, model, table, best.calibration, None,
                                  pairs=comp.pairs(), fits=comp.fits(),
                                  seeds=seeds, n_best=args.next_tests)
    write_csv(out / "compare.csv", comp.table())
    if proposals:
        write_csv(out / "next_tests.csv", proposals_table(proposals))
    doc = {**comp.to_dict(), "next_tests": [t.to_dict() for t in proposals]}
    write_json(out / "compare.json", doc)
    if args.json:
        emit_json(doc)
        return 0
    print(comp.message)
    for r in comp.table().to_dict(orient="records"):
        print(f"  {r['rank']}. {r['effect']:<22s} delta-BIC {r['delta_bic']:+7.1f}  chi2 "
              f"{r['chi2']:.1f}/{r['dof']}  RMSE {r['rmse_deg']:.2f} deg  {r['strength']}")
    if proposals:
        print("next tests to run (conditions not yet measured that would tell them apart, "
              "each effect at its own fit, best first):")
        for t in proposals:
            print("  " + t.line())
    print(f"written: {out / 'compare.csv'}, {out / 'compare.json'}"
          + (f", {out / 'next_tests.csv'}" if proposals else ""))
    return 0


def print_summary(result, steps, files, stream=None, replaced=()) -> None:
    """Human summary: metrics, parameters, step path, diagnosis, and the runs that were
    replaced by another seed (a run the engine could not finish or that gave no angle)."""
    stream = stream or sys.stdout
    s = result.summary()
    w = stream.write
    if replaced:
        w(f"{len(replaced)} run(s) replaced by another seed (the row's seeds are then not "
          "shared with the other rows):\n")
        for r in replaced:
            w(f"  {r}\n")
    w(f"effects added: {', '.join(result.effects) or 'none'}\n")
    w(f"RMSE {s['rmse_deg']:.2f} deg  MAE {s['mae_deg']:.2f} deg  bias {s['bias_deg']:+.2f} deg"
      f"  chi2 {s['chi2']:.1f}/{s['dof']}  rows disagreeing: {s['n_disagree']}/{s['n']}\n")
    for lab, v in s["parameters"].items():
        w(f"  {lab:<40s} {v:.4g} +- {s['parameter_se'][lab]:.2g}\n")
    # why the fit stopped where it did (unconverged, a bound, a second start kept or not)
    for msg in result.calibration.warnings:
        w(f"  fit: {msg}\n")
    w("steps:\n")
    for st in steps:
        w(f"  {st['step']}  {st['label']:<40s} RMSE {st['rmse_deg']:.2f} deg\n")
    if result.diagnosis is not None:
        w(f"diagnosis: {result.diagnosis.message}\n")
        for c in result.diagnosis.ranking:
            r = c.as_row()
            w(f"  {r['rank']}. {r['effect']:<22s} dBIC {r['delta_bic']:+8.1f}  explained "
              f"{100 * r['explained']:5.1f} %  cross-validated {100 * r['cv_explained']:6.1f} %"
              f"  identifiability {r['identifiability']:.2f}  strength {r['strength']}\n")
    if "report" in files:
        w(f"report: {files['report']}\n")
