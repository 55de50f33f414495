"""``labkit dem``: the virtual angle-of-repose test in the DEM engine.

``labkit dem repose`` runs one configuration over a few seeds and prints the angle with its
seed-to-seed spread; ``labkit dem sweep`` runs a grid and writes thesis Tables 7.2/7.3 and
Figures 7.9/7.10 with the PFC2D values beside ours. Both resume from the run store in the
output folder and run on a Dask cluster with ``--scheduler ADDRESS``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from labkit.cli._common import add_common_options, emit_json, out_dir
from labkit.errors import InputError

__all__ = ["register", "run_repose_cmd", "run_sweep_cmd", "add_model_options",
           "add_run_options", "config_from_args", "run_kwargs", "parse_value",
           "parse_assignments"]


def add_model_options(p, *, sand_many: bool = False) -> None:
    """Model options (lab units: mm, g)."""
    p.add_argument("--config", metavar="FILE",
                   help="JSON or TOML file of ReposeConfig fields (the options below "
                        "override it)")
    if not sand_many:
        p.add_argument("--sand", default=None,
                       help="sand name: Sile, Silivri, Crushed, Meric, Sakarya (sets G_s and "
                            "the thesis clump; default Sile)")
        p.add_argument("--grading", default=None, choices=["uniform", "well", "custom"],
                       help="thesis gradation: uniform = No.16-40, well = equal masses of "
                            "No.10-16, 16-40, 40-70 (default uniform)")
        p.add_argument("--friction", type=float, default=None,
                       help="grain-grain sliding friction coefficient (default 0.5)")
    p.add_argument("--sieve-range", metavar="COARSE-FINE", default=None,
                   help="uniform gradation between two sieves, e.g. No.16-No.40")
    p.add_argument("--sieve-sheet", metavar="CSV", default=None,
                   help="gradation from a sieve sheet (labkit sieve input); with --sample")
    p.add_argument("--sample", default=None,
                   help="sample of --sieve-sheet (default: the first)")
    p.add_argument("--base-friction", type=float, default=None,
                   help="grain-base plate friction (default: same as --friction)")
    p.add_argument("--shape", choices=["clumps", "balls"], default=None,
                   help="grains as rigid clumps (default) or plain balls")
    p.add_argument("--clump-library", metavar="JSON", default=None,
                   help="clump library (labkit clumps output); default the thesis's Table 7.1 "
                        "clump of the sand")
    p.add_argument("--balls-per-clump", type=int, default=None,
                   help="balls per clump: 1 (plain balls), 2, 4 (thesis, default)")
    p.add_argument("--size-convention", choices=["diameter", "radius"], default=None,
                   help="sieve opening = grain diameter (default) or radius (the thesis)")
    p.add_argument("--preset", choices=["quick", "standard", "paper"], default=None,
                   help="quick: 200 grains, soft contacts, 20 mm drop, ~seconds a run "
                        "(default); standard: 500 uniform / 1,000 well-graded grains, flanks "
                        "fitted over 10-90 %% of the height, seeds until the mean's standard "
                        "error is <= 0.5 deg; paper: thesis counts (2000/1251), 200 mm drop")
    p.add_argument("--particles", type=int, default=None,
                   help="number of grains (overrides the preset)")
    p.add_argument("--drop-height-mm", type=float, default=None,
                   help="funnel tip above the plate, mm (lab: 200)")
    p.add_argument("--sample-mass-g", type=float, default=None,
                   help="lab sample mass, g: grains = paper count x mass / 750 g")
    p.add_argument("--geometry", choices=["funnel", "peers", "drum"], default=None,
                   help="funnel pour (thesis), the peers' LAMMPS plain-disk pour, or a "
                        "rotating drum (dynamic angle; --set drum_froude=, drum_turns=)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="set any model parameter by dotted name, e.g. "
                        "effects.rolling_resistance.mu_r=0.1 or contact.restitution=0.4 "
                        "(repeatable)")


def add_run_options(p, default_seeds: int | None = 3) -> None:
    """How the runs are run: seeds, pool or cluster, store."""
    default_text = (f"default {default_seeds}" if default_seeds is not None else
                    "default: the preset's, for 'standard' as many as it takes to bring the "
                    "mean's standard error to 0.5 deg (6-16), otherwise 3")
    p.add_argument("--seeds", type=int, default=default_seeds,
                   help=f"number of seeds per configuration (seeds 0..N-1; {default_text})")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="Dask scheduler address (tcp://host:8786): run on that cluster "
                        "instead of the local process pool")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores over --threads)")
    p.add_argument("--threads", type=int, default=1,
                   help="threads of each run (default 1: with several runs queued, a run a "
                        "core pays more; 2 shortens a single large run, e.g. a paper pour "
                        "from 91 to 58 s here). Runs of another thread count are stored "
                        "apart: their forces sum in another order")
    p.add_argument("--store", metavar="SQLITE", default=None,
                   help="run store (default OUT/runs.sqlite); finished runs are reused")


def parse_value(text: str):
    """'0.5' -> 0.5, '3' -> 3, 'true' -> True, 'none' -> None, otherwise the string."""
    t = text.strip()
    low = t.lower()
    if low in ("none", "null"):
        return None
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def parse_assignments(items, option="--set") -> dict:
    """['a.b=1', ...] -> {'a.b': 1, ...}."""
    out = {}
    for item in items:
        if "=" not in item:
            raise InputError(f"expected NAME=VALUE, got {item!r}", field=option)
        name, value = item.split("=", 1)
        out[name.strip()] = parse_value(value)
    return out


def _load_config_file(path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise InputError("configuration file not found", file=path)
    text = p.read_text(encoding="utf-8")
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            return tomllib.loads(text)
        return json.loads(text)
    except ValueError as exc:
        raise InputError(f"cannot parse: {exc}", file=path) from None


def config_from_args(args):
    """The :class:`ReposeConfig` the options describe."""
    from labkit.simulate import ReposeConfig
    from labkit.simulate.sample import gradation_from_range

    d = _load_config_file(args.config) if getattr(args, "config", None) else {}
    base = ReposeConfig.from_dict(d, file=getattr(args, "config", None))
    params = {}
    mapping = {"sand": "sand", "grading": "grading", "friction": "friction",
               "base_friction": "base_friction", "shape": "shape",
               "clump_library": "clump_library", "balls_per_clump": "balls_per_clump",
               "size_convention": "size_convention", "preset": "preset",
               "particles": "particle_count", "drop_height_mm": "drop_height_mm",
               "sample_mass_g": "sample_mass_g", "geometry": "geometry"}
    for opt, name in mapping.items():
        v = getattr(args, opt, None)
        if v is not None:
            params[name] = v
    if getattr(args, "sieve_range", None):
        parts = args.sieve_range.replace("--", "-").split("-")
        if len(parts) != 2:
            raise InputError(f"expected COARSE-FINE like No.16-No.40, got {args.sieve_range!r}",
                             field="--sieve-range")
        params["gradation"] = gradation_from_range(parts[0], parts[1])
        params.setdefault("grading", "custom")
    if getattr(args, "sieve_sheet", None):
        from labkit.simulate.sample import gradation_from_sheet

        params["gradation"] = gradation_from_sheet(args.sieve_sheet, args.sample)
        params.setdefault("grading", "custom")
    params.update(parse_assignments(getattr(args, "set", []) or []))
    return base.with_params(params) if params else base


def run_kwargs(args, out: Path) -> dict:
    """Keywords for :func:`labkit.simulate.run_many` from the run options."""
    threads = args.threads
    if threads < 1:
        raise InputError(f"--threads must be >= 1, got {threads}", field="--threads")
    return {"scheduler": args.scheduler, "workers": args.workers,
            "store": Path(args.store) if args.store else out / "runs.sqlite",
            "log_dir": out / "logs", "progress": True, "threads": threads}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "dem", help="virtual angle-of-repose tests in the DEM engine (repose, sweep)",
        description="Pour the sample's grains from the thesis's funnel onto a base plate in "
                    "the DEM engine and measure the pile as the lab photos are measured.")
    sub = p.add_subparsers(dest="dem_command", metavar="SUBCOMMAND")
    sub.required = True

    r = sub.add_parser(
        "repose", help="one configuration over a few seeds: angle and seed spread",
        description="Run the virtual angle-of-repose test for one configuration and N seeds; "
                    "print mean, left and right angles with the seed-to-seed spread, write "
                    "an image of each pile with the fitted lines (pile_seedK.png), VTK files "
                    "of the final state (vtk/) and runs.csv.")
    add_model_options(r)
    add_run_options(r, default_seeds=None)
    r.add_argument("--target-se", type=float, default=None, metavar="DEG",
                   help="add seeds (a batch per round) until the seed-mean angle's standard "
                        "error is at most DEG (default: the preset's; standard 0.5)")
    add_common_options(r, default_out="out/dem")
    r.set_defaults(func=run_repose_cmd)

    s = sub.add_parser(
        "sweep", help="grid of sands x gradings x frictions x parameters x seeds",
        description="Run a grid and write runs.csv, summary.csv, table_7_2_uniform.csv / "
                    "table_7_3_well.csv (ours, PFC2D, difference per sand and friction, and "
                    "the lab row) and fig_7_9_uniform.png / fig_7_10_well.png.")
    s.add_argument("--sands", nargs="+", default=None,
                   help="sands (default all five: Sile Silivri Crushed Meric Sakarya)")
    s.add_argument("--gradings", nargs="+", default=["uniform"], choices=["uniform", "well"],
                   help="gradings (default uniform)")
    s.add_argument("--frictions", nargs="+", type=float, default=None,
                   help="friction coefficients (default: the thesis's 0.5..0.9 uniform, "
                        "0.4..0.9 well)")
    s.add_argument("--param", action="append", default=[], metavar="NAME=V1,V2",
                   help="sweep any dotted parameter too, e.g. "
                        "effects.rolling_resistance.mu_r=0,0.05,0.1 (repeatable)")
    add_model_options(s, sand_many=True)
    add_run_options(s, default_seeds=1)
    add_common_options(s, default_out="out/dem_sweep")
    s.set_defaults(func=run_sweep_cmd)


def _write_vtk(run, stem: Path) -> str | None:
    """VTK point file of a run's final disks (radius, clump id) for ParaView."""
    if run.x_m is None:
        return None
    import numpy as np
    from pyevtk.hl import pointsToVTK

    stem.parent.mkdir(parents=True, exist_ok=True)
    x = np.ascontiguousarray(run.x_m, dtype=float)
    y = np.ascontiguousarray(run.y_m, dtype=float)
    data = {"radius": np.ascontiguousarray(run.r_m, dtype=float),
            "clump": np.ascontiguousarray(run.clump, dtype=float)}
    return pointsToVTK(str(stem), x, y, np.zeros_like(x), data=data)


