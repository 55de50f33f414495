"""Check figures and the chart cell."""

import pytest

from labkit.shape.chart import chart_cell, chart_figure
from labkit.shape.figures import annotate_image
from labkit.shape.measure import measure_image
from labkit.shape.synth import disc, render_photo, rounded_rectangle


def test_annotated_photo_draws_the_circles_where_they_are():
    g = [rounded_rectangle(1.5, 1.0, 0.4).scaled(40), disc(40.0)]
    p = render_photo(g, [(100, 100), (260, 100)], (200, 360), seed=3)
    res = measure_image(p.image, 1.0)
    img = annotate_image(p.image, res.grains)
    assert img.shape == (200, 360, 3)
    d = max(res.grains, key=lambda r: r.centroid_x_px)
    cx, cy = d.centroid_x_px, d.centroid_y_px
    r_circ = d.circumscribed_radius_mm  # px_per_mm = 1
    # on the right of the disc the enclosing circle is drawn red (BGR 40, 40, 220)
    patch = img[int(cy) - 2:int(cy) + 3, int(cx + r_circ) - 2:int(cx + r_circ) + 3]
    assert (patch[..., 2].astype(int) - patch[..., 0] > 80).any()
    # the grain interior stays the photo (gray)
    centre = img[int(cy) + 10, int(cx) + 10]
    assert abs(int(centre[0]) - int(centre[2])) < 10


@pytest.mark.parametrize("R,S,cell", [(0.05, 0.95, (0.1, 0.9)), (0.41, 0.59, (0.5, 0.5)),
                                      (0.61, 0.61, (0.7, 0.7)), (1.0, 0.2, (0.9, 0.3))])
def test_chart_cell_is_the_nearest(R, S, cell):
    assert chart_cell(R, S) == cell


def test_chart_figure_has_the_grid_and_points():
    fig = chart_figure([0.3, 0.5, float("nan")], [0.6, 0.7, 0.8])
    ax = fig.axes[0]
    assert list(ax.get_xticks()) == [0.1, 0.3, 0.5, 0.7, 0.9]
    assert list(ax.get_yticks()) == [0.3, 0.5, 0.7, 0.9]
    # 20 chart cells drawn as grain shapes, two finite grains scattered
    assert len(ax.patches) == 20
    assert ax.collections[0].get_offsets().shape == (2, 2)
    mean = ax.lines[-1].get_xydata()[0]
    assert mean == pytest.approx([0.4, 0.65])
