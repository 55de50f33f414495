"""The study's steps: each calls one package's public API and reduces its result to the
data the report reads (the contract is in :mod:`labkit.study.report`).

=========  ========  ====================================================================
step       per       calls
=========  ========  ====================================================================
sieve      sand      :mod:`labkit.lab` (sieve sheet -> D10..D60, Cu, Cc, USCS, curve)
gs         sand      :mod:`labkit.lab` (pycnometer sheet -> G_s at 20 C)
shape      sand      :mod:`labkit.shape` (grain photos per sieve range -> R, S)
repose     sand      :mod:`labkit.repose` (pile photos -> left/right/mean angle)
clumps     sand      :mod:`labkit.clumps` (measured outlines -> clump library)
calibrate  sand      :mod:`labkit.simulate` (virtual repose test sweep + calibration)
validate   study     :mod:`labkit.validation` (model against every lab angle)
diagnose   study     :mod:`labkit.validation` (which effect is missing)
=========  ========  ====================================================================

Imports of the step packages happen inside each step, so a study whose data does not need
a step never imports it, and a broken package fails only its own tasks.
"""

from __future__ import annotations

from pathlib import Path

from labkit.errors import ComputationError, InputError
from labkit.study.chain import STUDY, Step, hash_path

__all__ = ["default_steps", "DEM_SETTINGS"]

#: DEM effort per preset used by the study: friction points of the Table 7.2/7.3 sweep and
#: seeds per point. The grain counts are the simulate package's presets.
DEM_SETTINGS = {
    "quick": {"frictions": (0.4, 0.65, 0.9), "seeds": 1, "max_iter": 2},
    "paper": {"frictions": (0.4, 0.5, 0.6, 0.7, 0.8, 0.9), "seeds": 3, "max_iter": 6},
}


def _rel(ctx, path: Path) -> str:
    return Path(path).resolve().relative_to(ctx.out.resolve()).as_posix()


def _need_file(path, field, sand):
    if path is None:
        return None
    p = Path(path)
    if not p.exists():
        raise InputError(f"sand {sand!r}: {p} does not exist", file=p, field=field)
    return {"path": str(p), "sha256": hash_path(p)}


def _lab_rows(ctx, sand: str) -> list[dict]:
    """The measurement-table rows of ``sand`` (sand, grading, repose_deg[, repose_sd_deg])."""
    import pandas as pd

    meas = ctx.study.measurements
    if meas is None:
        return []
    df = pd.read_csv(meas)
    for col in ("sand", "grading", "repose_deg"):
        if col not in df.columns:
            raise InputError(f"missing column {col!r}", file=meas, field=col)
    df = df[df["sand"] == sand]
    return df.to_dict(orient="records")


# ----------------------------------------------------------------------------- sieve, G_s
def _sieve_inputs(ctx, sand):
    spec = ctx.study.sand(sand)
    if spec.sieve_sheet is None:
        return None
    return {"sheet": _need_file(spec.sieve_sheet, "sieve_sheet", sand),
            "samples": spec.sieve_samples}


def _sieve_run(ctx, sand, upstream, workdir):
    from labkit import lab

    spec = ctx.study.sand(sand)
    wanted = spec.sieve_samples or {"uniform": sand}
    results = {r.sample: r for r in lab.analyse_sieve_sheet(spec.sieve_sheet)}
    samples = []
    for grading, name in wanted.items():
        if name not in results:
            raise InputError(f"sample {name!r} not in the sheet (has: "
                             f"{', '.join(sorted(results))})", file=spec.sieve_sheet,
                             field="sample")
        r = results[name]
        d = {k: v for k, v in r.to_dict().items()
             if k not in ("sieves", "gradation", "clauses", "uscs_candidates")}
        d["grading"] = grading
        d["curve"] = {"size_mm": [float(x) for x in r.gradation.sizes_mm],
                      "percent_finer": [float(x) for x in r.gradation.percent_finer]}
        samples.append(d)
    from labkit.fileio import save_figure

    fig = lab.plot_gradation([results[n] for n in wanted.values()], title=sand)
    path = save_figure(fig, workdir / "gradation.png")
    return {"samples": samples,
            "figures": [{"path": _rel(ctx, path), "caption": f"{sand}: gradation curves"}]}


