"""Lab computations: sieve analysis (gradation, D10-D60, Cu, Cc, USCS) and specific gravity.

Public API
----------
Sieve analysis
    - :func:`read_sieve_sheet` (path -> :class:`SieveSheet` of :class:`SieveTest`)
    - :func:`sieve_analysis` (a :class:`SieveTest`, or sieves + retained masses ->
      :class:`SieveResult`), :func:`analyse_sieve_sheet` (path -> list of results)
    - :class:`Gradation` -- ``result.gradation``: ``sizes_mm`` (coarsest first) and
      ``percent_finer``; ``size_at(p)``, ``percent_finer_at(d_mm)``, ``mass_fractions``.
      This is the data contract for DEM sample generation.
    - :func:`characteristic_size`, :func:`parse_sieve`, :data:`E11_SIEVES`, :class:`Sieve`
    - :func:`classify_coarse`, :func:`classify_fines`, :class:`UscsResult` (ASTM D2487)
    - :func:`plot_gradation` (figure)
Specific gravity
    - :func:`read_pycnometer_sheet`, :func:`specific_gravity`, :func:`analyse_pycnometer_sheet`,
      :class:`GsResult`
    - :func:`water_density` (kg/m^3), :func:`temperature_coefficient`,
      :func:`gs_at_test_temperature`, :func:`particle_density` (kg/m^3)
Exchange
    - :func:`write_ags`, :func:`read_ags`, :func:`check_ags` (AGS4 GRAG/GRAT/LPDN)
Rules
    - :mod:`labkit.lab.rules`: every threshold of a standard, with its clause.

Example
-------
>>> from labkit.lab import sieve_analysis
>>> r = sieve_analysis(["No. 16", "No. 40", "pan"], [0.0, 99.0, 1.0], initial_dry_mass_g=100.0)
>>> r.gradation.sizes_mm, r.gradation.percent_finer
((1.18, 0.425), (100.0, 1.0))

All results are frozen dataclasses with ``to_dict()`` (the JSON of the CLI), carrying their
inputs, method, clauses, warnings and (USCS) decision path. Lab units (g, mm, deg C) as on
the sheets; SI where noted (``Gradation.sizes_m``, densities in kg/m^3).
"""

from labkit.lab import rules
from labkit.lab.ags import AgsData, check_ags, read_ags, write_ags
from labkit.lab.figures import plot_gradation
from labkit.lab.gs import (
    GsResult,
    GsTrial,
    analyse_pycnometer_sheet,
    gs_at_test_temperature,
    particle_density,
    specific_gravity,
    temperature_coefficient,
    water_density,
)
from labkit.lab.sheets import (
    PycnometerSample,
    PycnometerSheet,
    PycnometerTrial,
    SieveSheet,
    SieveTest,
    read_pycnometer_sheet,
    read_sieve_sheet,
    read_table,
)
from labkit.lab.sieve import (
    Gradation,
    SieveResult,
    SieveRow,
    analyse_sieve_sheet,
    characteristic_size,
    sieve_analysis,
)
from labkit.lab.sieves import E11_SIEVES, Sieve, parse_sieve
from labkit.lab.uscs import UscsResult, classify_coarse, classify_fines

__all__ = [
    "rules", "AgsData", "check_ags", "read_ags", "write_ags", "plot_gradation",
    "GsResult", "GsTrial", "analyse_pycnometer_sheet", "gs_at_test_temperature",
    "particle_density", "specific_gravity", "temperature_coefficient", "water_density",
    "PycnometerSample", "PycnometerSheet", "PycnometerTrial", "SieveSheet", "SieveTest",
    "read_pycnometer_sheet", "read_sieve_sheet", "read_table", "Gradation", "SieveResult",
    "SieveRow", "analyse_sieve_sheet", "characteristic_size", "sieve_analysis", "E11_SIEVES",
    "Sieve", "parse_sieve", "UscsResult", "classify_coarse", "classify_fines",
]
