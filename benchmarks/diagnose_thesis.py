"""The thesis's own case: one friction for both gradings (samples/thesis), what the
diagnosis says about the 0.85 (uniform) vs 0.52 (well graded) inconsistency, and the
frictions our engine calibrates per grading for comparison.

Run:  python benchmarks/diagnose_thesis.py [--seeds 1,2] [--out out/bench_thesis]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.validation.engine import DemPredictor  # noqa: E402
from labkit.validation.measurements import read_measurements  # noqa: E402
from labkit.validation.modelfile import read_model  # noqa: E402
from labkit.validation.workflow import validate  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default=None, help="DEM seeds (default: the model file's)")
    ap.add_argument("--out", default="out/bench_thesis", help="output folder (run store)")
    ap.add_argument("--workers", type=int, default=None, help="local processes")
    args = ap.parse_args(argv)
    seeds = None if args.seeds is None else [int(s) for s in args.seeds.split(",")]
    table = read_measurements(ROOT / "samples/thesis/measurements.csv")
    model = read_model(ROOT / "samples/thesis/model.toml")
    predict = DemPredictor(store=str(Path(args.out) / "runs.sqlite"), workers=args.workers)
    t0 = time.perf_counter()
    one = validate(predict, model, table, seeds=seeds)
    s = one.summary()
    print("== one friction for both gradings")
    print(f"friction {s['parameters']['friction']:.3f} +- {s['parameter_se']['friction']:.3f};"
          f" RMSE {s['rmse_deg']:.2f} deg, bias {s['bias_deg']:+.2f}, chi2 {s['chi2']:.1f}/"
          f"{s['dof']}")
    pred = one.predictions()
    for g in ("uniform", "well"):
        sel = pred["grading"] == g
        print(f"  mean residual {g:<8s} {pred.loc[sel, 'residual_deg'].mean():+.2f} deg")
    print("diagnosis:", one.diagnosis.message)
    print(one.diagnosis.table().to_string(index=False))
    for a in one.diagnosis.association[:3]:
        print(f"  residual vs {a['covariate']}: {a['test']} {a['signed']:+.2f} "
              f"(p = {a['p_value']:.2g})")
    per = dataclasses.replace(model, calibrate=tuple(
        dataclasses.replace(p, per="grading") for p in model.calibrate))
    two = validate(predict, per, table, seeds=seeds, run_diagnosis=False)
    t = two.summary()
    print("== friction per grading (the thesis's way: 0.85 uniform, 0.52 well)")
    for lab, v in t["parameters"].items():
        print(f"  {lab:<20s} {v:.3f} +- {t['parameter_se'][lab]:.3f}")
    print(f"  RMSE {t['rmse_deg']:.2f} deg, chi2 {t['chi2']:.1f}/{t['dof']}")
    print(f"runs new {predict.runs_new}, reused {predict.runs_cached}; "
          f"wall {time.perf_counter() - t0:.0f} s")
    print("rerun: python benchmarks/diagnose_thesis.py " + " ".join(argv or sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
