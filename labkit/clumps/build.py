"""From measured grains (or a chart cell) to a clump library: choose representative grains,
fit a clump to each, measure its fidelity.

Representative grains: the sample's grains are grouped by k-means in the (R, S) plane
(seeded), and the grain nearest each group's mean stands for the group, with a weight equal
to the group's share of the grains. ``k = 0`` (or k >= the number of grains) keeps every
grain with equal weights.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit.clumps.chart import chart_outline, check_chart_target
from labkit.clumps.fidelity import clump_fidelity
from labkit.clumps.generate import MAX_BALLS, MIN_GAIN, MIN_RADIUS, ClumpPacker
from labkit.clumps.library import ClumpTemplate, make_template
from labkit.clumps.outline import polygon_area, validate_outline
from labkit.errors import InputError, LabkitError

__all__ = ["GrainInput", "TemplateFit", "SampleClumps", "select_representatives",
           "build_sample", "build_from_outlines", "build_chart_cell", "CURVE_BALLS",
           "DEFAULT_TEMPLATES", "MIN_RADIUS_REQ", "MIN_RADIUS_PX"]

#: N values of the fidelity-against-N curve drawn for each template.
CURVE_BALLS = (1, 2, 4, 8, 16)
#: Templates per sample by default.
DEFAULT_TEMPLATES = 4
#: Smallest disk radius, as a fraction of the grain's equivalent radius...
MIN_RADIUS_REQ = MIN_RADIUS
#: ...and never below this many pixels of the photo the outline came from (finer detail
#: than the photo resolved is noise, so a grain a few pixels across is too small for many
#: disks).
MIN_RADIUS_PX = 1.0


@dataclass(frozen=True, eq=False)
class GrainInput:
    """One grain to build a clump from (outline in mm, x right, y up)."""

    outline: np.ndarray
    roundness: float
    sphericity: float
    image: str = ""
    grain: int = 0
    px_per_mm: float | None = None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class TemplateFit:
    """A template with what the figures need (outline in the template frame, curve)."""

    template: ClumpTemplate
    outline: np.ndarray
    curve: list  # [{"n_balls", "iou", "roundness", "sphericity"}, ...]


@dataclass(frozen=True, eq=False)
class SampleClumps:
    """The result for one sample."""

    sample: str
    fits: list
    n_grains: int
    meta: dict = field(default_factory=dict)

    @property
    def templates(self) -> list[ClumpTemplate]:
        """The library's templates."""
        return [f.template for f in self.fits]


def select_representatives(roundness, sphericity, k: int, seed: int = 0):
    """Indices and weights of ``k`` representative grains in the (R, S) plane.

    Returns
    -------
    list of (int, float)
        ``(index, weight)``, sorted by index; weights sum to 1.

    Examples
    --------
    >>> r = [0.2, 0.22, 0.21, 0.8, 0.79, 0.81]
    >>> s = [0.5, 0.52, 0.51, 0.9, 0.88, 0.9]
    >>> select_representatives(r, s, 2)     # the grains nearest (0.21, 0.51), (0.8, 0.893)
    [(2, 0.5), (3, 0.5)]
    """
    from scipy.cluster.vq import kmeans2

    pts = np.c_[np.asarray(roundness, float), np.asarray(sphericity, float)]
    n = len(pts)
    # A grain the photo code could not read (NaN) joins the groups at the sample's mean.
    for j in range(2):
        bad = ~np.isfinite(pts[:, j])
        if bad.any():
            pts[bad, j] = np.nanmean(pts[:, j]) if (~bad).any() else 0.5
    if k <= 0 or k >= n:
        return [(i, 1.0 / n) for i in range(n)]
    rng = np.random.default_rng(seed)
    centres, labels = kmeans2(pts, k, seed=rng, minit="++")
    picks = []
    for j in range(k):
        members = np.nonzero(labels == j)[0]
        if members.size == 0:
            continue
        centre = pts[members].mean(axis=0)
        best = members[np.argmin(np.hypot(*(pts[members] - centre).T))]
        picks.append((int(best), members.size / n))
    return sorted(picks)


