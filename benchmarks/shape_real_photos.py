"""Grain shape on harsh photos (issue 17): synthetic photos with rough rims, texture with
highlights, a background gradient and translucent grains (analytic truth), and a real
photograph that ships with scikit-image (``skimage.data.coins()``: 24 round coins, front
lit, uneven light), at native size and upscaled 3x.

    PYTHONPATH=. taskset -c 1 python benchmarks/shape_real_photos.py [--photos 4] [--seed 1700]

Synthetic: ``--photos`` photos of 6 grains each per condition, 70 px inscribed radius,
1000 x 1400 px, dark on light and light on dark alternating. A grain is *found whole* when
a measured grain's centroid lies within 0.3 r_in of the truth's and its inscribed radius
within 10 % of the truth's. R truth is the smooth grain's (roughness is not roundness),
S truth the rendered (roughened) outline's.

Coins: the reference (where the 24 coins are, how big) comes from an independent method,
scikit-image's Hough circle transform on Canny edges; a coin is found whole when one
grain's centroid lies within 0.3 of its radius from the Hough centre and the grain's
equivalent radius is within 15 % of the Hough radius. A coin's outline is close to a
circle, so R should read near 0.9-1.0, and the same photo at 2x and 3x should agree, on
the mean and coin by coin (each coin is matched to its Hough circle at every size). The clean
masks (what R reads when segmentation is not to blame) are the masks of the found coins
by the method of scikit-image's coins tutorial (:func:`labkit.shape.reference.coin_masks`),
measured as binary masks at 1x and as (bilinear) coverage masks at 3x.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CONDITIONS = {
    "clean": {},
    "rough rim 1 px RMS": {"rim_roughness": 1.0},
    "texture + highlights": {"texture": 0.2, "highlights": 8},
    "background gradient": {"background_ramp": 0.4},
    "translucent": {"translucent": 0.7},
}


def synthetic(cond, photos, seed, rin=70.0):
    from labkit.shape.measure import measure_image
    from labkit.shape.synth import random_photo

    rows, n_truth, t_meas, n_meas, warn = [], 0, 0.0, 0, 0
    for i in range(photos):
        p = random_photo(seed + i, inscribed_px=rin, shape=(1000, 1400),
                         dark_on_light=i % 2 == 0, **CONDITIONS[cond])
        t0 = time.perf_counter()
        res = measure_image(p.image, 10.0)
        t_meas += time.perf_counter() - t0
        n_meas += len(res.grains)
        warn += bool(getattr(res, "warnings", ()))
        for t in p.truth:
            n_truth += 1
            r_t = t["inscribed_radius_px"]
            best = None
            for g in res.grains:
                d = np.hypot(g.centroid_x_px - t["x_px"], g.centroid_y_px - t["y_px"])
                if d < 0.3 * r_t and abs(g.inscribed_radius_mm * 10 - r_t) < 0.1 * r_t:
                    best = g
            if best is None:
                continue
            rows.append((t["roundness"], best.roundness - t["roundness"],
                         best.sphericity - t["sphericity"], getattr(best, "quality", "")))
    return rows, n_truth, t_meas, n_meas, warn


def coins_reference(img):
    """Centres (x, y) and radii (px) of the coins by a Hough circle transform."""
    from skimage.feature import canny
    from skimage.transform import hough_circle, hough_circle_peaks

    edges = canny(img, sigma=2.0, low_threshold=10, high_threshold=40)
    radii = np.arange(14, 36)
    acc = hough_circle(edges, radii)
    _, cx, cy, rr = hough_circle_peaks(acc, radii, min_xdistance=25, min_ydistance=25,
                                       total_num_peaks=24)
    return np.column_stack([cx, cy, rr]).astype(float)


def coins(factor, ref):
    import cv2
    from skimage import data

    from labkit.shape.measure import measure_image

    img = data.coins()
    if factor != 1:
        img = cv2.resize(img, None, fx=factor, fy=factor, interpolation=cv2.INTER_CUBIC)
    t0 = time.perf_counter()
    res = measure_image(img, 2.5 * factor)
    dt = time.perf_counter() - t0
    whole, index = [], []
    for i, (x, y, r) in enumerate(ref):
        hits = [g for g in res.grains
                if np.hypot(g.centroid_x_px / factor - x, g.centroid_y_px / factor - y) < 0.3 * r]
        ok = [g for g in hits
              if abs(g.equivalent_diameter_mm * 2.5 / 2 - r) < 0.15 * r]
        if len(hits) == 1 and ok:
            whole.append(ok[0])
            index.append(i)
    return res, whole, dt, index


def clean_masks():
    """R of each clean coin mask at native size (binary) and 3x (bilinear coverage)."""
    import cv2

    from labkit.shape.measure import measure_mask
    from labkit.shape.reference import coin_masks

    out = {1: [], 3: []}
    for m in coin_masks():
        for factor in (1, 3):
            mm = m if factor == 1 else cv2.resize(m.astype(np.float32), None, fx=factor,
                                                  fy=factor, interpolation=cv2.INTER_LINEAR)
            res = measure_mask(mm, 2.5 * factor)
            out[factor].append(res[0].roundness if len(res) == 1 else np.nan)
    return {k: np.array(v) for k, v in out.items()}


#: Sands without a sand hue for the pile photos (RGB): the issue's grey, and a white and
#: a black sand as further checks of the colour-free segmentation.
COLOURLESS_SANDS = {"Grey": (150, 150, 150), "White": (215, 215, 210),
                    "Black": (70, 68, 66)}


def colourless_piles(n, first_seed=500, sand="Grey"):
    """A colourless sand (:data:`COLOURLESS_SANDS`) on the pile renderer's cluttered wall:
    how many of ``n`` photos are measured, and each one's largest flank error (deg)."""
    import labkit.repose.synth as rsynth
    from labkit.errors import InputError
    from labkit.repose.pipeline import measure_photo

    rsynth.SAND_RGB.setdefault(sand, COLOURLESS_SANDS[sand])
    errs, fails = [], []
    for s in range(first_seed, first_seed + n):
        g = np.random.default_rng(s)
        left = 20 + 25 * g.random()
        right = float(np.clip(left + g.uniform(-2, 2), 20, 45))
        img, _ = rsynth.pile_photo(left, right, sand=sand, seed=s)
        try:
            r = measure_photo(img, source=f"{sand.lower()}_{s}").result
        except InputError as exc:
            fails.append(f"seed {s}: {str(exc)[-90:]}")
            continue
        errs.append(max(abs(r.left_deg - left), abs(r.right_deg - right)))
    return errs, fails


