"""Accuracy of the angle of repose from synthetic pile photos and from model piles.

Photos: ``N`` fresh photos from :func:`labkit.repose.synth.pile_photo` with left angle
uniform in 20-45 deg and the right flank within +-2 deg of it (clipped to 20-45), the five
sand colours in turn, tilt uniform in +-2 deg; each is measured by
:func:`labkit.repose.pipeline.measure_photo` and compared with the drawn angles. Model piles:
disks along known straight flanks (:func:`labkit.repose.synth.model_pile_along_flanks`) with
strays, measured by :func:`labkit.repose.measure_model_pile`.

Rerun:  PYTHONPATH=. python benchmarks/repose_accuracy.py [N_PHOTOS] [FIRST_SEED]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from labkit.repose import measure_model_pile
from labkit.repose.pipeline import measure_photo
from labkit.repose.synth import SAND_RGB, model_pile_along_flanks, pile_photo


def photos(n: int, first_seed: int):
    sands = sorted(SAND_RGB)
    flank, mean, tilt, within2se, times, fails = [], [], [], [], [], []
    for s in range(first_seed, first_seed + n):
        g = np.random.default_rng(s)
        left = 20.0 + 25.0 * g.random()
        right = float(np.clip(left + g.uniform(-2.0, 2.0), 20.0, 45.0))
        img, t = pile_photo(left, right, sand=sands[s % len(sands)], seed=s)
        t0 = time.perf_counter()
        try:
            m = measure_photo(img, px_per_mm=t["px_per_mm"])
        except Exception as exc:  # noqa: BLE001 - a benchmark counts every failure
            fails.append((s, str(exc)))
            continue
        times.append(time.perf_counter() - t0)
        r = m.result
        el, er = r.left_deg - left, r.right_deg - right
        flank += [el, er]
        within2se += [abs(el) <= 2 * r.left_se_deg, abs(er) <= 2 * r.right_se_deg]
        mean.append(r.mean_deg - t["mean_deg"])
        tilt.append(m.baseline.tilt_deg - t["tilt_deg"])
    return (np.abs(flank), np.abs(mean), np.abs(tilt), np.array(within2se), np.array(times),
            fails)


def models(n: int, first_seed: int):
    errs, times = [], []
    for s in range(first_seed, first_seed + n):
        g = np.random.default_rng(s)
        left, right = 20.0 + 25.0 * g.random(), 20.0 + 25.0 * g.random()
        x, y, r = model_pile_along_flanks(left, right, height=0.05, radius=1e-3,
                                          n_strays=int(g.integers(0, 8)), seed=s)
        t0 = time.perf_counter()
        res = measure_model_pile(x, y, r)
        times.append(time.perf_counter() - t0)
        errs += [res.left_deg - left, res.right_deg - right]
    return np.abs(errs), np.array(times)


def main(argv):
    n = int(argv[1]) if len(argv) > 1 else 100
    first = int(argv[2]) if len(argv) > 2 else 0
    fl, me, ti, cov, tm, fails = photos(n, first)
    print(f"photos: {n} generated (seeds {first}-{first + n - 1}), {len(fails)} failed")
    for s, msg in fails:
        print(f"  seed {s}: {msg}")
    print(f"  per-flank |error| deg: mean {fl.mean():.3f}, median {np.median(fl):.3f}, "
          f"95th pct {np.percentile(fl, 95):.3f}, max {fl.max():.3f}  (targets 0.3 / 0.8)")
    print(f"  mean-angle |error| deg: mean {me.mean():.3f}, max {me.max():.3f}")
    print(f"  tilt |error| deg: mean {ti.mean():.3f}, max {ti.max():.3f}")
    print(f"  flank errors within 2 reported SE: {cov.mean():.1%}")
    print(f"  measure time per photo: median {np.median(tm):.3f} s (1200x800 px)")
    me_m, tm_m = models(n, first)
    print(f"model piles: {n} (left, right uniform 20-45 deg, 0-7 strays)")
    print(f"  per-flank |error| deg: mean {me_m.mean():.3f}, max {me_m.max():.3f} "
          f"(target 0.5)")
    print(f"  measure time per pile: median {np.median(tm_m) * 1e3:.1f} ms")
    print(f"rerun: PYTHONPATH=. python benchmarks/repose_accuracy.py {n} {first}")


if __name__ == "__main__":
    main(sys.argv)