def _fit_one(g: GrainInput, name: str, n_balls, fidelity, inertia: str, curve_ns,
             max_balls: int, where: str, min_radius_req: float) -> TemplateFit:
    outline = np.asarray(g.outline, float)
    min_radius = min_radius_req
    min_gain = MIN_GAIN
    if g.px_per_mm:
        # Detail finer than the photo resolved is noise: no member below MIN_RADIUS_PX
        # pixels, and each must cover at least one photo pixel not yet covered.
        req_px = np.sqrt(abs(polygon_area(outline)) / np.pi) * g.px_per_mm
        min_radius = max(min_radius_req, MIN_RADIUS_PX / req_px)
        min_gain = max(MIN_GAIN, 1.0 / (np.pi * req_px ** 2))
    packer = ClumpPacker(outline, min_radius=min(min_radius, 0.99), max_balls=max_balls,
                         min_gain=min(min_gain, 0.5), where=where)
    clump = packer.clump(n=n_balls, fidelity=fidelity)
    fid = clump_fidelity(clump.disks, target_roundness=g.roundness,
                         target_sphericity=g.sphericity, iou=clump.iou)
    curve = []
    for k in sorted(set(curve_ns) | {clump.n_balls}):
        try:
            disks, iou = packer.fit(k)
        except InputError:  # too small for k disks: the curve stops short
            continue
        if k == clump.n_balls:
            curve.append({"n_balls": k, "iou": clump.iou, "roundness": fid.roundness,
                          "sphericity": fid.sphericity})
            continue
        from labkit.clumps.disks import normalise_disks

        f = clump_fidelity(normalise_disks(disks)[0], iou=iou)
        curve.append({"n_balls": k, "iou": iou, "roundness": f.roundness,
                      "sphericity": f.sphericity})
    source = {"image": g.image, "grain": g.grain, "roundness": g.roundness,
              "sphericity": g.sphericity, "area_mm2": abs(polygon_area(outline)),
              "scale_mm": 1.0 / clump.scale, **g.extra}
    fidelity_d = fid.to_dict()
    fidelity_d["curve"] = curve
    template = make_template(name, clump.disks, source=source, fidelity=fidelity_d,
                             inertia=inertia)
    return TemplateFit(template=template, outline=clump.outline, curve=curve)


def build_sample(sample: str, grains: list[GrainInput], *, n_balls: int | None = None,
                 fidelity: float | None = None, templates: int = DEFAULT_TEMPLATES,
                 seed: int = 0, inertia: str = "sphere", curve_ns=CURVE_BALLS,
                 max_balls: int = MAX_BALLS, min_radius: float = MIN_RADIUS_REQ,
                 source_file: str = "", progress=None) -> SampleClumps:
    """Clump templates for one sample.

    Every outline of the sample is validated first; one bad outline (not closed,
    self-intersecting) fails the whole sample, so nothing is written for it.

    Parameters
    ----------
    sample : str
    grains : list of GrainInput
    n_balls, fidelity
        Exactly one: disks per clump, or the IoU target reached with the fewest disks.
    templates : int
        Representative grains to keep (0 = all).
    seed : int
        Seed of the k-means selection (recorded).
    inertia : {"sphere", "disk"}
        The DEM's mass convention for the template volumes.
    curve_ns : sequence of int
        N values of the fidelity-against-N curve.
    max_balls : int
        Largest N tried with ``fidelity``.
    min_radius : float
        Smallest member radius / the grain's equivalent radius (never below
        :data:`MIN_RADIUS_PX` photo pixels).
    progress : callable, optional
        Wraps the template loop (a progress bar).

    Raises
    ------
    InputError
        A bad outline (naming the image and grain), too small for N disks, fidelity not reached.
    """
    if not grains:
        raise InputError(f"sample {sample!r}: no grains")
    if (n_balls is None) == (fidelity is None):
        raise InputError("give exactly one of --balls N or --fidelity F")
    if n_balls is not None and not 1 <= int(n_balls) <= 256:
        raise InputError(f"--balls must be between 1 and 256, got {n_balls}")
    if not 0.0 < min_radius < 1.0:
        raise InputError(f"--min-radius must be in (0, 1), got {min_radius}")
    problems = []
    for g in grains:
        where = f"sample {sample!r}, image {g.image!r}, grain {g.grain}"
        try:
            validate_outline(g.outline, where=where)
        except InputError as exc:
            problems.append(str(exc))
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise InputError(problems[0] + more)
    picks = select_representatives([g.roundness for g in grains],
                                   [g.sphericity for g in grains], templates, seed)
    loop = progress(picks) if progress else picks
    fits = []
    for idx, weight in loop:
        g = grains[idx]
        where = f"sample {sample!r}, image {g.image!r}, grain {g.grain}"
        name = f"{g.image or sample}#{g.grain}" if g.image else f"{sample}_{idx + 1:03d}"
        fit = _fit_one(g, name, n_balls, fidelity, inertia, curve_ns,
                       max_balls if n_balls is None else max(max_balls, int(n_balls)), where,
                       min_radius)
        t = fit.template
        fits.append(TemplateFit(
            template=ClumpTemplate(t.name, t.disks, weight, t.volume, t.source, t.fidelity),
            outline=fit.outline, curve=fit.curve))
    r = np.array([g.roundness for g in grains], float)
    s = np.array([g.sphericity for g in grains], float)
    meta = {"source_file": source_file, "n_grains": len(grains),
            "roundness_mean": float(np.nanmean(r)), "sphericity_mean": float(np.nanmean(s)),
            "selection": {"method": "k-means in (R, S), grain nearest each mean",
                          "templates": templates, "seed": seed},
            "min_radius_req": min_radius}
    return SampleClumps(sample=sample, fits=fits, n_grains=len(grains), meta=meta)


