"""Rigid clumps: mass properties of a union of disks, and the clump-library file.

Notes
-----
``inertia="disk"`` (unit thickness): area A, first moments and the polar second moment of the
union are line integrals over its boundary (Green's theorem), which is made of the arcs of each
circle not covered by another circle:

``A = 1/2 oint (x dy - y dx)``, ``S_x = 1/2 oint x^2 dy``, ``S_y = -1/2 oint y^2 dx``,
``J = 1/3 oint (x^3 dy - y^3 dx)``; on an arc ``x = cx + R cos t, y = cy + R sin t`` the
integrands are trigonometric polynomials, integrated exactly by Gauss-Legendre quadrature.
Mass ``rho A``, polar inertia about the centroid ``rho (J - A |c|^2)``.

``inertia="sphere"``: each disk stands for a sphere with its centre in the plane; the union's
thickness at (x, y) is ``h = 2 max_i sqrt(r_i^2 - |p - c_i|^2)``; volume, centroid and the
moment about the out-of-plane axis, ``int h (x^2 + y^2) dA``, are integrated with
Gauss-Legendre in polar strips around each member (the part of its disk where it is the
thickest), to a relative error below 1e-3.
"""

import json
import math
from dataclasses import dataclass, field

import numpy as np

from dem.errors import DEMInputError

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


def _exposed_arcs(d):
    """Angular intervals of each circle's boundary not inside another circle."""
    n = d.shape[0]
    arcs = []
    for i in range(n):
        xi, yi, ri = d[i]
        cover = []
        inside = False
        for j in range(n):
            if j == i:
                continue
            xj, yj, rj = d[j]
            dist = math.hypot(xj - xi, yj - yi)
            if dist + ri <= rj and (dist + ri < rj or j < i):
                inside = True  # circle i inside j (identical circles: keep the first)
                break
            if dist >= ri + rj or dist + rj <= ri:
                continue
            c = (dist * dist + ri * ri - rj * rj) / (2.0 * dist * ri)
            half = math.acos(max(-1.0, min(1.0, c)))
            mid = math.atan2(yj - yi, xj - xi)
            cover.append((mid - half, mid + half))
        if inside:
            continue
        if not cover:
            arcs.append((i, 0.0, 2.0 * math.pi))
            continue
        # normalise intervals to start in [0, 2 pi) and merge on the circle
        base = []
        for a, b in cover:
            w = b - a
            a = a % (2.0 * math.pi)
            base.append((a, a + w))
        base.sort()
        merged = [list(base[0])]
        for a, b in base[1:]:
            if a <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], b)
            else:
                merged.append([a, b])
        # wrap-around: the last interval may cover the start of the first
        end = merged[0][0] + 2.0 * math.pi
        if merged[-1][1] >= end:
            if len(merged) == 1:
                continue  # fully covered
            merged[0][0] = merged[-1][0] - 2.0 * math.pi
            merged[0][1] = max(merged[0][1], merged[-1][1] - 2.0 * math.pi)
            merged.pop()
        for k in range(len(merged)):
            a = merged[k][1]
            b = merged[k + 1][0] if k + 1 < len(merged) else merged[0][0] + 2.0 * math.pi
            if b > a:
                arcs.append((i, a, b))
    return arcs


def _disk_union(d):
    A = Sx = Sy = J = 0.0
    pieces = []
    for i, a, b in _exposed_arcs(d):
        # short sub-arcs: Gauss-Legendre is then exact to rounding for these trig polynomials
        k = max(1, int(math.ceil((b - a) / (math.pi / 8))))
        edges = np.linspace(a, b, k + 1)
        pieces += [(i, edges[q], edges[q + 1]) for q in range(k)]
    for i, a, b in pieces:
        cx, cy, R = d[i]
        t = 0.5 * (b - a) * _GL_X + 0.5 * (b + a)
        wq = 0.5 * (b - a) * _GL_W
        x = cx + R * np.cos(t)
        y = cy + R * np.sin(t)
        dx = -R * np.sin(t)
        dy = R * np.cos(t)
        A += 0.5 * np.sum(wq * (x * dy - y * dx))
        Sx += 0.5 * np.sum(wq * x * x * dy)
        Sy += -0.5 * np.sum(wq * y * y * dx)
        J += np.sum(wq * (x**3 * dy - y**3 * dx)) / 3.0
    return A, Sx, Sy, J


def _sphere_union(d, nr=48, nt=96):
    V = Sx = Sy = J = 0.0
    xr, wr = np.polynomial.legendre.leggauss(nr)
    tt = (np.arange(nt) + 0.5) * (2.0 * math.pi / nt)  # periodic: midpoint is spectral
    wt = 2.0 * math.pi / nt
    for i in range(d.shape[0]):
        cx, cy, R = d[i]
        # radial Gauss in s = sqrt(1 - rho^2 / R^2) removes the sqrt edge singularity
        s = 0.5 * (xr + 1.0)
        ws = 0.5 * wr
        rho = R * np.sqrt(1.0 - s * s)
        # d(rho) = -R s / sqrt(1 - s^2) ds; rho d(rho) = -R^2 s ds
        RR, TT = np.meshgrid(rho, tt, indexing="ij")
        W = (R * R * s * ws)[:, None] * wt
        px = cx + RR * np.cos(TT)
        py = cy + RR * np.sin(TT)
        h_i = 2.0 * np.sqrt(np.maximum(R * R - RR * RR, 0.0))
        own = np.ones_like(h_i, dtype=bool)
        for j in range(d.shape[0]):
            if j == i:
                continue
            xj, yj, rj = d[j]
            hj = 2.0 * np.sqrt(np.maximum(rj * rj - (px - xj) ** 2 - (py - yj) ** 2, 0.0))
            own &= (h_i > hj) | ((h_i == hj) & (i < j))
        hw = np.where(own, h_i, 0.0) * W
        V += hw.sum()
        Sx += (hw * px).sum()
        Sy += (hw * py).sum()
        J += (hw * (px * px + py * py)).sum()
    # about the axis normal to the plane the moment is int (x^2 + y^2) dm: z does not enter
    return V, Sx, Sy, J


