"""The study's model steps: the virtual repose test and its calibration (per sand), the
model against every measurement, and the diagnosis of the missing effect (whole study)."""

from __future__ import annotations

import statistics

from labkit.errors import ComputationError, InputError
from labkit.study.lab_steps import _lab_rows, _need_file
from labkit.study.loop import verdict_text

__all__ = ["DEM_SETTINGS", "CANDIDATES", "sample_config", "study_model", "cohesion_bounds",
           "COHESION_PROBE_BOND", "COHESION_UPPER_BOND"]

#: DEM effort per preset used by the study: friction points of the Table 7.2/7.3 sweep,
#: seeds per point, Gauss-Newton steps of the base fit and of the re-fit after an effect is
#: added (the quick preset's keep the README's main command within 10 minutes when the
#: diagnosis names an effect). The grain counts are the simulate package's presets.
DEM_SETTINGS = {
    "quick": {"frictions": (0.4, 0.65, 0.9), "seeds": 1, "max_iter": 2, "refit_iter": 2},
    "paper": {"frictions": (0.4, 0.5, 0.6, 0.7, 0.8, 0.9), "seeds": 3, "max_iter": 6,
              "refit_iter": 10},
    # the standard preset's least seeds (PRESETS["standard"]["seeds_min"]): a uniform heap's
    # seed sd of 1.2-1.8 deg gives a seed-mean se of 0.5-0.75 deg at every point; its sweep
    # is the calibration bracket's ends and midpoint, as the quick preset's
    "standard": {"seeds": 6, "max_iter": 3, "refit_iter": 6},
}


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
    if ctx.preset in ("quick", "standard"):
        values = (lo, round((lo + hi) / 2, 6), hi)
    else:
        inner = tuple(v for v in base["frictions"] if lo < v < hi)
        values = (lo, *inner, hi)
    if ctx.study.model.calibrate != "friction":
        values = (lo, round((lo + hi) / 2, 6), hi)
    seeds = ctx.study.model.seeds or base["seeds"]
    return {"values": values, "seeds": seeds, "max_iter": base["max_iter"],
            "refit_iter": base["refit_iter"]}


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
        row = {"grading": grading, "curve": curve, "bracket": list(model.bounds),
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
    # probe and upper are placeholders: study_model sets them from the study's grains by
    # their Bond number (cohesion_bounds)
    "cohesion": {"param": "effects.cohesion.surface_energy", "off": 0.0, "probe": 0.002,
                 "lower": 0.0, "upper": 1.0},
}

#: Bond numbers (pull-off / grain weight) of the cohesion candidate's probe, for the
#: study's median sample, and of its upper bound, for its finest sample. Measured on the
#: quick funnel (Meric uniform, friction 0.65, one seed each; session 17 of
#: benchmarks/README.md): Bo 0 / 1 / 3 / 10 / 30 / 100 -> 26.0 / 27.7 / 29.4 / 42.3 / 60.0
#: / 61.2 deg. Bo 3 moves the heap clearly past seed scatter; the response saturates by
#: Bo 30. A fixed 1.0 J/m^2 bound (Bo 87-324 for the sample study's grains) let the line
#: search pour plugs that jammed the funnel: 453 s, 60 % of the README's main command.
COHESION_PROBE_BOND = 3.0
COHESION_UPPER_BOND = 30.0


def _sig3(x: float) -> float:
    return float(f"{x:.3g}")


def cohesion_bounds(samples) -> dict:
    """The cohesion candidate's probe and upper bound (J/m^2) for a study's samples.

    Parameters
    ----------
    samples : iterable of dict
        Per sample, ``gradation`` ((lo_mm, hi_mm, fraction) rows), optional
        ``size_convention`` and ``density_kg_m3`` (kg/m^3, default 2650).

    Returns
    -------
    dict
        ``probe``: :data:`COHESION_PROBE_BOND` times the median sample's Bond-1 surface
        energy; ``upper``: :data:`COHESION_UPPER_BOND` times the finest sample's, at least
        three probes (3 significant digits each).

    Examples
    --------
    One uniform 0.42-1.19 mm sand: Bond 1 at 2.808e-3 J/m^2 (``bond_surface_energy``), so
    probe 3 * 2.808e-3 = 8.42e-3 and upper 30 * 2.808e-3 = 8.42e-2:

    >>> cohesion_bounds([{"gradation": ((0.42, 1.19, 1.0),)}])
    {'probe': 0.00842, 'upper': 0.0842}
    """
    from labkit.simulate import bond_surface_energy

    g1 = sorted(bond_surface_energy(1.0, s["gradation"], s.get("size_convention") or "diameter",
                                    s.get("density_kg_m3") or 2650.0) for s in samples)
    if not g1:
        raise ValueError("cohesion_bounds needs at least one sample")
    probe = _sig3(COHESION_PROBE_BOND * statistics.median(g1))
    return {"probe": probe, "upper": _sig3(max(COHESION_UPPER_BOND * g1[0], 3.0 * probe))}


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
    # each sample's gradation, size convention and density as the runs resolve them (the
    # cohesion candidate's bounds)
    bond_samples = []
    for sand in sands:
        up = {k: v[sand] for k, v in upstream.items() if isinstance(v, dict) and sand in v}
        for smp in up["sieve"]["samples"]:
            rc = sample_config(ctx, sand, smp["grading"], up)
            cfg = rc.to_dict()
            keep = ("gradation", "size_convention", "specific_gravity", "shape",
                    "clump_library", "balls_per_clump", "preset", *ctx.options)
            lookup[f"{sand} {smp['grading']}"] = {k: cfg[k] for k in keep
                                                  if cfg.get(k) is not None}
            r = rc.resolved()
            bond_samples.append({"gradation": r.gradation, "size_convention": r.size_convention,
                                 "density_kg_m3": r.density_kg_m3})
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
            if name == "cohesion":
                cands.append({"name": name, **CANDIDATES[name],
                              **cohesion_bounds(bond_samples)})
            elif name in CANDIDATES:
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


