"""Outline validation: closed, simple, enough vertices; orientation."""

import numpy as np
import pytest

from labkit.clumps.outline import (
    polygon_area,
    polygon_centroid,
    rasterise_polygon,
    self_intersections,
    validate_outline,
)
from labkit.errors import InputError


def circle(n=64, r=1.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def test_l_shape_area_and_centroid_by_hand():
    # L made of a 3x1 bar (centroid (1.5, 0.5)) and a 1x1 square on top (centroid (0.5, 1.5)):
    # area 4, centroid ((3*1.5 + 1*0.5)/4, (3*0.5 + 1*1.5)/4) = (1.25, 0.75)
    p = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]]
    assert polygon_area(p) == pytest.approx(4.0)
    assert polygon_centroid(p) == pytest.approx([1.25, 0.75])


def test_clockwise_outline_is_reversed_and_closing_vertex_dropped():
    cw = circle()[::-1]
    closed = np.vstack([cw, cw[:1]])
    out = validate_outline(closed)
    assert len(out) == 64
    assert polygon_area(out) > 0


def test_open_contour_is_not_closed():
    # three quarters of a circle traced: the last-to-first gap is a quarter chord, ~10 edges
    t = np.linspace(0, 1.5 * np.pi, 40)
    with pytest.raises(InputError, match="not closed"):
        validate_outline(np.c_[np.cos(t), np.sin(t)], where="grain 7")


def test_figure_eight_is_self_intersecting():
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    eight = np.c_[np.sin(t), np.sin(t) * np.cos(t)]  # lemniscate of Gerono, crosses at 0
    with pytest.raises(InputError, match="self-intersecting"):
        validate_outline(eight)


def test_bow_tie_crossing_found_between_edges_0_and_2():
    assert self_intersections([[0, 0], [1, 1], [1, 0], [0, 1]]) == [(0, 2)]
    assert self_intersections(circle()) == []


def test_too_few_vertices_and_non_finite():
    with pytest.raises(InputError, match="at least"):
        validate_outline(circle(5))
    bad = circle()
    bad[3, 0] = np.nan
    with pytest.raises(InputError, match="finite"):
        validate_outline(bad)


def test_raster_area_of_a_unit_square_scaled_is_exact_on_pixel_centres():
    # a 10 x 5 rectangle at 4 px/unit covers exactly 40 x 20 pixel centres
    m = rasterise_polygon([[0, 0], [10, 0], [10, 5], [0, 5]], 4.0, (0, 0), (30, 50))
    assert m.sum() == 40 * 20