def piles(args):
    """Print each --pile-sands sand's pile figures: measured, largest and mean flank error,
    and the seeds over 1 deg or not measured."""
    for sand in (args.pile_sands.split(",") if args.piles else ()):
        errs, fails = colourless_piles(args.piles, args.pile_seed, sand)
        print(f"{sand.lower()} sand piles on a cluttered wall (seeds {args.pile_seed}-"
              f"{args.pile_seed + args.piles - 1}): {len(errs)} of {args.piles} measured, "
              f"largest flank error {max(errs, default=float('nan')):.2f} deg, mean "
              f"{np.mean(errs) if errs else float('nan'):.2f}, over 1 deg "
              f"{sum(e > 1 for e in errs)}")
        measured = [s for s in range(args.pile_seed, args.pile_seed + args.piles)
                    if not any(f.startswith(f"seed {s}:") for f in fails)]
        over = [f"{s} ({e:.2f})" for s, e in zip(measured, errs, strict=True) if e > 1]
        if over:
            print(f"    over 1 deg: {', '.join(over)}")
        for f in fails:
            print(f"    not measured: {f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--photos", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1700)
    ap.add_argument("--skip-synthetic", action="store_true")
    ap.add_argument("--piles", type=int, default=0,
                    help="also measure this many pile photos of each --pile-sands sand")
    ap.add_argument("--pile-seed", type=int, default=500, help="first pile photo's seed")
    ap.add_argument("--pile-sands", default="Grey",
                    help="comma list of " + ", ".join(COLOURLESS_SANDS))
    ap.add_argument("--piles-only", action="store_true",
                    help="measure only the pile photos (no coins, no synthetic grains)")
    args = ap.parse_args()
    if args.piles_only:
        piles(args)
        return
    from skimage import data

    ref = coins_reference(data.coins())
    print(f"coins: Hough reference finds {len(ref)} coins, radius "
          f"{ref[:, 2].min():.0f}-{ref[:, 2].max():.0f} px")
    Rs = {}
    for f in (1, 2, 3):
        res, whole, dt, index = coins(f, ref)
        R = np.array([g.roundness for g in whole])
        Rs[f] = dict(zip(index, R, strict=True))
        print(f"coins x{f}: {len(res.grains)} grains measured, {len(whole)} of {len(ref)} "
              f"coins found whole, R mean {R.mean():.3f} min {R.min():.3f}, S mean "
              f"{np.mean([g.sphericity for g in whole]):.3f}; specks {res.excluded_specks}; "
              f"warnings {list(getattr(res, 'warnings', ()))}; {dt:.2f} s")
    for f in (2, 3):
        # the same coin at two sizes (issue 17: "the same grain at 1x and 3x within 0.05")
        both = sorted(set(Rs[1]) & set(Rs[f]))
        d = np.array([abs(Rs[f][i] - Rs[1][i]) for i in both])
        print(f"coins x{f} against x1, coin by coin ({len(both)} found whole at both): "
              f"|R difference| mean {d.mean():.3f}, median {np.median(d):.3f}, max "
              f"{d.max():.3f}; within 0.05: {(d <= 0.05).sum()} of {len(both)}")
    cm = clean_masks()
    print(f"coins, clean masks of the same {len(cm[1])} coins: R mean x1 {cm[1].mean():.3f} "
          f"(min {cm[1].min():.3f}), x3 {cm[3].mean():.3f} (min {cm[3].min():.3f}); mean "
          f"|x3 - x1| {np.abs(cm[3] - cm[1]).mean():.3f}")
    if not args.skip_synthetic:
        for k, cond in enumerate(CONDITIONS):
            rows, n_truth, t_meas, n_meas, warn = synthetic(cond, args.photos,
                                                           args.seed + 100 * k)
            eR = np.array([r[1] for r in rows])
            eS = np.array([r[2] for r in rows])
            print(f"{cond:22s} found whole {len(rows):3d}/{n_truth:3d} (measured {n_meas}) | "
                  f"R mean|err| {np.abs(eR).mean():.4f} bias {eR.mean():+.4f} worst "
                  f"{np.abs(eR).max():.4f} | S mean|err| {np.abs(eS).mean():.4f} worst "
                  f"{np.abs(eS).max():.4f} | {t_meas / max(n_meas, 1) * 1000:.0f} ms/grain"
                  f" | photos with a warning {warn}/{args.photos}")
    piles(args)
    print(f"rerun: PYTHONPATH=. taskset -c 1 python benchmarks/shape_real_photos.py "
          f"--photos {args.photos} --seed {args.seed}"
          + (f" --piles {args.piles} --pile-seed {args.pile_seed} --pile-sands "
             f"{args.pile_sands}" if args.piles else ""))


if __name__ == "__main__":
    main()
