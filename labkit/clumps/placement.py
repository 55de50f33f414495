"""Replace the balls of an assembly by clumps of equal mass (thesis 7.2 and 7.4).

Each ball (centre, radius from the gradation) becomes one clump drawn from the library
(templates drawn with their weights), scaled to the ball's mass under the DEM's mass
convention, its centroid on the ball's centre, turned to a random angle. Angles are tried
in a seeded random order until the clump's member disks overlap the clumps already placed by
no more than ``tolerance`` times the smaller member radius; when no angle of ``tries`` does,
other templates are drawn (``redraws`` times); what is left is reported (or raised).

Clump centroids follow the engine: :meth:`dem.Simulation.add_clumps` puts the clump's mass
centroid (under ``inertia``) at ``(x, y)``, which for sphere masses lies a little off the
silhouette centroid the library is normalised to; the member positions computed here use the
same mass centroid, so the overlaps checked here are the overlaps the engine will see.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit.clumps.disks import as_disks, bounding_radius, rotate_disks
from labkit.clumps.mass import INERTIA_CONVENTIONS, clump_volume, scale_for_ball
from labkit.errors import ComputationError, InputError

__all__ = ["ClumpPlacement", "place_clumps", "template_mass_centroid", "DEFAULT_TOLERANCE"]

#: Largest initial overlap accepted between members of different clumps, as a fraction of
#: the smaller member radius (the engine stops a run at 0.5 by default).
DEFAULT_TOLERANCE = 0.05


def template_mass_centroid(disks, inertia: str = "sphere") -> np.ndarray:
    """The template's mass centroid under the engine's convention (template frame)."""
    d = as_disks(disks)
    try:
        import dem

        _, c, _ = dem.clump_mass_properties(d, 1.0, inertia=inertia)
        return np.asarray(c, dtype=float)
    except (ImportError, AttributeError):
        pass
    if inertia == "disk":
        from labkit.clumps.disks import union_area_centroid

        return union_area_centroid(d)[1]
    # Sphere union: x-moment of the half-thickness field on a grid.
    lo = (d[:, :2] - d[:, 2:]).min(axis=0)
    hi = (d[:, :2] + d[:, 2:]).max(axis=0)
    h = float((hi - lo).max()) / 600
    xs = lo[0] + (np.arange(int(np.ceil((hi[0] - lo[0]) / h))) + 0.5) * h
    ys = lo[1] + (np.arange(int(np.ceil((hi[1] - lo[1]) / h))) + 0.5) * h
    half = np.zeros((len(ys), len(xs)))
    for x, y, r in d:
        q = r * r - (xs[None, :] - x) ** 2 - (ys[:, None] - y) ** 2
        np.maximum(half, np.sqrt(np.clip(q, 0.0, None)), out=half)
    w = half.sum()
    return np.array([(half.sum(axis=0) * xs).sum() / w, (half.sum(axis=1) * ys).sum() / w])


@dataclass(frozen=True, eq=False)
class ClumpPlacement:
    """Clumps that replace the balls of an assembly.

    Attributes
    ----------
    template_index : numpy.ndarray of int, shape (n,)
        Template of each clump (index into the template list given).
    x, y : numpy.ndarray, shape (n,)
        Clump mass centroids = the ball centres (same unit as the input).
    angle : numpy.ndarray, shape (n,)
        Rotation of each clump, rad counter-clockwise.
    scale : numpy.ndarray, shape (n,)
        Length factor on the template (unit silhouette area -> clump).
    ball_radius : numpy.ndarray, shape (n,)
    volume : numpy.ndarray, shape (n,)
        Clump volume under ``inertia`` (= the ball's: 4/3 pi r^3, or pi r^2 for disks).
    max_overlap : float
        Largest overlap between members of different clumps / the smaller member radius.
    n_overlapping : int
        Clumps left with an overlap above ``tolerance``.
    inertia, tolerance, seed
        The settings used (provenance).
    templates : list of numpy.ndarray
        The template disks (template frame), as given.
    """

    template_index: np.ndarray
    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    scale: np.ndarray
    ball_radius: np.ndarray
    volume: np.ndarray
    max_overlap: float
    n_overlapping: int
    inertia: str
    tolerance: float
    seed: int
    templates: list = field(default_factory=list, repr=False)

    @property
    def n_clumps(self) -> int:
        """Number of clumps."""
        return len(self.x)

    def member_disks(self) -> tuple[np.ndarray, np.ndarray]:
        """World ``[x, y, r]`` of every member disk and the clump each belongs to."""
        rows, owner = [], []
        for k in range(self.n_clumps):
            rows.append(_world_disks(self._centred[self.template_index[k]], self.x[k],
                                     self.y[k], self.angle[k], self.scale[k]))
            owner.append(np.full(len(rows[-1]), k))
        if not rows:
            return np.zeros((0, 3)), np.zeros(0, dtype=int)
        return np.vstack(rows), np.concatenate(owner)

    @property
    def _centred(self) -> list:
        got = self.__dict__.get("_centred_cache")
        if got is None:
            got = [d - np.r_[template_mass_centroid(d, self.inertia), 0.0] for d in
                   (as_disks(t) for t in self.templates)]
            object.__setattr__(self, "_centred_cache", got)
        return got

    def add_clumps_kwargs(self) -> dict:
        """Keyword arguments of :meth:`dem.Simulation.add_clumps` (add ``material``)."""
        return {"templates": [as_disks(t) for t in self.templates],
                "template_index": self.template_index.copy(), "x": self.x.copy(),
                "y": self.y.copy(), "angle": self.angle.copy(), "scale": self.scale.copy()}

    def to_dict(self) -> dict:
        """Summary for JSON output (no per-clump arrays)."""
        counts = np.bincount(self.template_index, minlength=len(self.templates))
        return {"n_clumps": self.n_clumps, "inertia": self.inertia, "seed": self.seed,
                "tolerance": self.tolerance, "max_overlap": self.max_overlap,
                "n_overlapping": self.n_overlapping, "template_counts": counts.tolist()}


def _world_disks(centred, x, y, angle, scale):
    d = rotate_disks(centred, angle)
    d[:, :2] = d[:, :2] * scale + (x, y)
    d[:, 2] *= scale
    return d


def _template_arrays(templates):
    disks, volumes, weights = [], [], []
    for i, t in enumerate(templates):
        if hasattr(t, "disks"):
            d = as_disks(t.disks)
            volumes.append(getattr(t, "volume", float("nan")))
            weights.append(getattr(t, "weight", 1.0))
        else:
            d = as_disks(t)
            volumes.append(float("nan"))
            weights.append(1.0)
        if len(d) == 0 or not np.isfinite(d).all() or (d[:, 2] <= 0).any():
            raise InputError(f"template {i}: expected disks [[x, y, r], ...] with r > 0",
                             field="templates")
        disks.append(d)
    return disks, np.array(volumes, float), np.array(weights, float)


def place_clumps(x, y, r, templates, *, seed: int = 0, inertia: str = "sphere",
                 tolerance: float = DEFAULT_TOLERANCE, tries: int = 36, redraws: int = 3,
                 weights=None, on_overlap: str = "raise") -> ClumpPlacement:
    """Replace balls by randomly oriented clumps of equal mass drawn from a library.

    Parameters
    ----------
    x, y, r : array_like, shape (n,)
        Ball centres and radii (any length unit, e.g. m).
    templates : list of ClumpTemplate or of (m, 3) arrays
        The library's templates (unit silhouette area). Template volumes are recomputed
        when missing.
    seed : int
        Seed of the template draws and the angles (recorded).
    inertia : {"sphere", "disk"}
        The engine's mass convention; the clump's volume equals the ball's under it.
    tolerance : float
        Accepted initial overlap / smaller member radius (:data:`DEFAULT_TOLERANCE`).
    tries : int
        Random angles tried per template draw.
    redraws : int
        Other templates drawn for a ball whose clump overlaps at every angle.
    weights : array_like, optional
        Template draw probabilities (default: the templates' ``weight``, else equal).
    on_overlap : {"raise", "report"}
        What to do when some clumps still overlap beyond ``tolerance``: raise
        :class:`ComputationError`, or return the placement with ``n_overlapping > 0``.

    Returns
    -------
    ClumpPlacement

    Notes
    -----
    Scale ``s`` of a template of volume ``V1`` (at unit area) for a ball of radius ``r``:
    ``s = (4/3 pi r^3 / V1)^(1/3)`` (sphere) or ``s = sqrt(pi r^2 / V1)`` (disk).

    Examples
    --------
    >>> two = [[-0.2, 0.0, 0.4], [0.2, 0.0, 0.4]]         # any two-disk template
    >>> p = place_clumps([0.0, 5.0], [0.0, 0.0], [1.0, 2.0], [two], seed=1)
    >>> bool(np.allclose(p.volume, 4 / 3 * np.pi * np.array([1.0, 8.0])))
    True
    """
    if inertia not in INERTIA_CONVENTIONS:
        raise InputError(f"inertia must be one of {INERTIA_CONVENTIONS}", field="inertia")
    if on_overlap not in ("raise", "report"):
        raise InputError("on_overlap must be 'raise' or 'report'", field="on_overlap")
    if not tolerance >= 0:
        raise InputError(f"tolerance must be >= 0, got {tolerance}", field="tolerance")
    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    r = np.asarray(r, float).ravel()
    if not (len(x) == len(y) == len(r)):
        raise InputError("x, y and r must have the same length", field="r")
    if len(r) and (not np.isfinite(np.r_[x, y, r]).all() or (r <= 0).any()):
        raise InputError("ball centres must be finite and radii > 0", field="r")
    if not templates:
        raise InputError("no templates", field="templates")
    disks, volumes, tweights = _template_arrays(templates)
    for i in range(len(disks)):
        if not np.isfinite(volumes[i]) or volumes[i] <= 0:
            volumes[i] = clump_volume(disks[i], inertia)
    w = np.asarray(weights, float) if weights is not None else tweights
    if len(w) != len(disks) or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise InputError("template weights must be >= 0, one per template, not all zero",
                         field="weights")
    w = w / w.sum()
    centred = [d - np.r_[template_mass_centroid(d, inertia), 0.0] for d in disks]
    reach = np.array([bounding_radius(c) for c in centred])
    n = len(r)
    rng = np.random.default_rng(seed)
    tidx = rng.choice(len(disks), size=n, p=w)
    angles = np.zeros(n)
    scales = np.zeros(n)
    worst = np.zeros(n)
    placed = np.zeros(n, dtype=bool)
    # Upper bound on any clump's reach, for the neighbour search.
    ball_scale = np.array([scale_for_ball(volumes[k], 1.0, inertia) for k in range(len(disks))])
    max_reach = float(np.max(reach * ball_scale)) * (float(r.max()) if n else 0.0)
    from scipy.spatial import cKDTree

    tree = cKDTree(np.c_[x, y]) if n else None
    world: list[np.ndarray | None] = [None] * n
    for i in range(n):
        options = [tidx[i]] + list(rng.choice(len(disks), size=redraws, p=w))
        best = (np.inf, None, None, None)
        for t in options:
            s = float(scale_for_ball(volumes[t], r[i], inertia))
            near = [j for j in tree.query_ball_point((x[i], y[i]), reach[t] * s + max_reach)
                    if placed[j]]
            trial = rng.uniform(0.0, 2.0 * np.pi, tries)
            if not near:
                best = (0.0, t, trial[0], s)
                break
            other = np.vstack([world[j] for j in near])
            base = centred[t] * s
            c, sn = np.cos(trial), np.sin(trial)
            px = c[:, None] * base[None, :, 0] - sn[:, None] * base[None, :, 1] + x[i]
            py = sn[:, None] * base[None, :, 0] + c[:, None] * base[None, :, 1] + y[i]
            dist = np.hypot(px[:, :, None] - other[None, None, :, 0],
                            py[:, :, None] - other[None, None, :, 1])
            rs = base[None, :, 2, None]
            ro = other[None, None, :, 2]
            depth = (rs + ro - dist) / np.minimum(rs, ro)
            over = depth.reshape(tries, -1).max(axis=1)
            ok = np.nonzero(over <= tolerance)[0]
            k = int(ok[0]) if ok.size else int(np.argmin(over))
            if over[k] < best[0]:
                best = (float(over[k]), t, trial[k], s)
            if ok.size:
                break
        depth_i, t, ang, s = best
        tidx[i], angles[i], scales[i] = t, ang, s
        worst[i] = max(depth_i, 0.0)
        world[i] = _world_disks(centred[t], x[i], y[i], ang, s)
        placed[i] = True
    bad = int(np.count_nonzero(worst > tolerance))
    result = ClumpPlacement(
        template_index=tidx.astype(int), x=x, y=y, angle=angles, scale=scales, ball_radius=r,
        volume=np.array([volumes[tidx[i]] * scales[i] ** (3 if inertia == "sphere" else 2)
                         for i in range(n)]),
        max_overlap=float(worst.max()) if n else 0.0, n_overlapping=bad, inertia=inertia,
        tolerance=float(tolerance), seed=int(seed), templates=[d.copy() for d in disks])
    if bad and on_overlap == "raise":
        raise ComputationError(
            f"{bad} of {n} clumps overlap their neighbours by more than {tolerance:g} of a "
            f"member radius at every angle tried (worst {result.max_overlap:.3g}); space the "
            "balls further apart (clumps reach beyond the ball they replace), raise "
            "tolerance, or pass on_overlap='report'")
    return result
