"""Clumps of overlapping disks made from measured grain shapes, their fidelity, the clump
library the DEM loads, and the replacement of an assembly's balls by clumps of equal mass.

Public API
----------
generate_clump(outline, n_balls=None, fidelity=None)   fit one clump to a grain outline
ClumpPacker(outline)                                  greedy sequence + fits for many N
silhouette_iou(outline, disks)                        area IoU of outline and clump
clump_fidelity(disks, outline, R, S) / measure_clump  IoU, R and S of the clump silhouette
build_sample / build_from_outlines / build_chart_cell the ``labkit clumps`` workflow
ClumpTemplate, make_template, write_library, read_library, validate_library
place_clumps(x, y, r, templates, seed=...)            balls -> clumps of equal mass
clump_volume, scale_for_ball                          the DEM's mass convention
template_figure, fidelity_figure                      figures
THESIS_CLUMPS, thesis_clump, thesis_templates         thesis Table 7.1
"""

from labkit.clumps.build import (
    GrainInput,
    SampleClumps,
    TemplateFit,
    build_chart_cell,
    build_from_outlines,
    build_sample,
    select_representatives,
)
from labkit.clumps.chart import (
    CHART_ROUNDNESS,
    CHART_SPHERICITY,
    chart_outline,
    check_chart_target,
)
from labkit.clumps.disks import normalise_disks, rasterise_disks, union_area_centroid
from labkit.clumps.fidelity import ClumpFidelity, clump_fidelity, measure_clump
from labkit.clumps.figures import fidelity_figure, template_figure
from labkit.clumps.generate import Clump, ClumpPacker, generate_clump, silhouette_iou
from labkit.clumps.library import (
    ClumpTemplate,
    library_document,
    make_template,
    read_library,
    validate_library,
    write_library,
)
from labkit.clumps.mass import ball_volume, clump_volume, scale_for_ball
from labkit.clumps.outline import validate_outline
from labkit.clumps.placement import ClumpPlacement, place_clumps, template_mass_centroid
from labkit.clumps.thesis import THESIS_CLUMPS, THESIS_SHAPE_NO16_40, thesis_clump, thesis_templates

__all__ = [
    "CHART_ROUNDNESS", "CHART_SPHERICITY", "Clump", "ClumpFidelity", "ClumpPacker",
    "ClumpPlacement", "ClumpTemplate", "GrainInput", "SampleClumps", "THESIS_CLUMPS",
    "THESIS_SHAPE_NO16_40", "TemplateFit", "ball_volume", "build_chart_cell",
    "build_from_outlines", "build_sample", "chart_outline", "check_chart_target",
    "clump_fidelity", "clump_volume", "fidelity_figure", "generate_clump", "library_document",
    "make_template", "measure_clump", "normalise_disks", "place_clumps", "rasterise_disks",
    "read_library", "scale_for_ball", "select_representatives", "silhouette_iou",
    "template_figure", "template_mass_centroid", "thesis_clump", "thesis_templates",
    "union_area_centroid", "validate_library", "validate_outline", "write_library",
]
