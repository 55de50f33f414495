"""``labkit repose``: angle of repose from side-view pile photos (thesis sec. 5.3)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from labkit.cli._common import add_common_options, emit_json, out_dir
from labkit.errors import InputError
from labkit.repose.segment import MIN_SATURATION, SAND_HUE_DEG

__all__ = ["register", "run", "CSV_COLUMNS"]

#: Columns of repose.csv, in order (Table 5.1 form: one row per photo, sand and grading).
CSV_COLUMNS = [
    "image", "sand", "grading", "left_deg", "right_deg", "mean_deg", "left_se_deg",
    "right_se_deg", "mean_se_deg", "left_right_diff_deg", "diff_flag", "cross_check_deg",
    "height_mm", "base_width_mm", "fitted_base_width_mm", "height_px", "base_width_px",
    "px_per_mm", "tilt_deg", "baseline", "segmentation", "band_lo", "band_hi", "annotated",
    "warnings",
]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "repose", help="angle of repose from side-view pile photos",
        description="Measure the angle of repose on side-view photos of sand piles on a "
                    "plate: find the plate edge (and level a tilted camera), segment the "
                    "pile, fit a robust line to each flank over a height band, and write "
                    "repose.csv (one row per photo) with annotated photos. A photo that "
                    "cannot be measured is reported and the others are still measured; "
                    "the exit code is then 2.")
    p.add_argument("dirs", nargs="+", metavar="DIR",
                   help="folders of photos (.png .jpg .tif .bmp) or single photo files")
    p.add_argument("--manifest", metavar="CSV",
                   help="CSV with columns image (file name) and optionally sand, grading, "
                        "px_per_mm (scale, px per mm) or ref_length_px + ref_length_mm "
                        "(a known length in the photo), base_row (plate top edge row, px "
                        "from the top, when detection fails)")
    p.add_argument("--band", nargs=2, type=float, metavar=("LO", "HI"), default=[0.25, 0.75],
                   help="height band of the flank fits, fractions of the pile height "
                        "(default 0.25 0.75)")
    p.add_argument("--sand-hue", nargs=2, type=float, metavar=("LO", "HI"),
                   default=None,
                   help="hue band of the sand, degrees on the HSV colour circle (default "
                        f"{SAND_HUE_DEG[0]:g} {SAND_HUE_DEG[1]:g}: yellow to brown)")
    p.add_argument("--min-saturation", type=float, default=None, metavar="S",
                   help="least HSV saturation of a sand pixel, 0-1 (default "
                        f"{MIN_SATURATION:g}; greys of wall and plate lie below)")
    p.add_argument("--segmentation", choices=("auto", "colour", "intensity"), default=None,
                   help="how the pile is told from the background: colour (the hue band "
                        "and saturation above), intensity (colour-free: brighter/darker/"
                        "textured than the background, for grey, white or black sands), "
                        "auto (colour, then colour-free and plate edges of either sign; "
                        "default, or colour when --sand-hue or --min-saturation is given)")
    p.add_argument("--no-figures", action="store_true",
                   help="do not write the annotated photos")
    add_common_options(p, default_out="out/repose")
    p.set_defaults(func=run)


def _row(m, annotated):
    r, rm = m.result, m.result_mm
    nan = float("nan")
    return {
        "image": Path(m.image).name, "sand": m.meta.get("sand", ""),
        "grading": m.meta.get("grading", ""), "left_deg": r.left_deg,
        "right_deg": r.right_deg, "mean_deg": r.mean_deg, "left_se_deg": r.left_se_deg,
        "right_se_deg": r.right_se_deg, "mean_se_deg": r.mean_se_deg,
        "left_right_diff_deg": r.left_right_diff_deg, "diff_flag": r.diff_flag,
        "cross_check_deg": r.cross_check_deg,
        "height_mm": rm.height if rm else nan, "base_width_mm": rm.base_width if rm else nan,
        "fitted_base_width_mm": rm.fitted_base_width if rm else nan,
        "height_px": r.height, "base_width_px": r.base_width,
        "px_per_mm": m.px_per_mm if m.px_per_mm else nan, "tilt_deg": m.baseline.tilt_deg,
        "baseline": m.baseline.method,
        "segmentation": r.inputs.get("segmentation", "") if r.inputs else "",
        "band_lo": r.band[0], "band_hi": r.band[1],
        "annotated": annotated, "warnings": "; ".join(r.warnings),
    }


def run(args) -> int:
    import pandas as pd

    from labkit.fileio import write_csv
    from labkit.repose.figures import plot_photo
    from labkit.repose.pipeline import measure_folders, read_image

    lo, hi = args.band
    if not (0.0 <= lo < hi <= 1.0):
        raise InputError(f"--band needs 0 <= LO < HI <= 1 (fractions of the height), got "
                         f"{lo:g} {hi:g}", field="--band")
    if args.manifest is not None and not Path(args.manifest).is_file():
        raise InputError("manifest not found", file=args.manifest)
    colour_given = args.sand_hue is not None or args.min_saturation is not None
    segmentation = args.segmentation or ("colour" if colour_given else "auto")
    h0, h1 = args.sand_hue if args.sand_hue is not None else SAND_HUE_DEG
    min_sat = args.min_saturation if args.min_saturation is not None else MIN_SATURATION
    if not (0.0 <= h0 < h1 <= 360.0):
        raise InputError(f"--sand-hue needs 0 <= LO < HI <= 360 (deg), got {h0:g} {h1:g}",
                         field="--sand-hue")
    if not (0.0 <= min_sat < 1.0):
        raise InputError(f"--min-saturation needs a value in [0, 1), got "
                         f"{min_sat:g}", field="--min-saturation")
    done, failed = measure_folders(args.dirs, manifest=args.manifest, band=(lo, hi),
                                   sand_hue=(h0, h1), min_saturation=min_sat,
                                   segmentation=segmentation)
    if not done and not failed:
        raise InputError("no photos found (.png .jpg .jpeg .tif .tiff .bmp)",
                         file=", ".join(map(str, args.dirs)))
    out = out_dir(args)
    rows = []
    for m in done:
        annotated = ""
        if not args.no_figures:
            target = out / "annotated" / f"{Path(m.image).stem}_repose.png"
            plot_photo(read_image(m.image), m.result, m.baseline, target)
            annotated = str(target.relative_to(out))
        rows.append(_row(m, annotated))
    csv_path = write_csv(out / "repose.csv", pd.DataFrame(rows, columns=CSV_COLUMNS),
                         float_format="%.4g")
    fail_path = None
    if failed:
        fail_path = write_csv(out / "repose_failures.csv",
                              pd.DataFrame(failed, columns=["image", "error"]))
    for _file, msg in failed:
        print(f"labkit repose: {msg}", file=sys.stderr)
    if args.json:
        emit_json({"command": "repose", "band": [lo, hi], "results": rows,
                   "failures": [{"image": f, "error": e} for f, e in failed],
                   "outputs": {"csv": str(csv_path),
                               "failures": None if fail_path is None else str(fail_path)}})
    else:
        print(f"{'image':<28} {'left':>6} {'right':>6} {'mean':>6} {'+-':>5} {'diff':>5} "
              f"{'H mm':>6} {'D mm':>6} {'atan(2H/D)':>10}")
        for r in rows:
            def fmt(v, w, p=1):
                return f"{v:>{w}.{p}f}" if isinstance(v, float) and math.isfinite(v) else \
                    f"{'-':>{w}}"
            print(f"{r['image'][:28]:<28} {fmt(r['left_deg'], 6)} {fmt(r['right_deg'], 6)} "
                  f"{fmt(r['mean_deg'], 6)} {fmt(r['mean_se_deg'], 5, 2)} "
                  f"{fmt(r['left_right_diff_deg'], 5)}{'!' if r['diff_flag'] else ' '}"
                  f"{fmt(r['height_mm'], 6)} {fmt(r['base_width_mm'], 6)} "
                  f"{fmt(r['cross_check_deg'], 10)}")
        print(f"{len(rows)} measured, {len(failed)} failed; wrote {csv_path}")
    return 2 if failed else 0
