"""Grain sizes and densities of a DEM sample, taken from lab data.

A gradation is a tuple of bins ``(d_lo_mm, d_hi_mm, mass_fraction)``: the grains of one bin
passed the sieve of opening ``d_hi_mm`` and were retained on the sieve of opening ``d_lo_mm``.
Inside a bin the model's sizes are spread uniformly between the two openings, as in the
thesis ("linearly distributed between the opening sizes of sieves", Section 7.4).

Size convention
---------------
By default a sieve opening is a grain *diameter* (``size_convention="diameter"``): a grain
retained between No.16 and No.40 has a diameter of 0.42-1.19 mm. The thesis (Section 7.4 and
``test_setup.csv``) used the openings as *radii*; ``size_convention="radius"`` reproduces that
(grains twice as large, hence a pile of the same count is about twice as wide and high).
"""

from __future__ import annotations

import math
import re

import numpy as np

from labkit.errors import InputError

__all__ = [
    "SIEVE_OPENINGS_MM", "RHO_WATER_20C", "THESIS_SPECIFIC_GRAVITY", "SANDS",
    "gradation_from_range", "gradation_from_sieve", "gradation_from_sheet", "thesis_gradation",
    "normalise_gradation",
    "sample_radii", "density_from_gs", "bin_counts",
]

#: Sieve openings (mm) as the thesis prints them (Section 7.4: No.16 = 1.19 mm, No.40 =
#: 0.42 mm; the older ASTM E11 series). The current E11 values are 2.00, 1.18, 0.425, 0.212.
SIEVE_OPENINGS_MM = {
    "No.4": 4.75, "No.10": 2.00, "No.16": 1.19, "No.20": 0.84, "No.30": 0.59,
    "No.40": 0.42, "No.50": 0.30, "No.60": 0.25, "No.70": 0.21, "No.100": 0.149,
    "No.140": 0.105, "No.200": 0.075,
}

#: Density of water at 20 degC, kg/m^3 (ASTM D854 Table 1); the thesis's G_s were measured at
#: 20 degC (Section 3.5), so rho_s = G_s * rho_w(20 degC).
RHO_WATER_20C = 998.2

#: Specific gravity of the five sands, thesis Table 3.4 (pycnometer, ASTM D854 method B).
THESIS_SPECIFIC_GRAVITY = {
    "Sile": 2.63, "Silivri": 2.69, "Crushed": 2.84, "Meric": 2.58, "Sakarya": 2.68,
}

#: The sands the thesis modelled (Chapter 7), in its table order.
SANDS = ("Sile", "Silivri", "Crushed", "Meric", "Sakarya")


def _opening(name: str) -> float:
    digits = re.sub(r"(?i)^\s*no\.?\s*", "", str(name)).strip()
    key = f"No.{digits}"
    if key not in SIEVE_OPENINGS_MM:
        raise InputError(f"unknown sieve {name!r}; expected one of {list(SIEVE_OPENINGS_MM)}",
                         field="sieve")
    return SIEVE_OPENINGS_MM[key]


def gradation_from_range(coarse: str, fine: str):
    """One bin between two named sieves (uniform grading), e.g. ``("No.16", "No.40")``.

    Examples
    --------
    >>> gradation_from_range("No.16", "No.40")
    ((0.42, 1.19, 1.0),)
    """
    d_hi, d_lo = _opening(coarse), _opening(fine)
    if not d_hi > d_lo:
        raise InputError(f"sieve {coarse} must be coarser than {fine}", field="sieve")
    return ((d_lo, d_hi, 1.0),)


def thesis_gradation(sand: str, grading: str):
    """The thesis's model gradations (Section 5.3).

    ``uniform``: No.16-No.40. ``well``: equal masses (250 g each) of No.10-16, No.16-40 and
    No.40-70; Sile sand had nothing above No.16, so 375 g each of No.16-40 and No.40-70.

    Examples
    --------
    >>> thesis_gradation("Sile", "well")
    ((0.21, 0.42, 0.5), (0.42, 1.19, 0.5))
    >>> [b[2] for b in thesis_gradation("Meric", "well")]
    [0.3333333333333333, 0.3333333333333333, 0.3333333333333333]
    """
    if grading == "uniform":
        return gradation_from_range("No.16", "No.40")
    if grading == "well":
        if sand == "Sile":
            return ((0.21, 0.42, 0.5), (0.42, 1.19, 0.5))
        third = 1.0 / 3.0
        return ((0.21, 0.42, third), (0.42, 1.19, third), (1.19, 2.00, third))
    raise InputError(f"unknown grading {grading!r}; expected 'uniform' or 'well' "
                     "(or give a gradation)", field="grading")


