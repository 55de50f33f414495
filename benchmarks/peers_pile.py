"""Our engine on the peers' LAMMPS plain-disk pile pour, beside LAMMPS and PFC2D.

The pour of ``shared/peers/repose_lammps.in``: 2,000 disks, radius U(0.42, 1.19) mm, 2650 kg/m^3,
Hertz-Mindlin E = 1e7 Pa, nu = 0.3, restitution 0.5, tangential damping 1.0, dt = 3.5e-6 s,
inserted 27 at a time into a 9 mm wide region 200-250 mm above a 600 mm floor at 2 m/s; four
cases: mu 0.6 / 0.9, without and with rolling resistance (mu_r 0.1). Each pile is measured
twice: with ``labkit.repose.measure_model_pile`` (our photo method) and with the peers'
``analyze_pile.py`` method (2 mm bins, crown at 90 %, flanks in 25-75 % of the height), so the
comparison with LAMMPS uses the same reading.

Run (about 10-30 min on the shared 2-core machine; cases run two at a time)::

    python benchmarks/peers_pile.py [--particles 2000] [--workers 2] [--out out/bench_peers]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.simulate import ReposeConfig, run_many  # noqa: E402

#: LAMMPS (peers' README, one seed each) and PFC2D (thesis Section 7.1), mean angle, deg.
LAMMPS = {(0.6, 0.0): 15.2, (0.9, 0.0): 18.5, (0.6, 0.1): 23.2, (0.9, 0.1): 22.7}
LAMMPS_WALL_S = {(0.6, 0.0): 90, (0.9, 0.0): 127, (0.6, 0.1): 117, (0.9, 0.1): 157}
PFC2D = {(0.6, 0.0): 18.0, (0.9, 0.0): 25.0}


def peers_angle(x, y, r, binw=2.0e-3, lo=0.25, hi=0.75):
    """``shared/peers/analyze_pile.py``'s reading, on arrays (m): (left, right, mean) deg."""
    keep = (y - r) < 0.15
    x, y, r = x[keep], y[keep], r[keep]
    k = np.floor(x / binw).astype(int)
    top = {}
    for kk, v in zip(k, y + r, strict=True):
        top[kk] = max(top.get(kk, 0.0), v)
    h = max(top.values())
    crown = [kk for kk, v in top.items() if v >= 0.9 * h]
    kl, kr = min(crown), max(crown)

    def fit(pts):
        if len(pts) <= 2:
            return math.nan
        p = np.array(pts)
        slope = np.polyfit(p[:, 0], p[:, 1], 1)[0]
        return math.degrees(math.atan(abs(slope)))

    left = [((kk + 0.5) * binw, v) for kk, v in top.items() if kk < kl and lo * h <= v <= hi * h]
    right = [((kk + 0.5) * binw, v) for kk, v in top.items() if kk > kr and lo * h <= v <= hi * h]
    a, b = fit(left), fit(right)
    return a, b, 0.5 * (a + b)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=2000, help="disks (default 2000)")
    ap.add_argument("--workers", type=int, default=2, help="cases run at once (default 2)")
    ap.add_argument("--settle", type=float, default=1e-6,
                    help="stop at KE < this fraction of the PE released (default 1e-6, about "
                         "LAMMPS's 1e-11 J per disk)")
    ap.add_argument("--max-settle-s", type=float, default=1.05,
                    help="most simulated seconds after the last insertion (default 1.05 = "
                         "LAMMPS's 300,000-step settle cap)")
    ap.add_argument("--out", default="out/bench_peers", help="output folder")
    args = ap.parse_args(argv)
    base = ReposeConfig(
        sand="peers", geometry="peers", shape="balls", grading="custom",
        gradation=((0.84, 2.38, 1.0),), density_kg_m3=2650.0, preset="paper",
        particle_count=args.particles, drop_height_mm=200.0, settle_ke_fraction=args.settle,
        max_simulated_s=args.max_settle_s,
        contact={"model": "hertz", "youngs_modulus_pa": 1e7, "poisson": 0.3,
                 "restitution": 0.5, "time_step_s": 3.5e-6, "local_damping": 0.0})
    cases = [(0.6, 0.0), (0.9, 0.0), (0.6, 0.1), (0.9, 0.1)]
    configs = []
    for mu, mur in cases:
        c = base.with_params({"friction": mu})
        if mur:
            c = c.with_params({"effects.rolling_resistance.mu_r": mur})
        configs.append(c)
    out = Path(args.out)
    t0 = time.perf_counter()
    runs = run_many(configs, [0], store=out / "runs.sqlite", workers=args.workers,
                    log_dir=out / "logs")
    wall = time.perf_counter() - t0
    rows = []
    print(f"{'case':<28}{'ours deg':>9}{'ours/peers-reading':>20}{'LAMMPS':>8}{'PFC2D':>7}"
          f"{'wall s':>8}{'steps':>9}{'sim s':>7}{'lost':>6}")
    for (mu, mur), r in zip(cases, runs, strict=True):
        pl, pr, pm = (peers_angle(r.x_m, r.y_m, r.r_m) if r.x_m is not None
                      else (math.nan,) * 3)
        name = f"mu {mu}, " + (f"rolling {mur}" if mur else "no rolling")
        print(f"{name:<28}{r.mean_deg:>9.1f}{pm:>14.1f} ({pl:.1f}/{pr:.1f})"
              f"{LAMMPS[(mu, mur)]:>8.1f}{PFC2D.get((mu, mur), math.nan):>7.1f}"
              f"{r.wall_s:>8.0f}{r.steps:>9d}{r.simulated_s:>7.2f}{r.lost:>6d}")
        rows.append({"mu": mu, "mu_r": mur, "ours_deg": r.mean_deg, "ours_left_deg": r.left_deg,
                     "ours_right_deg": r.right_deg, "peers_reading_deg": pm,
                     "peers_reading_left_right": [pl, pr], "lammps_deg": LAMMPS[(mu, mur)],
                     "lammps_wall_s": LAMMPS_WALL_S[(mu, mur)],
                     "pfc2d_deg": PFC2D.get((mu, mur)), "wall_s": r.wall_s, "steps": r.steps,
                     "simulated_s": r.simulated_s, "steps_per_s": r.steps_per_s,
                     "disk_steps_per_s": r.steps_per_s * r.disks, "lost": r.lost,
                     "settled": r.settled, "cached": r.cached, "warnings": list(r.warnings)})
    out.mkdir(parents=True, exist_ok=True)
    (out / "peers_pile.json").write_text(json.dumps({"rows": rows, "wall_s": wall}, indent=2))
    print(f"total wall {wall:.0f} s ({args.workers} at a time); rerun: python "
          f"benchmarks/peers_pile.py --particles {args.particles} --workers {args.workers}")


if __name__ == "__main__":
    main()
