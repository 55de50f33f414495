"""Accuracy of ``labkit.shape`` on synthetic photos of analytic grains (rounded rectangles,
triangles, hexagons, stadiums, discs and random convex grains with rounded corners),
against the issue's targets.

    PYTHONPATH=. python benchmarks/shape_accuracy.py [--photos 20] [--seed 500]

Prints, per inscribed radius (30, 70, 120 px): mean |R error|, R bias, worst |R error| for
R >= 0.2, mean |S error|, worst |S error|, by grain kind; then the change of R and S under
rotation (6 angles) for a rounded rectangle, hexagon and triangle at 72 px.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def run(rin, photos, seed):
    from labkit.shape.measure import measure_image
    from labkit.shape.synth import random_photo

    shape = (1000, 1400) if rin <= 80 else (int(rin * 13), int(rin * 18))
    if rin <= 35:
        shape = (520, 720)
    rows, t_meas = [], 0.0
    for i in range(photos):
        p = random_photo(seed + i, inscribed_px=rin, shape=shape, dark_on_light=i % 2 == 0,
                         bit_depth=16 if i % 5 == 3 else 8, color=i % 7 == 4)
        t0 = time.perf_counter()
        res = measure_image(p.image, 10.0)
        t_meas += time.perf_counter() - t0
        for t in p.truth:
            g = min(res.grains, key=lambda g: (g.centroid_x_px - t["x_px"]) ** 2
                    + (g.centroid_y_px - t["y_px"]) ** 2)
            rows.append((t["kind"], t["roundness"], g.roundness - t["roundness"],
                         g.sphericity - t["sphericity"]))
    return rows, t_meas


def report(rin, rows, t_meas):
    kinds = np.array([r[0] for r in rows])
    R0 = np.array([r[1] for r in rows])
    eR = np.array([r[2] for r in rows])
    eS = np.array([r[3] for r in rows])
    big = R0 >= 0.2
    print(f"r_in {rin:5.0f} px, {len(rows)} grains, {t_meas / len(rows) * 1000:.0f} ms/grain "
          f"(segmentation included): R mean|err| {np.abs(eR).mean():.4f}  bias "
          f"{eR.mean():+.4f}  worst(R>=0.2) {np.abs(eR[big]).max():.4f} | S mean|err| "
          f"{np.abs(eS).mean():.4f}  bias {eS.mean():+.4f}  worst {np.abs(eS).max():.4f}")
    for k in sorted(set(kinds)):
        m = kinds == k
        print(f"    {k:18s} n {m.sum():3d}  R mean|err| {np.abs(eR[m]).mean():.4f} bias "
              f"{eR[m].mean():+.4f} worst {np.abs(eR[m]).max():.4f} | S mean|err| "
              f"{np.abs(eS[m]).mean():.4f}")


def rotation():
    from labkit.shape.measure import measure_image
    from labkit.shape.synth import render_photo, rounded_ngon, rounded_rectangle

    for name, g in (("rounded rectangle 1.6:1, R 0.3", rounded_rectangle(1.6, 1.0, 0.3)),
                    ("rounded hexagon R 0.25", rounded_ngon(6, 1.0, 0.25)),
                    ("rounded triangle R 0.4", rounded_ngon(3, 1.0, 0.4))):
        R, S = [], []
        for k, ang in enumerate(np.radians([0, 13, 31, 45, 62, 87])):
            p = render_photo([g.scaled(72.0)], [(230.4, 221.7)], (460, 460), angles=[ang],
                             seed=40 + k)
            m = measure_image(p.image, 10.0).grains[0]
            R.append(m.roundness)
            S.append(m.sphericity)
        print(f"rotation, {name}: R {min(R):.4f}-{max(R):.4f} (change {max(R) - min(R):.4f}), "
              f"S change {max(S) - min(S):.4f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--photos", type=int, default=20)
    ap.add_argument("--seed", type=int, default=500)
    args = ap.parse_args()
    print("targets (issue 3): r_in >= 70 px: R mean|err| <= 0.03, |bias| <= 0.02, worst <= "
          "0.10 (R >= 0.2), S mean|err| <= 0.004, rotation <= 0.02; 30 px: R <= 0.06, "
          "S <= 0.015")
    for rin in (30.0, 70.0, 120.0):
        n = args.photos if rin < 100 else max(args.photos // 4, 2)
        report(rin, *run(rin, n, args.seed + int(rin) * 100))
    rotation()
    print(f"rerun: PYTHONPATH=. python benchmarks/shape_accuracy.py --photos {args.photos} "
          f"--seed {args.seed}")


if __name__ == "__main__":
    main()
