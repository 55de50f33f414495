"""How well a clump represents its grain: silhouette IoU, and the clump silhouette's own
roundness and sphericity measured by the photo code (so shape is compared with shape).

The clump's silhouette (the union of its disks) is rasterised, anti-aliased (each pixel's
covered area fraction, :func:`labkit.clumps.disks.coverage_disks`), at
:data:`SILHOUETTE_PX_PER_REQ` pixels per equivalent radius and measured by
:func:`labkit.shape.measure_mask`, exactly as a grain in a photo is: same sub-pixel contour,
same inscribed and enclosing circles, same corner detection. A boolean raster would read S
about 0.4 px / r_inscribed too low from its pixel staircase; the coverage raster's edge is
as good as a photo's gray edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.clumps.disks import as_disks, coverage_disks, rasterise_disks, union_area_centroid
from labkit.errors import ComputationError

__all__ = ["ClumpFidelity", "SILHOUETTE_PX_PER_REQ", "silhouette_mask", "measure_clump",
           "clump_fidelity"]

#: Resolution at which a clump silhouette is "photographed", pixels per equivalent radius
#: (the photo code meets its accuracy targets from 70 px of inscribed radius).
SILHOUETTE_PX_PER_REQ = 100.0


@dataclass(frozen=True)
class ClumpFidelity:
    """Fidelity figures of one clump.

    Attributes
    ----------
    n_balls : int
    iou : float or None
        Area IoU against the grain outline (None when there is no outline).
    roundness, sphericity, regularity : float
        Of the clump's silhouette, by the photo code.
    target_roundness, target_sphericity : float or None
        The grain's own values (from ``labkit shape`` or the chart cell).
    roundness_error, sphericity_error : float or None
        Clump minus target.
    """

    n_balls: int
    iou: float | None
    roundness: float
    sphericity: float
    regularity: float
    target_roundness: float | None = None
    target_sphericity: float | None = None
    roundness_error: float | None = None
    sphericity_error: float | None = None

    def to_dict(self) -> dict:
        """Plain dict (the ``fidelity`` object of a library template)."""
        import dataclasses

        return dataclasses.asdict(self)


def silhouette_mask(disks, px_per_req: float = SILHOUETTE_PX_PER_REQ, coverage: bool = True):
    """Raster picture of a clump's silhouette with a free border, and its scale.

    Parameters
    ----------
    coverage : bool
        True (default): each pixel's covered area fraction (float in [0, 1]); False: a
        boolean raster of the pixel centres inside.

    Returns
    -------
    mask : numpy.ndarray of float (coverage) or bool
    px_per_unit : float
        Pixels per length unit of ``disks``.
    """
    d = as_disks(disks)
    area, _ = union_area_centroid(d)
    ppu = px_per_req / np.sqrt(area / np.pi)
    lo = (d[:, :2] - d[:, 2:]).min(axis=0) - 8.0 / ppu
    hi = (d[:, :2] + d[:, 2:]).max(axis=0) + 8.0 / ppu
    shape = (int(np.ceil((hi[1] - lo[1]) * ppu)), int(np.ceil((hi[0] - lo[0]) * ppu)))
    raster = coverage_disks if coverage else rasterise_disks
    return raster(d, ppu, lo, shape), float(ppu)


def measure_clump(disks, px_per_req: float = SILHOUETTE_PX_PER_REQ):
    """Measure a clump's silhouette with the photo code.

    Returns
    -------
    labkit.shape.GrainResult
        Lengths in the disks' unit (mm if the disks are in mm).

    Examples
    --------
    >>> m = measure_clump([[0, 0, 1], [1.2, 0, 1]])
    >>> abs(m.sphericity - 1.0 / 1.6) < 0.005   # inscribed radius 1, enclosing 1.6
    True
    """
    from labkit.shape import measure_mask

    mask, ppu = silhouette_mask(disks, px_per_req)
    found = measure_mask(mask, ppu)
    if len(found) != 1:
        raise ComputationError(f"clump silhouette measured as {len(found)} grains, expected 1 "
                               "(disks not connected?)")
    return found[0]


def clump_fidelity(disks, outline=None, target_roundness: float | None = None,
                   target_sphericity: float | None = None,
                   iou: float | None = None) -> ClumpFidelity:
    """Fidelity of a clump: IoU against its outline, and its silhouette's R and S.

    Parameters
    ----------
    disks : array_like, shape (n, 3)
    outline : array_like, shape (m, 2), optional
        The grain outline in the disks' frame; gives the IoU unless ``iou`` is passed.
    target_roundness, target_sphericity : float, optional
        The grain's measured (or chart) values, for the errors.
    iou : float, optional
        An IoU already computed (skips the raster).
    """
    from labkit.clumps.generate import silhouette_iou

    d = as_disks(disks)
    if iou is None and outline is not None:
        iou = silhouette_iou(outline, d)
    m = measure_clump(d)
    r, s = float(m.roundness), float(m.sphericity)
    return ClumpFidelity(
        n_balls=len(d), iou=None if iou is None else float(iou), roundness=r, sphericity=s,
        regularity=0.5 * (r + s),
        target_roundness=target_roundness, target_sphericity=target_sphericity,
        roundness_error=None if target_roundness is None else r - float(target_roundness),
        sphericity_error=None if target_sphericity is None else s - float(target_sphericity),
    )
