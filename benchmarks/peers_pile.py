"""Our engine on the peers' LAMMPS plain-disk pile pour, beside LAMMPS and PFC2D.

The pour of ``shared/peers/repose_lammps.in``: 2,000 disks, radius U(0.42, 1.19) mm, 2650 kg/m^3,
Hertz-Mindlin E = 1e7 Pa, nu = 0.3, restitution 0.5, tangential damping 1.0, dt = 3.5e-6 s,
inserted 27 at a time into a 9 mm wide region 200-250 mm above a 600 mm floor at 2 m/s; four
cases: mu 0.6 / 0.9, without and with rolling resistance (mu_r 0.1). Each pile is measured
twice: with ``labkit.repose.measure_model_pile`` (our photo method) and with the peers'
``analyze_pile.py`` method (2 mm bins, crown at 90 %, flanks in 25-75 % of the height), so the
comparison with LAMMPS uses the same reading.

The peers' reading is taken on the disks resting on the floor (y > 0, |x| <= 300 mm): LAMMPS
loses the disks that roll off the floor's ends (they leave its box), ours fall into troughs.

With ``--workers 1`` the cases run one after another and the table, the JSON and the figure
are rewritten after each case, so a stopped run keeps what it measured. Writes
``<out>/peers_pile.json``, ``<out>/peers_pile.md``, ``<out>/peers_pile.png`` and the final
disks ``<out>/pile_<case>.npz`` (x, y, r in m).

Run (one case is 2,000 disks, about 2.5-3.5 s of physical time, 0.7-1 million steps)::

    python benchmarks/peers_pile.py [--particles 2000] [--workers 1] [--cases 0 1 2 3]
        [--out out/bench_peers]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from labkit.fileio import save_figure, write_json, write_text  # noqa: E402
from labkit.simulate import ReposeConfig, run_many  # noqa: E402

#: LAMMPS (peers' README, one seed each) and PFC2D (thesis Section 7.1), mean angle, deg.
LAMMPS = {(0.6, 0.0): 15.2, (0.9, 0.0): 18.5, (0.6, 0.1): 23.2, (0.9, 0.1): 22.7}
LAMMPS_WALL_S = {(0.6, 0.0): 90, (0.9, 0.0): 127, (0.6, 0.1): 117, (0.9, 0.1): 157}
PFC2D = {(0.6, 0.0): 18.0, (0.9, 0.0): 25.0}


CASES = [(0.6, 0.0), (0.9, 0.0), (0.6, 0.1), (0.9, 0.1)]


def peers_angle(x, y, r, binw=2.0e-3, lo=0.25, hi=0.75, detail=False):
    """``shared/peers/analyze_pile.py``'s reading, on arrays (m): (left, right, mean) deg.

    With ``detail`` also returns the bin surface and the two fitted lines (for the figure).
    """
    keep = (y - r) < 0.15
    x, y, r = x[keep], y[keep], r[keep]
    k = np.floor(x / binw).astype(int)
    top = {}
    for kk, v in zip(k, y + r, strict=True):
        top[kk] = max(top.get(kk, 0.0), v)
    h = max(top.values())
    crown = [kk for kk, v in top.items() if v >= 0.9 * h]
    kl, kr = min(crown), max(crown)

    def fit(pts):
        if len(pts) <= 2:
            return math.nan, None
        p = np.array(pts)
        coef = np.polyfit(p[:, 0], p[:, 1], 1)
        return math.degrees(math.atan(abs(coef[0]))), (coef, p[:, 0].min(), p[:, 0].max())

    left = [((kk + 0.5) * binw, v) for kk, v in top.items() if kk < kl and lo * h <= v <= hi * h]
    right = [((kk + 0.5) * binw, v) for kk, v in top.items() if kk > kr and lo * h <= v <= hi * h]
    (a, la), (b, lb) = fit(left), fit(right)
    if detail:
        bins = sorted(top)
        surf = np.array([((kk + 0.5) * binw, top[kk]) for kk in bins])
        return a, b, 0.5 * (a + b), {"surface": surf, "lines": (la, lb), "height": h}
    return a, b, 0.5 * (a + b)


def case_name(mu, mur):
    return f"mu {mu}, " + (f"rolling {mur}" if mur else "no rolling")


def case_tag(mu, mur):
    return f"mu{mu:g}_mur{mur:g}".replace(".", "")


def floor_disks(run):
    """Final disks on the floor (m): what LAMMPS would still hold in its box."""
    x, y, r = run.x_m, run.y_m, run.r_m
    sel = run.on_plate if run.on_plate is not None else (y > 0.0) & (np.abs(x) <= 0.3)
    return x[sel], y[sel], r[sel]


def loadavg():
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:  # pragma: no cover - not on this platform
        return "n/a"


def row_of(mu, mur, r):
    if r.x_m is not None:
        pl, pr, pm = peers_angle(*floor_disks(r))
    else:
        pl, pr, pm = (math.nan,) * 3
    return {"case": case_name(mu, mur), "mu": mu, "mu_r": mur,
            "ours_deg": r.mean_deg, "ours_left_deg": r.left_deg,
            "ours_right_deg": r.right_deg, "peers_reading_deg": pm,
            "peers_reading_left_deg": pl, "peers_reading_right_deg": pr,
            "lammps_deg": LAMMPS[(mu, mur)], "lammps_wall_s": LAMMPS_WALL_S[(mu, mur)],
            "pfc2d_deg": PFC2D.get((mu, mur)), "wall_s": r.wall_s, "steps": r.steps,
            "steps_per_s": r.steps_per_s, "disk_steps_per_s": r.steps_per_s * r.disks,
            "simulated_s": r.simulated_s, "last_insert_s": r.pour_s,
            "settle_after_last_insert_s": r.simulated_s - r.pour_s,
            "settled": r.settled, "ke_final_j": r.ke_final_j, "lost": r.lost,
            "height_mm": r.height_mm, "base_width_mm": r.base_width_mm,
            "cached": r.cached, "warnings": list(r.warnings), "log": list(r.log),
            "phase_wall_s": dict(r.phase_wall_s)}


def fmt(v, spec=".1f"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def table_md(rows):
    lines = ["| case | ours deg (photo method, L/R) | ours deg (peers' reading, L/R) | LAMMPS deg "
             "| PFC2D deg | our wall s | steps | steps/s | simulated s | settle s after last "
             "insertion | settled | lost | LAMMPS wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for w in rows:
        lines.append(
            f"| {w['case']} | {fmt(w['ours_deg'])} ({fmt(w['ours_left_deg'])}/"
            f"{fmt(w['ours_right_deg'])}) | {fmt(w['peers_reading_deg'])} "
            f"({fmt(w['peers_reading_left_deg'])}/{fmt(w['peers_reading_right_deg'])}) | "
            f"{fmt(w['lammps_deg'])} | {fmt(w['pfc2d_deg'])} | {w['wall_s']:.0f} | "
            f"{w['steps']:,} | {w['steps_per_s']:,.0f} | {w['simulated_s']:.2f} | "
            f"{w['settle_after_last_insert_s']:.2f} | {'yes' if w['settled'] else 'no'} | "
            f"{w['lost']} | {w['lammps_wall_s']} |")
    return "\n".join(lines) + "\n"


def plot(done, target):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    fig, axes = plt.subplots(len(done), 1, figsize=(8, 1.9 * len(done)), squeeze=False)
    for ax, (mu, mur, r) in zip(axes[:, 0], done, strict=True):
        x, y, rad = floor_disks(r)
        ax.add_collection(PatchCollection([Circle((a * 1e3, b * 1e3), c * 1e3)
                                           for a, b, c in zip(x, y, rad, strict=True)],
                                          facecolor="0.6", edgecolor="none"))
        pl, pr, pm, d = peers_angle(x, y, rad, detail=True)
        s = d["surface"]
        ax.plot(s[:, 0] * 1e3, s[:, 1] * 1e3, color="tab:blue", lw=0.6)
        for line in d["lines"]:
            if line is not None:
                coef, x0, x1 = line
                xx = np.array([x0, x1])
                ax.plot(xx * 1e3, np.polyval(coef, xx) * 1e3, color="tab:red", lw=1.2)
        ax.set_xlim(-150, 150)
        ax.set_ylim(0, max(60.0, d["height"] * 1e3 * 1.15))
        ax.set_aspect("equal")
        ax.set_title(f"{case_name(mu, mur)}: ours {fmt(r.mean_deg)} deg (photo), "
                     f"{fmt(pm)} deg (peers' reading); LAMMPS {LAMMPS[(mu, mur)]} deg",
                     fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("x, mm", fontsize=8)
    fig.tight_layout()
    save_figure(fig, target, dpi=90)
    plt.close(fig)


def write_outputs(out, done, args, wall, loads):
    rows = [row_of(mu, mur, r) for mu, mur, r in done]
    header = (f"{len(done)} of {len(args.cases)} case(s) measured; {args.particles} disks, "
              f"--settle {args.settle:g}, --max-settle-s {args.max_settle_s:g}, "
              f"--workers {args.workers}; disks lost off the plate or thrown out of the "
              f"apparatus (deleted by the scenario, as LAMMPS deletes atoms leaving its box): "
              f"{sum(r.lost for _, _, r in done)}; total wall {wall:.0f} s; "
              f"load average (1/5/15 min) "
              f"at each case start/end: {'; '.join(loads)}\n\n")
    write_text(out / "peers_pile.md", header + table_md(rows))
    write_json(out / "peers_pile.json", {"rows": rows, "wall_s": wall, "loadavg": loads,
                                         "args": vars(args)})
    for mu, mur, r in done:
        if r.x_m is not None:
            np.savez_compressed(out / f"pile_{case_tag(mu, mur)}.npz", x=r.x_m, y=r.y_m,
                                r=r.r_m, on_plate=r.on_plate)
    plot(done, out / "peers_pile.png")
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=2000, help="disks (default 2000)")
    ap.add_argument("--workers", type=int, default=1,
                    help="cases run at once (default 1: one after another)")
    ap.add_argument("--cases", type=int, nargs="+", default=[0, 1, 2, 3],
                    help="which cases, in this order: 0 mu 0.6, 1 mu 0.9, 2 mu 0.6 + rolling "
                         "0.1, 3 mu 0.9 + rolling 0.1 (default all)")
    ap.add_argument("--settle", type=float, default=1e-6,
                    help="stop at KE < this fraction of the PE released (default 1e-6, about "
                         "LAMMPS's 1e-11 J per disk)")
    ap.add_argument("--max-settle-s", type=float, default=1.05,
                    help="most simulated seconds after the last insertion (default 1.05 = "
                         "LAMMPS's 300,000-step settle cap)")
    ap.add_argument("--out", default="out/bench_peers", help="output folder")
    args = ap.parse_args(argv)
    base = ReposeConfig(
        sand="peers", geometry="peers", shape="balls", grading="custom",
        gradation=((0.84, 2.38, 1.0),), density_kg_m3=2650.0, preset="paper",
        particle_count=args.particles, drop_height_mm=200.0, settle_ke_fraction=args.settle,
        max_simulated_s=args.max_settle_s,
        contact={"model": "hertz", "youngs_modulus_pa": 1e7, "poisson": 0.3,
                 "restitution": 0.5, "time_step_s": 3.5e-6, "local_damping": 0.0})
    cases = [CASES[i] for i in args.cases]
    configs = []
    for mu, mur in cases:
        c = base.with_params({"friction": mu})
        if mur:
            c = c.with_params({"effects.rolling_resistance.mu_r": mur})
        configs.append(c)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    done, loads = [], []
    groups = ([[i] for i in range(len(cases))] if args.workers <= 1
              else [list(range(len(cases)))])
    for g in groups:
        load0 = loadavg()
        runs = run_many([configs[i] for i in g], [0], store=out / "runs.sqlite",
                        workers=args.workers, log_dir=out / "logs")
        loads.append(f"{load0} -> {loadavg()}")
        done += [(*cases[i], r) for i, r in zip(g, runs, strict=True)]
        rows = write_outputs(out, done, args, time.perf_counter() - t0, loads)
        w = rows[-1]
        print(f"{w['case']}: ours {fmt(w['ours_deg'])} deg, peers' reading "
              f"{fmt(w['peers_reading_deg'])} deg, LAMMPS {w['lammps_deg']} deg; wall "
              f"{w['wall_s']:.0f} s, {w['steps']} steps, {w['simulated_s']:.2f} s simulated",
              flush=True)
    wall = time.perf_counter() - t0
    print(table_md(rows))
    print(f"total wall {wall:.0f} s ({args.workers} at a time); load {'; '.join(loads)}; "
          f"rerun: python benchmarks/peers_pile.py --particles {args.particles} "
          f"--workers {args.workers} --cases {' '.join(map(str, args.cases))}")


if __name__ == "__main__":
    main()
