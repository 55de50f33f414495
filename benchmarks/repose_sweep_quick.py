"""The Table 7.2 sweep (5 sands x 5 frictions, uniform grading) in the quick preset: wall time on
this machine, and the table beside PFC2D.

The quick preset is not the paper's test (200 grains, 20 mm drop, soft contacts, local damping
0.2; see ``labkit.simulate.config``), so the angles show the trends, not the thesis's values.

Run::

    python benchmarks/repose_sweep_quick.py [--seeds 1] [--workers 2] [--out out/bench_quick]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.simulate import SANDS, ReposeConfig, grid, run_sweep  # noqa: E402
from labkit.simulate.sweep import thesis_table  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1, help="seeds per configuration")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--out", default="out/bench_quick", help="output folder")
    args = ap.parse_args(argv)
    cfgs = grid(ReposeConfig(preset="quick"), sands=SANDS, gradings=["uniform"],
                frictions=[0.5, 0.6, 0.7, 0.8, 0.9])
    t0 = time.perf_counter()
    runs, summary, paths = run_sweep(cfgs, args.seeds, args.out, workers=args.workers)
    wall = time.perf_counter() - t0
    run_wall = np.array([r.wall_s for r in runs])
    sps = np.array([r.steps_per_s * r.disks for r in runs])
    t = thesis_table(summary, "uniform")
    cols = ["friction"] + [c for c in t.columns if c.endswith(("_ours_deg", "_pfc2d_deg"))]
    print(t[cols].to_string(index=False))
    slope = np.polyfit(summary["friction"], summary["mean_deg"], 1)[0]
    doc = {"runs": len(runs), "computed": int(sum(not r.cached for r in runs)),
           "wall_s": wall, "run_wall_s_median": float(np.median(run_wall)),
           "run_wall_s_max": float(run_wall.max()),
           "steps_median": float(np.median([r.steps for r in runs])),
           "simulated_s_median": float(np.median([r.simulated_s for r in runs])),
           "settle_s_median": float(np.median([r.settle_s for r in runs])),
           "disk_steps_per_s_median": float(np.median(sps)),
           "slope_deg_per_unit_friction": float(slope),
           "mean_abs_diff_vs_pfc2d_deg": float(np.nanmean(np.abs(summary["diff_deg"])))}
    print(json.dumps(doc, indent=2))
    Path(args.out, "bench_quick.json").write_text(json.dumps(doc, indent=2))
    print(f"rerun: python benchmarks/repose_sweep_quick.py --seeds {args.seeds} "
          f"--workers {args.workers} --out {args.out}  (a rerun reuses {args.out}/runs.sqlite;"
          " delete it to time again)")


if __name__ == "__main__":
    main()