def _validation(ctx, upstream, workdir, diagnose: bool, exclude=(), *, effects=(),
                starts=None, warm=None, max_iter=None, compare=()):
    """Calibrate the study's model on its measurements (and diagnose it): the base model,
    or with ``effects`` switched on, each starting at ``starts[name]`` and every other
    calibrated parameter at ``warm`` (name -> value or {label: value}), the values the
    previous step left (the path ``labkit validate --with`` takes). With ``compare``
    (candidate names), each of them re-fitted alone on top of ``effects`` instead
    (:func:`labkit.validation.compare.compare_effects`, ``labkit validate --compare``),
    and the :class:`~labkit.validation.compare.Comparison` returned."""
    import pandas as pd

    from labkit.validation import ModelFile, read_measurements, validate, write_model
    from labkit.validation.compare import compare_effects
    from labkit.validation.engine import dem_predictor
    from labkit.validation.workflow import add_effects, with_added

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
    if compare:
        predict = dem_predictor(store=ctx.store, scheduler=ctx.scheduler, progress=True)
        # each alternative warms itself: its second start is the study model's own
        comp = compare_effects(predict, add_effects(model, effects, starts), table, compare,
                               starts=starts, warm=warm,
                               max_iter=max_iter or _settings(ctx)["max_iter"])
        return comp, predict, left_out
    restart = None
    if effects:
        # restart: the study model's own starts, where a second fit starts if the warm one
        # does not converge (workflow.second_start)
        model, restart = with_added(model, effects, starts, warm)
    write_model(model, workdir / "model.toml")
    predict = dem_predictor(store=ctx.store, scheduler=ctx.scheduler, progress=True)
    res = validate(predict, model, table, run_diagnosis=diagnose,
                   max_iter=max_iter or _settings(ctx)["max_iter"], restart=restart)
    return res, predict, left_out


def _validation_robust(ctx, upstream, workdir, diagnose: bool, **kw):
    """:func:`_validation`, leaving out a sand and grading whose pour the DEM cannot finish
    at some parameter value (named by the error), and trying again."""
    import re

    exclude = []
    while True:
        try:
            res, predict, left_out = _validation(ctx, upstream, workdir, diagnose, exclude,
                                                 **kw)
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
    summ = res.summary()
    rows = prediction_rows(res, upstream)
    notes = ([f"left out (no DEM pour or calibration): {', '.join(left_out)}"]
             if left_out else [])
    return {"rows": rows, "rmse_deg": summ["rmse_deg"], "mae_deg": summ["mae_deg"],
            "bias_deg": summ["bias_deg"], "chi2": summ["chi2"], "dof": summ["dof"],
            "parameters": summ["parameters"], "parameter_se": summ["parameter_se"],
            "parameter_bounds": parameter_bounds(res.calibration),
            "warnings": summ["warnings"], "notes": notes, **predict.stats()}


def prediction_rows(res, upstream) -> list[dict]:
    """One row per measurement of a validation: measured, model, residual, z, flag and the
    grains' covariates (what the report's model-against-measurement tables read)."""
    return [{"sand": r["sand"], "grading": r["grading"], "measured_deg": r["measured_deg"],
             "measured_sd_deg": r["measured_sd_deg"], "predicted_deg": r["predicted_deg"],
             "spread_deg": r["seed_spread_deg"], "residual_deg": r["residual_deg"],
             "z": r["z"], "flag": bool(r["disagree"]),
             **_covariates(upstream, r["sand"], r["grading"])}
            for r in res.predictions().to_dict("records")]


def parameter_bounds(cal) -> dict:
    """Allowed range of each calibrated value, by label: [lower, upper]."""
    p = cal.param
    return {lab: [float(lo), float(hi)] for lab, lo, hi in zip(cal.labels, p.lower, p.upper,
                                                               strict=True)}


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
                      "cv_explained": r.get("cv_explained"),
                      "identifiability": r["identifiability"], "confusable_with": conf,
                      "note": r.get("note")})
    notes = [c["advice"] for c in d["confusable"]]
    if d.get("follows"):
        notes.append(f"the residual follows: {d['follows']}")
    return {"verdict": verdict_text(res.diagnosis), "best": d["best"],
            "candidates": cands, "notes": notes, "chi2": d["chi2"], "dof": d["dof"],
            "strengths": res.diagnosis.strengths(),
            "start_values": res.calibration.warm_start_values(), **predict.stats()}


