"""How long OpenMP threads spin at a barrier: two-thread speed idle and beside a busy process.

A step of the engine on several threads has two parallel regions tens of microseconds apart.
A thread that reaches the end of one first either spins (keeps its core) or sleeps (gives it
up and pays a wake-up). GNU OpenMP spins ``GOMP_SPINCOUNT`` iterations, then sleeps;
``OMP_WAIT_POLICY=PASSIVE`` sleeps at once. Idle, spinning saves the wake-ups; beside
another busy process (a second test worker, another run of a sweep) a spinning thread holds
the core its partner needs to finish, until the scheduler's time slice ends.

For each setting, in a fresh interpreter (libgomp reads it once), the peers' deposition
problem (``dem_lammps.py``: N polydisperse disks, 20,000 steps) runs on one thread and on two
threads, idle and then beside one busy-looping process; it prints particle-steps/s and the
two-thread speed-up over one thread in the same condition.

Run (idle machine): ``python benchmarks/omp_wait.py [--n 8000] [--steps 20000]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PEERS = os.path.join(ROOT, "..", "shared", "peers")

SETTINGS = {
    "active": {"OMP_WAIT_POLICY": "ACTIVE"},
    "spin 100000": {"GOMP_SPINCOUNT": "100000"},
    "spin 10000": {"GOMP_SPINCOUNT": "10000"},
    "spin 1000": {"GOMP_SPINCOUNT": "1000"},
    "passive": {"OMP_WAIT_POLICY": "PASSIVE"},
}

_CHILD = """
import json, sys
sys.path.insert(0, {here!r})
import dem_lammps as b
out = {{}}
for th in (1, 2):
    r = b.run_ours({data!r}, {steps}, threads=th)
    out[th] = r["rate"]
print(json.dumps(out))
"""


def _one(setting: dict, data: str, steps: int) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY", "KMP_BLOCKTIME")}
    env.update(setting)
    env["PYTHONPATH"] = ROOT
    code = _CHILD.format(here=HERE, data=data, steps=steps)
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], env=env,
                         capture_output=True, text=True, check=True).stdout
    return {int(k): v for k, v in json.loads(out.strip().splitlines()[-1]).items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8000, help="disks")
    ap.add_argument("--steps", type=int, default=20000, help="steps timed")
    ap.add_argument("--settings", nargs="+", choices=sorted(SETTINGS), default=None,
                    help="the settings to run (default: all); the engine's own is spin 1000")
    args = ap.parse_args(argv)
    work = tempfile.mkdtemp(prefix="omp_wait_")
    subprocess.run([sys.executable, os.path.join(PEERS, "gen_init.py"), str(args.n)],
                   cwd=work, check=True, capture_output=True)
    data = os.path.join(work, f"init_{args.n}.data")
    print(f"load average at the start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; "
          f"N = {args.n}, {args.steps} steps")
    _one(SETTINGS["passive"], data, 200)   # fill the kernel cache outside the timings
    for name, setting in SETTINGS.items():
        if args.settings and name not in args.settings:
            continue
        idle = _one(setting, data, args.steps)
        busy_proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        try:
            time.sleep(0.5)
            busy = _one(setting, data, args.steps)
        finally:
            busy_proc.kill()
            busy_proc.wait()
        print(f"{name:12s} idle: 1 thread {idle[1]:.3g}, 2 threads {idle[2]:.3g} "
              f"(x{idle[2] / idle[1]:.2f}) | beside a busy process: 1 thread {busy[1]:.3g}, "
              f"2 threads {busy[2]:.3g} (x{busy[2] / busy[1]:.2f})", flush=True)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
