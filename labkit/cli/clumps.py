"""``labkit clumps``: clump libraries from measured grain outlines or from a chart cell.

    labkit clumps SHAPE_OUT_DIR [--balls N | --fidelity F] [--templates K] [--out clumps.json]
    labkit clumps --roundness R --sphericity S [--balls N | --fidelity F]
"""

from __future__ import annotations

import sys
from pathlib import Path

from labkit.cli._common import add_common_options, emit_json
from labkit.errors import InputError, LabkitError

DEFAULT_OUT = "out/clumps"
DEFAULT_BALLS = 4  # the thesis's choice (7.2)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "clumps",
        help="clump libraries (overlapping disks) from grain outlines or a chart cell",
        description="Build a clump library per sample from the grain outlines written by "
                    "`labkit shape --out DIR` (DIR/outlines.json), or one clump for a chart "
                    "cell (--roundness R --sphericity S). Each template is N overlapping "
                    "disks in the grain's own frame, unit silhouette area, with the grain's "
                    "R and S and the clump's fidelity (area IoU, and the clump silhouette's "
                    "R and S measured by the photo code). The DEM loads the library directly "
                    "(dem.load_clump_library).",
    )
    p.add_argument("shape_out", nargs="?", metavar="SHAPE_OUT_DIR",
                   help="folder written by `labkit shape --out` (or its outlines.json)")
    n = p.add_mutually_exclusive_group()
    n.add_argument("--balls", type=int, metavar="N",
                   help=f"disks per clump (default {DEFAULT_BALLS}, as in the thesis)")
    n.add_argument("--fidelity", type=float, metavar="F",
                   help="area IoU target in (0, 1): the fewest disks per clump that reach it")
    p.add_argument("--templates", type=int, default=4, metavar="K",
                   help="representative grains per sample (k-means in the R-S plane; "
                        "0 = every grain; default 4)")
    p.add_argument("--max-balls", type=int, default=32, metavar="N",
                   help="largest N tried with --fidelity (default 32)")
    p.add_argument("--min-radius", type=float, default=0.15, metavar="F",
                   help="smallest member disk radius as a fraction of the grain's equivalent "
                        "radius sqrt(A/pi) (default 0.15; never below 1 photo pixel); small "
                        "members shorten the DEM time step and overlap more at impact")
    p.add_argument("--roundness", type=float, metavar="R",
                   help="chart cell roundness (0.1-0.9), with --sphericity")
    p.add_argument("--sphericity", type=float, metavar="S",
                   help="chart cell sphericity (0.3-0.9), with --roundness")
    p.add_argument("--inertia", choices=("sphere", "disk"), default="sphere",
                   help="the DEM's mass convention for the template volumes (default sphere, "
                        "as PFC2D)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the representative-grain selection (default 0)")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the PNG figures (templates with disks, fidelity against N)")
    add_common_options(p, default_out=DEFAULT_OUT)
    for action in p._actions:  # --out also takes the library file name
        if "--out" in action.option_strings:
            action.help = (f"clump library file (*.json) or a folder for clumps.json and the "
                           f"figures (default: {DEFAULT_OUT})")
    p.set_defaults(func=run)


def _paths(out: str) -> tuple[Path, Path]:
    path = Path(out)
    if path.suffix.lower() == ".json":
        return path, path.parent
    return path / "clumps.json", path


def _summary(result) -> dict:
    rows = []
    for t in result.templates:
        f, s = t.fidelity, t.source
        rows.append({"name": t.name, "n_balls": t.n_balls, "weight": t.weight,
                     "iou": f.get("iou"), "roundness": f.get("roundness"),
                     "sphericity": f.get("sphericity"), "grain_roundness": s.get("roundness"),
                     "grain_sphericity": s.get("sphericity"), "volume": t.volume})
    return {"sample": result.sample, "n_grains": result.n_grains, "templates": rows}


def run(args) -> int:
    from labkit.clumps.build import build_chart_cell, build_from_outlines
    from labkit.clumps.library import write_library
    from labkit.progress import progress

    chart = args.roundness is not None or args.sphericity is not None
    if chart and (args.roundness is None or args.sphericity is None):
        raise InputError("a chart cell needs both --roundness and --sphericity")
    if chart == (args.shape_out is not None):
        raise InputError("give either SHAPE_OUT_DIR or --roundness R --sphericity S")
    if args.templates < 0:
        raise InputError(f"--templates must be >= 0, got {args.templates}", field="templates")
    n_balls = args.balls
    if n_balls is None and args.fidelity is None:
        n_balls = DEFAULT_BALLS
    if n_balls is not None and n_balls < 1:
        raise InputError(f"--balls must be >= 1, got {n_balls}", field="balls")

    lib_path, fig_dir = _paths(args.out)
    failures: list[str] = []
    if chart:
        results = [build_chart_cell(args.roundness, args.sphericity, n_balls=n_balls,
                                    fidelity=args.fidelity, inertia=args.inertia,
                                    min_radius=args.min_radius, max_balls=args.max_balls)]
    else:
        def bar(items):
            return progress(items, desc="clumps", unit="template")

        results, failures = build_from_outlines(
            args.shape_out, n_balls=n_balls, fidelity=args.fidelity, templates=args.templates,
            seed=args.seed, inertia=args.inertia, max_balls=args.max_balls,
            min_radius=args.min_radius, progress=bar)

    figures: list[str] = []
    if results:
        generator = {"method": "greedy Euclidean-map disks + least-squares refinement",
                     "balls": n_balls, "fidelity": args.fidelity, "templates": args.templates,
                     "seed": args.seed, "min_radius_req": args.min_radius,
                     "source": "chart" if chart else str(args.shape_out)}
        write_library(lib_path, {r.sample: r.templates for r in results},
                      inertia=args.inertia, generator=generator,
                      samples={r.sample: r.meta for r in results})
        if not args.no_figures:
            from labkit.clumps.figures import fidelity_figure, template_figure
            from labkit.fileio import save_figure

            for r in results:
                safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in r.sample)
                try:
                    a = save_figure(template_figure(r.fits, f"{r.sample}: clump templates"),
                                    fig_dir / f"clumps_{safe}_templates.png")
                    b = save_figure(fidelity_figure(r.fits, f"{r.sample}: fidelity against N"),
                                    fig_dir / f"clumps_{safe}_fidelity.png")
                    figures += [str(a), str(b)]
                except (LabkitError, ValueError) as exc:  # a figure never loses the library
                    failures.append(f"{r.sample}: figure not drawn ({exc})")

    if args.json:
        emit_json({"library": str(lib_path) if results else None,
                   "inertia": args.inertia,
                   "samples": [_summary(r) for r in results], "figures": figures,
                   "failures": failures})
    else:
        if results:
            print(f"clump library: {lib_path}")
            print(f"{'sample':<16} {'template':<24} {'N':>3} {'weight':>6} {'IoU':>6} "
                  f"{'R grain':>7} {'R clump':>7} {'S grain':>7} {'S clump':>7}")
            for r in results:
                for row in _summary(r)["templates"]:
                    print(f"{r.sample:<16.16} {row['name']:<24.24} {row['n_balls']:>3d} "
                          f"{row['weight']:>6.2f} {row['iou']:>6.3f} "
                          f"{row['grain_roundness']:>7.2f} {row['roundness']:>7.2f} "
                          f"{row['grain_sphericity']:>7.2f} {row['sphericity']:>7.2f}")
            for f in figures:
                print(f"figure: {f}")
        for msg in failures:
            print(f"failed: {msg}", file=sys.stderr)
    if failures:
        return 2
    return 0
