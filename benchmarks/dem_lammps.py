"""Speed benchmark: our DEM engine against LAMMPS on the peers problem (../shared/peers/).

N polydisperse disks (r 0.42-1.19 mm, 2650 kg/m^3, sphere mass) released in a box (floor and
two side walls), Hertz-Mindlin E = 1e7 Pa, nu = 0.3, mu = 0.6, dt = 3.5e-6 s; deposition
(steps 0-40,000) and the whole run to 100,000 steps (dense bed). Both codes start from the same
``init_N.data`` (gen_init.py) in the same run. Prints particle-steps/s of each code and the
ratio, the kinetic energy at step 20,000 of both (must agree within a few percent), our
first-call compile time (fresh Numba cache) and our two-thread speed-up.

Matching LAMMPS (29 Sep 2021, ``pair granular`` / ``fix wall/gran``) exactly:
- ``damping tsuji`` reads the number after E as a restitution and converts it with the Tsuji
  polynomial: the input's 0.341 becomes alpha = 0.5128 (restitution 0.477 for this law);
- ``fix wall/gran hertz/material`` uses E/(2(1 - nu)) as the wall's effective modulus (the
  pair style uses E/(2(1 - nu^2))); we set that pair coefficient explicitly;
- ``fix nve/sphere disc`` integrates rotation with I = m r^2 / 2 (mass of spheres);
- LAMMPS's ``ke`` is translational kinetic energy.
Our tangential law is PFC's incremental shear force; LAMMPS's ``mindlin`` keeps a shear
displacement; both cap at mu Fn.

Run (from the repository root; needs ``lmp`` on PATH):
    python benchmarks/dem_lammps.py                    # N = 2000, both phases
    python benchmarks/dem_lammps.py --n 2000 8000 --phases deposition
    python benchmarks/dem_lammps.py --n 8000 --phases deposition --two-cores --repeat 5

``--two-cores`` adds LAMMPS on two MPI ranks (``mpirun``) and two one-thread copies of ours
run at once, each pinned to its core: what this machine gives two independent jobs is the
ceiling for two threads in one. ``--repeat`` runs the whole round several times and reports
the median and range of each ratio, every ratio taken within one round: this machine's
speed drifts by tens of per cent from one minute to the next, for LAMMPS as for us.
"""

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

PEERS = os.path.join(ROOT, "..", "shared", "peers")
E, NU, MU, DT, RHO = 1.0e7, 0.3, 0.6, 3.5e-6, 2650.0
LAMMPS_COR = 0.341      # the value bench_lammps.in passes to damping tsuji
PHASES = {"deposition": 40_000, "dense": 100_000}


def tsuji_poly(e):
    c = [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218]
    return sum(ck * e**k for k, ck in enumerate(c))


def read_data(path):
    """LAMMPS ``atom_style sphere`` data file: returns (x, y, r, width, top)."""
    with open(path) as f:
        lines = f.read().splitlines()
    xhi = yhi = None
    rows = []
    in_atoms = False
    for ln in lines:
        if ln.endswith("xlo xhi"):
            xhi = float(ln.split()[1])
        elif ln.endswith("ylo yhi"):
            yhi = float(ln.split()[1])
        elif ln.startswith("Atoms"):
            in_atoms = True
        elif in_atoms and ln.strip():
            p = ln.split()
            rows.append((int(p[0]), float(p[2]), float(p[4]), float(p[5])))
    rows.sort()
    a = np.array(rows)
    return a[:, 2].copy(), a[:, 3].copy(), 0.5 * a[:, 1].copy(), xhi, yhi


def build_sim(x, y, r, width, top, threads=1):
    import dem

    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), dt=DT, inertia="sphere",
                         threads=threads, tangential_damping=1.0, skin=0.21e-3)
    g = sim.add_material("disk", density=RHO, youngs_modulus=E, poisson=NU)
    w = sim.add_material("wall", density=RHO, youngs_modulus=E, poisson=NU)
    alpha = tsuji_poly(LAMMPS_COR)
    sim.set_pair(g, g, friction=MU, damping=alpha)
    # LAMMPS wall: E_eff = E / (2 (1 - nu)); G_eff as for two disks
    sim.set_pair(g, w, friction=MU, damping=alpha, normal_coef=E / (2 * (1 - NU)),
                 shear_coef=E / (4 * (2 - NU) * (1 + NU)))
    sim.add_balls(x, y, r, material=g, beta=0.5)
    H = 20 * top
    sim.add_polyline([(0.0, H), (0.0, 0.0), (width, 0.0), (width, H)], material=w)
    return sim


#: On several threads the disks are renumbered along space every this many steps
#: (``Simulation.renumber``), as LAMMPS sorts its atoms every 1,000 steps by default
#: (``atom_modify sort``).
SORT_EVERY = 1000


