"""Wall time of the thesis Table 7.2 sweep: 5 sands x 5 frictions, paper preset (2,000 four-ball
clumps, 200 mm drop), one seed.

``--mode estimate`` (default) measures the engine's throughput on one paper-size pour for a short
stretch of simulated time (fill + the first part of the pour, where all 8,000 disks are in
the simulation) and projects the sweep from it: steps per run = simulated time per run / dt,
with the simulated time per run taken from ``--sim-per-run`` (default: measured on the quick
preset's pours, scaled; see below) -- state the projection, not a measurement.
``--mode full`` runs the whole sweep through ``labkit.simulate.run_sweep`` (resumable) and
reports the measured wall time, steps per second, simulated seconds and time to settle.

Run::

    python benchmarks/repose_sweep_table72.py                    # estimate, ~2-4 min
    python benchmarks/repose_sweep_table72.py --mode one         # one whole paper pour
    python benchmarks/repose_sweep_table72.py --mode full --workers 2 --out out/table72
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.simulate import SANDS, ReposeConfig, grid  # noqa: E402

FRICTIONS = [0.5, 0.6, 0.7, 0.8, 0.9]


def estimate(args):
    from dem.scenarios import ContactSpec, FunnelGeometry, funnel_pour
    from labkit.simulate.runner import pour_grains

    cfg = ReposeConfig(sand="Sile", friction=0.5, preset="paper").resolved()
    grains = pour_grains(cfg, 0)
    c = cfg.contact
    spec = ContactSpec(law=c.model, youngs_modulus=c.youngs_modulus_pa, poisson=c.poisson,
                       restitution=c.restitution, dt=c.time_step_s)
    t0 = time.perf_counter()
    res = funnel_pour(grains, friction=0.5, base_friction=0.5, contact=spec,
                      geometry=FunnelGeometry(), settle_ke_fraction=cfg.settle_ke_fraction,
                      max_time=args.probe_s, fill_time_max=args.probe_s, seed=0)
    wall = time.perf_counter() - t0
    sps = res.steps / wall
    disk_sps = sps * res.n_disks
    steps_per_run = args.sim_per_run / res.dt
    run_s = steps_per_run / sps
    n_runs = len(SANDS) * len(FRICTIONS)
    sweep_s = n_runs * run_s / args.workers
    doc = {"mode": "estimate", "disks": res.n_disks, "grains": res.n_grains, "dt_s": res.dt,
           "probe_steps": res.steps, "probe_simulated_s": res.simulated_s,
           "probe_wall_s": wall, "steps_per_s": sps, "disk_steps_per_s": disk_sps,
           "assumed_simulated_s_per_run": args.sim_per_run,
           "projected_run_wall_s": run_s, "runs": n_runs, "workers": args.workers,
           "projected_sweep_wall_s": sweep_s}
    print(f"probe: {res.n_grains} grains = {res.n_disks} disks, dt {res.dt:.2e} s, "
          f"{res.steps} steps ({res.simulated_s:.3f} s simulated) in {wall:.1f} s: "
          f"{sps:.0f} steps/s = {disk_sps:.2e} disk-steps/s")
    print(f"assumed {args.sim_per_run:.1f} s simulated per pour (fill, 200 mm fall, pour of 2000 "
          f"grains through the 9 mm tip, settle) = {steps_per_run:.3g} steps -> "
          f"{run_s / 60:.0f} min per run; {n_runs} runs on {args.workers} cores -> "
          f"{sweep_s / 3600:.1f} h (goal 0.5 h)")
    return doc


def one(args):
    """One whole paper pour of the sweep, measured; the sweep projected as 25 such runs."""
    from labkit.simulate import run_repose

    cfg = ReposeConfig(sand=args.sand, friction=args.friction, preset="paper")
    if args.local_damping is not None:
        cfg = cfg.with_params({"contact.local_damping": args.local_damping})
    r = run_repose(cfg, seed=0, keep_arrays=False, png_path=Path(args.out) / "one_pile.png")
    n_runs = len(SANDS) * len(FRICTIONS)
    sweep_s = n_runs * r.wall_s / args.workers
    doc = {"mode": "one", "sand": args.sand, "friction": args.friction,
           "local_damping": cfg.resolved().contact.local_damping,
           "mean_deg": r.mean_deg, "left_deg": r.left_deg, "right_deg": r.right_deg,
           "grains": r.particles_total, "disks": r.disks, "dt_s": r.dt_s, "steps": r.steps,
           "simulated_s": r.simulated_s, "fill_s": r.fill_s, "pour_s": r.pour_s,
           "settle_s": r.settle_s, "settled": r.settled, "taps": r.taps, "lost": r.lost,
           "wall_s": r.wall_s, "steps_per_s": r.steps_per_s,
           "disk_steps_per_s": r.steps_per_s * r.disks, "phase_wall_s": r.phase_wall_s,
           "peak_overlap": r.peak_overlap, "warnings": list(r.warnings),
           "projected_sweep_wall_s": sweep_s, "workers": args.workers}
    print(f"{args.sand} mu={args.friction}: {r.mean_deg:.1f} deg (L {r.left_deg:.1f}, "
          f"R {r.right_deg:.1f}); {r.particles_total} grains = {r.disks} disks, "
          f"dt {r.dt_s:.2e} s, {r.steps} steps = {r.simulated_s:.2f} s simulated (pour "
          f"{r.pour_s:.2f} s, settled {r.settled} at {r.settle_s:.2f} s, {r.taps} taps) in "
          f"{r.wall_s:.0f} s: {r.steps_per_s:.0f} steps/s; phases "
          + ", ".join(f"{k} {v:.0f} s" for k, v in r.phase_wall_s.items()))
    print(f"projected sweep: {n_runs} such runs on {args.workers} cores -> "
          f"{sweep_s / 3600:.2f} h (goal 0.5 h)")
    return doc


def full(args):
    from labkit.simulate import run_sweep

    cfgs = grid(ReposeConfig(preset="paper"), sands=SANDS, gradings=["uniform"],
                frictions=FRICTIONS)
    t0 = time.perf_counter()
    runs, summary, paths = run_sweep(cfgs, 1, args.out, workers=args.workers)
    wall = time.perf_counter() - t0
    steps = np.array([r.steps for r in runs])
    doc = {"mode": "full", "runs": len(runs), "wall_s": wall,
           "run_wall_s": [r.wall_s for r in runs],
           "steps_per_s_mean": float(np.mean([r.steps_per_s for r in runs])),
           "simulated_s_mean": float(np.mean([r.simulated_s for r in runs])),
           "settle_s_mean": float(np.mean([r.settle_s for r in runs])),
           "steps_mean": float(steps.mean()), "paths": {k: str(v) for k, v in paths.items()}}
    print(f"{len(runs)} runs in {wall / 60:.1f} min on {args.workers} workers; "
          f"{doc['steps_per_s_mean']:.0f} steps/s, {doc['simulated_s_mean']:.2f} s simulated, "
          f"settle {doc['settle_s_mean']:.2f} s per run")
    doc["against_pfc2d"] = against_pfc2d(runs)
    return doc


def against_pfc2d(runs) -> dict:
    """Our angle beside PFC2D's (thesis Table 7.2) per sand and friction, and each one's
    slope dtheta/dmu (least squares over the frictions run), printed as a table."""
    from funnel_standard import slope_ci

    from labkit.simulate.sweep import pfc2d_reference

    def slope(points):
        """Least-squares slope (equal weights) and its 95 % half width, deg per unit."""
        mus = [m for m in FRICTIONS if m in points and np.isfinite(points[m])]
        if len(mus) < 2:
            return float("nan"), float("nan")
        return slope_ci(mus, [points[m] for m in mus], np.ones(len(mus)))

    ref = pfc2d_reference().query("grading == 'uniform'")
    out, diffs = {}, []
    print("| sand | " + " | ".join(f"mu {m}" for m in FRICTIONS)
          + " | dtheta/dmu ours | PFC2D |")
    print("|---|" + "---|" * (len(FRICTIONS) + 2))
    for sand in SANDS:
        ours = {round(r.config.friction, 3): r.mean_deg for r in runs if r.config.sand == sand}
        pfc = {round(float(f), 3): float(a) for f, a in
               ref.query("sand == @sand")[["friction", "repose_deg"]].itertuples(index=False)}
        mus = [m for m in FRICTIONS if m in ours and np.isfinite(ours[m])]
        (b, half), (pb, _) = slope(ours), slope(pfc)
        cells = [f"{ours.get(m, float('nan')):.1f} ({pfc.get(m, float('nan')):.1f})"
                 for m in FRICTIONS]
        print(f"| {sand} | " + " | ".join(cells) + f" | {b:+.1f} | {pb:+.1f} |")
        diffs += [ours[m] - pfc[m] for m in mus if m in pfc]
        out[sand] = {"ours_deg": ours, "pfc2d_deg": pfc, "slope_deg_per_unit": b,
                     "slope_ci95_half_width": half, "pfc2d_slope_deg_per_unit": pb}
    d = np.array(diffs)
    print(f"ours - PFC2D over {d.size} points: mean {d.mean():+.2f} deg, mean |diff| "
          f"{np.abs(d).mean():.2f} deg (one seed a point; angle deg, PFC2D in brackets)")
    out["mean_diff_deg"] = float(d.mean()) if d.size else None
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=["estimate", "one", "full"], default="estimate",
                    help="estimate: short probe; one: one whole paper pour, measured, and the "
                         "sweep projected from it; full: the whole sweep")
    ap.add_argument("--sand", default="Meric", help="sand of --mode one (default Meric)")
    ap.add_argument("--friction", type=float, default=0.7,
                    help="friction of --mode one (default 0.7, mid-sweep)")
    ap.add_argument("--workers", type=int, default=2, help="cores used (default 2)")
    ap.add_argument("--probe-s", type=float, default=0.01,
                    help="simulated seconds of fill and of pour in the probe (default 0.01)")
    ap.add_argument("--sim-per-run", type=float, default=2.5,
                    help="simulated seconds a paper pour needs (default 2.5: LAMMPS's "
                         "2,000-disk pour takes 2.5-2.8 s)")
    ap.add_argument("--local-damping", type=float, default=None,
                    help="PFC local damping of --mode one (default: the paper preset's 0; "
                         "PFC2D's default is 0.7)")
    ap.add_argument("--out", default="out/bench_table72", help="output folder")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"estimate": estimate, "one": one, "full": full}[args.mode](args)
    (out / f"table72_{args.mode}.json").write_text(json.dumps(doc, indent=2))
    print(f"rerun: python benchmarks/repose_sweep_table72.py --mode {args.mode} "
          f"--workers {args.workers}")


if __name__ == "__main__":
    main()
