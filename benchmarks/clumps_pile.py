"""A DEM pile made of a labkit clump library: the virtual angle-of-repose test
(labkit.simulate.run_repose, ``quick`` preset) poured with automatic clumps of a Sile-shaped
grain (R = 0.46, S = 0.65, thesis Table 4.2) at N balls per clump, beside the thesis's own
4-ball Sile clump (Table 7.1).

Prints, per clump set: the clump's fidelity (IoU, R, S), the pile's angle (mean, left,
right), grains in the pile, steps, simulated and wall time; writes a PNG per pile.

Run:  python benchmarks/clumps_pile.py [--balls 2 4 8] [--friction 0.5] [--out out/clumps_pile]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.clumps import build_chart_cell, write_library  # noqa: E402
from labkit.simulate import ReposeConfig, run_repose  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--balls", type=int, nargs="+", default=[4], help="balls per clump")
    ap.add_argument("--friction", type=float, default=0.5, help="grain-grain friction")
    ap.add_argument("--seed", type=int, default=0, help="seed of the pour")
    ap.add_argument("--out", default="out/clumps_pile", help="folder for libraries and PNGs")
    ap.add_argument("--thesis", action="store_true", help="also pour the thesis's 4-ball clump")
    args = ap.parse_args(argv)
    out = Path(args.out)
    runs = []
    for n in args.balls:
        res = build_chart_cell(0.46, 0.65, n_balls=n, sample="Sile", curve_ns=())
        path = write_library(out / f"sile_{n}.json", {"Sile": res.templates},
                             generator={"by": "benchmarks/clumps_pile.py", "balls": n})
        runs.append((f"labkit N={n}", res.templates[0].fidelity,
                     ReposeConfig(sand="Sile", clump_library=str(path), balls_per_clump=n,
                                  friction=args.friction, preset="quick")))
    if args.thesis:
        runs.append(("thesis Table 7.1", {}, ReposeConfig(sand="Sile", balls_per_clump=4,
                                                          friction=args.friction,
                                                          preset="quick")))
    print(f"{'clumps':<18} {'IoU':>6} {'R':>5} {'S':>5} {'angle':>6} {'left':>6} {'right':>6} "
          f"{'grains':>6} {'steps':>8} {'sim s':>6} {'wall s':>7}")
    for label, fid, cfg in runs:
        safe = label.replace(" ", "_").replace("=", "").replace(".", "")
        run = run_repose(cfg, seed=args.seed, png_path=out / f"pile_{safe}.png")
        iou = fid.get("iou")
        print(f"{label:<18} {'' if iou is None else f'{iou:.3f}':>6} "
              f"{fid.get('roundness', float('nan')):>5.2f} "
              f"{fid.get('sphericity', float('nan')):>5.2f} {run.mean_deg:>6.1f} "
              f"{run.left_deg:>6.1f} {run.right_deg:>6.1f} {run.particles:>6d} {run.steps:>8d} "
              f"{run.simulated_s:>6.2f} {run.wall_s:>7.1f}")
        for w in run.warnings:
            print(f"  warning: {w}")
    print(f"piles in {out}/")
    print("rerun: python benchmarks/clumps_pile.py " + " ".join(sys.argv[1:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
