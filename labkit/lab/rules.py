"""Every threshold of a standard used by :mod:`labkit.lab`, one named constant each.

Each constant carries its source (standard and clause, or the thesis section). Code never
writes these numbers inline; tests import them, so a change of rule is one line here.

Sources
-------
- ASTM D2487-17, Standard Practice for Classification of Soils for Engineering Purposes
  (Unified Soil Classification System): Table 1 and its footnotes, Fig. 3 (coarse-grained
  flow chart), Fig. 4 (plasticity chart).
- ASTM D6913/D6913M-17, Particle-Size Distribution (Gradation) of Soils Using Sieve Analysis.
- ASTM D854-14, Specific Gravity of Soil Solids by Water Pycnometer.
- ASTM E11, Woven Wire Test Sieve Cloth and Test Sieves (the sieve series, in
  ``data/astm_e11.csv``).
- Thesis = the source thesis of this project (``shared/seed``), Sections 3.1.2, 3.4.2, 3.6.2.
"""

from __future__ import annotations

# --- USCS size limits (ASTM D2487-17, Section 3 terminology and Table 1) -------------------
#: Gravel/sand boundary, the No. 4 sieve (ASTM D2487-17 Section 3 terminology; Table 1), mm.
GRAVEL_SAND_BOUNDARY_MM = 4.75
#: Sand/fines boundary, the No. 200 sieve (ASTM D2487-17 Table 1), mm.
FINES_BOUNDARY_MM = 0.075
#: Upper limit of the material D2487 classifies, the 3-in. sieve (ASTM D2487-17 1.2), mm.
COBBLE_BOUNDARY_MM = 75.0

# --- USCS coarse-grained criteria (ASTM D2487-17 Table 1) ---------------------------------
#: Coarse-grained when more than 50 % is retained on No. 200, i.e. fines < 50 % (Table 1).
COARSE_FINES_MAX_PERCENT = 50.0
#: Clean gravel / clean sand: less than 5 % fines (Table 1, "Clean Gravels", "Clean Sands").
CLEAN_FINES_MAX_PERCENT = 5.0
#: Dual symbols for 5 % to 12 % fines inclusive (Table 1 footnotes D and H).
DUAL_FINES_MAX_PERCENT = 12.0
#: Well-graded gravel: Cu >= 4 (Table 1, GW).
GRAVEL_CU_MIN = 4.0
#: Well-graded sand: Cu >= 6 (Table 1, SW).
SAND_CU_MIN = 6.0
#: Well graded when 1 <= Cc <= 3 (Table 1, GW and SW). The thesis (Section 3.1.2.2) writes
#: the bounds as strict (Cu > 6, 1 < Cc < 3); labkit follows D2487, where they are inclusive.
CC_MIN = 1.0
CC_MAX = 3.0
#: "with sand" / "with gravel" in the group name from 15 % of the other coarse fraction
#: (Table 1 footnotes E/I; Fig. 3).
WITH_OTHER_FRACTION_MIN_PERCENT = 15.0

# --- Plasticity chart (ASTM D2487-17 Fig. 4) for the type of fines ------------------------
#: A-line PI = 0.73 (LL - 20); the slope and LL intercept (Fig. 4).
A_LINE_SLOPE = 0.73
A_LINE_LL_INTERCEPT = 20.0
#: CL-ML hatched zone 4 <= PI <= 7 on or above the A-line (Fig. 4; Table 1 fine-grained).
CL_ML_PI_MIN = 4.0
CL_ML_PI_MAX = 7.0
#: Liquid limit 50 separates low (L) from high (H) plasticity (Table 1).
HIGH_PLASTICITY_LL = 50.0

# --- Sieve analysis checks ------------------------------------------------------------------
#: Thesis Section 3.4.2, dry sieving step 6 (after Bardet 1997): retained + pan within about
#: 1 % of the initial mass, otherwise repeat. The default limit, percent of the initial mass.
SIEVING_LOSS_LIMIT_PERCENT_THESIS = 1.0
#: ASTM D6913/D6913M-17 (calculation of the sieving loss, Method A): the test is unacceptable
#: when the sieving loss exceeds 2 %. Kept beside the thesis rule for reference.
SIEVING_LOSS_LIMIT_PERCENT_ASTM_D6913 = 2.0

# --- Specific gravity (pycnometer) ----------------------------------------------------------
#: Thesis Section 3.6.2 step 7 (after Bardet 1997): repeat until the G_s values are within 2 %
#: of each other. Applied as (max - min) / mean <= 2 %.
GS_SPREAD_LIMIT_PERCENT_THESIS = 2.0
#: ASTM D854-14 Section 13 (precision), Table 3: single-operator acceptable range of two
#: results (d2s) for the poorly graded sand (SP) of the interlaboratory study, 0.02.
#: Stricter than the thesis rule for G_s near 2.65 (2 % of 2.65 = 0.053).
GS_RANGE_LIMIT_ASTM_D854 = 0.02
#: Reference temperature of G_s (ASTM D854-14 Section 3, definition; Section 11), deg C.
GS_REFERENCE_TEMPERATURE_C = 20.0
#: A G_s outside this open-closed interval is non-physical for soil solids: solids lighter than
#: water (G_s <= 1) float and cannot be measured by displacement; 6 is above the densest common
#: soil-forming or ore mineral (hematite about 5.3). A plausibility guard, not a clause.
GS_PHYSICAL_MIN = 1.0
GS_PHYSICAL_MAX = 6.0

#: Relative tolerance of the >= / <= comparisons above: Cu and Cc come out of logarithms, and
#: a value that is 6 on paper can be 5.999999999 in floating point. Numerical, not a rule.
COMPARISON_RTOL = 1e-9


def at_least(value: float, limit: float) -> bool:
    """``value >= limit`` with the floating-point guard :data:`COMPARISON_RTOL`.

    Examples
    --------
    >>> at_least(5.999999999999, 6.0), at_least(5.99, 6.0)
    (True, False)
    """
    return value >= limit - COMPARISON_RTOL * max(1.0, abs(limit))


def at_most(value: float, limit: float) -> bool:
    """``value <= limit`` with the floating-point guard :data:`COMPARISON_RTOL`.

    Examples
    --------
    >>> at_most(3.0000000000001, 3.0), at_most(3.01, 3.0)
    (True, False)
    """
    return value <= limit + COMPARISON_RTOL * max(1.0, abs(limit))
