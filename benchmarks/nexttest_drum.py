"""The next test to run, on the DEM (issue 18): a drum design in which grain shape and
sieve range move together, a hidden rolling resistance, the tests ``propose_tests``
proposes, and the diagnosis with those rows added.

The design (8 rows): disks always in the coarse class (No.16-No.40), two-ball clumps
always in the fine one (No.30-No.50), glass and rubber plates alternating. Rolling
resistance acts most on the round disks, cohesion most on the fine grains, so on this
design the two candidates draw the same pattern (disks' rows against clumps' rows). The
truth is grain friction 0.5 with rolling resistance 0.2 (``hidden.STANDARD_TRUTH``); the
measurements are synthesised at 0.5 deg noise. The benchmark then runs, on the drum of the
standard check (``hidden.DRUM_SETUP``):

1. ``validate`` on the 8 rows (calibration, diagnosis), and the pairs to separate;
2. ``propose_tests`` (every unmeasured combination of the levels the model reads);
3. the two best proposals measured from the same truth (noise seed 4) and ``validate``
   again on the 10 rows.

It reports the verdict, the ranking and the confusable pairs before and after, the
proposals with their expected evidence, and the wall time and runs.

    python benchmarks/nexttest_drum.py [--workers 1] [--store out/bench_nexttest/runs.sqlite]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.validation.engine import DemPredictor  # noqa: E402
from labkit.validation.hidden import (  # noqa: E402
    D50_MM,
    DRUM_SETUP,
    STANDARD_MODEL,
    STANDARD_TRUTH,
    standard_model,
    standard_truth,
)
from labkit.validation.measurements import MeasurementTable  # noqa: E402
from labkit.validation.nexttest import pairs_to_separate, propose_tests  # noqa: E402
from labkit.validation.synth import synthesize  # noqa: E402
from labkit.validation.workflow import validate  # noqa: E402

COARSE, FINE = "No.16-No.40", "No.30-No.50"


def confounded_design() -> pd.DataFrame:
    """8 drum tests: disks with the coarse class, two-ball clumps with the fine one."""
    rows = []
    for i in range(8):
        bpc, sieve = (1, COARSE) if i % 2 == 0 else (2, FINE)
        rows.append({"test_id": f"C{i + 1}", "balls_per_clump": bpc,
                     "base_material": "glass" if (i // 2) % 2 == 0 else "rubber",
                     "sieve_range": sieve, "d50_mm": D50_MM[sieve],
                     "humidity": "dry"})
    return pd.DataFrame(rows)


def _summary(label, res):
    d = res.diagnosis
    pairs = pairs_to_separate(d)
    print(f"{label}: verdict {d.verdict!r}, best {d.best}, ranking "
          f"{[c.name for c in d.ranking]}, confusable pairs {pairs}; RMSE "
          f"{res.metrics['rmse_deg']:.2f} deg", flush=True)
    return pairs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--store", default="out/bench_nexttest/runs.sqlite")
    ap.add_argument("--seeds", default="1,2", help="DEM seeds per row (comma list)")
    ap.add_argument("--noise", type=float, default=0.5, help="measurement noise, deg")
    ap.add_argument("--truth", choices=["rolling_resistance", "cohesion"],
                    default="rolling_resistance", help="the hidden effect")
    args = ap.parse_args(argv)
    seeds = tuple(int(s) for s in args.seeds.split(","))
    Path(args.store).parent.mkdir(parents=True, exist_ok=True)
    predict = DemPredictor(store=args.store, workers=args.workers, progress=True)
    setup = dict(DRUM_SETUP)
    model = standard_model(setup, seeds=seeds, **STANDARD_MODEL)
    effects = ({"rolling_resistance": {"mu_r": STANDARD_TRUTH["rolling"]}}
               if args.truth == "rolling_resistance"
               else {"cohesion": {"surface_energy": STANDARD_TRUTH["cohesion"]}})
    truth = standard_truth(setup, seeds=seeds, friction=STANDARD_TRUTH["friction"],
                           effects=effects)
    print(f"truth: friction {STANDARD_TRUTH['friction']}, {effects}")
    t0 = time.perf_counter()
    design = confounded_design()
    meas = synthesize(predict, truth, design, noise_deg=args.noise, seed=3)
    res = validate(predict, model, MeasurementTable.from_frame(meas))
    pairs = _summary("8 confounded rows", res)
    t1 = time.perf_counter()
    props = propose_tests(predict, model, MeasurementTable.from_frame(meas),
                          res.calibration, res.diagnosis, n_best=2)
    for p in props:
        print("  " + p.line())
    t2 = time.perf_counter()
    if not props:
        print("nothing proposed (no confusable pair)")
    else:
        base = design.iloc[0].to_dict()
        new = []
        for k, p in enumerate(props):
            row = {**base, **p.conditions, "test_id": f"N{k + 1}"}
            if "sieve_range" in p.conditions:
                row["d50_mm"] = D50_MM[p.conditions["sieve_range"]]
            new.append(row)
        new = pd.DataFrame(new).drop_duplicates(subset=list(props[0].conditions))
        more = pd.concat([meas, synthesize(predict, truth, new, noise_deg=args.noise,
                                           seed=4)], ignore_index=True)
        res2 = validate(predict, model, MeasurementTable.from_frame(more))
        pairs2 = _summary(f"{len(more)} rows (proposed rows added)", res2)
        sep = [pr for pr in pairs if pr in pairs2 or pr[::-1] in pairs2]
        print(f"pairs still confusable after adding the proposed rows: {sep or 'none'}")
    t3 = time.perf_counter()
    print(f"\nwall: first diagnosis {t1 - t0:.0f} s, proposals {t2 - t1:.0f} s, second "
          f"diagnosis {t3 - t2:.0f} s, total {t3 - t0:.0f} s; runs new {predict.runs_new}, "
          f"reused {predict.runs_cached}; substitutions {len(predict.substitutions)}")
    print("rerun: python benchmarks/nexttest_drum.py " + " ".join(argv or sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
