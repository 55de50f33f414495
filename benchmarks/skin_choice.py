"""Wall time of whole pours at fixed Verlet skins against the automatic one (``dem.skin``).

The skin changes a run's cost, never its result: each line prints the angle and the steps,
which must be the same for every skin. A fixed skin is given in median grain radii (the
scenarios' rule before the automatic skin: 0.7), patched into
``dem.scenarios.ContactSpec.simulation``; ``auto`` is the engine's choice.

Run (one core, idle machine; one process per skin so each loads its kernel alike)::

    taskset -c 0 python benchmarks/skin_choice.py --skins 0.7 0.35 auto \\
        [--config Sile/uniform/0.5] [--geometry funnel|drum] [--preset standard] [--seeds 0 1]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def one(skin: str, config: str, geometry: str, preset: str, seeds: list[int]) -> None:
    import numpy as np

    import dem.scenarios.funnel as F
    from labkit.simulate import ReposeConfig
    from labkit.simulate.runner import run_repose, warm_kernels

    orig = F.ContactSpec.simulation

    def simulation(self, radius, *, inertia, threads, seed, skin=None, max_overlap=0.5):
        s = "auto" if fixed is None else fixed * float(np.median(radius))
        return orig(self, radius, inertia=inertia, threads=threads, seed=seed, skin=s,
                    max_overlap=max_overlap)

    fixed = None if skin == "auto" else float(skin)
    F.ContactSpec.simulation = simulation
    sand, grading, mu = config.split("/")
    cfg = ReposeConfig(sand=sand, grading=grading, friction=float(mu), preset=preset,
                       geometry=geometry)
    warm_kernels([cfg])
    for seed in seeds:
        t0 = time.perf_counter()
        r = run_repose(cfg, seed=seed, keep_arrays=False)
        print(f"skin {skin}: {preset} {geometry} {config} seed {seed}: wall "
              f"{time.perf_counter() - t0:.2f} s, angle {r.mean_deg:.2f} deg, {r.steps} steps, "
              f"load {os.getloadavg()[0]:.2f}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skins", nargs="+", default=["0.7", "0.35", "auto"])
    ap.add_argument("--config", default="Sile/uniform/0.5", help="SAND/GRADING/FRICTION")
    ap.add_argument("--geometry", default="funnel", choices=["funnel", "drum"])
    ap.add_argument("--preset", default="standard")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        one(args.one, args.config, args.geometry, args.preset, args.seeds)
        return
    for skin in args.skins:
        subprocess.run([sys.executable, __file__, "--one", skin, "--config", args.config,
                        "--geometry", args.geometry, "--preset", args.preset, "--seeds",
                        *map(str, args.seeds)], check=True)


if __name__ == "__main__":
    main()
