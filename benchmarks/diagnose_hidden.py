"""Hidden-effect benchmark: for each hidden effect of the standard 8-test design, the
diagnosis's ranking, the fitted strength against the truth and the RMSE before/after.

Run:  python benchmarks/diagnose_hidden.py [--test drum|funnel] [--seeds 1,2] [--store PATH]
      [--rows all|disks] [--write-sample samples/hidden]
      python benchmarks/diagnose_hidden.py --sample-only samples/hidden

``--write-sample DIR`` also writes the shipped hidden-effect example (measurements,
model, design) from one of the truths below; the truth itself is only in this script.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.fileio import write_csv  # noqa: E402
from labkit.validation.engine import DemPredictor  # noqa: E402
from labkit.validation.hidden import (  # noqa: E402
    CASE_SEEDS,
    DRUM_SETUP,
    FUNNEL_SEEDS,
    FUNNEL_SETUP,
    STANDARD_MODEL,
    STANDARD_TRUTH,
    HiddenCase,
    disk_rows,
    run_hidden,
    standard_cases,
    standard_design,
    standard_model,
    standard_truth,
)
from labkit.validation.modelfile import write_model  # noqa: E402
from labkit.validation.synth import synthesize  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--test", choices=["drum", "funnel"], default="drum",
                    help="virtual test: the standard drum (hidden.DRUM_SETUP) or the "
                         "standard funnel pour (hidden.FUNNEL_SETUP)")
    ap.add_argument("--seeds", default=None,
                    help="DEM seeds per row for every case (comma list; default: drum 1,2 "
                         "and hidden.CASE_SEEDS, as the CI test; funnel hidden.FUNNEL_SEEDS)")
    ap.add_argument("--count", type=int, default=None,
                    help="grains per test (default: drum 150, funnel the standard preset's)")
    ap.add_argument("--rows", choices=["all", "disks"], default="all",
                    help="the standard 8-row design, or its 4 disk rows (hidden.disk_rows)")
    ap.add_argument("--cases", default=None,
                    help="only these cases (comma list of names, e.g. cohesion)")
    ap.add_argument("--no-user", action="store_true",
                    help="skip the case of an effect outside the candidates")
    ap.add_argument("--noise", type=float, default=0.5, help="measurement noise, deg")
    ap.add_argument("--store", default="out/bench_hidden/runs.sqlite", help="run store")
    ap.add_argument("--workers", type=int, default=None, help="local processes")
    ap.add_argument("--after-iter", type=int, default=3,
                    help="Gauss-Newton steps after adding the effect")
    ap.add_argument("--write-sample", default=None, metavar="DIR",
                    help="also write the shipped hidden-effect sample into DIR")
    args = ap.parse_args(argv)
    if args.seeds is not None:
        seeds, case_seeds = tuple(int(s) for s in args.seeds.split(",")), None
    elif args.test == "funnel":
        # every case at the funnel's seed count: cohesion's extra seeds are the drum's
        seeds, case_seeds = FUNNEL_SEEDS, None
    else:
        seeds, case_seeds = (1, 2), CASE_SEEDS
    setup = test_setup(args.test, args.count)
    predict = DemPredictor(store=args.store, workers=args.workers, progress=True)
    model = standard_model(setup, seeds=seeds, **STANDARD_MODEL)
    t0 = time.perf_counter()
    results = []
    cases = standard_cases(setup, seeds=seeds, case_seeds=case_seeds, **STANDARD_TRUTH)
    if not args.no_user:
        register_liquid_bridge()
        cases.append(HiddenCase("user liquid bridge", standard_truth(
            setup, seeds=seeds, friction=STANDARD_TRUTH["friction"], lookup={"humidity": {
                "humid": {"effects.bench_liquid_bridge.pull_off": 4e-6}, "dry": {}}}),
            "unexplained"))
    order = ["base_friction", "rolling_resistance", "cohesion", "no hidden effect",
             "user liquid bridge"]
    cases.sort(key=lambda c: order.index(c.name) if c.name in order else len(order))
    if args.cases:
        keep = set(args.cases.split(","))
        cases = [c for c in cases if c.name in keep]
    in_process = DemPredictor(store=args.store, workers=1, progress=False)
    design = standard_design() if args.rows == "all" else disk_rows()
    costs = []
    for case in cases:
        t = time.perf_counter()
        n0 = (predict.runs_new + in_process.runs_new, predict.runs_cached
              + in_process.runs_cached)
        r = run_hidden(predict, model, design, case, noise_deg=args.noise,
                       noise_seed=11, after_iter=args.after_iter, truth_predict=in_process
                       if case.hidden == "unexplained" else None)
        results.append(r)
        costs.append((time.perf_counter() - t,
                      predict.runs_new + in_process.runs_new - n0[0],
                      predict.runs_cached + in_process.runs_cached - n0[1]))
        print(r.line(), f"[{costs[-1][0]:.0f} s, runs new {costs[-1][1]}, reused "
              f"{costs[-1][2]}]", flush=True)
    print(f"\n{'case':<22s} {'verdict':<18s} {'first':<20s} {'strength fit / truth':<28s}"
          f" {'RMSE before':>11s} {'after':>6s} {'seed sd':>7s} {'wall s':>7s} "
          f"{'new':>5s} {'reused':>6s}")
    for r, (w, new, old) in zip(results, costs, strict=True):
        st = ("-" if r.truth_value is None
              else f"{_v(r.strength_fitted)} / {_v(r.truth_value)}")
        after = "-" if r.rmse_after is None else f"{r.rmse_after:.2f}"
        sd = "-" if r.model_sd_deg is None else f"{r.model_sd_deg:.2f}"
        first = r.ranking[0] if r.ranking else "-"
        print(f"{r.case:<22s} {r.verdict:<18s} {first:<20s} {st:<28s}"
              f" {r.rmse_before:11.2f} {after:>6s} {sd:>7s} {w:7.0f} {new:5d} {old:6d}"
              f"  {'ok' if r.passed else 'FAIL'}")
    per = "".join(f", {k} {v}" for k, v in (case_seeds or {}).items())
    grains = setup.get("particle_count") or "the preset's"
    print(f"\ntest {args.test}; rows {args.rows}; noise {args.noise} deg; seeds {seeds}{per}; "
          f"{grains} grains; runs new {predict.runs_new + in_process.runs_new}, reused "
          f"{predict.runs_cached + in_process.runs_cached}; "
          f"wall {time.perf_counter() - t0:.0f} s")
    print("rerun: python benchmarks/diagnose_hidden.py " + " ".join(argv or sys.argv[1:]))
    if args.write_sample:
        write_sample(Path(args.write_sample), predict, setup, seeds, args.noise)
    return 0 if all(r.passed for r in results) else 1


def test_setup(test: str, count: int | None) -> dict:
    """The virtual test's setup: the standard drum (150 grains unless ``count``), or the
    standard funnel pour of :data:`labkit.validation.hidden.FUNNEL_SETUP` (its preset's
    grain count unless ``count``)."""
    if test == "drum":
        return {**DRUM_SETUP, "particle_count": 150 if count is None else count}
    return dict(FUNNEL_SETUP) if count is None else {**FUNNEL_SETUP, "particle_count": count}


def sample_main(argv=None):
    """Only write the shipped sample (``--sample-only DIR``)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--sample-only", required=True)
    ap.add_argument("--count", type=int, default=150)
    ap.add_argument("--store", default="out/bench_hidden/runs.sqlite")
    args = ap.parse_args(argv)
    setup = test_setup("drum", args.count)
    predict = DemPredictor(store=args.store, workers=2, progress=True)
    write_sample(Path(args.sample_only), predict, setup, (1, 2), 0.5)
    return 0


