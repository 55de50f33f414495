"""Angle of repose from side-view pile photos and from model (DEM) piles, measured by the
same profile code (thesis sec. 5.3 and ch. 7).

Public API
----------
measure_model_pile(x, y, r, *, band, base_y) -> ReposeResult    (model pile, SI metres)
measure_profile(x, y, *, band, base_y) -> ReposeResult          (any surface profile)
measure_photo(image, *, band, base_row, px_per_mm) -> PhotoMeasurement
measure_folders(dirs, *, manifest, band) -> (measurements, failures)
plot_model_pile(x, y, r, result, path), plot_photo(image, result, baseline, path)
read_lammps_dump(path) -> x, y, r
"""

from labkit.repose.figures import plot_model_pile, plot_photo
from labkit.repose.fit import LineFit, robust_line_fit
from labkit.repose.model import disk_envelope, measure_model_pile, pile_particles, read_lammps_dump
from labkit.repose.pipeline import PhotoMeasurement, measure_folders, measure_photo
from labkit.repose.profile import DEFAULT_BAND, measure_profile
from labkit.repose.result import ReposeResult

__all__ = ["DEFAULT_BAND", "LineFit", "PhotoMeasurement", "ReposeResult", "disk_envelope",
           "measure_folders", "measure_model_pile", "measure_photo", "measure_profile",
           "pile_particles", "plot_model_pile", "plot_photo", "read_lammps_dump",
           "robust_line_fit"]
