"""``labkit shape DIR...``: roundness, sphericity and regularity of every grain in folders of
photos, per-sample means (thesis Tables 4.1-4.3), outline file and check figures."""

from __future__ import annotations

import sys
from pathlib import Path

from labkit.cli._common import add_common_options, emit_json, out_dir

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "shape",
        help="grain roundness, sphericity and regularity from folders of photos",
        description="Measure every grain in each folder's PNG/JPEG/TIFF photos (grains dark "
                    "on light or light on dark) by computational geometry: S = r_inscribed / "
                    "r_circumscribed, R = mean corner-circle radius / r_inscribed (Wadell; "
                    "Zheng & Hryciw 2015), regularity = (R + S) / 2. Writes grains.csv, "
                    "summary.csv, failures.csv, outlines.json and figures/.")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="folders of photos (one sample each "
                   "unless the manifest names the samples)")
    p.add_argument("--px-per-mm", type=float, default=None, metavar="X",
                   help="scale of the photos in pixels per millimetre (px/mm), for photos "
                        "without one in the manifest")
    p.add_argument("--manifest", metavar="CSV", default=None,
                   help="CSV with columns image, sample, sand, sieve_range, px_per_mm "
                        "(px/mm); only image is required")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: number of CPUs, at most 8)")
    p.add_argument("--min-grain-px", type=int, default=None, metavar="N",
                   help="components smaller than N pixels are specks (default 300 px)")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the annotated photos and chart figures")
    add_common_options(p, default_out="shape_out")
    p.set_defaults(func=run)


def run(args) -> int:
    import pandas as pd

    from labkit.errors import InputError
    from labkit.fileio import save_figure, write_csv
    from labkit.shape.chart import chart_figure
    from labkit.shape.measure import CSV_FIELDS
    from labkit.shape.outlines import write_outlines
    from labkit.shape.pipeline import process_folders, read_manifest, summarize

    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs must be >= 1, got {args.jobs}", field="--jobs")
    if args.min_grain_px is not None and args.min_grain_px < 1:
        raise InputError(f"--min-grain-px must be >= 1, got {args.min_grain_px}",
                         field="--min-grain-px")
    manifest = read_manifest(args.manifest) if args.manifest else None
    out = out_dir(args)
    figdir = None if args.no_figures else out / "figures"
    result = process_folders(args.dirs, px_per_mm=args.px_per_mm, manifest=manifest,
                             figures_dir=figdir, jobs=args.jobs,
                             min_grain_px=args.min_grain_px)
    cols = list(CSV_FIELDS) + [c for c in ("sand", "sieve_range")
                               if any(c in g for g in result.grains)]
    grains = pd.DataFrame(result.grains, columns=cols)
    summary = summarize(result)
    files = {"grains": out / "grains.csv", "summary": out / "summary.csv",
             "failures": out / "failures.csv", "outlines": out / "outlines.json"}
    write_csv(files["grains"], grains, float_format="%.6g")
    write_csv(files["summary"], pd.DataFrame(summary), float_format="%.6g")
    write_csv(files["failures"], pd.DataFrame(result.failures,
                                              columns=["sample", "image", "reason"]))
    write_outlines(files["outlines"], result.outlines)
    charts = []
    if figdir is not None:
        for row in summary:
            gs = grains[grains["sample"] == row["sample"]]
            if len(gs) == 0:
                continue
            fig = chart_figure(gs["roundness"].to_numpy(), gs["sphericity"].to_numpy(),
                               title=f"{row['sample']}: n = {row['n']}")
            name = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in row["sample"])
            charts.append(save_figure(fig, figdir / f"chart_{name}.png"))
    for f in result.failures:
        print(f"labkit shape: {f['reason']}", file=sys.stderr)
    if args.json:
        emit_json({"summary": summary, "failures": result.failures,
                   "files": {k: str(v) for k, v in files.items()},
                   "figures": result.figures + [str(c) for c in charts]})
    else:
        _print_table(summary, out)
    return 2 if result.failures else 0


def _fmt(m, ci):
    if m != m:  # NaN
        return "   -"
    return f"{m:.2f}" + ("" if ci != ci else f" +/- {ci:.2f}")


def _print_table(summary, out: Path) -> None:
    print(f"{'sample':20s} {'n':>4s}  {'roundness':>13s}  {'sphericity':>13s}  "
          f"{'regularity':>13s}  chart(R,S)")
    for r in summary:
        rr = _fmt(r["roundness_mean"], r["roundness_ci95"])
        print(f"{r['sample'][:20]:20s} {r['n']:4d}  {rr:>13s}"
              f"  {_fmt(r['sphericity_mean'], r['sphericity_ci95']):>13s}"
              f"  {_fmt(r['regularity_mean'], r['regularity_ci95']):>13s}"
              f"  ({r['chart_roundness']:.1f}, {r['chart_sphericity']:.1f})")
        if r["warning"]:
            print(f"  warning: {r['warning']}")
        if r["excluded_border"] or r["excluded_specks"]:
            print(f"  excluded: {r['excluded_border']} cut by the border, "
                  f"{r['excluded_specks']} specks")
        if r["failed_files"]:
            print(f"  failed: {r['failures']}")
    print(f"(+/- is the 95 % confidence interval of the mean) outputs in {out}")
