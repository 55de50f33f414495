"""Grid sweeps of the virtual test and the thesis's tables and figures (Tables 7.2/7.3,
Figures 7.9/7.10), with the PFC2D values beside ours and the difference."""

from __future__ import annotations

import csv
import itertools
import math
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from labkit.fileio import save_figure, write_csv
from labkit.simulate.config import ReposeConfig
from labkit.simulate.runner import run_many, summarise_seeds

__all__ = ["grid", "pfc2d_reference", "lab_angles", "sweep_frame", "summary_frame",
           "thesis_table", "plot_sweep", "write_sweep_outputs", "run_sweep", "TABLE_NAMES"]

#: Output names per grading: (thesis table, thesis figure).
TABLE_NAMES = {"uniform": ("table_7_2_uniform", "fig_7_9_uniform"),
               "well": ("table_7_3_well", "fig_7_10_well")}


def _read_data(name):
    with resources.files("labkit.simulate").joinpath(f"data/{name}").open() as fh:
        return list(csv.DictReader(fh))


def pfc2d_reference() -> pd.DataFrame:
    """PFC2D angles of the thesis's 4-ball clumps (Tables 7.2, 7.3): grading, friction, sand,
    repose_deg.

    Examples
    --------
    >>> ref = pfc2d_reference()
    >>> float(ref.query("grading == 'uniform' and friction == 0.8 and sand == 'Silivri'")
    ...       .repose_deg.iloc[0])
    31.0
    """
    df = pd.DataFrame(_read_data("repose_pfc2d_clumps.csv"))
    df["friction"] = df["friction"].astype(float)
    df["repose_deg"] = df["repose_deg"].astype(float)
    return df


def lab_angles() -> pd.DataFrame:
    """Lab angles of repose (thesis Table 5.1): sand, grading, sieve_range, repose_deg."""
    df = pd.DataFrame(_read_data("repose_lab.csv"))
    df["repose_deg"] = df["repose_deg"].astype(float)
    return df


def grid(base: ReposeConfig | None = None, *, sands=None, gradings=None, frictions=None,
         params: dict | None = None) -> list[ReposeConfig]:
    """Every combination of sands x gradings x frictions x any dotted parameter's values.

    Examples
    --------
    >>> cs = grid(sands=["Sile", "Meric"], frictions=[0.5, 0.9],
    ...           params={"effects.rolling_resistance.mu_r": [0.0, 0.1]})
    >>> len(cs), cs[-1].sand, cs[-1].friction, cs[-1].get("effects.rolling_resistance.mu_r")
    (8, 'Meric', 0.9, 0.1)
    """
    base = base or ReposeConfig()
    axes = {}
    if sands:
        axes["sand"] = list(sands)
    if gradings:
        axes["grading"] = list(gradings)
    if frictions:
        axes["friction"] = [float(f) for f in frictions]
    for name, values in (params or {}).items():
        axes[name] = list(values)
    if not axes:
        return [base]
    names = list(axes)
    return [base.with_params(dict(zip(names, combo, strict=True)))
            for combo in itertools.product(*(axes[n] for n in names))]


def _swept_params(runs) -> list[str]:
    """Dotted names (beyond sand, grading, friction) whose values differ between runs."""
    names = set()
    for r in runs:
        names.update(r.config.parameter_names())
    out = []
    for n in sorted(names):
        if n in ("sand", "grading", "friction"):
            continue
        vals = {repr(r.config.get(n)) for r in runs}
        if len(vals) > 1:
            out.append(n)
    return out


def sweep_frame(runs) -> pd.DataFrame:
    """One row per run: sand, grading, friction, swept parameters, seed, angles, statistics."""
    extra = _swept_params(runs)
    rows = []
    for r in runs:
        c = r.config
        row = {"sand": c.sand, "grading": c.grading, "friction": c.friction}
        row.update({n: c.get(n) for n in extra})
        row.update(seed=r.seed, mean_deg=r.mean_deg, left_deg=r.left_deg,
                   right_deg=r.right_deg, particles=r.particles, lost=r.lost, taps=r.taps,
                   settled=r.settled, steps=r.steps, simulated_s=r.simulated_s,
                   settle_s=r.settle_s, wall_s=r.wall_s, steps_per_s=r.steps_per_s,
                   cached=r.cached, key=r.key, warnings="; ".join(r.warnings))
        rows.append(row)
    return pd.DataFrame(rows)


def summary_frame(runs) -> pd.DataFrame:
    """Seeds pooled: one row per configuration with mean, spread, PFC2D, difference, lab.

    ``diff_deg = mean_deg - pfc2d_deg`` (ours minus the thesis's PFC2D value at the same
    sand, grading and friction; NaN where the thesis has no value).
    """
    extra = _swept_params(runs)
    groups = {}
    for r in runs:
        c = r.config
        key = (c.sand, c.grading, c.friction) + tuple(repr(c.get(n)) for n in extra)
        groups.setdefault(key, []).append(r)
    ref = pfc2d_reference().set_index(["grading", "friction", "sand"])["repose_deg"]
    lab = lab_angles().set_index(["sand", "grading"])["repose_deg"]
    rows = []
    for rs in groups.values():
        c = rs[0].config
        s = summarise_seeds(rs)
        pfc = ref.get((c.grading, round(c.friction, 6), c.sand), math.nan)
        row = {"sand": c.sand, "grading": c.grading, "friction": c.friction}
        row.update({n: c.get(n) for n in extra})
        row.update(mean_deg=s["mean_deg"], spread_deg=s["spread_deg"], seeds=s["seeds"],
                   left_deg=s["left_deg"], right_deg=s["right_deg"], pfc2d_deg=float(pfc),
                   diff_deg=s["mean_deg"] - float(pfc),
                   lab_deg=float(lab.get((c.sand, c.grading), math.nan)),
                   particles=s["particles"], wall_s=s["wall_s"])
        rows.append(row)
    return pd.DataFrame(rows)