def register_liquid_bridge():
    """A user-written effect outside the candidates (registered only here): a constant
    grain-grain pull-off force while in contact, switched on for humid tests."""
    import numpy as np
    from numba import njit

    import dem
    from dem.effects import Effect

    if "bench_liquid_bridge" in dem.available_effects():
        return

    @njit(cache=False)
    def bridge(p, h, k, hb, ov, nx, ny, vn, vt, wi, wj, ri, rj, reff, meff,
               m_i, I_i, m_j, I_j, kn, fn, fs, mu, dt, is_wall):
        if is_wall == 1:
            return 0.0, 0.0, 0.0, 0.0
        return -p[0], 0.0, 0.0, 0.0

    @dem.register_effect
    class LiquidBridge(Effect):
        name = "bench_liquid_bridge"
        doc = "constant grain-grain pull-off pull_off (N) while in contact (benchmark)"
        kind = "contact"
        kernel = bridge
        defaults = {"pull_off": None}

        def pack(self, sim):
            return np.array([float(self.params["pull_off"])])


def _v(x):
    if isinstance(x, dict):
        return ",".join(f"{k}={v:.3g}" for k, v in x.items())
    return f"{x:.3g}"


def write_sample(out: Path, predict, setup, seeds, noise):
    """The shipped example: its truth (one effect the model lacks) stays here."""
    seeds = seeds[:2]
    truth = standard_truth(setup, seeds=seeds, friction=0.55, lookup={"base_material": {
        "glass": {"base_friction": 0.2}, "rubber": {}}})
    design = standard_design()
    meas = synthesize(predict, truth, design, noise_deg=noise, seed=2026)
    write_csv(out / "design.csv", design)
    write_csv(out / "measurements.csv", meas)
    write_model(standard_model(setup, seeds=seeds, **STANDARD_MODEL), out / "model.toml")
    print(f"wrote {out}/design.csv, measurements.csv, model.toml")


if __name__ == "__main__":
    sys.exit(sample_main() if "--sample-only" in sys.argv else main())
