"""Speed of ``labkit shape``: 100 photos of 6 grains (1000 x 1400 px, 1.4 Mpx) on N workers.

    PYTHONPATH=. python benchmarks/shape_speed.py [--photos 100] [--jobs 2] [--figures]

Generates the photos once (in a temporary folder; not timed), then times the whole command
(`labkit.cli.main(["shape", ...])`: reading, segmentation, measurement, outline file, CSVs,
and with --figures the annotated photos and chart). Prints wall time, CPU time of this
process and its workers, grains per second, and the issue's target (< 15 s on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--photos", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--figures", action="store_true")
    args = ap.parse_args()

    import pandas as pd

    from labkit.cli import main as cli
    from labkit.shape.synth import write_photo_folder

    tmp = Path(tempfile.mkdtemp(prefix="shape_speed_"))
    folder = tmp / "photos"
    t0 = time.perf_counter()
    write_photo_folder(folder, n_photos=args.photos, seed=77, n_grains=6, inscribed_px=70.0,
                       shape=(1000, 1400), px_per_mm=100.0)
    t_gen = time.perf_counter() - t0
    os.environ["LABKIT_PROGRESS"] = "0"
    cmd = ["shape", str(folder), "--px-per-mm", "100", "--out", str(tmp / "out"),
           "--jobs", str(args.jobs)]
    if not args.figures:
        cmd.append("--no-figures")
    r0s, r0c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    code = cli(cmd)
    wall = time.perf_counter() - t0
    r1s, r1c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime
              for a, b in ((r0s, r1s), (r0c, r1c)))
    n = len(pd.read_csv(tmp / "out" / "grains.csv"))
    load = os.getloadavg()[0]
    print(f"photos {args.photos} (1000 x 1400 px), grains measured {n}, exit code {code}")
    print(f"generation {t_gen:.1f} s (not timed)")
    print(f"labkit shape, {args.jobs} workers{', with figures' if args.figures else ''}: "
          f"wall {wall:.2f} s, CPU {cpu:.2f} s, {n / wall:.1f} grains/s, "
          f"{args.photos / wall:.2f} photos/s")
    print(f"load average at the end {load:.1f} on {os.cpu_count()} CPUs "
          f"(a shared machine inflates wall time)")
    met = "met" if wall * 100 / args.photos < 15 else "NOT met"
    print(f"target: 100 photos < 15 s on 2 cores -> {met} (wall, scaled to 100 photos)")
    print(f"rerun: PYTHONPATH=. python benchmarks/shape_speed.py --photos {args.photos} "
          f"--jobs {args.jobs}{' --figures' if args.figures else ''}")


if __name__ == "__main__":
    main()
