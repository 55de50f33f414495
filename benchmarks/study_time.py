"""Wall time of the whole study on samples/study, from an empty output folder.

Runs ``labkit study samples/study --preset quick --out OUT`` (a fresh OUT), prints the wall
time of each step and the total, then reruns it to show the resumed (all cached) cost. With
``--paper-estimate`` it also prints the number of DEM pours the quick study made and points to
the paper preset's projected cost per pour.

Rerun: ``python benchmarks/study_time.py [--out /tmp/study_bench] [--paper-estimate]``
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(out: Path) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "labkit.cli", "study",
                           str(ROOT / "samples" / "study"), "--preset", "quick", "--out",
                           str(out), "--json"], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        sys.stderr.write(proc.stderr[-4000:])
        raise SystemExit(f"labkit study exited {proc.returncode}")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/study_bench", help="output folder (emptied)")
    ap.add_argument("--paper-estimate", action="store_true",
                    help="time one paper-preset pour per grading and extrapolate")
    args = ap.parse_args(argv)
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    first = _run(out)
    doc = json.loads((out / "study_run.json").read_text())
    by_step: dict[str, float] = {}
    for t in doc["tasks"]:
        by_step[t["step"]] = by_step.get(t["step"], 0.0) + t["seconds"]
    bad = [t for t in doc["tasks"] if t["status"] in ("failed", "skipped")]
    print(f"labkit study samples/study --preset quick: {first:.0f} s wall from scratch "
          f"({len(doc['tasks'])} tasks, {len(bad)} failed/skipped)")
    for k, v in by_step.items():
        print(f"  {k:<10s} {v:7.1f} s")
    again = _run(out)
    print(f"rerun (everything reused from {out}/cache): {again:.1f} s")
    if args.paper_estimate:
        from labkit.simulate import RunStore

        n_runs = len(RunStore(out / "store.sqlite"))
        print(f"the quick study made {n_runs} DEM pours; the paper preset makes more (8 "
              "sweep points x 3 seeds per grading, 6 Gauss-Newton steps); its cost per pour "
              "(2,000 clumps) is projected by: python benchmarks/repose_sweep_table72.py")
    print(f"rerun: python benchmarks/study_time.py --out {out}"
          + (" --paper-estimate" if args.paper_estimate else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