def _gs_inputs(ctx, sand):
    spec = ctx.study.sand(sand)
    if spec.gs_sheet is None:
        return None
    return {"sheet": _need_file(spec.gs_sheet, "gs_sheet", sand), "sample": spec.gs_sample}


def _gs_run(ctx, sand, upstream, workdir):
    from labkit import lab

    spec = ctx.study.sand(sand)
    results = {r.sample: r for r in lab.analyse_pycnometer_sheet(spec.gs_sheet)}
    if spec.gs_sample not in results:
        raise InputError(f"sample {spec.gs_sample!r} not in the sheet (has: "
                         f"{', '.join(sorted(results))})", file=spec.gs_sheet, field="sample")
    d = results[spec.gs_sample].to_dict()
    d["trials"] = d.pop("n_trials")
    return d


# ----------------------------------------------------------------------------- shape
def _shape_inputs(ctx, sand):
    spec = ctx.study.sand(sand)
    if not spec.grain_photos:
        return None
    return {"folders": {k: _need_file(v, f"grain_photos.{k}", sand)
                        for k, v in sorted(spec.grain_photos.items())},
            "px_per_mm": spec.px_per_mm}


#: The thesis's rule (sec. 4.3, law of large numbers): at least 30 grains per sample.
MIN_GRAINS = 30


def _stats(values) -> dict:
    """Mean, sample standard deviation and 95 % confidence half-width (Student t)."""
    import numpy as np
    from scipy import stats

    v = np.asarray([x for x in values if x == x], float)
    n = len(v)
    if n == 0:
        return {"mean": None, "std": None, "ci95": None}
    sd = float(v.std(ddof=1)) if n > 1 else None
    ci = float(stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n)) if n > 1 else None
    return {"mean": float(v.mean()), "std": sd, "ci95": ci}


def _shape_run(ctx, sand, upstream, workdir):
    import pandas as pd

    from labkit.fileio import save_figure, write_csv
    from labkit.shape.chart import chart_figure
    from labkit.shape.outlines import write_outlines
    from labkit.shape.pipeline import find_images, process_folders

    spec = ctx.study.sand(sand)
    manifest, folders, failures = {}, [], []
    for rng, folder in sorted(spec.grain_photos.items()):
        scale = spec.scale(rng)
        if scale is None:
            raise InputError(f"sand {sand!r}: no px_per_mm for the {rng} photos",
                             field="px_per_mm")
        folders.append(folder)
        for p in find_images(Path(folder)):
            manifest[p.name] = {"sample": f"{sand} {rng}", "px_per_mm": scale, "sand": sand,
                                "sieve_range": rng}
    # one process pool over every photo of the sand (labkit shape's own pipeline)
    run = process_folders(folders, manifest=manifest, progress_desc=f"shape {sand}")
    failures = [{"file": f.get("image") or f.get("sample"), "error": f["reason"]}
                for f in run.failures]
    ranges, grains, figures, outlines = [], {}, [], {}
    for rng in sorted(spec.grain_photos):
        sample = f"{sand} {rng}"
        rows = [g for g in run.grains if g["sample"] == sample]
        if not rows:
            continue
        sub = workdir / _safe(rng)
        write_csv(sub / "grains.csv", pd.DataFrame(rows))
        path = write_outlines(sub / "outlines.json",
                              [o for o in run.outlines if o["sample"] == sample])
        outlines[rng] = _rel(ctx, path)
        R = [g["roundness"] for g in rows]
        S = [g["sphericity"] for g in rows]
        sr, ss = _stats(R), _stats(S)
        sg = _stats([g["regularity"] for g in rows])
        notes = [n for n in run.images if n["sample"] == sample]
        warnings = []
        if len(rows) < MIN_GRAINS:
            warnings.append(f"{len(rows)} grains < {MIN_GRAINS} (thesis sec. 4.3)")
        ranges.append({"sieve_range": rng, "n": len(rows), "px_per_mm": spec.scale(rng),
                       "roundness_mean": sr["mean"], "roundness_std": sr["std"],
                       "roundness_ci95": sr["ci95"], "sphericity_mean": ss["mean"],
                       "sphericity_std": ss["std"], "sphericity_ci95": ss["ci95"],
                       "regularity_mean": sg["mean"], "regularity_ci95": sg["ci95"],
                       "excluded_border": sum(n["excluded_border"] for n in notes),
                       "excluded_specks": sum(n["excluded_specks"] for n in notes),
                       "warnings": warnings})
        grains[rng] = [[round(a, 4), round(b, 4)] for a, b in zip(R, S, strict=True)]
        fpath = save_figure(chart_figure(R, S, title=sample), sub / "chart.png", dpi=80)
        figures.append({"path": _rel(ctx, fpath),
                        "caption": f"{sample}: grains on the Krumbein-Sloss chart"})
    if not ranges:
        raise InputError(f"sand {sand!r}: no grain measured in any photo ("
                         + "; ".join(f"{f['file']}: {f['error']}" for f in failures[:3]) + ")",
                         file=next(iter(spec.grain_photos.values())))
    return {"ranges": ranges, "grains": grains, "failures": failures, "figures": figures,
            "outlines": outlines}


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


