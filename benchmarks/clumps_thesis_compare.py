"""The thesis's hand-made 4-ball clumps against automatic clumps, shape compared with shape.

For each sand (thesis Table 7.1 clumps, Table 4.2 No.16-No.40 means):

* the thesis clump's silhouette R and S, measured by the photo code, against the sand's
  measured mean R and S (what the clump was meant to represent);
* the IoU of the thesis clump against an analytic grain with those mean R and S
  (``labkit.shape.synth.grain_outline_for``), best over rotations and mirror image (the
  thesis does not say how its clump is oriented relative to the chart silhouette);
* our clumps of that analytic grain at N = 2, 4, 8, 16: IoU, R and S of the silhouette.

Run:  python benchmarks/clumps_thesis_compare.py [--out out/benchmarks/clumps_thesis.csv]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.clumps import (  # noqa: E402
    THESIS_SHAPE_NO16_40,
    ClumpPacker,
    measure_clump,
    normalise_disks,
    silhouette_iou,
    thesis_clump,
)
from labkit.clumps.disks import rotate_disks  # noqa: E402
from labkit.shape.synth import grain_outline_for  # noqa: E402

NS = (2, 4, 8, 16)


def best_aligned_iou(outline_unit, disks_unit, n_angles=72):
    """Largest IoU over rotations (and the mirror image) of a unit-area clump about its
    centroid against a unit-area outline centred on its centroid."""
    best = 0.0
    for mirror in (False, True):
        d = disks_unit.copy()
        if mirror:
            d[:, 1] = -d[:, 1]
        for a in np.linspace(0, np.pi, n_angles, endpoint=False):  # both grains are
            best = max(best, silhouette_iou(outline_unit, rotate_disks(d, a)))  # centred
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="CSV of the table (optional)")
    args = ap.parse_args(argv)
    import pandas as pd

    rows = []
    t0 = time.perf_counter()
    for sand, (r_mean, s_mean) in THESIS_SHAPE_NO16_40.items():
        grain = grain_outline_for(r_mean, s_mean)
        packer = ClumpPacker(grain.outline)
        outline_unit = packer.outline  # unit area about its centroid
        thesis_unit, _, _ = normalise_disks(thesis_clump(sand))
        m = measure_clump(thesis_unit)
        rows.append({"sand": sand, "clump": "thesis 4-ball (Table 7.1)", "n_balls": 4,
                     "grain_roundness": r_mean, "grain_sphericity": s_mean,
                     "iou": best_aligned_iou(outline_unit, thesis_unit),
                     "roundness": m.roundness, "sphericity": m.sphericity})
        for n in NS:
            disks, iou = packer.fit(n)
            m = measure_clump(normalise_disks(disks)[0])
            rows.append({"sand": sand, "clump": "labkit", "n_balls": n,
                         "grain_roundness": r_mean, "grain_sphericity": s_mean, "iou": iou,
                         "roundness": m.roundness, "sphericity": m.sphericity})
    df = pd.DataFrame(rows)
    df["roundness_error"] = df["roundness"] - df["grain_roundness"]
    df["sphericity_error"] = df["sphericity"] - df["grain_sphericity"]
    pd.set_option("display.width", 140)
    print(df.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print()
    summary = df.groupby(["clump", "n_balls"])[["iou", "roundness_error", "sphericity_error"]]
    print("mean over the five sands (clump minus grain for R and S; IoU against the grain):")
    print(summary.mean().to_string(float_format=lambda v: f"{v:+.3f}"))
    print("mean |error|:")
    errors = df.groupby(["clump", "n_balls"])[["roundness_error", "sphericity_error"]]
    print(errors.agg(lambda v: np.abs(v).mean()).to_string(float_format=lambda v: f"{v:.3f}"))
    print(f"\n{time.perf_counter() - t0:.1f} s")
    if args.out:
        from labkit.fileio import write_csv

        write_csv(args.out, df)
        print(f"wrote {args.out}")
    print("rerun: python benchmarks/clumps_thesis_compare.py")
    return 0


if __name__ == "__main__":
    sys.exit(main())