def run_ours(datafile, steps, threads=1, barrier=None):
    x, y, r, width, top = read_data(datafile)
    sim = build_sim(x, y, r, width, top, threads)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # busy-machine warning for threads
        sim.run(steps=1)                   # compile / load the kernel outside the timing
    if barrier is not None:
        barrier.wait()                     # the copies of run_copies start timing together
    ke = {}
    t0 = time.perf_counter()
    c0 = time.process_time()
    done = 1
    for mark in sorted({min(20_000, steps), steps}):
        if mark <= done:
            continue
        if threads > 1:
            while done < mark:
                k = min(SORT_EVERY, mark - done)
                sim.run(steps=k, check_every=k)
                sim.renumber()
                done += k
        else:
            sim.run(steps=mark - done, check_every=mark - done)
        done = mark
        ke[mark] = sim.translational_kinetic_energy()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return {"n": x.shape[0], "steps": steps - 1, "wall": wall, "cpu": cpu,
            "ke20k": ke.get(20_000), "rate": x.shape[0] * (steps - 1) / wall,
            "rate_cpu": x.shape[0] * (steps - 1) / cpu, "rebuilds": sim.rebuild_count()}


def _copy(datafile, steps, cpu, barrier, queue):
    os.sched_setaffinity(0, {cpu})
    queue.put(run_ours(datafile, steps, barrier=barrier))


