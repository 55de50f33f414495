"""The ``standard`` funnel preset: precision (seed-mean standard error) and cost per configuration.

Each configuration runs through :func:`labkit.simulate.precision.run_to_precision`, exactly as
``labkit dem repose --preset standard`` does: seeds 0..5, then a batch of ``--workers`` seeds
at a time until the seed-mean angle's standard error is <= 0.5 deg or 16 seeds have run. The
wall time per configuration is measured around that call (all seeds included); a rerun reuses
the run store, so delete ``--out`` to time again.

``--estimators`` also re-measures every stored pile with three flank bands (25-75 %, the
thesis's mid-height line and the quick/paper presets'; 15-85 %, the standard preset's until
2026-12-17 evening; 10-90 %, its band since) and prints the seed-to-seed sd and mean of
each, the measurement behind the standard preset's band (with ``--sweep``, per point).

``--sweep SAND...`` runs the friction response instead: every named sand at
``--frictions`` (default 0.2, 0.4, 0.6, 0.8, 1.0) and ``--grading``, each point to the same
precision, then fits dtheta/dmu per sand (weighted least squares, 95 % interval) over the
whole range and over its lower and upper halves (where the response saturates), and draws
``friction_response.png``.

Run::

    python benchmarks/funnel_standard.py [--configs Sile/uniform/0.5 Meric/well/0.5]
        [--workers 2] [--out out/bench_standard] [--estimators]
    python benchmarks/funnel_standard.py --sweep Sile Silivri Crushed Meric Sakarya
        [--grading uniform] [--frictions 0.2 0.4 0.6 0.8 1.0] [--out out/bench_sweep]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.simulate import ReposeConfig  # noqa: E402
from labkit.simulate.precision import run_to_precision  # noqa: E402
from labkit.simulate.store import RunStore  # noqa: E402

BANDS = ((0.25, 0.75), (0.15, 0.85), (0.10, 0.90))


def parse_config(text: str, preset: str) -> ReposeConfig:
    """``SAND/GRADING/FRICTION[/NAME=VALUE...]`` -> a :class:`ReposeConfig`."""
    parts = text.split("/")
    if len(parts) < 3:
        raise SystemExit(f"expected SAND/GRADING/FRICTION, got {text!r}")
    params = {}
    for p in parts[3:]:
        k, v = p.split("=", 1)
        params[k] = float(v)
    cfg = ReposeConfig(sand=parts[0], grading=parts[1], friction=float(parts[2]),
                       preset=preset)
    return cfg.with_params(params) if params else cfg


def band_table(runs) -> dict:
    """Seed-mean angle and seed sd of ``runs`` re-measured with each band of :data:`BANDS`."""
    from labkit.repose import measure_model_pile

    out = {}
    for band in BANDS:
        a = []
        for r in runs:
            if r.x_m is None:
                continue
            on = np.asarray(r.on_plate, bool)
            try:
                res = measure_model_pile(r.x_m[on], r.y_m[on], r.r_m[on], band=band,
                                         base_y=0.0)
                a.append(res.mean_deg)
            except Exception:  # noqa: BLE001 - a pile this band cannot fit is left out
                continue
        a = np.asarray(a)
        out[f"{band[0]:.2f}-{band[1]:.2f}"] = {
            "mean_deg": float(a.mean()) if a.size else math.nan,
            "sd_deg": float(a.std(ddof=1)) if a.size > 1 else math.nan, "n": int(a.size)}
    return out


def slope_ci(mu, mean, se) -> tuple[float, float]:
    """Weighted least-squares slope of ``mean`` on ``mu`` (weights 1/se^2) and the half
    width of its 95 % interval (t on n - 2 dof, scaled by the fit's own scatter when that
    exceeds the standard errors).

    Examples
    --------
    >>> b, h = slope_ci([0.2, 0.6, 1.0], [20.0, 24.0, 28.0], [0.5, 0.5, 0.5])
    >>> round(b, 6), bool(h > 0)
    (10.0, True)
    """
    from scipy import stats

    mu, mean, se = (np.asarray(v, float) for v in (mu, mean, se))
    w = 1.0 / se ** 2
    xm = np.sum(w * mu) / w.sum()
    ym = np.sum(w * mean) / w.sum()
    sxx = np.sum(w * (mu - xm) ** 2)
    b = float(np.sum(w * (mu - xm) * (mean - ym)) / sxx)
    dof = mu.size - 2
    var_b = 1.0 / sxx
    if dof > 0:
        chi2 = float(np.sum(w * (mean - ym - b * (mu - xm)) ** 2))
        var_b *= max(1.0, chi2 / dof)
        t = float(stats.t.ppf(0.975, dof))
    else:
        t = 1.96
    return b, t * math.sqrt(var_b)


def sweep(args, store) -> list[dict]:
    """The friction response of each sand: rows per point, slopes per sand."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points, slopes = [], []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for sand in args.sweep:
        rows = []
        for mu in args.frictions:
            cfg = ReposeConfig(sand=sand, grading=args.grading, friction=mu,
                               preset=args.preset)
            t0 = time.perf_counter()
            runs, s = run_to_precision(cfg, workers=args.workers, store=store,
                                       progress=False)
            rows.append({"sand": sand, "grading": args.grading, "friction": mu,
                         "mean_deg": s["mean_deg"], "se_deg": s["se_deg"],
                         "sd_deg": s["spread_deg"], "seeds": s["seeds"],
                         "wall_s": time.perf_counter() - t0,
                         "computed": sum(not r.cached for r in runs)})
            print(f"{sand} {args.grading} mu {mu:g}: {s['mean_deg']:.2f} +/- "
                  f"{s['se_deg']:.2f} deg ({s['seeds']} seeds, "
                  f"{rows[-1]['wall_s']:.0f} s)", flush=True)
            if args.estimators:
                rows[-1]["bands"] = band_table(runs)
                print("    " + "; ".join(f"{k}: mean {v['mean_deg']:.2f}, sd {v['sd_deg']:.2f}"
                                         for k, v in rows[-1]["bands"].items()), flush=True)
        points += rows
        mu = np.array([r["friction"] for r in rows])
        m = np.array([r["mean_deg"] for r in rows])
        e = np.array([r["se_deg"] for r in rows])
        half = mu.size // 2
        whole = slope_ci(mu, m, e)
        low = slope_ci(mu[:half + 1], m[:half + 1], e[:half + 1])
        high = slope_ci(mu[half:], m[half:], e[half:])
        slopes.append({"sand": sand, "slope": whole, "low": low, "high": high,
                       "mu_low": (float(mu[0]), float(mu[half])),
                       "mu_high": (float(mu[half]), float(mu[-1]))})
        ax.errorbar(mu, m, yerr=1.96 * e, marker="o", capsize=3, label=sand)
    ax.set_xlabel("interparticle friction")
    ax.set_ylabel("angle of repose (deg), 95 % interval of the seed mean")
    ax.set_title(f"{args.preset} preset, {args.grading} grading")
    ax.legend()
    fig.tight_layout()
    fig.savefig(Path(args.out) / "friction_response.png", dpi=120)
    print("\n| sand | " + " | ".join(f"mu {m:g}" for m in args.frictions)
          + " | dtheta/dmu (deg per unit) | lower half | upper half |")
    print("|---|" + "---|" * (len(args.frictions) + 3))
    for sl in slopes:
        vals = [p for p in points if p["sand"] == sl["sand"]]
        cells = " | ".join(f"{p['mean_deg']:.1f} +/- {p['se_deg']:.1f}" for p in vals)
        fmt = "{:.1f} [{:.1f}, {:.1f}]"
        print(f"| {sl['sand']} | {cells} | "
              + " | ".join(fmt.format(b, b - h, b + h)
                           for b, h in (sl["slope"], sl["low"], sl["high"])) + " |")
    return [{"points": points, "slopes": slopes}]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+",
                    default=["Sile/uniform/0.5", "Meric/uniform/0.8", "Meric/well/0.5"],
                    help="SAND/GRADING/FRICTION[/param=value] (default: three)")
    ap.add_argument("--preset", default="standard")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--target-se", type=float, default=None)
    ap.add_argument("--seeds-min", type=int, default=None)
    ap.add_argument("--seeds-max", type=int, default=None)
    ap.add_argument("--estimators", action="store_true",
                    help="re-measure the piles with three flank bands")
    ap.add_argument("--sweep", nargs="+", default=None, metavar="SAND",
                    help="friction response of these sands instead of --configs")
    ap.add_argument("--grading", default="uniform", choices=["uniform", "well"])
    ap.add_argument("--frictions", nargs="+", type=float, default=[0.2, 0.4, 0.6, 0.8, 1.0])
    ap.add_argument("--out", default="out/bench_standard")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    store = RunStore(out / "runs.sqlite")
    if args.sweep:
        t0 = time.perf_counter()
        doc = {"sweep": sweep(args, store), "wall_s": time.perf_counter() - t0,
               "loadavg": os.getloadavg(), "workers": args.workers,
               "command": "python benchmarks/funnel_standard.py "
                          + " ".join(argv or sys.argv[1:])}
        (out / "friction_response.json").write_text(json.dumps(doc, indent=2))
        print(f"{doc['wall_s']:.0f} s wall; load average {doc['loadavg'][0]:.2f}")
        print(f"rerun: {doc['command']}")
        return
    rows = []
    for text in args.configs:
        cfg = parse_config(text, args.preset)
        t0 = time.perf_counter()
        runs, s = run_to_precision(cfg, target_se_deg=args.target_se,
                                   seeds_min=args.seeds_min, seeds_max=args.seeds_max,
                                   workers=args.workers, store=store, progress=False)
        wall = time.perf_counter() - t0
        row = {"config": text, "grains": cfg.resolved().particle_count,
               "mean_deg": s["mean_deg"], "se_deg": s["se_deg"], "sd_deg": s["spread_deg"],
               "seeds": s["seeds"], "runs": s["runs"], "reached": s["reached"],
               "refused": s.get("refused"), "heap_height_d50": s["heap"]["height_d50"],
               "wall_s": wall, "computed": sum(not r.cached for r in runs),
               "run_wall_s_mean": float(np.mean([r.wall_s for r in runs])),
               "steps_mean": float(np.mean([r.steps for r in runs])),
               "height_mm_mean": float(np.nanmean([r.height_mm for r in runs])),
               "angles_deg": [r.mean_deg for r in runs],
               "warnings": sorted({w for r in runs for w in r.warnings
                                   if "not touching" not in w})}
        if args.estimators:
            row["bands"] = band_table(runs)
        rows.append(row)
        print(f"{text}: {row['grains']} grains, {s['mean_deg']:.2f} +/- {s['se_deg']:.2f} deg "
              f"(sd {s['spread_deg']:.2f}, {s['seeds']} seeds, target "
              f"{'reached' if s['reached'] else 'NOT reached'}), {wall:.1f} s wall "
              f"({row['computed']} runs computed, {row['run_wall_s_mean']:.1f} s a run), "
              f"pile {row['height_mm_mean']:.1f} mm", flush=True)
        for band, b in row.get("bands", {}).items():
            print(f"    band {band}: mean {b['mean_deg']:.2f}, sd {b['sd_deg']:.2f} "
                  f"({b['n']} piles)")
    load = os.getloadavg()
    doc = {"rows": rows, "workers": args.workers, "loadavg": load,
           "command": "python benchmarks/funnel_standard.py " + " ".join(argv or sys.argv[1:])}
    (out / "funnel_standard.json").write_text(json.dumps(doc, indent=2))
    print("\n| configuration | grains | mean deg | se deg | seed sd deg | seeds | wall s |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['config']} | {r['grains']} | {r['mean_deg']:.2f} | {r['se_deg']:.2f} | "
              f"{r['sd_deg']:.2f} | {r['seeds']} | {r['wall_s']:.0f} |")
    print(f"load average at the end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"rerun: {doc['command']}  (delete {out} to time again)")


if __name__ == "__main__":
    main()
