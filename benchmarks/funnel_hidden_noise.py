"""The funnel hidden-effect check's noise: seed-to-seed sd and cost per run of the standard
design's configurations on the funnel test (``labkit.validation.hidden.FUNNEL_SETUP``).

Run:  python benchmarks/funnel_hidden_noise.py --store out/hid_funnel/measure.sqlite \\
          [--seeds 1,2,3,4,5,6,7,8] [--settle 1e-4] [--pooled] [--crn 0.5 0.4]

Without ``--pooled``/``--crn`` it runs (or reuses from the store) the design's four
base-model configurations (disks / two-ball clumps x No.16-No.40 / No.30-No.50) at the
truths' friction and prints per configuration the seed mean, sd and seconds a run.
``--pooled`` reads every configuration in the store that has at least 8 seeds (for example
after ``benchmarks/diagnose_hidden.py --test funnel`` wrote to the same store) and pools
the seed variance per shape and sieve class; ``--crn A B`` prints, per base
configuration, the seed-by-seed correlation between friction A and B (common random
numbers: does a seed's pile keep its deviation when the friction changes?).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.simulate.config import ReposeConfig  # noqa: E402
from labkit.simulate.runner import run_many  # noqa: E402
from labkit.simulate.store import RunStore  # noqa: E402
from labkit.validation.hidden import FUNNEL_SETUP, SIEVE_RANGES, STANDARD_TRUTH  # noqa: E402


def measure(store, seeds, settle=None):
    """Seed mean, sd and s a run of the four base configurations at the truths' friction."""
    setup = dict(FUNNEL_SETUP)
    if settle is not None:
        setup["settle_ke_fraction"] = settle
    for bpc in (1, 2):
        for sieve, lk in SIEVE_RANGES.items():
            flat = {**setup, "friction": STANDARD_TRUTH["friction"], "balls_per_clump": bpc,
                    **lk}
            t = time.perf_counter()
            runs = run_many([ReposeConfig().with_params(flat)], seeds, store=store,
                            progress=False, workers=1)
            w = time.perf_counter() - t
            a = np.array([r.mean_deg for r in runs], float)
            new = sum(not r.cached for r in runs)
            per = f"{w / new:.1f} s a run ({new} new)" if new else "all reused"
            print(f"balls_per_clump {bpc} {sieve}: mean {np.nanmean(a):.2f} sd "
                  f"{np.nanstd(a, ddof=1):.2f} deg over {len(a)} seeds; {per}; angles "
                  f"{np.round(a, 2).tolist()}", flush=True)


def _stored(path):
    """The store's runs grouped by configuration: its config, angle per seed, wall times."""
    out = {}
    for row in RunStore(path).rows():
        rec = out.setdefault(row["config_hash"], {"config": row["config"], "angles": {},
                                                  "wall": []})
        rec["angles"][row["seed"]] = row["result"].get("mean_deg")
        rec["wall"].append(row["wall_s"])
    return out


def pooled(path, min_seeds=8):
    """Seed variance pooled per shape and sieve class over the store's configurations
    at the standard settling (those run with another ``settle_ke_fraction`` are left out)."""
    groups, walls, allv = {}, [], []
    for rec in _stored(path).values():
        c = rec["config"]
        if c.get("settle_ke_fraction") is not None:
            continue
        walls += [w for w in rec["wall"] if w]
        a = np.array([np.nan if x is None else x for x in rec["angles"].values()], float)
        if np.isfinite(a).sum() < min_seeds:
            continue
        v = float(np.nanvar(a, ddof=1))
        key = (c["balls_per_clump"], "No.30-No.50" if c.get("grading") == "custom"
               else "No.16-No.40")
        groups.setdefault(key, []).append(v)
        allv.append(v)
    for key, v in sorted(groups.items()):
        print(f"balls_per_clump {key[0]} {key[1]}: {len(v)} configurations, pooled sd "
              f"{np.sqrt(np.mean(v)):.2f} deg (each {np.round(np.sqrt(v), 2).tolist()})")
    print(f"all: {len(allv)} configurations, pooled sd {np.sqrt(np.mean(allv)):.2f} deg; "
          f"{len(walls)} runs at the preset's settling in the store, {np.mean(walls):.2f} s a "
          f"run on average "
          f"(median {np.median(walls):.2f})")


def crn(path, fa, fb):
    """Seed-by-seed angles of the base configurations at frictions ``fa`` and ``fb``."""
    d = {}
    for rec in _stored(path).values():
        c = rec["config"]
        if c.get("effects") or c.get("settle_ke_fraction") or c.get("base_friction"):
            continue
        d.setdefault((c["balls_per_clump"], c.get("grading")), {})[
            round(c["friction"], 4)] = rec
    for key, byf in sorted(d.items()):
        if fa not in byf or fb not in byf:
            continue
        ang = {f: byf[f]["angles"] for f in (fa, fb)}
        common = sorted(set(ang[fa]) & set(ang[fb]))
        a = np.array([ang[fa][s] for s in common])
        b = np.array([ang[fb][s] for s in common])
        print(f"balls_per_clump {key[0]} {key[1]}, seeds {common}: correlation "
              f"{np.corrcoef(a, b)[0, 1]:.2f}; sd {a.std(ddof=1):.2f} / {b.std(ddof=1):.2f}; "
              f"paired difference {np.mean(b - a):+.2f} (sd {(b - a).std(ddof=1):.2f}) deg")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--store", required=True, help="run store (SQLite)")
    ap.add_argument("--seeds", default="1,2,3,4,5,6,7,8", help="seeds (comma list)")
    ap.add_argument("--settle", type=float, default=None,
                    help="settle_ke_fraction instead of the preset's")
    ap.add_argument("--pooled", action="store_true", help="pool the store's seed variance")
    ap.add_argument("--crn", nargs=2, type=float, metavar=("A", "B"),
                    help="seed-by-seed correlation between frictions A and B")
    args = ap.parse_args(argv)
    if args.pooled:
        pooled(args.store)
    if args.crn:
        crn(args.store, *args.crn)
    if not (args.pooled or args.crn):
        measure(args.store, [int(s) for s in args.seeds.split(",")], args.settle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