def build_from_outlines(path, **kwargs) -> tuple[list[SampleClumps], list[str]]:
    """Clump templates for every sample of an ``outlines.json`` (or a folder holding one).

    Returns
    -------
    results : list of SampleClumps
        The samples that succeeded.
    failures : list of str
        One message per sample that failed (nothing is written for those).
    """
    from pathlib import Path

    from labkit.shape import read_outlines

    path = Path(path)
    if path.is_dir():
        path = path / "outlines.json"
    if not path.exists():
        raise InputError("no outlines.json here (run `labkit shape --out DIR` first)",
                         file=path)
    grains = read_outlines(path)
    if not grains:
        raise InputError("no grains in the outline file", file=path, field="grains")
    by_sample: dict[str, list[GrainInput]] = {}
    for g in grains:
        by_sample.setdefault(g.sample, []).append(GrainInput(
            outline=g.outline_mm, roundness=g.roundness, sphericity=g.sphericity,
            image=g.image, grain=g.grain, px_per_mm=g.px_per_mm))
    results, failures = [], []
    for sample, items in by_sample.items():
        try:
            results.append(build_sample(sample, items, source_file=str(path), **kwargs))
        except LabkitError as exc:
            failures.append(f"{path}: {exc}")
    return results, failures


def build_chart_cell(roundness: float, sphericity: float, *, n_balls: int | None = None,
                     fidelity: float | None = None, inertia: str = "sphere",
                     curve_ns=CURVE_BALLS, sample: str | None = None,
                     min_radius: float = MIN_RADIUS_REQ,
                     max_balls: int = MAX_BALLS) -> SampleClumps:
    """A one-template library for a chart cell (R, S): the clump of the analytic grain.

    Raises
    ------
    InputError
        R or S outside the chart (0.1-0.9, 0.3-0.9).
    """
    check_chart_target(roundness, sphericity)
    g = chart_outline(roundness, sphericity)
    name = sample or f"chart_R{roundness:.2f}_S{sphericity:.2f}"
    grain = GrainInput(outline=g.outline, roundness=g.roundness, sphericity=g.sphericity,
                       image="chart", grain=1, extra={"kind": g.kind})
    return build_sample(name, [grain], n_balls=n_balls, fidelity=fidelity, templates=0,
                        inertia=inertia, curve_ns=curve_ns, source_file="chart",
                        min_radius=min_radius, max_balls=max_balls)
