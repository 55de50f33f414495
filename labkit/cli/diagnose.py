"""``labkit diagnose MEAS --model MODEL [--out DIR] [--json]``.

Calibrates the model file's free parameters, measures each candidate effect's signature
(DEM runs at its probe strength), and ranks the candidates: fitted strength with its
interval, fraction of the remaining residual explained, delta-BIC, identifiability,
confusable pairs and the condition that would separate them; says "partly explained" when
the best candidate explains most of the residual but what it leaves is above the noise
(add it, then diagnose again), "no effect needed", or "unexplained" with the condition the
residual still follows.
"""

from __future__ import annotations

from labkit.cli import validate as _v
from labkit.cli._common import emit_json, out_dir
from labkit.fileio import write_csv, write_json

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser("diagnose", help="which physical effect the model misses",
                              description=__doc__.split("\n\n")[1])
    _v.add_run_options(p)
    p.add_argument("--next-tests", type=int, default=3, metavar="N",
                   help="when candidates are confusable (or the verdict is 'partly "
                        "explained'), propose the N unmeasured conditions that would separate "
                        "them best, with the expected evidence (2 x seeds model runs per "
                        "candidate condition, at most 16 conditions); 0: none (default 3)")
    p.set_defaults(func=run)


def run(args) -> int:
    from labkit.validation.workflow import validate

    if args.next_tests < 0:
        from labkit.errors import InputError

        raise InputError("--next-tests must be >= 0", field="--next-tests")
    table, model = _v.load_inputs(args)
    out = out_dir(args)
    predict = _v.make_predictor(args)
    seeds = _v._seeds(args.seeds)
    result = validate(predict, model, table, seeds=seeds,
                      max_iter=args.max_iter)
    d = result.diagnosis
    proposals = []
    if args.next_tests:
        from labkit.validation.nexttest import proposals_table, propose_tests

        proposals = propose_tests(predict, model, table, result.calibration, d,
                                  seeds=seeds, n_best=args.next_tests)
        if proposals:
            write_csv(out / "next_tests.csv", proposals_table(proposals))
    # the diagnosis is a step of the history too (its fitted strengths are where
    # ``labkit validate --with EFFECT --out`` the same folder starts the effect)
    from labkit.validation.history import history_step, record_step, table_hash

    record_step(out, history_step(result, list(model.added)), table_hash(table.frame))
    write_csv(out / "diagnosis.csv", d.table())
    write_json(out / "diagnosis.json", {**d.to_dict(), "calibration": result.summary(),
                                        "next_tests": [t.to_dict() for t in proposals]})
    stats = predict.stats() if hasattr(predict, "stats") else {}
    if args.json:
        emit_json({**d.to_dict(), "calibration": result.summary(),
                   "next_tests": [t.to_dict() for t in proposals], **stats})
    else:
        s = result.summary()
        print(f"calibrated: RMSE {s['rmse_deg']:.2f} deg, chi2 {s['chi2']:.1f} on {s['dof']} dof")
        print(d.message)
        for c in d.ranking:
            r = c.as_row()
            print(f"  {r['rank']}. {r['effect']:<22s} dBIC {r['delta_bic']:+8.1f}  explained "
                  f"{100 * r['explained']:5.1f} %  cross-validated "
                  f"{100 * r['cv_explained']:6.1f} %  identifiability "
                  f"{r['identifiability']:.2f}  strength {r['strength']}  {r['note']}")
        replaced = stats.get("substituted_runs") or []
        if replaced:
            print(f"{len(replaced)} run(s) replaced by another seed (the row's seeds are "
                  "then not shared with the other rows):")
            for x in replaced:
                print(f"  {x}")
        for c in d.confusions:
            print("  " + c.advice())
        if proposals:
            print("next tests to run (conditions not yet measured that would tell them "
                  "apart, best first):")
            for t in proposals:
                print("  " + t.line())
        print(f"written: {out / 'diagnosis.csv'}, {out / 'diagnosis.json'}")
    return 0
