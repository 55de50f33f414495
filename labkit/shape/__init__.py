"""Grain shape from photos: roundness, sphericity and regularity by computational geometry.

Public API
----------
measure_mask(mask, px_per_mm)      per-grain results of a boolean mask (a clump silhouette)
measure_outline(xy_mm)             one outline in mm (x right, y up)
measure_image(image, px_per_mm)    every grain of a photo
process_folders(dirs, ...)         the ``labkit shape`` workflow
read_outlines(path)                the outline file ``outlines.json``
synth                              analytic grains (grain_outline_for(R, S)) and photos
"""

from labkit.shape import synth
from labkit.shape.chart import CHART_ROUNDNESS, CHART_SPHERICITY, chart_cell
from labkit.shape.measure import (
    CSV_FIELDS,
    GrainGeometry,
    GrainResult,
    measure_contour,
    measure_mask,
    measure_outline,
)
from labkit.shape.outlines import GrainOutline, read_outlines, write_outlines
from labkit.shape.synth import grain_outline_for

__all__ = [
    "CHART_ROUNDNESS", "CHART_SPHERICITY", "CSV_FIELDS", "GrainGeometry", "GrainOutline",
    "GrainResult", "chart_cell", "grain_outline_for", "measure_contour", "measure_mask",
    "measure_outline", "read_outlines", "synth", "write_outlines",
]
