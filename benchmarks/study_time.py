"""Wall time of the whole study on samples/study, from an empty output folder.

Runs ``labkit study samples/study --preset PRESET --out OUT`` (a fresh OUT; ``--preset``
quick by default, or standard for the full-precision study), prints the wall time of each
step and the total, then reruns it to show the resumed (all cached) cost. With
``--paper-estimate`` it also prints the number of DEM pours the quick study made and points to
the paper preset's projected cost per pour. ``--progress OUT`` reads a study that is still
running (or was interrupted) instead: each finished task's time from its cache file, and the
DEM runs in its store with their wall time.

Rerun: ``python benchmarks/study_time.py [--out /tmp/study_bench] [--preset standard]
[--paper-estimate]`` or ``python benchmarks/study_time.py --progress OUT``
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


def _run(out: Path, preset: str = "quick") -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "labkit.cli", "study",
                           str(ROOT / "samples" / "study"), "--preset", preset, "--out",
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
    ap.add_argument("--preset", default="quick", choices=["quick", "standard", "paper"])
    ap.add_argument("--progress", metavar="OUT", default=None,
                    help="report a running or interrupted study's finished tasks and runs")
    args = ap.parse_args(argv)
    if args.progress:
        return progress(Path(args.progress))
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    first = _run(out, args.preset)
    doc = json.loads((out / "study_run.json").read_text())
    by_step: dict[str, float] = {}
    for t in doc["tasks"]:
        by_step[t["step"]] = by_step.get(t["step"], 0.0) + t["seconds"]
    bad = [t for t in doc["tasks"] if t["status"] in ("failed", "skipped")]
    print(f"labkit study samples/study --preset {args.preset}: {first:.0f} s wall from scratch "
          f"({len(doc['tasks'])} tasks, {len(bad)} failed/skipped)")
    for k, v in by_step.items():
        print(f"  {k:<10s} {v:7.1f} s")
    again = _run(out, args.preset)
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


def progress(out: Path) -> int:
    """Finished tasks of a study folder (from their cache files) and its DEM runs."""
    import sqlite3

    rows = []
    for f in sorted((out / "cache").glob("*/*.json")):
        doc = json.loads(f.read_text())
        rows.append((doc["step"], doc["target"], float(doc.get("seconds", 0.0))))
    total = sum(r[2] for r in rows)
    print(f"{out}: {len(rows)} task(s) finished, {total:.0f} s of task time")
    for step, target, sec in rows:
        print(f"  {step:<10s} {target:<10s} {sec:8.1f} s")
    db = out / "store.sqlite"
    if db.is_file():
        con = sqlite3.connect(db)
        try:
            n, wall = con.execute("SELECT COUNT(*), SUM(wall_s) FROM runs").fetchone()
        finally:
            con.close()
        print(f"store: {n} DEM run(s), {wall or 0:.0f} s of run time (summed over workers)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