def _pile_image(run, path: Path) -> str | None:
    if run.x_m is None or not math.isfinite(run.mean_deg):
        return None
    import numpy as np

    from labkit.repose import measure_model_pile, plot_model_pile

    on = np.asarray(run.on_plate, dtype=bool)
    x, y, r = run.x_m[on], run.y_m[on], run.r_m[on]
    from labkit.simulate.runner import flank_band

    res = measure_model_pile(x, y, r, band=flank_band(run.config.resolved()), base_y=0.0)
    return str(plot_model_pile(x, y, r, res, path))


def run_repose_cmd(args) -> int:
    from labkit.fileio import write_csv, write_json
    from labkit.simulate import run_many, summarise_seeds
    from labkit.simulate.precision import heap_verdict, run_to_precision, seed_policy
    from labkit.simulate.runner import check_heap, flank_band
    from labkit.simulate.sweep import sweep_frame

    if args.seeds is not None and args.seeds < 1:
        raise InputError("--seeds must be >= 1", field="--seeds")
    if args.target_se is not None and not args.target_se > 0:
        raise InputError("--target-se must be > 0 deg", field="--target-se")
    cfg = config_from_args(args)
    check_heap(cfg)
    out = out_dir(args)
    pol = seed_policy(cfg)
    target = args.target_se if args.target_se is not None else pol["target_se_deg"]
    t0 = time.perf_counter()
    kw = run_kwargs(args, out)
    if args.seeds is not None:
        # a fixed count: that many seeds, no more (the target is reported, not pursued)
        lo = hi = max(args.seeds, 1)
    else:
        lo, hi = pol["seeds_min"], pol["seeds_max"]
    if lo >= 2 and (target is not None and hi > lo):
        runs, _ = run_to_precision(cfg, target_se_deg=target, seeds_min=lo, seeds_max=hi,
                                   **kw)
    else:
        runs = run_many([cfg], lo, **kw)
    wall = time.perf_counter() - t0
    s = summarise_seeds(runs)
    images, vtks = [], []
    for run in runs:
        img = _pile_image(run, out / f"pile_seed{run.seed}.png")
        if img:
            images.append(img)
        v = _write_vtk(run, out / "vtk" / f"pile_seed{run.seed}")
        if v:
            vtks.append(v)
    write_csv(out / "runs.csv", sweep_frame(runs))
    heap = heap_verdict(cfg, runs)
    if heap["carpet"]:
        s.update(mean_deg=math.nan, se_deg=math.nan)
    reached = bool(target is not None and s["se_deg"] <= target)
    doc = {"refused": heap["reason"] or None, "heap_height_d50": heap["height_d50"],
           "mean_deg": s["mean_deg"], "left_deg": s["left_deg"], "right_deg": s["right_deg"],
           "spread_deg": s["spread_deg"], "se_deg": s["se_deg"], "seeds": s["seeds"],
           "target_se_deg": target, "target_reached": reached,
           "angles_deg": [r.mean_deg for r in runs], "seed_list": [r.seed for r in runs],
           "flank_band": list(flank_band(cfg.resolved())),
           "particles": s["particles"], "wall_s": wall, "threads": kw["threads"],
           "run_wall_s": [r.wall_s for r in runs], "cached": [r.cached for r in runs],
           "config": cfg.to_dict(), "config_hash": cfg.hash(), "images": images, "vtk": vtks,
           "runs": [r.to_dict() for r in runs]}
    write_json(out / "repose_model.json", doc)
    if args.json:
        emit_json(doc)
    else:
        se = "" if not math.isfinite(s["se_deg"]) else f" +/- {s['se_deg']:.2f} (se)"
        sd = "" if not math.isfinite(s["spread_deg"]) else f", seed sd {s['spread_deg']:.1f}"
        print(f"{cfg.label()} ({cfg.resolved().preset}, {cfg.resolved().particle_count} "
              f"grains): angle of repose {s['mean_deg']:.2f}{se} deg over {s['seeds']} "
              f"seed(s){sd} (left {s['left_deg']:.1f}, right {s['right_deg']:.1f}); "
              f"{wall:.1f} s wall")
        if heap["carpet"]:
            print(f"  refused: {heap['reason']}")
        elif target is not None and not reached:
            print(f"  standard error target {target:g} deg not reached with {len(runs)} "
                  "seed(s)")
        for r in runs:
            flag = " (stored)" if r.cached else ""
            print(f"  seed {r.seed}: {r.mean_deg:.1f} deg, {r.particles} grains in the pile, "
                  f"{r.steps} steps, {r.simulated_s:.2f} s simulated, {r.wall_s:.1f} s{flag}"
                  + (f"; {'; '.join(r.warnings)}" if r.warnings else ""))
        print(f"  wrote {out}/repose_model.json, runs.csv, {len(images)} image(s), "
              f"{len(vtks)} VTK file(s)")
    return 0 if s["seeds"] and not heap["carpet"] else 1


