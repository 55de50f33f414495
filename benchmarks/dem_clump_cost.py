"""Cost of a DEM step against the number of balls per clump (for sizing clump libraries).

The same number of member disks (default 2,000, radius 0.5 mm, Hertz E = 1e7 Pa) is arranged
as free balls or as clumps of k overlapping members (a row, spacing 0.6 r), dropped in a box
and run for a fixed number of steps. Prints CPU seconds per step, per member-ball-step and per
clump-step. CPU time (not wall time) because the machine is shared.

Run: python benchmarks/dem_clump_cost.py [--members 2000] [--steps 30000] [--k 1 2 4 8]
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def build(k, members, r=0.5e-3, seed=0):
    import dem

    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), tangential_damping=1.0,
                         seed=seed)
    m = sim.add_material("grain", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.5, restitution=0.5)
    n_bodies = members // k
    length = (k - 1) * 0.6 * r + 2 * r
    pitch = length + 0.5 * r
    ncol = int(np.ceil(np.sqrt(n_bodies * pitch / (2.5 * r))))
    idx = np.arange(n_bodies)
    x = (idx % ncol + 0.5) * pitch
    y = (idx // ncol + 0.5) * 2.5 * r
    if k == 1:
        sim.add_balls(x, y, np.full(n_bodies, r), material=m)
    else:
        tpl = np.column_stack([(np.arange(k) - (k - 1) / 2) * 0.6 * r, np.zeros(k),
                               np.full(k, r)])
        rng = np.random.default_rng(seed)
        sim.add_clumps([tpl], np.zeros(n_bodies, int), x, y,
                       angle=rng.uniform(-0.1, 0.1, n_bodies), material=m)
    W = ncol * pitch
    sim.add_polyline([(0.0, 1.0), (0.0, 0.0), (W, 0.0), (W, 1.0)], material=m)
    return sim, n_bodies


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=2000, help="member disks in total")
    ap.add_argument("--steps", type=int, default=30000, help="steps timed per case")
    ap.add_argument("--k", type=int, nargs="+", default=[1, 2, 4, 8], help="balls per clump")
    args = ap.parse_args(argv)
    base = None
    for k in args.k:
        sim, nb = build(k, args.members)
        sim.run(steps=1)
        c0 = time.process_time()
        sim.run(steps=args.steps, check_every=args.steps)
        cpu = (time.process_time() - c0) / args.steps
        per_member = cpu / sim.n_balls
        base = base or per_member
        ncont = sim.snapshot().contact_i.size
        print(f"k={k:2d}: {sim.n_balls} members in {nb} bodies, {ncont} contacts at the end | "
              f"{1e6 * cpu:.1f} us/step | "
              f"{1e9 * per_member:.1f} ns per member-step (x{per_member / base:.2f} of free "
              f"balls) | {1e9 * cpu / nb:.1f} ns per body-step | dt {sim.dt:.3g} s", flush=True)
    print("rerun: python benchmarks/dem_clump_cost.py " + " ".join(sys.argv[1:]))


if __name__ == "__main__":
    main()
