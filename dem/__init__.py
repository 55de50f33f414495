"""dem: a 2D discrete-element engine in Numba (balls, rigid clumps and walls; linear and
Hertz-Mindlin contacts; switchable physical effects), after the PFC2D formulation (thesis
Chapter 6). Public API: docs/dem_api.md.

It never imports :mod:`labkit`.
"""

from dem.clumps import ClumpTemplate, clump_mass_properties, load_clump_library
from dem.effects import Effect, available_effects, register_effect
from dem.errors import DEMError, DEMInputError, InstabilityError
from dem.output import render_png, write_vtk
from dem.simulation import Simulation
from dem.snapshot import Snapshot
from dem.threads import ThreadChooser

__version__ = "0.1.0"

__all__ = [
    "ClumpTemplate",
    "DEMError",
    "DEMInputError",
    "Effect",
    "InstabilityError",
    "Simulation",
    "Snapshot",
    "ThreadChooser",
    "available_effects",
    "clump_mass_properties",
    "load_clump_library",
    "register_effect",
    "render_png",
    "write_vtk",
]
