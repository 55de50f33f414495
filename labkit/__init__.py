"""labkit: soil-laboratory computations (sieve, G_s, grain shape, angle of repose),
clump generation and the model-against-measurement workflow.

SI units inside (m, kg, s, Pa); the sheets and the CLI speak the lab's units (mm, g,
deg C) and say so in column names. The DEM engine is the separate package :mod:`dem`.
"""

from labkit.errors import ComputationError, InputError, LabkitError

__version__ = "0.1.0"

__all__ = ["ComputationError", "InputError", "LabkitError", "__version__"]
