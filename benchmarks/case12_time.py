"""Wall time of a 12-row drum case on the users' path, from synthesis to the added effect.

Issue 18's cost target: a 12-row case from ``labkit synth measurements`` to ``labkit
validate --with EFFECT`` in <= 5 min wall on the 2-core machine, at the drum's settings
(``samples/hidden/model.toml``: 150 grains, Fr 0.1, two seeds a row). The design is the
issue's: disks and two-ball clumps x three base materials x two sieve ranges (12 rows),
with a numeric ``humidity_percent`` column no effect uses (drawn with ``--seed``). The truth
is the model's set-up at friction ``--friction`` with one hidden effect (``--effect``, at
``--strength``). Every command runs from an empty output folder and store, as a new user
would run it, and the script prints each command's wall time, the diagnosis's first line,
the re-fitted parameters against the truth and the RMSE before and after.

Rerun: ``python benchmarks/case12_time.py [--out /tmp/case12] [--effect rolling_resistance
--strength 0.2] [--workers 2]``
"""

from __future__ import annotations

import argparse
import itertools
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "samples" / "hidden" / "model.toml"
#: The model file's parameter each hidden effect sets.
PARAM = {"rolling_resistance": "effects.rolling_resistance.mu_r",
         "cohesion": "effects.cohesion.surface_energy"}
SIEVES = {"No.16-No.40": 0.8, "No.30-No.50": 0.45}


def write_case(folder: Path, effect: str, strength: float, friction: float,
               seed: int) -> None:
    """``design.csv`` (12 rows) and ``truth.toml`` (the model's set-up and conditions, the
    truth's friction and effect) in ``folder``."""
    rng = np.random.default_rng(seed)
    lines = ["test_id,balls_per_clump,base_material,sieve_range,d50_mm,humidity_percent"]
    for k, (bpc, mat, sieve) in enumerate(itertools.product(
            (1, 2), ("glass", "rubber", "steel"), SIEVES)):
        lines.append(f"T{k + 1},{bpc},{mat},{sieve},{SIEVES[sieve]},"
                     f"{rng.uniform(20.0, 80.0):.1f}")
    (folder / "design.csv").write_text("\n".join(lines) + "\n")
    model = MODEL.read_text()
    setup = model[:model.index("[effects]")]
    conditions = model[model.index("[conditions.columns]"):model.index("[[calibrate]]")]
    group, key = PARAM[effect].rsplit(".", 1)
    truth = (setup.replace("[setup]\n", f"[setup]\nfriction = {friction}\n", 1)
             + f"[{group}]\n{key} = {strength}\n\n" + conditions)
    (folder / "truth.toml").write_text(truth)


def _labkit(args: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "labkit.cli", *args], capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-3000:] + proc.stderr[-3000:])
        raise SystemExit(f"labkit {args[0]} exited {proc.returncode}")
    return wall, proc.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="/tmp/case12", help="work folder (emptied first)")
    ap.add_argument("--effect", default="rolling_resistance", choices=sorted(PARAM))
    ap.add_argument("--strength", type=float, default=0.2)
    ap.add_argument("--friction", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=2412, help="draws the humidity column")
    ap.add_argument("--noise", type=float, default=0.5, help="measurement noise, deg")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    work = Path(args.out)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    write_case(work, args.effect, args.strength, args.friction, args.seed)
    w = ["--workers", str(args.workers)]
    times = {}
    times["synth"], _ = _labkit(["synth", "measurements", "--truth", str(work / "truth.toml"),
                                 "--design", str(work / "design.csv"), "--noise",
                                 str(args.noise), "--out", str(work / "meas.csv"), *w])
    out = work / "out"
    times["diagnose"], text = _labkit(["diagnose", str(work / "meas.csv"), "--model",
                                       str(MODEL), "--out", str(out), *w])
    verdicts = ("missing effect", "no effect", "unexplained", "partly")
    first = next((ln for ln in text.splitlines() if ln.startswith(verdicts)),
                 text.splitlines()[-1] if text else "")
    times["validate --with"], _ = _labkit(["validate", str(work / "meas.csv"), "--model",
                                           str(MODEL), "--with", args.effect, "--out",
                                           str(out), "--json", *w])
    hist = json.loads((out / "history.json").read_text())["steps"]
    total = sum(times.values())
    print(f"12-row drum case, truth friction {args.friction} + {args.effect} "
          f"{args.strength:g}; noise {args.noise} deg; {args.workers} workers")
    print("diagnosis: " + first)
    for s in hist:
        par = ", ".join(f"{k}={v:.4g}" for k, v in s.get("parameters", {}).items())
        print(f"  step {s['label']:<24} RMSE {s['rmse_deg']:.2f} deg  {par}")
    print(", ".join(f"{k} {v:.0f} s" for k, v in times.items())
          + f"; total {total:.0f} s ({total / 60:.1f} min; issue 18's target 5 min: "
          + ("met" if total <= 300 else "not met") + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
