"""The thesis's own case: one friction for both gradings (samples/thesis), what the
diagnosis says about the 0.85 (uniform) vs 0.52 (well graded) inconsistency, and the
frictions calibrated per grading for comparison.

Two models: ``--model pfc2d`` (default) is the thesis's own PFC2D model, its Tables 7.2/7.3
(angle against friction per sand and grading, ../shared/reference/repose_pfc2d_clumps.csv)
interpolated linearly in friction; it has one extra candidate, a friction offset for the
well-graded tests (what the thesis's two frictions amount to). ``--model dem`` runs our
engine on samples/thesis/model.toml (quick preset).

Run:  python benchmarks/diagnose_thesis.py [--model pfc2d|dem] [--seeds 1,2]
      [--out out/bench_thesis]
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


def _print_residuals_and_diagnosis(res, table=False):
    """Mean residual per grading, the diagnosis (its table if asked) and the top three
    covariates the residual follows."""
    pred = res.predictions()
    for g in ("uniform", "well"):
        sel = pred["grading"] == g
        print(f"  mean residual {g:<8s} {pred.loc[sel, 'residual_deg'].mean():+.2f} deg")
    print("diagnosis:", res.diagnosis.message)
    if table:
        print(res.diagnosis.table().to_string(index=False))
    for a in res.diagnosis.association[:3]:
        print(f"  residual vs {a['covariate']}: {a['test']} {a['signed']:+.2f} "
              f"(p = {a['p_value']:.2g})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default=None, help="DEM seeds (default: the model file's)")
    ap.add_argument("--out", default="out/bench_thesis", help="output folder (run store)")
    ap.add_argument("--workers", type=int, default=None, help="local processes")
    ap.add_argument("--model", choices=("pfc2d", "dem"), default="pfc2d",
                    help="the thesis's PFC2D tables (default) or our DEM")
    args = ap.parse_args(argv)
    if args.model == "pfc2d":
        return pfc2d_case()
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
    _print_residuals_and_diagnosis(one, table=True)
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


REFERENCE = ROOT.parent / "shared" / "reference" / "repose_pfc2d_clumps.csv"


def pfc2d_predict(configs, seeds):
    """Angle of the thesis's PFC2D model (Tables 7.2/7.3), linear in friction between the
    tabulated values and beyond them; ``friction_offset_well`` is added to the friction of
    well-graded tests."""
    import numpy as np
    import pandas as pd

    ref = pd.read_csv(REFERENCE)
    out = []
    for c in configs:
        sub = ref[(ref["sand"] == c["sand"]) & (ref["grading"] == c["grading"])]
        sub = sub.sort_values("friction")
        mu = float(c["friction"])
        if c["grading"] == "well":
            mu += float(c.get("friction_offset_well", 0.0))
        x, y = sub["friction"].to_numpy(), sub["repose_deg"].to_numpy()
        if mu < x[0]:
            a = y[0] + (mu - x[0]) * (y[1] - y[0]) / (x[1] - x[0])
        elif mu > x[-1]:
            a = y[-1] + (mu - x[-1]) * (y[-1] - y[-2]) / (x[-1] - x[-2])
        else:
            a = float(np.interp(mu, x, y))
        out.append([a for _ in seeds])
    return np.array(out)


def pfc2d_case():
    from labkit.validation.modelfile import ModelFile

    table = read_measurements(ROOT / "samples/thesis/measurements.csv")
    base = {"seeds": [0], "conditions": {"columns": {"sand": "sand", "grading": "grading"}},
            "calibrate": [{"name": "friction", "start": 0.7, "step": 0.05, "lower": 0.2,
                           "upper": 1.2}]}
    offset = {"name": "friction_by_grading", "param": "friction_offset_well", "off": 0.0,
              "probe": -0.1, "lower": -1.0, "upper": 1.0, "separate_by": ["grading"]}
    # the PFC2D tables were read to 0.5 deg: that is the model's own uncertainty here
    for label, cands in (("no candidate (what does the residual follow?)", []),
                         ("candidate: a friction offset for the well-graded tests",
                          [offset])):
        model = ModelFile.from_dict({**base, "candidates": cands})
        res = validate(pfc2d_predict, model, table, model_sd_deg=0.5)
        s = res.summary()
        print(f"== PFC2D tables, one friction for both gradings; {label}")
        print(f"friction {s['parameters']['friction']:.3f} +- "
              f"{s['parameter_se']['friction']:.3f}; RMSE {s['rmse_deg']:.2f} deg, "
              f"chi2 {s['chi2']:.1f}/{s['dof']}")
        _print_residuals_and_diagnosis(res)
    added = ModelFile.from_dict({**base, "candidates": [offset]}).with_effect(
        "friction_by_grading", start=-0.3)
    after = validate(pfc2d_predict, added, table, model_sd_deg=0.5, run_diagnosis=False)
    t = after.summary()
    mu = t["parameters"]["friction"]
    off = t["parameters"]["friction_offset_well"]
    print(f"== with the offset: friction uniform {mu:.3f}, well {mu + off:.3f} "
          f"(thesis 0.85 / 0.52); RMSE {t['rmse_deg']:.2f} deg, chi2 {t['chi2']:.1f}/"
          f"{t['dof']}")
    print("rerun: python benchmarks/diagnose_thesis.py --model pfc2d")
    return 0


if __name__ == "__main__":
    sys.exit(main())