# ----------------------------------------------------------------------------- repose
def _repose_inputs(ctx, sand):
    spec = ctx.study.sand(sand)
    if spec.pile_photos is None:
        return None
    return {"folder": _need_file(spec.pile_photos, "pile_photos", sand),
            "manifest": _need_file(spec.pile_manifest, "pile_manifest", sand),
            "px_per_mm": spec.pile_px_per_mm}


def _repose_run(ctx, sand, upstream, workdir):
    import numpy as np

    from labkit.fileio import write_text
    from labkit.repose.figures import plot_photo
    from labkit.repose.pipeline import find_images, measure_folders, read_image

    spec = ctx.study.sand(sand)
    manifest = spec.pile_manifest
    if manifest is None and spec.pile_px_per_mm is not None:
        # one scale for the folder: say it through a manifest, the pipeline's own input
        lines = ["image,px_per_mm"] + [f"{p.name},{spec.pile_px_per_mm}"
                                       for p in find_images([spec.pile_photos])]
        manifest = write_text(workdir / "manifest.csv", "\n".join(lines) + "\n")
    done, failed = measure_folders([spec.pile_photos], manifest=manifest,
                                   progress_desc=f"repose {sand}")
    photos, figures = [], []
    for k, m in enumerate(done):
        r = m.result_mm or m.result
        name = Path(m.image).name
        grading = m.meta.get("grading") or _grading_from_name(name)
        photos.append({"image": name, "grading": grading, "left_deg": r.left_deg,
                       "right_deg": r.right_deg, "mean_deg": r.mean_deg,
                       "mean_se_deg": r.mean_se_deg,
                       "left_right_diff_deg": r.left_right_diff_deg,
                       "height_mm": r.height if m.result_mm is not None else None,
                       "base_width_mm": r.base_width if m.result_mm is not None else None,
                       "cross_check_deg": r.cross_check_deg})
        if k < 2:  # two annotated photos on the page are enough to check the machine
            path = plot_photo(read_image(m.image), m.result, m.baseline,
                              workdir / f"{Path(name).stem}_repose.png", width_in=6.0)
            figures.append({"path": _rel(ctx, path), "caption": f"{sand}: {name}"})
    if not photos:
        raise InputError(f"sand {sand!r}: no pile measured ({len(failed)} photo(s) failed: "
                         + "; ".join(msg for _, msg in failed[:3]) + ")",
                         file=spec.pile_photos)
    gradings = []
    for g in sorted({p["grading"] for p in photos}):
        q = [p for p in photos if p["grading"] == g]
        m = np.array([p["mean_deg"] for p in q], float)
        gradings.append({"grading": g, "n": len(q), "mean_deg": float(m.mean()),
                         "sd_deg": float(m.std(ddof=1)) if len(m) > 1 else None,
                         "left_deg": float(np.mean([p["left_deg"] for p in q])),
                         "right_deg": float(np.mean([p["right_deg"] for p in q]))})
    return {"photos": photos, "gradings": gradings, "figures": figures,
            "failures": [{"file": f, "error": msg} for f, msg in failed]}


