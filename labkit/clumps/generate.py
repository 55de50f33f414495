"""Clumps of overlapping disks that fill a grain outline.

Method (a 2D Euclidean-map packing, after the CLUMP library's ``Euclidean`` generator,
Angelidakis et al. 2021, followed by a least-squares fit):

1. The outline is scaled to unit area about its centroid and rasterised
   (:data:`GREEDY_PX_PER_REQ` pixels per equivalent radius); its Euclidean distance map
   gives, at every medial-axis pixel, the largest disk inscribed there.
2. Greedy covering: disks are taken one at a time among those medial-axis disks, each time
   the one that covers the most pixels not yet covered, subject to a minimum-overlap rule
   (a new disk must overlap an earlier one by at least ``min_overlap`` of the smaller radius,
   so the clump is one connected body). The greedy sequence is computed once; the N-disk
   start is its first N disks.
3. Refinement: centres and radii are moved by ``scipy.optimize.least_squares`` so that the
   union's boundary passes through the outline: the residual at each of
   :data:`FIT_POINTS` points spaced evenly along the outline is its signed distance to the
   union, ``min_i(|p - c_i| - r_i)``, which is negative where a disk sticks out and positive
   where the grain is not covered. Radii stay above ``min_radius`` (a fraction of the
   equivalent radius). The refined set is kept only if its area IoU beats the greedy one
   and it is still one body under the minimum-overlap rule (on an elongated grain the
   unconstrained fit can pull the disks apart, one to each end).
4. The disks are scaled so that their union has unit area, with its centroid at the origin.

N is either fixed or the smallest N whose IoU reaches a target.

References
----------
Angelidakis, V., Nadimi, S., Utili, S. (2021). CLUMP: A Code Library to generate Universal
Multi-sphere Particles. SoftwareX 15, 100735. doi:10.1016/j.softx.2021.100735
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit.clumps.disks import normalise_disks, rasterise_disks
from labkit.clumps.outline import (
    polygon_area,
    polygon_centroid,
    rasterise_polygon,
    resample_closed,
    validate_outline,
)
from labkit.errors import InputError

__all__ = [
    "Clump",
    "ClumpPacker",
    "generate_clump",
    "silhouette_iou",
    "GREEDY_PX_PER_REQ",
    "IOU_PX_PER_REQ",
    "FIT_POINTS",
    "MAX_BALLS",
    "MIN_GAIN",
    "MIN_RADIUS",
]

#: Raster resolution of the greedy stage, pixels per equivalent radius sqrt(A/pi).
GREEDY_PX_PER_REQ = 40.0
#: Raster resolution of the IoU, pixels per equivalent radius (IoU error ~ 1e-3).
IOU_PX_PER_REQ = 80.0
#: Points along the outline in the least-squares fit.
FIT_POINTS = 240
#: Default smallest disk radius / equivalent radius: in tests on chart grains, going from
#: 0.05 to 0.15 changed the 16-disk IoU by at most 0.001 (R = 0.1, S = 0.45).
MIN_RADIUS = 0.15
#: Largest N tried when N is chosen from a fidelity target.
MAX_BALLS = 32
#: A greedy disk must cover at least this fraction of the grain's area that is not yet
#: covered; when no disk does, the outline is "too small for N disks" at this resolution.
MIN_GAIN = 2e-4
#: Outlines with more vertices are resampled to this many, evenly along the perimeter.
MAX_OUTLINE_POINTS = 512
#: Off-axis greedy candidates are taken on a lattice of about this many pixels.
MAX_CANDIDATES = 1200


@dataclass(frozen=True)
class Clump:
    """A clump fitted to one outline.

    Attributes
    ----------
    disks : numpy.ndarray, shape (n, 3)
        ``[x, y, r]`` of the member disks; their union has unit area, centroid at the origin.
    outline : numpy.ndarray, shape (m, 2)
        The grain outline in the same frame (same shift and scale as the disks).
    iou : float
        Area intersection-over-union of the clump's silhouette and the outline.
    n_balls : int
        Number of disks.
    scale : float
        Lengths of the input outline times ``scale`` give this frame (``1/sqrt(clump area)``).
    curve : tuple of (int, float)
        ``(N, IoU)`` for every N fitted on the way (the fidelity-against-N curve).
    method : dict
        Parameters of the method, for provenance.
    """

    disks: np.ndarray
    outline: np.ndarray
    iou: float
    n_balls: int
    scale: float
    curve: tuple = ()
    method: dict = field(default_factory=dict)


def silhouette_iou(outline, disks, px_per_unit: float | None = None) -> float:
    """Area intersection-over-union of a polygon and a union of disks (raster estimate).

    Parameters
    ----------
    outline : array_like, shape (m, 2)
        Closed polygon.
    disks : array_like, shape (n, 3)
        ``[x, y, r]`` rows, same units and frame as ``outline``.
    px_per_unit : float, optional
        Raster resolution; default :data:`IOU_PX_PER_REQ` per equivalent radius of the outline.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> round(silhouette_iou(np.c_[np.cos(t), np.sin(t)], [[0, 0, 1]]), 3)
    1.0
    >>> round(silhouette_iou(np.c_[np.cos(t), np.sin(t)], [[0, 0, 0.5]]), 3)  # 0.25 of the area
    0.25
    """
    p = np.asarray(outline, dtype=float)
    d = np.asarray(disks, dtype=float).reshape(-1, 3)
    req = np.sqrt(abs(polygon_area(p)) / np.pi)
    ppu = px_per_unit or IOU_PX_PER_REQ / req
    lo = np.minimum(p.min(axis=0), (d[:, :2] - d[:, 2:]).min(axis=0)) - 2.0 / ppu
    hi = np.maximum(p.max(axis=0), (d[:, :2] + d[:, 2:]).max(axis=0)) + 2.0 / ppu
    shape = (int(np.ceil((hi[1] - lo[1]) * ppu)), int(np.ceil((hi[0] - lo[0]) * ppu)))
    a = rasterise_polygon(p, ppu, lo, shape)
    b = rasterise_disks(d, ppu, lo, shape)
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b) / union) if union else 0.0


class ClumpPacker:
    """Greedy disk sequence and least-squares fits for one outline.

    Parameters
    ----------
    outline : array_like, shape (m, 2)
        Closed grain outline (validated here).
    min_overlap : float
        Each new greedy disk overlaps an earlier one by at least this fraction of the smaller
        radius (0.25 by default).
    min_radius : float
        Smallest disk radius as a fraction of the equivalent radius ``sqrt(A/pi)``
        (:data:`MIN_RADIUS`). Small members on a heavy clump take its whole momentum on a
        small contact radius: they overlap more (relative to their radius) at impact and
        shorten the engine's critical time step, while adding little area.
    max_balls : int
        Length of the greedy sequence computed (:data:`MAX_BALLS`).
    min_gain : float
        Each greedy disk covers at least this fraction of the grain not covered yet
        (:data:`MIN_GAIN`; for a photographed grain, at least one photo pixel).
    where : str, optional
        Names the outline in error messages.
    """

    def __init__(self, outline, *, min_overlap: float = 0.25, min_radius: float = MIN_RADIUS,
                 max_balls: int = MAX_BALLS, min_gain: float = MIN_GAIN,
                 where: str | None = None):
        if not 0.0 <= min_overlap < 1.0:
            raise InputError(f"min_overlap must be in [0, 1), got {min_overlap}")
        if not 0.0 < min_radius < 1.0:
            raise InputError(f"min_radius must be in (0, 1), got {min_radius}")
        if max_balls < 1:
            raise InputError(f"max_balls must be >= 1, got {max_balls}")
        self.where = where or "outline"
        raw = validate_outline(outline, where=where)
        if len(raw) > MAX_OUTLINE_POINTS:
            # Finer than the rasters resolve; keeps the polygon fill and the fit cheap.
            raw = resample_closed(raw, MAX_OUTLINE_POINTS)
        c = polygon_centroid(raw)
        self.input_scale = 1.0 / np.sqrt(polygon_area(raw))
        # Unit-area frame of the outline: r_eq = 1/sqrt(pi).
        self.outline = (raw - c) * self.input_scale
        self.input_centroid = c
        self.req = 1.0 / np.sqrt(np.pi)
        self.min_overlap = float(min_overlap)
        self.min_radius = float(min_radius) * self.req
        self.max_balls = int(max_balls)
        if not 0.0 < min_gain < 1.0:
            raise InputError(f"min_gain must be in (0, 1), got {min_gain}")
        self.min_gain = float(min_gain)
        self.fit_points = resample_closed(self.outline, FIT_POINTS)
        self.greedy_px_per_req = GREEDY_PX_PER_REQ
        self._greedy()
        self._fits: dict[int, tuple[np.ndarray, float]] = {}

    # -- stage 1 and 2 -------------------------------------------------------------------
    def _greedy(self) -> None:
        from scipy.ndimage import distance_transform_edt
        from skimage.morphology import medial_axis

        ppu = self.greedy_px_per_req / self.req
        lo = self.outline.min(axis=0) - 3.0 / ppu
        hi = self.outline.max(axis=0) + 3.0 / ppu
        shape = (int(np.ceil((hi[1] - lo[1]) * ppu)), int(np.ceil((hi[0] - lo[0]) * ppu)))
        mask = rasterise_polygon(self.outline, ppu, lo, shape)
        # EDT measures to the nearest outside pixel centre; the outline is half a pixel nearer.
        dist = np.maximum(distance_transform_edt(mask) - 0.5, 0.0) / ppu
        # Candidates: every medial-axis disk (the maximal inscribed disks) plus a lattice of
        # off-axis ones, which fill the slivers the maximal disks leave along flat sides.
        ok = dist >= self.min_radius
        # medial_axis breaks ties between equally thin pixels in a random order, drawn from
        # an unseeded generator unless given one: the same outline gave other clumps from
        # run to run (the sample study's friction-only RMSE 13.1, 15.0 and 16.2 deg)
        cand_mask = medial_axis(mask, rng=0) & ok
        stride = max(1, int(np.sqrt(np.count_nonzero(ok) / MAX_CANDIDATES)) + 1)
        lattice = np.zeros_like(mask)
        lattice[::stride, ::stride] = True
        cand_mask |= lattice & ok
        rows, cols = np.nonzero(cand_mask)
        if rows.size == 0:  # thinner than the smallest disk allowed: take the widest pixels
            rows, cols = np.nonzero(dist >= 0.999 * dist.max())
        cand = np.c_[lo[0] + (cols + 0.5) / ppu, lo[1] + (rows + 0.5) / ppu, dist[rows, cols]]
        pr, pc = np.nonzero(mask)
        pix = np.c_[lo[0] + (pc + 0.5) / ppu, lo[1] + (pr + 0.5) / ppu]
        n_pix = len(pix)
        # cover[m, k]: candidate disk m covers pixel k (a few hundred x a few thousand).
        d2 = ((cand[:, None, 0] - pix[None, :, 0]) ** 2
              + (cand[:, None, 1] - pix[None, :, 1]) ** 2)
        cover = d2 <= cand[:, 2:3] ** 2
        uncovered = np.ones(n_pix, dtype=bool)
        chosen: list[int] = []
        gains: list[float] = []
        allowed = np.ones(len(cand), dtype=bool)
        min_gain = max(self.min_gain * n_pix, 1.0)
        for _ in range(self.max_balls):
            gain = (cover & uncovered).sum(axis=1).astype(float)
            if chosen:
                ch = cand[chosen]
                cc = np.hypot(cand[:, None, 0] - ch[None, :, 0], cand[:, None, 1] - ch[None, :, 1])
                rmin = np.minimum(cand[:, None, 2], ch[None, :, 2])
                depth = cand[:, None, 2] + ch[None, :, 2] - cc
                allowed = (depth >= self.min_overlap * rmin).any(axis=1)
            gain[~allowed] = -1.0
            m = int(np.argmax(gain))
            if gain[m] < min_gain:
                break
            chosen.append(m)
            gains.append(gain[m] / n_pix)
            uncovered &= ~cover[m]
        self.greedy_disks = cand[chosen].copy()
        self.greedy_gains = np.array(gains)
        self.greedy_coverage = 1.0 - uncovered.mean()

    def _iou(self, disks: np.ndarray) -> float:
        """:func:`silhouette_iou` with the outline's raster cached on a padded grid."""
        if not hasattr(self, "_iou_grid"):
            ppu = IOU_PX_PER_REQ / self.req
            pad = 0.3 * np.ptp(self.outline, axis=0).max()
            lo = self.outline.min(axis=0) - pad
            hi = self.outline.max(axis=0) + pad
            shape = (int(np.ceil((hi[1] - lo[1]) * ppu)), int(np.ceil((hi[0] - lo[0]) * ppu)))
            self._iou_grid = (ppu, lo, hi, shape, rasterise_polygon(self.outline, ppu, lo, shape))
        ppu, lo, hi, shape, a = self._iou_grid
        if (np.any(disks[:, :2] - disks[:, 2:] < lo + 1.0 / ppu)
                or np.any(disks[:, :2] + disks[:, 2:] > hi - 1.0 / ppu)):
            return silhouette_iou(self.outline, disks, ppu)
        b = rasterise_disks(disks, ppu, lo, shape)
        return float(np.count_nonzero(a & b) / np.count_nonzero(a | b))

    def _connected(self, disks: np.ndarray) -> bool:
        """Whether the disks are one body under the greedy rule: linked pairs overlap by
        at least ``min_overlap`` of the smaller radius."""
        d = np.asarray(disks, float)
        cc = np.hypot(d[:, None, 0] - d[None, :, 0], d[:, None, 1] - d[None, :, 1])
        link = (d[:, None, 2] + d[None, :, 2] - cc
                >= self.min_overlap * np.minimum(d[:, None, 2], d[None, :, 2]) - 1e-12)
        seen = np.zeros(len(d), bool)
        seen[0] = True
        while True:
            grown = seen | link[seen].any(axis=0)
            if (grown == seen).all():
                return bool(seen.all())
            seen = grown

    @property
    def n_available(self) -> int:
        """How many disks the greedy stage placed before running out of useful area."""
        return len(self.greedy_disks)

    # -- stage 3 -------------------------------------------------------------------------
    def _refine(self, start: np.ndarray) -> np.ndarray:
        from scipy.optimize import least_squares

        pts = self.fit_points
        n = len(start)
        rmax = 1.5 * np.ptp(self.outline, axis=0).max()

        def unpack(v):
            return v[0::3], v[1::3], v[2::3]

        def residual(v):
            x, y, r = unpack(v)
            dist = np.hypot(pts[:, None, 0] - x[None, :], pts[:, None, 1] - y[None, :])
            return (dist - r[None, :]).min(axis=1)

        def jacobian(v):
            x, y, r = unpack(v)
            dx = pts[:, None, 0] - x[None, :]
            dy = pts[:, None, 1] - y[None, :]
            dist = np.maximum(np.hypot(dx, dy), 1e-12)
            k = np.argmin(dist - r[None, :], axis=1)
            rows = np.arange(len(pts))
            jac = np.zeros((len(pts), 3 * n))
            jac[rows, 3 * k] = -dx[rows, k] / dist[rows, k]
            jac[rows, 3 * k + 1] = -dy[rows, k] / dist[rows, k]
            jac[rows, 3 * k + 2] = -1.0
            return jac

        v0 = start.reshape(-1).copy()
        lo = np.tile([-np.inf, -np.inf, self.min_radius], n)
        hi = np.tile([np.inf, np.inf, rmax], n)
        v0[2::3] = np.clip(v0[2::3], self.min_radius * (1 + 1e-9), rmax)
        sol = least_squares(residual, v0, jac=jacobian, bounds=(lo, hi), method="trf",
                            x_scale=self.req, xtol=1e-6, ftol=1e-6, max_nfev=200,
                            tr_solver="lsmr")
        return sol.x.reshape(n, 3)

    def fit(self, n: int, refine: bool = True) -> tuple[np.ndarray, float]:
        """Disks (outline frame, unit outline area) and IoU of the best N-disk clump."""
        if n < 1:
            raise InputError(f"{self.where}: number of balls must be >= 1, got {n}")
        if n > self.n_available and self.greedy_px_per_req == GREEDY_PX_PER_REQ:
            # Out of useful disks at this raster: the leftovers are slivers a few pixels wide.
            # A twice finer raster resolves them (about 4x the cost, paid only when needed).
            # Fits already made stay valid, and the warm start below still only adds an
            # inscribed disk, so fidelity still never falls with N.
            self.greedy_px_per_req = 2 * GREEDY_PX_PER_REQ
            self._greedy()
        if n > self.n_available:
            raise InputError(
                f"{self.where}: too small for {n} disks: only {self.n_available} disks of radius "
                f">= {self.min_radius / self.req:.3g} r_eq each cover at least "
                f"{self.min_gain:.2%} of the grain not covered yet (ask for fewer balls)")
        key = (n, refine)
        if key in self._fits:
            return self._fits[key]
        starts = [self.greedy_disks[:n]]
        if n > 1:
            # Warm start: the best (n-1)-disk clump plus the n-th greedy disk. That disk lies
            # inside the outline, so adding it cannot lower the IoU: fidelity never falls as
            # N grows.
            prev, _ = self.fit(n - 1, refine)
            starts.append(np.vstack([prev, self.greedy_disks[n - 1:n]]))
        best, best_iou = None, -1.0
        for start in starts:
            tries = [start, self._refine(start)] if refine else [start]
            for cand in tries:
                # the fit has no overlap constraint: on an elongated grain it can pull the
                # disks apart (one per end); such a set is not one body. The greedy start
                # always is, so one candidate is always left.
                if cand is not starts[0] and not self._connected(cand):
                    continue
                iou = self._iou(cand)
                if iou > best_iou:
                    best, best_iou = cand, iou
        self._fits[key] = (best, best_iou)
        return best, best_iou

    def clump(self, n: int | None = None, fidelity: float | None = None,
              refine: bool = True) -> Clump:
        """The clump of ``n`` disks, or of the fewest disks whose IoU reaches ``fidelity``."""
        if (n is None) == (fidelity is None):
            raise InputError("give exactly one of n (number of balls) or fidelity (IoU target)")
        curve = []
        if n is not None:
            disks, iou = self.fit(int(n), refine)
            curve.append((int(n), iou))
        else:
            if not 0.0 < fidelity < 1.0:
                raise InputError(f"fidelity must be an IoU in (0, 1), got {fidelity}")
            disks = None
            for k in range(1, self.max_balls + 1):
                try:
                    disks, iou = self.fit(k, refine)
                except InputError:  # no room for another disk
                    break
                curve.append((k, iou))
                if iou >= fidelity:
                    break
            if not curve or curve[-1][1] < fidelity:
                best = max((c[1] for c in curve), default=0.0)
                raise InputError(
                    f"{self.where}: IoU {fidelity} not reached with up to {len(curve)} "
                    f"disks (best {best:.3f}); lower --fidelity")
        unit, scale, centroid = normalise_disks(disks)
        outline = (self.outline - centroid) * scale
        return Clump(
            disks=unit, outline=outline, iou=float(iou), n_balls=len(unit),
            scale=float(scale * self.input_scale), curve=tuple(curve),
            method={"method": "greedy-edt+least-squares" if refine else "greedy-edt",
                    "min_overlap": self.min_overlap,
                    "min_radius_req": self.min_radius / self.req,
                    "greedy_px_per_req": self.greedy_px_per_req,
                    "iou_px_per_req": IOU_PX_PER_REQ,
                    "fit_points": FIT_POINTS},
        )

    def curve(self, ns, refine: bool = True) -> list[tuple[int, float]]:
        """``(N, IoU)`` for each N in ``ns`` that the outline can hold."""
        out = []
        for k in ns:
            try:
                out.append((int(k), self.fit(int(k), refine)[1]))
            except InputError:  # too small for k disks
                continue
        return out


