"""Angle of repose from side-view pile photos and from model (DEM) piles, measured by the
same profile code (thesis sec. 5.3 and ch. 7).

Public API
----------
measure_model_pile(x, y, r, *, band, base_y) -> ReposeResult
measure_profile(x, y, *, band, base_y) -> ReposeResult
plot_model_pile(x, y, r, result, path)
"""

from labkit.repose.figures import plot_model_pile
from labkit.repose.fit import LineFit, robust_line_fit
from labkit.repose.model import disk_envelope, measure_model_pile, pile_particles, read_lammps_dump
from labkit.repose.profile import DEFAULT_BAND, measure_profile
from labkit.repose.result import ReposeResult

__all__ = ["DEFAULT_BAND", "LineFit", "ReposeResult", "disk_envelope", "measure_model_pile",
           "measure_profile", "pile_particles", "plot_model_pile", "read_lammps_dump",
           "robust_line_fit"]