def _grading_from_name(name: str) -> str:
    low = name.lower()
    return "well" if ("well" in low or "mix" in low) else "uniform"


# ----------------------------------------------------------------------------- clumps
def _clumps_inputs(ctx, sand):
    m = ctx.study.model
    if m.balls_per_clump == 0:
        return None
    return {"balls": m.balls_per_clump, "templates": m.templates, "seed": ctx.study.seed}


def _clumps_run(ctx, sand, upstream, workdir):
    from labkit import clumps
    from labkit.fileio import save_figure

    m = ctx.study.model
    outlines = upstream["shape"]["outlines"]
    if not outlines:
        raise InputError(f"sand {sand!r}: the shape step wrote no outlines")
    # The thesis builds its clump from the No.16-40 grains (sec. 7.2); use that range when
    # measured, else the first one.
    rng = "No.16-No.40" if "No.16-No.40" in outlines else sorted(outlines)[0]
    results, failures = clumps.build_from_outlines(
        ctx.out / outlines[rng], n_balls=m.balls_per_clump, templates=m.templates,
        seed=ctx.study.seed, curve_ns=tuple(sorted({1, 2, m.balls_per_clump})))
    if not results:
        raise InputError("; ".join(failures) or f"sand {sand!r}: no clump built")
    res = results[0]
    tmp = clumps.write_library(workdir / "clumps.json", {sand: res.templates},
                               samples={sand: res.meta},
                               generator={"by": "labkit study", "sieve_range": rng,
                                          "balls": m.balls_per_clump,
                                          "templates": m.templates, "seed": ctx.study.seed})
    # The DEM store keys runs by configuration, which names the library by its path: a
    # content-addressed name makes new clumps new runs instead of stale cached ones.
    path = workdir / f"clumps-{hash_path(tmp)[:12]}.json"
    tmp.replace(path)
    fig1 = save_figure(clumps.template_figure(res.fits, title=f"{sand} ({rng})"),
                       workdir / "templates.png", dpi=80)
    fig2 = save_figure(clumps.fidelity_figure(res.fits, title=f"{sand} ({rng})"),
                       workdir / "fidelity.png", dpi=80)
    rows = []
    for t in res.templates:
        f, src = t.fidelity, t.source
        rows.append({"template": t.name, "balls": t.n_balls, "weight": t.weight,
                     "iou": f.get("iou"), "roundness": f.get("roundness"),
                     "sphericity": f.get("sphericity"),
                     "grain_roundness": src.get("roundness"),
                     "grain_sphericity": src.get("sphericity")})
    return {"library": _rel(ctx, path), "sample": sand, "sieve_range": rng,
            "balls": m.balls_per_clump, "templates": rows,
            "figures": [{"path": _rel(ctx, fig1), "caption": f"{sand}: clump templates"},
                        {"path": _rel(ctx, fig2),
                         "caption": f"{sand}: clump fidelity against balls per clump"}]}


# ----------------------------------------------------------------------------- DEM
def _dem_inputs(ctx, sand):
    rows = _lab_rows(ctx, sand)
    return {"preset": ctx.preset, "settings": _settings(ctx),
            "model": ctx.study.model.to_dict(ctx.study.root), "seed": ctx.study.seed,
            "lab": rows, "options": ctx.options}