def thesis_table(summary: pd.DataFrame, grading: str) -> pd.DataFrame:
    """Table 7.2 (uniform) / 7.3 (well) form: one row per friction, per sand three columns
    (ours, PFC2D, ours - PFC2D), and a last row with the lab ("experimental") values.

    Rows with other swept parameters are averaged per friction only if those parameters take
    one value; otherwise pass a filtered frame.
    """
    df = summary[summary["grading"] == grading]
    sands = [s for s in ("Sile", "Silivri", "Crushed", "Meric", "Sakarya")
             if s in set(df["sand"])] + sorted(set(df["sand"]) - {
                 "Sile", "Silivri", "Crushed", "Meric", "Sakarya"})
    rows = []
    for mu in sorted(set(df["friction"])):
        row = {"friction": f"{mu:g}"}
        for s in sands:
            sel = df[(df["sand"] == s) & (df["friction"] == mu)]
            ours = float(sel["mean_deg"].mean()) if len(sel) else math.nan
            pfc = float(sel["pfc2d_deg"].mean()) if len(sel) else math.nan
            row[f"{s}_ours_deg"] = round(ours, 1)
            row[f"{s}_spread_deg"] = round(float(sel["spread_deg"].mean()), 1) if len(sel) \
                else math.nan
            row[f"{s}_pfc2d_deg"] = pfc
            row[f"{s}_diff_deg"] = round(ours - pfc, 1)
        rows.append(row)
    lab = lab_angles().set_index(["sand", "grading"])["repose_deg"]
    row = {"friction": "experimental"}
    for s in sands:
        v = float(lab.get((s, grading), math.nan))
        row.update({f"{s}_ours_deg": v, f"{s}_spread_deg": math.nan, f"{s}_pfc2d_deg": v,
                    f"{s}_diff_deg": math.nan})
    rows.append(row)
    return pd.DataFrame(rows)


def plot_sweep(summary: pd.DataFrame, grading: str, path) -> Path:
    """Figure 7.9 / 7.10 form: angle against friction per sand, ours (solid, bars = seed
    spread) beside PFC2D (dashed) and the lab angle (dotted level)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    df = summary[summary["grading"] == grading].sort_values("friction")
    ref = pfc2d_reference()
    ref = ref[ref["grading"] == grading]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, sand in enumerate(dict.fromkeys(df["sand"])):
        col = colours[k % len(colours)]
        d = df[df["sand"] == sand].groupby("friction", as_index=False)[
            ["mean_deg", "spread_deg", "lab_deg"]].mean()
        ax.errorbar(d["friction"], d["mean_deg"], yerr=np.nan_to_num(d["spread_deg"]),
                    color=col, marker="o", capsize=3, label=f"{sand} (ours)")
        r = ref[ref["sand"] == sand].sort_values("friction")
        if len(r):
            ax.plot(r["friction"], r["repose_deg"], color=col, ls="--", marker="s", ms=3,
                    alpha=0.7, label=f"{sand} (PFC2D)")
        if np.isfinite(d["lab_deg"]).any():
            ax.axhline(float(d["lab_deg"].iloc[0]), color=col, ls=":", lw=1)
    ax.set_xlabel("interparticle friction coefficient")
    ax.set_ylabel("angle of repose (deg)")
    name = "uniformly graded (No.16-40)" if grading == "uniform" else "well graded (No.10-70)"
    ax.set_title(f"Angle of repose vs friction, {name}; dotted: lab")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def write_sweep_outputs(runs, out_dir) -> dict:
    """Write runs.csv, summary.csv and per grading the thesis table (CSV) and figure (PNG).

    Returns {name: path}.
    """
    out = Path(out_dir)
    paths = {"runs": write_csv(out / "runs.csv", sweep_frame(runs))}
    summary = summary_frame(runs)
    paths["summary"] = write_csv(out / "summary.csv", summary)
    for grading in dict.fromkeys(summary["grading"]):
        table_name, fig_name = TABLE_NAMES.get(grading, (f"table_{grading}", f"fig_{grading}"))
        paths[table_name] = write_csv(out / f"{table_name}.csv", thesis_table(summary, grading))
        paths[fig_name] = plot_sweep(summary, grading, out / f"{fig_name}.png")
    return paths


def run_sweep(configs, seeds, out_dir, **kwargs):
    """Run a grid (resuming from ``out_dir/runs.sqlite``) and write its outputs.

    Returns (runs, summary frame, {name: path}).
    """
    out = Path(out_dir)
    kwargs.setdefault("store", out / "runs.sqlite")
    kwargs.setdefault("log_dir", out / "logs")
    runs = run_many(configs, seeds, **kwargs)
    paths = write_sweep_outputs(runs, out)
    return runs, summary_frame(runs), paths