def generate_clump(outline, n_balls: int | None = None, fidelity: float | None = None, *,
                   refine: bool = True, min_overlap: float = 0.25, min_radius: float = MIN_RADIUS,
                   max_balls: int = MAX_BALLS, where: str | None = None) -> Clump:
    """Fit a clump of overlapping disks to a closed grain outline.

    Parameters
    ----------
    outline : array_like, shape (m, 2)
        Closed outline (any length unit; mm from ``labkit shape``).
    n_balls : int, optional
        Number of disks. Exactly one of ``n_balls`` and ``fidelity`` is given.
    fidelity : float, optional
        IoU target in (0, 1): the fewest disks (up to ``max_balls``) that reach it.
    refine : bool
        Run the least-squares refinement after the greedy packing (default True).
    min_overlap, min_radius, max_balls
        See :class:`ClumpPacker`.
    where : str, optional
        Names the outline in error messages.

    Returns
    -------
    Clump
        Disks normalised to unit silhouette area, centroid at the origin, with the IoU.

    Raises
    ------
    InputError
        Bad outline (not closed, self-intersecting), too small for ``n_balls``, or a
        fidelity target that is not reached.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> c = generate_clump(np.c_[3 * np.cos(t), 3 * np.sin(t)], n_balls=1)
    >>> round(c.iou, 2), round(float(c.disks[0, 2] ** 2 * np.pi), 6)
    (1.0, 1.0)
    """
    packer = ClumpPacker(outline, min_overlap=min_overlap, min_radius=min_radius,
                         max_balls=max_balls if fidelity is not None or n_balls is None
                         else max(int(n_balls), 1), where=where)
    return packer.clump(n=n_balls, fidelity=fidelity, refine=refine)