def gradation_from_sieve(openings_mm, percent_finer, *, file=None,
                         min_fraction: float = 0.01):
    """Bins from a sieve-analysis curve: mass fraction of each bin = drop in percent finer.

    Parameters
    ----------
    openings_mm : sequence of float
        Sieve openings, mm, in any order.
    percent_finer : sequence of float
        Percent passing each sieve (0-100).
    file : str, optional
        The sheet the curve came from, for error messages.
    min_fraction : float
        Bins holding less than this fraction of the mass (default 1 %) are left out: trace
        fines would otherwise become many tiny model grains (a 2D grain's count per unit mass
        goes as 1/d^2) that set the time step.

    Returns
    -------
    tuple of (d_lo_mm, d_hi_mm, mass_fraction)
        Bins with mass, finest first. Mass finer than the finest sieve (the pan) is left out:
        no extrapolation beyond the finest sieve; the fractions are renormalised to 1.

    Examples
    --------
    >>> gradation_from_sieve([2.0, 1.19, 0.42, 0.21], [100, 80, 20, 0])
    ((0.21, 0.42, 0.2), (0.42, 1.19, 0.6), (1.19, 2.0, 0.2))
    """
    d = np.asarray(openings_mm, dtype=float)
    p = np.asarray(percent_finer, dtype=float)
    if d.shape != p.shape or d.size < 2:
        raise InputError("need at least two sieves with one percent finer each",
                         file=file, field="percent_finer")
    order = np.argsort(d)
    d, p = d[order], p[order]
    if np.any(np.diff(p) < -1e-9):
        raise InputError("percent finer must not increase on smaller sieves", file=file,
                         field="percent_finer")
    drops = np.diff(p)
    total = drops.sum()
    if not total > 0:
        raise InputError("no mass between the sieves", file=file, field="percent_finer")
    keep = [i for i in range(d.size - 1) if drops[i] > max(0.0, min_fraction) * total]
    if not keep:
        raise InputError("no sieve bin holds enough mass", file=file, field="percent_finer")
    kept = sum(drops[i] for i in keep)
    return tuple((float(d[i]), float(d[i + 1]), round(float(drops[i] / kept), 12))
                 for i in keep)


def gradation_from_sheet(path, sample: str | None = None, min_fraction: float = 0.01):
    """Gradation of one sample of a sieve sheet (``labkit sieve`` input), via
    :func:`labkit.lab.sieve.analyse_sieve_sheet`; bins under ``min_fraction`` of the mass
    (default 1 %) are left out.

    Examples
    --------
    >>> bins = gradation_from_sheet("samples/sheets/sieve_uniform.csv", "Sile")
    >>> [(lo, hi) for lo, hi, _ in bins]
    [(0.425, 1.18)]
    """
    from labkit.lab.sieve import analyse_sieve_sheet

    results = analyse_sieve_sheet(path)
    if sample is not None:
        results = [r for r in results if r.sample == sample]
        if not results:
            raise InputError(f"sample {sample!r} not in the sheet", file=path, field="sample")
    g = results[0].gradation
    return gradation_from_sieve(g.sizes_mm, g.percent_finer, file=path,
                                min_fraction=min_fraction)


def normalise_gradation(bins, *, field="gradation"):
    """Validate bins ``(d_lo_mm, d_hi_mm, mass_fraction)`` and scale fractions to sum 1."""
    out = []
    try:
        rows = [tuple(float(v) for v in b) for b in bins]
    except (TypeError, ValueError) as exc:
        raise InputError(f"gradation bins must be (d_lo_mm, d_hi_mm, mass_fraction): {exc}",
                         field=field) from None
    for row in rows:
        if len(row) != 3 or not (0 < row[0] < row[1]) or row[2] < 0:
            raise InputError(f"bad gradation bin {row}: need 0 < d_lo_mm < d_hi_mm and "
                             "mass_fraction >= 0", field=field)
        out.append(row)
    total = sum(r[2] for r in out)
    if not out or not total > 0:
        raise InputError("gradation has no mass", field=field)
    return tuple((lo, hi, w / total) for lo, hi, w in out if w > 0)


