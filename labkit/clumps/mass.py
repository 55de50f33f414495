"""The DEM's mass convention applied to clump templates.

The engine (docs/dem_api.md) gives balls and clumps sphere masses by default, as PFC2D does
(``inertia="sphere"``: a clump's mass is the density times the volume of the union of its
member *spheres*, centres in the plane), or unit-thickness disk masses (``inertia="disk"``:
density times the union's area). A ball of radius ``r_b`` is replaced by a clump of equal mass
(thesis 7.2: "the volume of the clump will be equal to the volume of the ball it replaces"),
so a template of unit area is scaled by

- ``"sphere"``: ``s = (4/3 pi r_b^3 / V1)^(1/3)``, V1 the sphere-union volume at unit area;
- ``"disk"``: ``s = sqrt(pi r_b^2 / 1) = sqrt(pi) r_b``.

Volumes are taken from :func:`dem.clump_mass_properties` (density 1), so labkit and the
engine agree on the mass to the engine's own quadrature; a local quadrature is used only when
the engine is not importable.
"""

from __future__ import annotations

import numpy as np

from labkit.clumps.disks import as_disks, union_area_centroid
from labkit.errors import InputError

__all__ = ["INERTIA_CONVENTIONS", "clump_volume", "sphere_union_volume", "ball_volume",
           "scale_for_ball"]

#: The engine's mass conventions.
INERTIA_CONVENTIONS = ("sphere", "disk")


def _check(inertia: str) -> None:
    if inertia not in INERTIA_CONVENTIONS:
        raise InputError(f"inertia must be one of {INERTIA_CONVENTIONS}, got {inertia!r}",
                         field="inertia")


def sphere_union_volume(disks, n: int = 600) -> float:
    """Volume of the union of spheres whose centres lie in the plane (midpoint quadrature).

    Notes
    -----
    ``V = integral over the silhouette of 2 max_i sqrt(r_i^2 - |p - c_i|^2) dA``, on an
    ``n``-cell grid across the largest extent (relative error about 1e-5 at n = 600).

    Examples
    --------
    >>> round(sphere_union_volume([[0, 0, 1]]) / (4 / 3 * np.pi), 4)
    1.0
    """
    d = as_disks(disks)
    lo = (d[:, :2] - d[:, 2:]).min(axis=0)
    hi = (d[:, :2] + d[:, 2:]).max(axis=0)
    h = float((hi - lo).max()) / n
    xs = lo[0] + (np.arange(int(np.ceil((hi[0] - lo[0]) / h))) + 0.5) * h
    ys = lo[1] + (np.arange(int(np.ceil((hi[1] - lo[1]) / h))) + 0.5) * h
    half = np.zeros((len(ys), len(xs)))
    for x, y, r in d:
        q = r * r - (xs[None, :] - x) ** 2 - (ys[:, None] - y) ** 2
        np.maximum(half, np.sqrt(np.clip(q, 0.0, None)), out=half)
    return float(2.0 * half.sum() * h * h)


def clump_volume(disks, inertia: str = "sphere") -> float:
    """Volume (``"sphere"``) or area (``"disk"``, unit thickness) of a clump, the DEM's way.

    Examples
    --------
    >>> round(clump_volume([[0, 0, 1]], "disk"), 6)
    3.141593
    """
    _check(inertia)
    d = as_disks(disks)
    try:
        import dem

        mass, _, _ = dem.clump_mass_properties(d, 1.0, inertia=inertia)
        return float(mass)
    except (ImportError, AttributeError):
        pass
    if inertia == "disk":
        return union_area_centroid(d)[0]
    return sphere_union_volume(d)


def ball_volume(r, inertia: str = "sphere"):
    """Volume (sphere) or area (disk) of balls of radius ``r``.

    Examples
    --------
    >>> round(float(ball_volume(1.0)), 6), round(float(ball_volume(1.0, "disk")), 6)
    (4.18879, 3.141593)
    """
    _check(inertia)
    r = np.asarray(r, dtype=float)
    return 4.0 / 3.0 * np.pi * r ** 3 if inertia == "sphere" else np.pi * r ** 2


def scale_for_ball(template_volume: float, r, inertia: str = "sphere"):
    """Length scale that gives a template (volume ``template_volume`` at scale 1) the mass of
    a ball of radius ``r``.

    Examples
    --------
    >>> v1 = 4 / 3 * np.pi * (1 / np.sqrt(np.pi)) ** 3   # one disk of unit area, as a sphere
    >>> round(float(scale_for_ball(v1, 0.5)), 6)          # radius 0.5 = 0.5 * sqrt(pi) * r1
    0.886227
    """
    _check(inertia)
    power = 3.0 if inertia == "sphere" else 2.0
    return (ball_volume(r, inertia) / template_volume) ** (1.0 / power)