def _settings(ctx) -> dict:
    """Sweep points and seeds: the preset's, with the sweep's ends on the calibration
    bracket so the calibration's first two evaluations come from the store."""
    base = DEM_SETTINGS[ctx.preset]
    lo, hi = ctx.study.model.bounds
    if ctx.preset == "quick":
        values = (lo, round((lo + hi) / 2, 6), hi)
    else:
        inner = tuple(v for v in base["frictions"] if lo < v < hi)
        values = (lo, *inner, hi)
    if ctx.study.model.calibrate != "friction":
        values = (lo, round((lo + hi) / 2, 6), hi)
    seeds = ctx.study.model.seeds or base["seeds"]
    return {"values": values, "seeds": seeds, "max_iter": base["max_iter"]}


def sample_config(ctx, sand: str, grading: str, upstream: dict):
    """The virtual repose test of one sand and grading built from the study's own data:
    gradation from the sieve curve, density from G_s, grains from the clump library (plain
    balls when the study has no clumps)."""
    from labkit import simulate

    curve = next((s["curve"] for s in upstream["sieve"]["samples"]
                  if s["grading"] == grading), None)
    if curve is None:
        raise InputError(f"sand {sand!r}: no {grading} sieve sample", field="sieve_samples")
    gradation = simulate.gradation_from_sieve(curve["size_mm"], curve["percent_finer"])
    kw = {"sand": sand, "grading": grading, "gradation": gradation,
          "size_convention": ctx.study.model.size_convention,
          "specific_gravity": float(upstream["gs"]["gs_20c"]), "preset": ctx.preset}
    clumps = upstream.get("clumps")
    if clumps:
        kw.update(shape="clumps", clump_library=str(ctx.out / clumps["library"]),
                  balls_per_clump=int(clumps["balls"]))
    else:
        kw.update(shape="balls", balls_per_clump=1)
    kw.update(ctx.options)
    return simulate.ReposeConfig(**kw)


def _calibrate_run(ctx, sand, upstream, workdir):
    from labkit import simulate

    model = ctx.study.model
    settings = _settings(ctx)
    seeds = settings["seeds"]
    lab = {r["grading"]: r for r in _lab_rows(ctx, sand)}
    gradings = []
    for s in upstream["sieve"]["samples"]:
        grading = s["grading"]
        cfg = sample_config(ctx, sand, grading, upstream)
        run_kw = {"scheduler": ctx.scheduler, "store": ctx.store,
                  "log_dir": workdir / "runs"}
        configs = [cfg.with_params({model.calibrate: v}) for v in settings["values"]]
        try:
            per_point = [(None, r) for r in _chunks(
                simulate.run_many(configs, seeds, progress=True, **run_kw), len(configs))]
        except ComputationError:
            # some pours failed: keep the others (they are in the store) and say which
            per_point = []
            for c in configs:
                try:
                    per_point.append((None, simulate.run_many([c], seeds, progress=False,
                                                               **run_kw)))
                except ComputationError as exc:
                    per_point.append((str(exc), []))
        curve, notes, all_runs = [], [], []
        for v, (err, runs) in zip(settings["values"], per_point, strict=True):
            if err is not None:
                notes.append(f"{model.calibrate} = {v:g}: {err}")
                continue
            st = simulate.summarise_seeds(runs)
            all_runs += runs
            curve.append({"value": v, "mean_deg": st["mean_deg"],
                          "spread_deg": st["spread_deg"], "seeds": st["seeds"]})
        if not curve:
            gradings.append({"grading": grading, "curve": [], "status": "failed",
                             "note": "every pour failed: " + notes[0]})
            continue
        row = {"grading": grading, "curve": curve,
               "particles": int(all_runs[0].particles_total),
               "wall_s": float(sum(r.wall_s for r in all_runs))}
        if grading in lab:
            target = float(lab[grading]["repose_deg"])
            row["lab_deg"] = target
            try:
                cal = simulate.calibrate_config(
                    cfg, target, param=model.calibrate, bracket=model.bounds, seeds=seeds,
                    measurement_sd_deg=float(lab[grading].get("repose_sd_deg")
                                             or ctx.study.repeatability_deg), **run_kw)
                row.update({"value": cal.value, "uncertainty": cal.sigma,
                            "status": cal.status, "runs": cal.runs})
                notes.insert(0, cal.statement)
            except ComputationError as exc:
                row.update({"value": None, "uncertainty": None, "status": "failed"})
                notes.insert(0, f"calibration failed: {exc}")
        row["note"] = "; ".join(notes)
        gradings.append(row)
    if not any(g["curve"] for g in gradings):
        raise ComputationError(f"{sand}: every pour failed: "
                               + "; ".join(f"{g['grading']}: {g['note']}" for g in gradings))
    return {"parameter": model.calibrate, "gradings": gradings, "seeds": seeds,
            "preset": ctx.preset}