def clump_mass_properties(disks, density, inertia="sphere"):
    """Mass, centroid and polar moment of inertia of a union of overlapping disks.

    Parameters
    ----------
    disks : array_like, shape (n, 3)
        ``[x, y, r]`` of each member, m.
    density : float
        kg/m^3.
    inertia : {"sphere", "disk"}
        Members are spheres with centres in the plane, or unit-thickness disks.

    Returns
    -------
    mass : float
        kg (per metre of thickness for ``"disk"``).
    centroid : ndarray, shape (2,)
        m.
    inertia : float
        Moment about the out-of-plane axis through the centroid, kg m^2.

    Notes
    -----
    Overlaps are counted once (see the module docstring for the method).

    Examples
    --------
    Two unit disks whose centres are 1 apart overlap in a lens of area
    ``2 acos(1/2) - (1/2) sqrt(3) = 1.228370``; the union is ``2 pi - 1.228370 = 5.054816``:

    >>> m, c, i = clump_mass_properties([[0, 0, 1], [1, 0, 1]], 1.0, inertia="disk")
    >>> round(m, 6), round(float(c[0]), 6), abs(round(float(c[1]), 6))
    (5.054816, 0.5, 0.0)
    """
    d = np.asarray(disks, dtype=float)
    if d.ndim != 2 or d.shape[1] != 3 or d.shape[0] == 0:
        raise DEMInputError("disks: expected an (n, 3) array of [x, y, r]")
    if np.any(d[:, 2] <= 0) or not np.all(np.isfinite(d)):
        raise DEMInputError("disks: radii must be > 0 and values finite")
    if not density > 0:
        raise DEMInputError("density: must be > 0 kg/m^3")
    if inertia == "disk":
        A, Sx, Sy, J = _disk_union(d)
    elif inertia == "sphere":
        A, Sx, Sy, J = _sphere_union(d)
    else:
        raise DEMInputError(f"inertia: expected 'sphere' or 'disk', got {inertia!r}")
    c = np.array([Sx / A, Sy / A])
    m = density * A
    i_c = density * (J - A * float(c @ c))
    return float(m), c, float(i_c)


@dataclass(frozen=True)
class ClumpTemplate:
    """One grain shape from a clump library (disks in the grain frame, unit area).

    ``weight`` is the share of its sample's grains the template stands for (default 1: the
    templates of a sample are drawn equally often).
    """

    name: str
    disks: np.ndarray
    source: dict = field(default_factory=dict)
    fidelity: dict = field(default_factory=dict)
    sample: str = ""
    weight: float = 1.0


def load_clump_library(path, sample=None):
    """Read a ``dem-clump-library`` JSON file (format in docs/dem_api.md).

    Parameters
    ----------
    path : str or Path
    sample : str or None
        Name of one library in the file; None loads all of them.

    Returns
    -------
    list of ClumpTemplate
    """
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as exc:
        raise DEMInputError(f"{path}: cannot read clump library ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != "dem-clump-library":
        raise DEMInputError(f"{path}: field 'format' must be 'dem-clump-library'")
    if doc.get("version") != 1:
        raise DEMInputError(f"{path}: field 'version' must be 1, got {doc.get('version')!r}")
    libs = doc.get("libraries")
    if not isinstance(libs, dict) or not libs:
        raise DEMInputError(f"{path}: field 'libraries' must be a non-empty object")
    if sample is not None:
        if sample not in libs:
            raise DEMInputError(f"{path}: no library {sample!r} (has {sorted(libs)})")
        libs = {sample: libs[sample]}
    out = []
    for sname, lib in libs.items():
        tpls = lib.get("templates") if isinstance(lib, dict) else None
        if not isinstance(tpls, list):
            raise DEMInputError(f"{path}: libraries.{sname}.templates must be a list")
        for k, t in enumerate(tpls):
            where = f"{path}: libraries.{sname}.templates[{k}]"
            try:
                disks = np.asarray(t["disks"], dtype=float)
            except (KeyError, TypeError, ValueError):
                raise DEMInputError(f"{where}.disks: expected [[x, y, r], ...]") from None
            if disks.ndim != 2 or disks.shape[1] != 3 or disks.shape[0] == 0 \
                    or np.any(disks[:, 2] <= 0) or not np.all(np.isfinite(disks)):
                raise DEMInputError(f"{where}.disks: expected [[x, y, r>0], ...]")
            try:
                weight = float(t.get("weight", 1.0))
            except (TypeError, ValueError):
                weight = -1.0
            if not (np.isfinite(weight) and weight >= 0):
                raise DEMInputError(f"{where}.weight: expected a number >= 0, got "
                                    f"{t.get('weight')!r}")
            out.append(ClumpTemplate(name=str(t.get("name", f"{sname}_{k}")), disks=disks,
                                     source=dict(t.get("source", {})),
                                     fidelity=dict(t.get("fidelity", {})), sample=sname,
                                     weight=weight))
    return out
