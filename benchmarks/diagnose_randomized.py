"""Randomized benchmark of the diagnosis: random designs, random truths (issue 18).

Each case draws a design (8-16 rows from the world's factors, each kept or dropped at
random, plus a humidity and an operator column no effect reads) and a truth (friction and
one registry effect at a random strength, none, or, on the toy, a term outside the
registry), synthesises the measurements (noise 0.5 deg), diagnoses, adds the named effect,
re-fits and scores the case (labkit/validation/randomized.py). Worlds:

- ``toy``: the analytic model of tests/labkit/validation/validation_toy.py (exactly known
  physics, 0.3 deg seed scatter): it measures the statistics, not the DEM;
- ``drum``: the DEM rotating drum of the standard hidden-effect check (150 grains, disks or
  two-ball clumps, three base plates, two sieve ranges), at the drum's cost.

Run:  python benchmarks/diagnose_randomized.py --world toy --cases 200 --seed 1
      python benchmarks/diagnose_randomized.py --world drum --cases 8 --seed 1 --workers 2

Writes OUT/cases.csv (one row per case), OUT/summary.json (rates, with the issue's targets)
and OUT/randomized.png.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.fileio import save_figure, write_csv, write_json  # noqa: E402
from labkit.validation.randomized import drum_world, run_randomized, summarize  # noqa: E402
from labkit.validation.workflow import MAX_ITER  # noqa: E402


def _figure(res, summ):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.5, 3.8), width_ratios=(1, 1.8))
    r = res["rmse_after_over_noise"].dropna().astype(float)
    if len(r):
        a1.hist(r, bins=20, color="tab:blue")
    a1.axvline(1.5, color="k", ls="--", lw=0.8, label="1.5 x noise")
    a1.set_xlabel("RMSE after the added effect / noise")
    a1.set_ylabel("cases")
    a1.legend(fontsize=8)
    names = ["wrong_strong_rate", "right_first_rate", "strength_within_30pct_rate",
             "right_first_rate_unabsorbed", "strength_within_30pct_rate_unabsorbed",
             "truth_in_95ci_rate", "no_effect_said_none", "outside_said_unexplained"]
    labels = ["wrong effect\nnamed", "right effect\nfirst", "strength\nwithin 30 %",
              "right first\n(unabsorbed)", "strength\n(unabsorbed)",
              "truth in\n95 % CI", "'no effect'\nwhen none", "'unexplained'\noutside"]
    vals = [summ.get(n) for n in names]
    a2.bar(range(len(vals)), [0 if v is None or v != v else v for v in vals],
           color=["tab:red", "tab:green", "tab:green", "tab:olive", "tab:olive",
                  "tab:green", "tab:green", "tab:gray"])
    for x, y in ((0, 0.05), (1, 0.9), (2, 0.8), (3, 0.9), (4, 0.8)):
        a2.plot([x - 0.4, x + 0.4], [y, y], "k-", lw=1.2)
    a2.set_xticks(range(len(vals)), labels, fontsize=7)
    a2.set_ylim(0, 1.05)
    a2.set_ylabel("rate (black: target)")
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--world", choices=["toy", "drum"], default="toy")
    ap.add_argument("--cases", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1, help="draws designs, truths and noise")
    ap.add_argument("--seeds", default="1,2", help="model seeds per row (comma list)")
    ap.add_argument("--noise", type=float, default=0.5, help="measurement noise, deg")
    ap.add_argument("--workers", type=int, default=None, help="DEM processes (drum)")
    ap.add_argument("--store", default=None, help="DEM run store (drum)")
    ap.add_argument("--out", default=None, help="output folder")
    ap.add_argument("--signatures", choices=["start", "calibrated"], default="calibrated",
                    help="where the candidates' signatures are measured: where the base "
                         "calibration ends (labkit diagnose's path, default) or at the "
                         "model's start values (shared between cases, as the CI check)")
    ap.add_argument("--base-iter", type=int, default=MAX_ITER,
                    help=f"Gauss-Newton steps of the base calibration (default {MAX_ITER}, "
                         "labkit diagnose's --max-iter)")
    ap.add_argument("--after-iter", type=int, default=MAX_ITER,
                    help=f"Gauss-Newton steps of the re-fit with the effect (default "
                         f"{MAX_ITER}, labkit validate's --max-iter)")
    ap.add_argument("--toy-noise", choices=["frozen", "chaotic"], default="frozen",
                    help="toy seed scatter: drawn per seed and condition, the same at every "
                         "parameter value (frozen), or drawn afresh whenever a parameter "
                         "moves, as the DEM's pours do (chaotic)")
    ap.add_argument("--toy-scatter", type=float, default=None,
                    help="toy seed scatter sd of one run, deg (default the toy's 0.3; the "
                         "drum's is about 0.8)")
    ap.add_argument("--only", default=None,
                    help="run just these case numbers (comma list, 1-based); the others are "
                         "drawn and skipped, so a case replays with its design, truth and "
                         "noise of the whole run")
    args = ap.parse_args(argv)
    seeds = tuple(int(s) for s in args.seeds.split(","))
    out = Path(args.out or f"out/bench_randomized_{args.world}")
    if args.world == "toy":
        sys.path.insert(0, str(ROOT / "tests" / "labkit" / "validation"))
        from toy_world import toy_world
        from validation_toy import SCATTER_DEG, toy_predictor

        world = toy_world()
        predict = toy_predictor(args.toy_noise == "chaotic",
                                SCATTER_DEG if args.toy_scatter is None else args.toy_scatter)
    else:
        from labkit.validation.engine import DemPredictor

        world = drum_world(seeds=seeds)
        predict = DemPredictor(store=args.store or str(out / "runs.sqlite"),
                               workers=args.workers, progress=False)
    t0 = time.perf_counter()

    def tick(k, n, row):
        print(f"[{k}/{n}] {row['case']} {row['effect'] or 'none'} size "
              f"{row['beyond_shift_sd']:.1f} sd ({row['unabsorbed_sd']:.1f} unabsorbed by "
              f"the calibration): {row['verdict']} ({row['best']}), first "
              f"{row['ranked_first']}, {time.perf_counter() - t0:.0f} s", flush=True)

    res = run_randomized(predict, world, args.cases, seed=args.seed, noise_deg=args.noise,
                         seeds=seeds, progress=tick, signatures_at=args.signatures,
                         base_iter=args.base_iter, after_iter=args.after_iter,
                         only=None if args.only is None else
                         [int(x) for x in args.only.split(",")])
    wall = time.perf_counter() - t0
    summ = summarize(res, noise_deg=args.noise)
    summ.update(world=args.world, seed=args.seed, wall_s=wall, toy_noise=args.toy_noise,
                toy_scatter=args.toy_scatter,
                command="python benchmarks/diagnose_randomized.py "
                        + " ".join(sys.argv[1:] if argv is None else argv))
    if hasattr(predict, "stats"):
        summ.update(predict.stats())
    write_csv(out / "cases.csv", res)
    write_json(out / "summary.json", summ)
    save_figure(_figure(res, summ), out / "randomized.png")
    print(json.dumps({k: v for k, v in summ.items() if k != "substituted_runs"}, indent=1,
                     default=str))
    print(f"written: {out}/cases.csv, summary.json, randomized.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