def _chunks(items, n):
    k = len(items) // n
    return [items[i * k:(i + 1) * k] for i in range(n)]


#: Candidate effects the diagnosis tries, by the study file's names: the configuration
#: value each switches, its "off" value (absent) and the strength of the probe runs (as
#: samples/thesis/model.toml of the validation package).
CANDIDATES = {
    "rolling_resistance": {"param": "effects.rolling_resistance.mu_r", "off": 0.0,
                           "probe": 0.1, "lower": 0.0, "upper": 1.0},
    "base_friction": {"param": "base_friction", "off": "friction", "probe": 0.2,
                      "lower": 0.0, "upper": 1.5},
    "cohesion": {"param": "effects.cohesion.surface_energy", "off": 0.0, "probe": 0.002,
                 "lower": 0.0, "upper": 1.0},
}


def _validate_inputs(ctx, target):
    if ctx.study.measurements is None:
        return None
    mf = ctx.study.model.model_file
    return {"measurements": _need_file(ctx.study.measurements, "file", "study"),
            "model_file": _need_file(mf, "model_file", "study") if mf else None,
            "preset": ctx.preset, "settings": _settings(ctx),
            "model": ctx.study.model.to_dict(ctx.study.root),
            "repeatability_deg": ctx.study.repeatability_deg, "seed": ctx.study.seed,
            "options": ctx.options}


