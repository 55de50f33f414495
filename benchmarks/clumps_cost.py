"""DEM cost per step against the number of balls per clump, for the same number of grains.

The same grains (count, radii 0.42-1.19 mm as the thesis's No.16-No.40 model, G_s 2.65,
Hertz-Mindlin E = 1e7 Pa, nu = 0.3, friction 0.5, restitution 0.5) are poured into a box as
plain balls and as clumps of N = 1, 2, 4, 8, 16 disks fitted to a Sile-shaped grain
(R = 0.46, S = 0.65, thesis Table 4.2), each clump of the same mass as the ball it replaces
(labkit.clumps.place_clumps). Every run uses the same time step (``--dt``, below a quarter of
every run's critical step), so the cost per step compares like with like; the engine's
critical step of each N is printed too, since smaller member disks also force a smaller step.

Measured: the grains are first deposited (untimed, with local damping until they rest: the
first call also compiles the kernels), then the process CPU time of ``--steps`` undamped
steps of the settled bed is taken (CPU time, since the machine may be shared): seconds per
step, microseconds per grain-step and per member-disk-step, contacts per grain, and the
ratio to plain balls. The N = 4 bed is rendered to PNG when ``--png`` is given.

Run:  python benchmarks/clumps_cost.py [--grains 1000] [--steps 4000] [--png out/pile.png]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dem  # noqa: E402
from labkit.clumps import ClumpPacker, chart_outline, normalise_disks, place_clumps  # noqa: E402

NS = (1, 2, 4, 8, 16)
RHO = 2650.0
E = 1e7
NU = 0.3


def grains(n, seed=0):
    """Ball centres on a loose lattice in a box, radii uniform 0.42-1.19 mm."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.42e-3, 1.19e-3, n)
    spacing = 2 * 1.19e-3 * 1.7  # room for clumps to turn freely (they reach ~1.5 r)
    cols = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    x = (k % cols + 0.5) * spacing
    y = (k // cols + 0.5) * spacing + 2e-3
    return x, y, r, cols * spacing


def build(kind, n_balls, x, y, r, width, dt=None, template=None):
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), dt=dt, inertia="sphere")
    sand = sim.add_material("sand", density=RHO, youngs_modulus=E, poisson=NU)
    wall = sim.add_material("plate", density=RHO, youngs_modulus=E, poisson=NU)
    sim.set_pair(sand, sand, friction=0.5, restitution=0.5)
    sim.set_pair(sand, wall, friction=0.5, restitution=0.5)
    top = float(y.max() + 3e-3)
    sim.add_polyline([(0.0, top), (0.0, 0.0), (width, 0.0), (width, top)], material=wall)
    if kind == "balls":
        sim.add_balls(x, y, r, material=sand)
    else:
        p = place_clumps(x, y, r, [template], seed=0, tolerance=0.0)
        sim.add_clumps(material=sand, **p.add_clumps_kwargs())
    return sim


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=1000, help="grains (balls or clumps)")
    ap.add_argument("--steps", type=int, default=4000, help="timed steps per run")
    ap.add_argument("--dt", type=float, default=3.5e-6,
                    help="time step of every run, s (default 3.5e-6, the peers' benchmark)")
    ap.add_argument("--png", default=None, help="render the N = 4 run's last state here")
    args = ap.parse_args(argv)

    x, y, r, width = grains(args.grains)
    outline = chart_outline(0.46, 0.65).outline
    packer = ClumpPacker(outline)
    templates = {n: normalise_disks(packer.fit(n)[0])[0] for n in NS}
    ious = {n: packer.fit(n)[1] for n in NS}

    runs = [("balls", 1, None)] + [("clumps", n, templates[n]) for n in NS]
    crit = {}
    for kind, n, tpl in runs:
        crit[(kind, n)] = build(kind, n, x, y, r, width, template=tpl).critical_time_step()
    dt = args.dt
    print(f"{args.grains} grains, dt = {dt:.3e} s for every run, {args.steps} timed steps "
          "of the settled bed; threads = 1")
    print(f"{'grains as':<14} {'IoU':>6} {'members':>8} {'crit dt s':>10} {'deposit':>9} "
          f"{'contacts':>8} "
          f"{'s/step':>10} {'us/grain-step':>14} {'us/disk-step':>13} {'x balls':>8}")
    base = None
    rows = []
    fall = np.sqrt(2 * float(y.max()) / 9.81)
    max_deposit = int(6.0 * fall / dt)
    print(f"deposit: local damping 0.5 until the kinetic energy is below 1e-6 of the potential "
          f"energy released (at most {max_deposit} steps), untimed")
    for kind, n, tpl in runs:
        sim = build(kind, n, x, y, r, width, dt=dt, template=tpl)
        sim.local_damping = 0.5  # settles fast; the timed phase runs undamped
        e_ref = abs(sim.potential_energy())
        done = sim.run(steps=max_deposit,
                       until=lambda s, e=e_ref: s.kinetic_energy() < 1e-6 * e,
                       check_every=2000)
        sim.local_damping = 0.0
        # CPU time of this process: the machine is shared, wall time would count the others
        t0 = time.process_time()
        sim.run(steps=args.steps)
        wall = time.process_time() - t0
        contacts = len(sim.snapshot().contact_i) / args.grains
        per_step = wall / args.steps
        base = base or per_step
        label = "balls" if kind == "balls" else f"{n}-disk clumps"
        iou = "" if kind == "balls" else f"{ious[n]:.3f}"
        print(f"{label:<14} {iou:>6} {sim.n_balls:>8d} {crit[(kind, n)]:>10.3e} {done:>9d} "
              f"{contacts:>8.2f} "
              f"{per_step:>10.3e} {per_step / args.grains * 1e6:>14.3f} "
              f"{per_step / sim.n_balls * 1e6:>13.3f} {per_step / base:>8.2f}")
        rows.append((label, n, per_step))
        if args.png and kind == "clumps" and n == 4:
            dem.render_png(sim.snapshot(), args.png)
            print(f"  rendered {args.png}")
    # Cost model: per step ~ a + b * members
    members = np.array([args.grains * n for _, n, _ in rows[1:]], float)
    cost = np.array([c for _, _, c in rows[1:]])
    b, a = np.polyfit(members, cost, 1)
    print(f"\nfit over the clump runs: s/step = {a:.3e} + {b:.3e} * member disks "
          f"({b * 1e6:.3f} us per member disk-step)")
    print(f"rerun: python benchmarks/clumps_cost.py --grains {args.grains} --steps {args.steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
