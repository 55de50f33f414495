"""The study's laboratory steps: sieve, G_s, grain shape, pile photos and clumps (each
per sand), and the helpers every step shares."""

from __future__ import annotations

from pathlib import Path

from labkit.errors import InputError
from labkit.study.chain import hash_path

__all__ = ["MIN_GRAINS"]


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