def study_model(ctx, upstream, sands) -> dict:
    """The validation package's model file (as a dict) for the study: the study's own
    gradation, G_s and clumps per sand and grading (a lookup on a ``sample`` column), the
    calibrated parameter and the candidate effects."""
    from labkit.validation import read_model

    model = ctx.study.model
    settings = _settings(ctx)
    lookup = {}
    for sand in sands:
        up = {k: v[sand] for k, v in upstream.items() if isinstance(v, dict) and sand in v}
        for smp in up["sieve"]["samples"]:
            cfg = sample_config(ctx, sand, smp["grading"], up).to_dict()
            keep = ("gradation", "size_convention", "specific_gravity", "shape",
                    "clump_library", "balls_per_clump", "preset", *ctx.options)
            lookup[f"{sand} {smp['grading']}"] = {k: cfg[k] for k in keep
                                                  if cfg.get(k) is not None}
    lo, hi = model.bounds
    if model.model_file is not None:
        d = read_model(model.model_file).to_dict()
    else:
        free = {"name": model.calibrate, "start": round((lo + hi) / 2, 6),
                "step": round(0.1 * (hi - lo), 6), "lower": lo, "upper": hi}
        # start where the per-grading calibration (Tables 8.2/8.3) put each sand: the
        # Gauss-Newton steps then need few DEM runs
        starts = {}
        for sand in sands:
            vals = [g["value"] for g in upstream["calibrate"][sand].get("gradings", [])
                    if g.get("value") is not None and g["value"] == g["value"]]
            if vals:
                starts[sand] = round(min(max(sum(vals) / len(vals), lo), hi), 4)
        if model.per == "sand":
            free["per"] = "sand"
            if starts:
                free["start"] = {**{s: free["start"] for s in sands}, **starts}
        elif starts:
            free["start"] = round(sum(starts.values()) / len(starts), 4)
        n_balls = next((v.get("balls_per_clump") for v in lookup.values()), 1)
        cands = []
        for name in model.candidates:
            if name in CANDIDATES:
                cands.append({"name": name, **CANDIDATES[name]})
            elif name in ("clump_balls", "balls_per_clump") and n_balls and n_balls > 1:
                cands.append({"name": "balls_per_clump", "param": "balls_per_clump",
                              "off": n_balls, "probe": max(1, n_balls // 2), "lower": 1,
                              "upper": n_balls})
            elif name not in ("clump_balls", "balls_per_clump"):
                raise InputError(f"unknown candidate effect {name!r}; known: "
                                 f"{', '.join([*CANDIDATES, 'clump_balls'])}",
                                 file=ctx.study.file, field="candidates")
        d = {"setup": {"preset": ctx.preset}, "calibrate": [free], "candidates": cands}
    d["seeds"] = list(range(settings["seeds"]))
    cond = d.setdefault("conditions", {})
    cond.setdefault("columns", {}).update({"sand": "sand", "grading": "grading"})
    cond.setdefault("lookup", {})["sample"] = lookup
    for e in model.effects:
        d.setdefault("effects", {}).setdefault(e, {})
    return d


def _validation(ctx, upstream, workdir, diagnose: bool, exclude=()):
    import pandas as pd

    from labkit.validation import ModelFile, read_measurements, validate, write_model
    from labkit.validation.engine import dem_predictor

    cal = upstream["calibrate"]
    sands = [s for s in cal if s in upstream.get("sieve", {}) and s in upstream.get("gs", {})]
    meas = pd.read_csv(ctx.study.measurements, comment="#")
    for col in ("sand", "grading", "repose_deg"):
        if col not in meas.columns:
            raise InputError(f"missing column {col!r}", file=ctx.study.measurements,
                             field=col)
    # rows whose sand and grading the DEM poured at every sweep point (a mix that goes
    # unstable at one friction would stop the whole validation later)
    n_points = len(_settings(ctx)["values"])
    ok = {(s, g["grading"]) for s in sands for g in cal[s].get("gradings", [])
          if len(g["curve"]) == n_points}
    ok -= set(exclude)
    keep = [(a, b) in ok for a, b in zip(meas["sand"], meas["grading"], strict=True)]
    left_out = sorted({f"{a} {b}" for (a, b), k in
                       zip(zip(meas["sand"], meas["grading"], strict=True), keep, strict=True)
                       if not k})
    meas = meas[keep].copy()
    if meas.empty:
        raise InputError("no measurement row of a sand whose DEM calibration completed",
                         file=ctx.study.measurements)
    meas["sample"] = meas["sand"] + " " + meas["grading"]
    meas = meas.drop(columns=[c for c in ("sieve_range",) if c in meas.columns])
    from labkit.fileio import write_csv

    mpath = write_csv(workdir / "measurements.csv", meas)
    table = read_measurements(mpath, repeatability_deg=ctx.study.repeatability_deg)
    model = ModelFile.from_dict(study_model(ctx, upstream, sands), source="study model")
    write_model(model, workdir / "model.toml")
    predict = dem_predictor(store=ctx.store, scheduler=ctx.scheduler, progress=True)
    res = validate(predict, model, table, run_diagnosis=diagnose,
                   max_iter=_settings(ctx)["max_iter"])
    return res, predict, left_out


def _validation_robust(ctx, upstream, workdir, diagnose: bool):
    """:func:`_validation`, leaving out a sand and grading whose pour the DEM cannot finish
    at some parameter value (named by the error), and trying again."""
    import re

    exclude = []
    while True:
        try:
            res, predict, left_out = _validation(ctx, upstream, workdir, diagnose, exclude)
            return res, predict, sorted(set(left_out) | {f"{a} {b}" for a, b in exclude})
        except ComputationError as exc:
            m = re.match(r"\s*([^/\s:]+)/([^/\s:]+)/", str(exc))
            if m is None or (m.group(1), m.group(2)) in exclude:
                raise
            exclude.append((m.group(1), m.group(2)))


def _covariates(upstream, sand, grading) -> dict:
    """The grain properties a residual may follow: R and S (No.16-40, else the first range
    measured), and Cu and D50 of the grading's sieve sample."""
    out = {}
    shape = upstream.get("shape", {}).get(sand)
    if shape and shape.get("ranges"):
        rng = next((r for r in shape["ranges"] if r["sieve_range"] == "No.16-No.40"),
                   shape["ranges"][0])
        out.update(roundness=rng.get("roundness_mean"), sphericity=rng.get("sphericity_mean"))
    sieve = upstream.get("sieve", {}).get(sand)
    if sieve:
        smp = next((x for x in sieve["samples"] if x["grading"] == grading), None)
        if smp:
            out.update(cu=smp.get("cu"), d50_mm=smp.get("d50_mm"))
    return out


def _validate_run(ctx, target, upstream, workdir):
    res, predict, left_out = _validation_robust(ctx, upstream, workdir, diagnose=False)
    pred = res.predictions()
    summ = res.summary()
    rows = [{"sand": r["sand"], "grading": r["grading"], "measured_deg": r["measured_deg"],
             "measured_sd_deg": r["measured_sd_deg"], "predicted_deg": r["predicted_deg"],
             "spread_deg": r["seed_spread_deg"], "residual_deg": r["residual_deg"],
             "z": r["z"], "flag": bool(r["disagree"]),
             **_covariates(upstream, r["sand"], r["grading"])}
            for r in pred.to_dict("records")]
    notes = ([f"left out (no DEM pour or calibration): {', '.join(left_out)}"]
             if left_out else [])
    return {"rows": rows, "rmse_deg": summ["rmse_deg"], "mae_deg": summ["mae_deg"],
            "bias_deg": summ["bias_deg"], "chi2": summ["chi2"], "dof": summ["dof"],
            "parameters": summ["parameters"], "parameter_se": summ["parameter_se"],
            "warnings": summ["warnings"], "notes": notes, **predict.stats()}


def _diagnose_run(ctx, target, upstream, workdir):
    # The calibration's runs are in the store, so re-validating costs only the signature
    # runs; the validate step's cache keeps the two steps resumable separately.
    res, predict, _ = _validation_robust(ctx, upstream, workdir, diagnose=True)
    d = res.diagnosis.to_dict()
    cands = []
    for r in d["ranking"]:
        conf = [c["b"] if c["a"] == r["effect"] else c["a"] for c in d["confusable"]
                if r["effect"] in (c["a"], c["b"])]
        cands.append({"effect": r["effect"], "strength": r["strength"],
                      "low": r["strength_lo"], "high": r["strength_hi"],
                      "explained_fraction": r["explained"], "score": r["delta_bic"],
                      "identifiability": r["identifiability"], "confusable_with": conf,
                      "note": r.get("note")})
    notes = [c["advice"] for c in d["confusable"]]
    if d.get("follows"):
        notes.append(f"the residual follows: {d['follows']}")
    return {"verdict": f"{d['verdict']}: {d['message']}", "best": d["best"],
            "candidates": cands, "notes": notes, "chi2": d["chi2"], "dof": d["dof"],
            **predict.stats()}


def default_steps() -> list[Step]:
    """The study chain, in order."""
    return [
        Step("sieve", "Sieve analysis", _sieve_run, _sieve_inputs),
        Step("gs", "Specific gravity", _gs_run, _gs_inputs),
        Step("shape", "Grain shape", _shape_run, _shape_inputs),
        Step("repose", "Angle of repose (photos)", _repose_run, _repose_inputs),
        Step("clumps", "Clumps", _clumps_run, _clumps_inputs, needs=("shape",)),
        Step("calibrate", "DEM repose test and calibration", _calibrate_run, _dem_inputs,
             needs=("sieve", "gs"), uses=("clumps",)),
        Step("validate", "Model against measurement", _validate_run, _validate_inputs,
             needs=("calibrate", "sieve", "gs"), uses=("shape", "clumps"), per_sand=False),
        Step("diagnose", "Diagnosis", _diagnose_run, _validate_inputs,
             needs=("validate", "calibrate"), uses=("sieve", "gs", "clumps"),
             per_sand=False),
    ]


del STUDY