def run_copies(datafile, steps, copies):
    """``copies`` one-thread runs of ours at once, each on its own core, timed together: what
    the machine gives independent work on that many cores (shared caches, memory bandwidth,
    the host's scheduling of the virtual cores), the ceiling for threads in one run.
    Returns the copies' results."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(copies), ctx.Queue()
    cpus = sorted(os.sched_getaffinity(0))
    procs = [ctx.Process(target=_copy, args=(datafile, steps, cpus[k % len(cpus)], barrier,
                                             queue)) for k in range(copies)]
    for p in procs:
        p.start()
    out = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    return out


def run_lammps(workdir, n, steps, ranks=1):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = ["lmp", "-var", "N", str(n), "-var", "steps", str(steps), "-in",
           os.path.join(PEERS, "bench_lammps.in"), "-log", "none"]
    if ranks > 1:
        # LAMMPS's own parallelism: a spatial decomposition over MPI ranks
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks), *cmd]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True,
                         check=True).stdout
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+)", out).group(1))
    ke = None
    for ln in out.splitlines():
        p = ln.split()
        if len(p) >= 4 and p[0] == "20000" and p[1] == str(n):
            ke = float(p[2])
    # CPU time of the whole process (setup included), so its CPU rate is a slight underestimate
    return {"n": n, "steps": steps, "wall": loop, "cpu": cpu, "ke20k": ke,
            "rate": n * steps / loop, "rate_cpu": n * steps / cpu}


def compile_time():
    """First-call time of our kernel with an empty Numba cache, in a fresh interpreter."""
    d = tempfile.mkdtemp(prefix="dem_cold_")
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(d, "numba"),
               DEM_KERNEL_CACHE=os.path.join(d, "kernels"), PYTHONPATH=ROOT)
    code = ("import time, numpy as np; t=time.perf_counter(); import sys; "
            f"sys.path.insert(0, {HERE!r}); import dem_lammps as b; "
            "s=b.build_sim(np.array([1e-3]), np.array([2e-3]), np.array([1e-3]), 5e-3, 5e-3); "
            "s.run(steps=1); print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    shutil.rmtree(d, ignore_errors=True)
    return float(out.strip().splitlines()[-1])


def _measure(datafile, work, n, ph, steps, args):
    """One round: ours on one thread, LAMMPS on one rank, ours on two threads, and with
    ``--two-cores`` two copies of ours at once and LAMMPS on two ranks; prints its lines
    and returns the results (None for what was skipped)."""
    ours = run_ours(datafile, steps)
    ts = args.thread_steps or steps
    one = ours if ts == steps else None
    two = copies = lmp2 = None
    lmp = None if args.no_lammps or not shutil.which("lmp") else run_lammps(work, n, steps)
    if not args.no_threads:
        one = one or run_ours(datafile, ts)
        two = run_ours(datafile, ts, threads=2)
        two["speedup"] = two["rate"] / one["rate"]
        two["steps_timed"] = ts
    if args.two_cores:
        one = one or run_ours(datafile, ts)
        copies = run_copies(datafile, ts, 2)
        copies = {"rates": [c["rate"] for c in copies],
                  "ceiling": sum(c["rate"] for c in copies) / one["rate"]}
        if lmp and shutil.which("mpirun"):
            lmp2 = run_lammps(work, n, steps, ranks=2)
            lmp2["speedup"] = lmp2["rate"] / lmp["rate"]
    line = (f"N={n:6d} {ph:10s} {steps:6d} steps | ours {ours['rate']:.3g} p-steps/s "
            f"({ours['wall']:.2f} s wall; {ours['rate_cpu']:.3g} per CPU-s; "
            f"{ours['rebuilds']} list builds)")
    if lmp:
        line += (f" | LAMMPS {lmp['rate']:.3g} ({lmp['wall']:.2f} s wall; "
                 f"{lmp['rate_cpu']:.3g} per CPU-s) | ours/LAMMPS wall "
                 f"{ours['rate'] / lmp['rate']:.2f}, "
                 f"CPU {ours['rate_cpu'] / lmp['rate_cpu']:.2f}")
    if two:
        line += (f" | 2 threads {two['rate']:.3g} (wall speed-up x{two['speedup']:.2f} "
                 f"over the first {two['steps_timed']} steps)")
    print(line, flush=True)
    if copies:
        each = " + ".join(f"{r:.3g}" for r in copies["rates"])
        line = (f"    two cores: two one-thread copies of ours at once {each} = "
                f"x{copies['ceiling']:.2f} one alone (the ceiling for 2 threads)")
        if lmp2:
            line += (f"; LAMMPS on 2 MPI ranks {lmp2['rate']:.3g} = x{lmp2['speedup']:.2f} "
                     "one rank")
            if two:
                line += f"; ours 2 threads / LAMMPS 2 ranks {two['rate'] / lmp2['rate']:.2f}"
        print(line, flush=True)
    if lmp and lmp["ke20k"] and ours["ke20k"]:
        dev = ours["ke20k"] / lmp["ke20k"] - 1
        print(f"    KE at step 20000: ours {ours['ke20k']:.5g} J, LAMMPS "
              f"{lmp['ke20k']:.5g} J ({100 * dev:+.2f} %)", flush=True)
    return {"ours": ours, "two": two, "lmp": lmp, "copies": copies, "lmp2": lmp2}


def _print_medians(n, ph, reps):
    """Median and range over the rounds of each ratio; each ratio is taken within one
    round (runs minutes apart on a machine whose speed drifts by tens of per cent)."""
    def stat(vals):
        vals = [v for v in vals if v is not None]
        if not vals:
            return None
        return f"{np.median(vals):.2f} ({min(vals):.2f}-{max(vals):.2f})"

    parts = {
        "ours/LAMMPS": stat([m["ours"]["rate"] / m["lmp"]["rate"] if m["lmp"] else None
                             for m in reps]),
        "2 threads / 1": stat([m["two"]["speedup"] if m["two"] else None for m in reps]),
        "two copies / one (ceiling)": stat([m["copies"]["ceiling"] if m["copies"] else None
                                            for m in reps]),
        "LAMMPS 2 ranks / 1": stat([m["lmp2"]["speedup"] if m["lmp2"] else None
                                    for m in reps]),
        "ours 2 threads / LAMMPS 2 ranks": stat(
            [m["two"]["rate"] / m["lmp2"]["rate"] if m["two"] and m["lmp2"] else None
             for m in reps]),
    }
    print(f"N={n:6d} {ph}: median (range) over {len(reps)} rounds: "
          + "; ".join(f"{k} {v}" for k, v in parts.items() if v), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2000], help="particle counts")
    ap.add_argument("--phases", nargs="+", default=["deposition", "dense"],
                    choices=sorted(PHASES), help="deposition = 40k steps, dense = 100k steps")
    ap.add_argument("--no-lammps", action="store_true", help="skip the LAMMPS runs")
    ap.add_argument("--no-threads", action="store_true", help="skip the two-thread runs")
    ap.add_argument("--thread-steps", type=int, default=None,
                    help="time the 1- and 2-thread comparison on this many steps only")
    ap.add_argument("--workdir", default=None, help="folder for init_N.data (default: temp)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="rounds per N and phase; with more than one, the median and range "
                         "of each ratio over the rounds")
    ap.add_argument("--two-cores", action="store_true",
                    help="also time LAMMPS on 2 MPI ranks and two one-thread copies of ours "
                         "at once (the machine's ceiling for two threads)")
    args = ap.parse_args(argv)
    work = args.workdir or tempfile.mkdtemp(prefix="dem_bench_")
    os.makedirs(work, exist_ok=True)
    print(f"cold first-call compile (fresh Numba cache): {compile_time():.1f} s")
    rows = []
    for n in args.n:
        subprocess.run([sys.executable, os.path.join(PEERS, "gen_init.py"), str(n)], cwd=work,
                       check=True, capture_output=True)
        datafile = os.path.join(work, f"init_{n}.data")
        for ph in args.phases:
            steps = PHASES[ph]
            reps = [_measure(datafile, work, n, ph, steps, args) for _ in range(args.repeat)]
            rows.extend((n, ph, m["ours"], m["two"], m["lmp"]) for m in reps)
            if args.repeat > 1:
                _print_medians(n, ph, reps)
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          "(wall-clock rates are only comparable on an idle machine)")
    print("rerun: python benchmarks/dem_lammps.py " + " ".join(sys.argv[1:]))
    return rows


if __name__ == "__main__":
    main()