def bin_mean_d2(bins) -> np.ndarray:
    """``E[d^2]`` of each bin, mm^2: ``(a^2 + ab + b^2) / 3`` for d uniform on ``[a, b]``."""
    return np.array([(b[0] ** 2 + b[0] * b[1] + b[1] ** 2) / 3.0 for b in bins])


def number_fractions(bins) -> np.ndarray:
    """Share of the grains in each bin that gives the bins their mass fractions (2D grains:
    mass as d^2), ``w_k / E_k[d^2]`` normalised."""
    w = np.array([b[2] for b in bins], dtype=float)
    f = w / bin_mean_d2(bins)
    return f / f.sum()


def bin_counts(bins, n: int) -> np.ndarray:
    """Grains per bin so that the *model's* mass fractions match the gradation.

    A 2D grain of diameter d has mass proportional to d^2, and a uniform spread over
    ``[a, b]`` has ``E[d^2] = (a^2 + ab + b^2) / 3``, so the number fraction of bin k is
    ``w_k / E_k[d^2]`` normalised. Counts are rounded by largest remainder to sum to ``n``.

    Examples
    --------
    Two bins of equal mass, 0.21-0.42 mm and 0.42-1.19 mm: E[d^2] = (0.0441 + 0.0882 +
    0.1764) / 3 = 0.1029 and (0.1764 + 0.4998 + 1.4161) / 3 = 0.6974 mm^2, so the fine bin
    holds 0.6974 / (0.6974 + 0.1029) = 87.1 % of the grains:

    >>> bin_counts(((0.21, 0.42, 0.5), (0.42, 1.19, 0.5)), 1000).tolist()
    [871, 129]
    """
    raw = number_fractions(bins) * n
    counts = np.floor(raw).astype(np.int64)
    short = n - int(counts.sum())
    if short > 0:
        counts[np.argsort(-(raw - counts), kind="stable")[:short]] += 1
    return counts


def sample_radii(bins, n: int, rng, size_convention: str = "diameter") -> np.ndarray:
    """Radii (m) of ``n`` grains drawn from a gradation, shuffled.

    Parameters
    ----------
    bins : tuple of (d_lo_mm, d_hi_mm, mass_fraction)
        The gradation (see :func:`normalise_gradation`).
    n : int
        Number of grains.
    rng : numpy.random.Generator
        Seeded generator (the run's seed).
    size_convention : {"diameter", "radius"}
        Whether an opening is a grain diameter (default) or, as in the thesis, a radius.

    Examples
    --------
    >>> r = sample_radii(((0.42, 1.19, 1.0),), 500, np.random.default_rng(1))
    >>> bool(r.min() >= 0.21e-3 and r.max() <= 0.595e-3)
    True
    >>> r2 = sample_radii(((0.42, 1.19, 1.0),), 500, np.random.default_rng(1), "radius")
    >>> bool(np.allclose(r2, 2 * r))
    True
    """
    if size_convention not in ("diameter", "radius"):
        raise InputError(f"size_convention must be 'diameter' or 'radius', got "
                         f"{size_convention!r}", field="size_convention")
    if n < 1:
        raise InputError(f"need at least one grain, got {n}", field="particle_count")
    bins = normalise_gradation(bins)
    counts = bin_counts(bins, n)
    parts = [rng.uniform(lo, hi, size=int(c)) for (lo, hi, _), c in zip(bins, counts, strict=True)]
    d_mm = np.concatenate(parts)
    rng.shuffle(d_mm)
    scale = 0.5e-3 if size_convention == "diameter" else 1.0e-3
    return d_mm * scale


def density_from_gs(specific_gravity: float) -> float:
    """Grain density, kg/m^3: ``rho_s = G_s * rho_w(20 degC)``.

    Examples
    --------
    >>> round(density_from_gs(2.65), 1)
    2645.2
    """
    gs = float(specific_gravity)
    if not (math.isfinite(gs) and 1.0 < gs < 10.0):
        raise InputError(f"specific gravity must be between 1 and 10, got {gs}",
                         field="specific_gravity")
    return gs * RHO_WATER_20C
