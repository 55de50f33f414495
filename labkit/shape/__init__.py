"""Grain shape from photos: roundness, sphericity and regularity by computational geometry.

Public API
----------
measure_mask(mask, px_per_mm)      per-grain results of a boolean or coverage mask
measure_outline(xy_mm)             one outline in mm (x right, y up)
measure_image(image, px_per_mm)    every grain of a photo (segmentation included)
process_folders(dirs, ...)         the ``labkit shape`` workflow; summarize() its samples
read_outlines(path)                the outline file ``outlines.json`` (docs/formats.md)
grain_outline_for(R, S)            an analytic grain with exactly that R and S
synth                              analytic grains and synthetic photos with their truth
reference                          a real photo that ships with scikit-image (coins), clean masks
"""

from labkit.shape import reference, synth
from labkit.shape.chart import CHART_ROUNDNESS, CHART_SPHERICITY, chart_cell, chart_figure
from labkit.shape.measure import (
    CSV_FIELDS,
    GrainGeometry,
    GrainResult,
    ImageResult,
    measure_contour,
    measure_image,
    measure_mask,
    measure_outline,
)
from labkit.shape.outlines import GrainOutline, outline_record, read_outlines, write_outlines
from labkit.shape.pipeline import ShapeRun, process_folders, summarize
from labkit.shape.synth import grain_outline_for

__all__ = [
    "CHART_ROUNDNESS", "CHART_SPHERICITY", "CSV_FIELDS", "GrainGeometry", "GrainOutline",
    "GrainResult", "ImageResult", "ShapeRun", "chart_cell", "chart_figure",
    "grain_outline_for", "measure_contour", "measure_image", "measure_mask",
    "measure_outline", "outline_record", "process_folders", "read_outlines", "summarize",
    "reference", "synth", "write_outlines",
]
