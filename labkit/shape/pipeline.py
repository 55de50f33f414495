"""Folder processing: every photo of every folder, in a process pool, with a progress bar;
per-sample statistics in the form of thesis Tables 4.1-4.3.

A file that cannot be processed (unreadable or corrupt, no grain, no scale or an absurd
scale) is recorded as a failure with a one-line reason naming it; the rest still runs.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit.errors import InputError

__all__ = ["IMAGE_SUFFIXES", "MIN_GRAINS_PER_SAMPLE", "DIAMETER_RANGE_MM", "ShapeRun",
           "find_images", "read_manifest", "read_image", "process_folders", "summarize",
           "mean_std_ci95"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")
#: The thesis measures 30 grains per sample ("law of large numbers", Section 4); fewer
#: gives a warning in the summary.
MIN_GRAINS_PER_SAMPLE = 30
#: Grains whose median equivalent diameter falls outside this range (mm) mean the scale is
#: absurd (sand and gravel are 0.075-75 mm; the margins allow silt and cobbles).
DIAMETER_RANGE_MM = (0.01, 300.0)
#: Plausible scales (pixels per mm).
PX_PER_MM_RANGE = (0.01, 1.0e5)
MANIFEST_COLUMNS = ("image", "sample", "sand", "sieve_range", "px_per_mm")


@dataclass
class ShapeRun:
    """Everything a run produced: per-grain results, outline records, per-image notes and
    failures (``{"sample", "image", "reason"}``)."""

    grains: list = field(default_factory=list)
    outlines: list = field(default_factory=list)
    images: list = field(default_factory=list)
    failures: list = field(default_factory=list)
    figures: list = field(default_factory=list)


def find_images(folder) -> list[Path]:
    """Image files of a folder (not recursive), sorted by name."""
    folder = Path(folder)
    return sorted(p for p in folder.iterdir()
                  if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)


def _check_scale(value, where: dict):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected a number of pixels per mm, got {value!r}",
                         **where) from None
    if not math.isfinite(v) or not PX_PER_MM_RANGE[0] <= v <= PX_PER_MM_RANGE[1]:
        raise InputError(f"expected pixels per mm in {PX_PER_MM_RANGE[0]:g}-"
                         f"{PX_PER_MM_RANGE[1]:g}, got {value!r}", **where)
    return v


def read_manifest(path) -> dict:
    """Read ``image, sample, sand, sieve_range, px_per_mm`` (only ``image`` is required);
    returns {image file name: row dict}.

    Raises InputError naming the row and column of a bad value.
    """
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as e:
        raise InputError(f"cannot read the manifest ({e})", file=path) from None
    cols = {c.strip().lower(): c for c in df.columns}
    if "image" not in cols:
        raise InputError("expected a column 'image' (and optionally sample, sand, "
                         "sieve_range, px_per_mm)", file=path, field="image")
    out = {}
    for i, row in enumerate(df.to_dict("records"), start=1):
        rec = {k: str(row[cols[k]]).strip() for k in MANIFEST_COLUMNS if k in cols}
        name = rec["image"]
        if not name:
            raise InputError("empty image name", file=path, row=i, field="image")
        if rec.get("px_per_mm", "") != "":
            rec["px_per_mm"] = _check_scale(rec["px_per_mm"],
                                            {"file": path, "row": i, "field": "px_per_mm"})
        else:
            rec.pop("px_per_mm", None)
        out[Path(name).name] = rec
    return out


def read_image(path) -> np.ndarray:
    """Read an 8/16-bit gray or colour PNG, JPEG or TIFF (RGB order)."""
    import cv2

    data = np.fromfile(str(path), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise InputError("cannot read the image (corrupt or not a PNG/JPEG/TIFF)", file=path)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    return img


def _work(task):
    """Process one photo (runs in a worker process)."""
    from labkit.shape.figures import save_annotated
    from labkit.shape.measure import measure_image
    from labkit.shape.outlines import outline_record

    path, sample, scale, extra, fig_path, min_grain_px = task
    out = {"sample": sample, "image": Path(path).name, "grains": [], "outlines": [],
           "failure": None, "note": None}
    try:
        if scale is None:
            raise InputError("no scale: give --px-per-mm or a px_per_mm column in the "
                             "manifest", file=path, field="px_per_mm")
        img = read_image(path)
        res = measure_image(img, scale, sample=sample, image_name=Path(path).name,
                            min_grain_px=min_grain_px)
        if not res.grains:
            raise InputError(f"no grain found ({res.excluded_border} cut by the border, "
                             f"{res.excluded_specks} specks)", file=path)
        d = float(np.median([g.equivalent_diameter_mm for g in res.grains]))
        if not DIAMETER_RANGE_MM[0] <= d <= DIAMETER_RANGE_MM[1]:
            raise InputError(f"absurd scale: {scale:g} px/mm gives grains of {d:.4g} mm "
                             f"(expected {DIAMETER_RANGE_MM[0]:g}-{DIAMETER_RANGE_MM[1]:g})",
                             file=path, field="px_per_mm")
        out["grains"] = [g.row() | extra for g in res.grains]
        out["outlines"] = [outline_record(g, extra) for g in res.grains]
        out["note"] = {"sample": sample, "image": Path(path).name, "polarity": res.polarity,
                       "grains": len(res.grains), "excluded_border": res.excluded_border,
                       "excluded_specks": res.excluded_specks,
                       "failed_grains": res.failed_grains,
                       "warnings": list(res.warnings)}
        if fig_path is not None:
            save_annotated(fig_path, img, res.grains, excluded=res.excluded)
            out["figure"] = str(fig_path)
    except InputError as exc:
        if exc.file is None:
            # raised below the pipeline (segmentation: "image too small"), which does not
            # know the photo's file
            exc = InputError(exc.message, file=path, row=exc.row, field=exc.field)
        out["failure"] = {"sample": sample, "image": Path(path).name, "reason": str(exc)}
    except Exception as exc:  # noqa: BLE001 - one bad photo must not stop the folder
        out["failure"] = {"sample": sample, "image": Path(path).name,
                          "reason": f"{path}: {type(exc).__name__}: {exc}"}
    return out


def process_folders(dirs, *, px_per_mm: float | None = None, manifest=None,
                    figures_dir=None, jobs: int | None = None,
                    min_grain_px: int | None = None, progress_desc: str = "shape") -> ShapeRun:
    """Measure every photo of the folders.

    Parameters
    ----------
    dirs : list of path
        Folders of photos; the sample name is the folder's name unless the manifest says
        otherwise.
    px_per_mm : float, optional
        Scale of every photo without one in the manifest.
    manifest : dict, optional
        From :func:`read_manifest`.
    figures_dir : path, optional
        Where the annotated photos go (``<sample>/<image>.png``); None: no figures.
    jobs : int, optional
        Worker processes (default: the CPU count, at most 8); 1 runs in this process.
    """
    from labkit.progress import progress

    if px_per_mm is not None:
        px_per_mm = _check_scale(px_per_mm, {"field": "--px-per-mm"})
    manifest = manifest or {}
    run = ShapeRun()
    tasks = []
    for d in dirs:
        d = Path(d)
        if not d.is_dir():
            raise InputError("not a folder", file=d)
        files = find_images(d)
        if not files:
            run.failures.append({"sample": d.name, "image": "",
                                 "reason": f"{d}: no PNG, JPEG or TIFF image in the folder"})
            continue
        for p in files:
            m = manifest.get(p.name, {})
            sample = m.get("sample") or d.name
            scale = m.get("px_per_mm", px_per_mm)
            extra = {k: m[k] for k in ("sand", "sieve_range") if m.get(k)}
            fig = None
            if figures_dir is not None:
                fig = Path(figures_dir) / _safe(sample) / (p.stem + ".png")
            tasks.append((str(p), sample, scale, extra, fig, min_grain_px))
    jobs = jobs or min(os.cpu_count() or 1, 8)
    jobs = max(1, min(jobs, len(tasks)))
    if jobs > 1:
        _warm_kernels()  # forked workers inherit the compiled kernels
    bar = progress(total=len(tasks), desc=progress_desc, unit="photo")
    try:
        if jobs == 1:
            results = []
            for t in tasks:
                results.append(_work(t))
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=jobs) as ex:
                results = []
                for r in ex.map(_work, tasks, chunksize=max(1, len(tasks) // (jobs * 8))):
                    results.append(r)
                    bar.update(1)
    finally:
        bar.close()
    for r in results:
        if r["failure"] is not None:
            run.failures.append(r["failure"])
            continue
        run.grains.extend(r["grains"])
        run.outlines.extend(r["outlines"])
        run.images.append(r["note"])
        if r.get("figure"):
            run.figures.append(r["figure"])
    return run


def _warm_kernels() -> None:
    from labkit.shape._kernels import fit_circle_kernel, inscribed_kernel, mec_kernel

    t = np.linspace(0.0, 6.0, 16)
    x, y = np.cos(t), np.sin(t)
    fit_circle_kernel(x, y, 2, 1)
    mec_kernel(x.copy(), y.copy())
    inscribed_kernel(x, y, 0.0, 0.0, 0.1, 0.05)


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name) or "sample"


def mean_std_ci95(values) -> tuple[float, float, float]:
    """Mean, sample standard deviation (ddof = 1) and the half-width of the 95 % confidence
    interval of the mean, t_{0.975, n-1} s / sqrt(n).

    Examples
    --------
    >>> m, s, ci = mean_std_ci95([0.4, 0.5, 0.6])
    >>> round(m, 3), round(s, 3), round(ci, 4)   # t(0.975, 2) = 4.3027; 0.1 * 4.3027 / sqrt 3
    (0.5, 0.1, 0.2484)
    """
    from scipy import stats

    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    n = len(v)
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    if n == 1:
        return float(v[0]), float("nan"), float("nan")
    s = float(v.std(ddof=1))
    return float(v.mean()), s, float(stats.t.ppf(0.975, n - 1) * s / math.sqrt(n))


def summarize(run: ShapeRun) -> list[dict]:
    """One row per sample: n, mean, std and ci95 of R, S and regularity (and of the other
    sphericities), the chart cell of the means, the images, the excluded grains and the
    failed files, and a warning when n < 30."""
    from labkit.shape.chart import chart_cell

    samples = []
    for g in run.grains:
        if g["sample"] not in samples:
            samples.append(g["sample"])
    for f in run.failures:
        if f["sample"] not in samples:
            samples.append(f["sample"])
    rows = []
    for s in samples:
        gs = [g for g in run.grains if g["sample"] == s]
        notes = [n for n in run.images if n["sample"] == s]
        fails = [f for f in run.failures if f["sample"] == s]
        row = {"sample": s}
        for k in ("sand", "sieve_range"):
            vals = sorted({g[k] for g in gs if g.get(k)})
            if vals:
                row[k] = ";".join(vals)
        row["n"] = len(gs)
        for q in ("roundness", "sphericity", "regularity", "sphericity_area",
                  "sphericity_diameter", "sphericity_perimeter", "sphericity_width_length",
                  "equivalent_diameter_mm"):
            m, sd, ci = mean_std_ci95([g[q] for g in gs])
            row[f"{q}_mean"], row[f"{q}_std"], row[f"{q}_ci95"] = m, sd, ci
        cr, cs = chart_cell(row["roundness_mean"], row["sphericity_mean"])
        row["chart_roundness"], row["chart_sphericity"] = cr, cs
        row["images"] = len(notes)
        row["excluded_border"] = sum(n["excluded_border"] for n in notes)
        row["excluded_specks"] = sum(n["excluded_specks"] for n in notes)
        row["split_grains"] = sum(bool(g["split"]) for g in gs)
        row["failed_files"] = len(fails)
        row["failures"] = "; ".join(f["image"] or "(folder)" for f in fails)
        row["flagged_grains"] = sum(g.get("quality", "ok") != "ok" for g in gs)
        warn = [f"n = {len(gs)} < {MIN_GRAINS_PER_SAMPLE} grains: the mean is not yet stable "
                f"(thesis Section 4)"] if len(gs) < MIN_GRAINS_PER_SAMPLE else []
        warn += [f"{n['image']}: {w}" for n in notes for w in n.get("warnings", ())]
        row["warning"] = "; ".join(warn)
        rows.append(row)
    return rows
