"""Where one funnel pour's time goes: kernel, neighbour rebuilds, clump integration, checks.

Runs one pour of a ``labkit dem repose`` configuration (default: the standard preset, Sile
uniform, friction 0.5, seed 0) on one core and reports its wall time, the kernel's share,
the engine's disk-steps/s, rebuilds and listed pairs per disk. With ``--parts`` it also saves
the state at a few points of the pour (``--marks`` steps) and times, on each saved state, a
neighbour-list build, a step of the clump integration, a step of the free-ball integration,
and a step of the whole kernel with the bodies frozen (dt = 1e-13 s: forces and integration
without rebuilds), so the per-step cost splits into its parts.

Run::

    taskset -c 0 python benchmarks/funnel_profile.py [--config Sile/uniform/0.5]
        [--preset standard] [--seed 0] [--parts] [--marks 30000 60000 100000] [--threads 2]
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import dem.simulation as S  # noqa: E402
from dem.integration import integrate_clumps, integrate_free  # noqa: E402
from dem.neighbours import build_pairs  # noqa: E402
from labkit.simulate import ReposeConfig  # noqa: E402
from labkit.simulate.runner import run_repose, warm_kernels  # noqa: E402


def best_time(f, *a, seconds=0.3, reps=5):
    """Shortest mean time of ``f(*a)`` over ``reps`` rounds of ``seconds`` each, s."""
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        k = 0
        while time.perf_counter() - t0 < seconds:
            f(*a)
            k += 1
        best = min(best, (time.perf_counter() - t0) / k)
    return best


def parts(path: str) -> dict:
    """Per-step cost of the kernel's parts on a saved state, microseconds."""
    sim = S.Simulation.load_checkpoint(path)
    sim.run(steps=1)
    b, c = sim._b, sim._c
    L = sim._lists
    out = {"balls": sim.n_balls, "pairs": len(L[0]), "wall_pairs": len(L[3])}
    dx = b["x"][L[1]] - b["x"][L[0]]
    dy = b["y"][L[1]] - b["y"][L[0]]
    rs = b["r"][L[0]] + b["r"][L[1]]
    out["touching"] = int(np.sum(dx * dx + dy * dy < rs * rs))
    out["build_pairs_us"] = 1e6 * best_time(build_pairs, b["x"], b["y"], b["r"], b["clump"],
                                            sim._skin, L[0], L[1], L[2])
    if sim.n_clumps:
        # on copies: the timing must not move the saved state
        args = (sim._fx.copy(), sim._fy.copy(), sim._mz.copy(), b["x"].copy(), b["y"].copy(),
                b["vx"].copy(), b["vy"].copy(), b["w"].copy(), b["th"].copy(), b["xref"],
                b["yref"], b["ih2"], c["cx"].copy(), c["cy"].copy(), c["cvx"].copy(),
                c["cvy"].copy(), c["cw"].copy(), c["cth"].copy(), c["ccs"].copy(), c["csn"].copy(),
                c["c_inv_m"], c["c_inv_I"], c["c_start"], c["c_count"], c["c_members"],
                b["dx0"], b["dy0"], 0.0, 0.0, sim.local_damping, 0.0, 0, sim.n_clumps)
        out["clumps_us"] = 1e6 * best_time(integrate_clumps, *args)
    fargs = (sim._fx.copy(), sim._fy.copy(), sim._mz.copy(), b["x"].copy(), b["y"].copy(),
             b["vx"].copy(), b["vy"].copy(), b["w"].copy(), b["th"].copy(), b["inv_m"],
             b["inv_I"], b["clump"], b["xref"], b["yref"], b["ih2"], 0.0, 0.0,
             sim.local_damping, 0.0, 0, sim.n_balls)
    out["free_us"] = 1e6 * best_time(integrate_free, *fargs)
    sim.dt = 1e-13
    t0 = time.perf_counter()
    sim.run(steps=5000, check_every=5000)
    out["frozen_step_us"] = 1e6 * (time.perf_counter() - t0) / 5000
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="Sile/uniform/0.5", help="SAND/GRADING/FRICTION")
    ap.add_argument("--preset", default="standard")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--parts", action="store_true", help="also time the kernel's parts")
    ap.add_argument("--threads", type=int, default=1, help="threads of the one run")
    ap.add_argument("--marks", type=int, nargs="+", default=[30000, 60000, 100000],
                    help="steps at which --parts saves the state")
    args = ap.parse_args(argv)
    sand, grading, mu = args.config.split("/")
    cfg = ReposeConfig(sand=sand, grading=grading, friction=float(mu), preset=args.preset)
    warm_kernels([cfg])

    tally = collections.Counter()
    saved = {}
    tmp = tempfile.mkdtemp(prefix="funnel_profile_")
    call = S.Simulation._call

    def timed_call(self, n):
        t0 = time.perf_counter()
        k = call(self, n)
        tally["kernel_s"] += time.perf_counter() - t0
        tally["steps"] += k
        tally["disk_steps"] += self.n_balls * k
        tally["pair_steps"] += len(self._lists[0]) * k
        tally["rebuilds"] = self._stats["rebuilds"]
        if args.parts:
            for m in args.marks:
                if tally["steps"] >= m and m not in saved:
                    saved[m] = os.path.join(tmp, f"state_{m}.npz")
                    self.save_checkpoint(saved[m])
        return k

    S.Simulation._call = timed_call
    t0 = time.perf_counter()
    run = run_repose(cfg, seed=args.seed, keep_arrays=False, threads=args.threads)
    wall = time.perf_counter() - t0
    S.Simulation._call = call
    print(f"load average {os.getloadavg()[0]:.2f}; {args.preset} {args.config} seed {args.seed}, "
          f"{args.threads} thread(s)")
    every = tally["steps"] / max(tally["rebuilds"], 1)
    print(f"angle {run.mean_deg:.2f} deg; wall {wall:.2f} s; kernel {tally['kernel_s']:.2f} s "
          f"({100 * tally['kernel_s'] / wall:.0f} %); {tally['steps']:,} steps; "
          f"{tally['rebuilds']:,} rebuilds (one every {every:.0f} steps)")
    print(f"disk-steps/s in the kernel {tally['disk_steps'] / tally['kernel_s']:.3g}; "
          f"listed pairs per disk {tally['pair_steps'] / tally['disk_steps']:.2f}")
    for m, path in sorted(saved.items()):
        p = parts(path)
        print(f"at step {m:,}: " + ", ".join(
            f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}" for k, v in p.items()))


if __name__ == "__main__":
    main()