THESIS_FRICTIONS = {"uniform": [0.5, 0.6, 0.7, 0.8, 0.9], "well": [0.4, 0.5, 0.6, 0.7, 0.8, 0.9]}


def run_sweep_cmd(args) -> int:
    from labkit.simulate import SANDS, grid
    from labkit.simulate.sweep import run_sweep, thesis_table

    base = config_from_args(args)
    sands = args.sands or list(SANDS)
    params = {}
    for item in args.param:
        if "=" not in item:
            raise InputError(f"expected NAME=V1,V2,..., got {item!r}", field="--param")
        name, values = item.split("=", 1)
        params[name.strip()] = [parse_value(v) for v in values.split(",") if v.strip()]
    configs = []
    for grading in args.gradings:
        fr = args.frictions or THESIS_FRICTIONS[grading]
        configs += grid(base, sands=sands, gradings=[grading], frictions=fr, params=params)
    out = out_dir(args)
    t0 = time.perf_counter()
    runs, summary, paths = run_sweep(configs, args.seeds, out, **run_kwargs(args, out))
    wall = time.perf_counter() - t0
    doc = {"runs": len(runs), "computed": sum(not r.cached for r in runs),
           "wall_s": wall, "run_wall_s_total": float(sum(r.wall_s for r in runs)),
           "paths": {k: str(v) for k, v in paths.items()},
           "summary": json.loads(summary.to_json(orient="records"))}
    if args.json:
        emit_json(doc)
    else:
        import pandas as pd

        with pd.option_context("display.width", 160, "display.max_columns", 40):
            for grading in args.gradings:
                print(f"\n{grading} graded: ours / PFC2D / difference (deg)")
                t = thesis_table(summary, grading)
                cols = ["friction"] + [c for c in t.columns if c.endswith(
                    ("_ours_deg", "_pfc2d_deg", "_diff_deg"))]
                print(t[cols].to_string(index=False))
        print(f"\n{len(runs)} runs ({doc['computed']} computed, "
              f"{len(runs) - doc['computed']} from the store) in {wall:.1f} s; wrote {out}")
    return 0
