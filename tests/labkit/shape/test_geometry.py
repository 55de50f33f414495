"""Circles and curves with values worked by hand."""

import math

import numpy as np
import pytest

from labkit.shape.contour import curvature_closed, resample_closed, smooth_closed
from labkit.shape.corners import corner_circles, roundness_from_corners
from labkit.shape.geometry import (
    chebyshev_inradius,
    fit_circle,
    largest_inscribed_circle,
    minimum_enclosing_circle,
)
from labkit.shape.synth import rounded_rectangle, stadium


def test_enclosing_circle_of_a_triangle_is_its_circumcircle_when_acute():
    # equilateral triangle of side 2: circumradius 2 / sqrt(3)
    tri = np.array([[0, 0], [2, 0], [1, math.sqrt(3)]])
    c = minimum_enclosing_circle(tri)
    assert c.r == pytest.approx(2 / math.sqrt(3), rel=1e-12)
    assert (c.x, c.y) == pytest.approx((1, 1 / math.sqrt(3)))


def test_enclosing_circle_of_an_obtuse_triangle_is_on_the_long_side():
    # the obtuse vertex (2, 0.5) lies inside the circle on the long side (0,0)-(4,0)
    c = minimum_enclosing_circle(np.array([[0, 0], [4, 0], [2, 0.5]]))
    assert (c.x, c.y, c.r) == pytest.approx((2, 0, 2))


def test_inscribed_circle_of_a_rectangle_polygon():
    # 6 x 2 rectangle: r = 1 (half the short side); the polygon method and the LP agree
    rect = np.array([[0, 0], [6, 0], [6, 2], [0, 2]], float)
    assert largest_inscribed_circle(rect).r == pytest.approx(1.0, abs=1e-4)
    assert chebyshev_inradius(rect).r == pytest.approx(1.0, abs=1e-9)


def test_inscribed_circle_of_a_concave_l_shape():
    # arms 2 wide hold a circle of r = 1, but at the inner corner a bigger one fits: centre
    # (t, t) touching x = 0, y = 0 and the reflex vertex (2, 2): t = sqrt2 (2 - t)
    L = np.array([[0, 0], [6, 0], [6, 2], [2, 2], [2, 6], [0, 6]], float)
    c = largest_inscribed_circle(L)
    t = 2 * math.sqrt(2) / (1 + math.sqrt(2))
    assert c.r == pytest.approx(t, abs=1e-3)


def test_inscribed_circle_from_a_seed_outside_the_polygon_climbs_in():
    # a segmentation seed can lie off a small outline (seen on skimage's coins); the search
    # on the unsigned distance walked away from the polygon for ever. Run in a child
    # process so that the old behaviour fails the test instead of hanging the suite.
    import subprocess
    import sys

    code = ("import numpy as np\n"
            "from labkit.shape.geometry import largest_inscribed_circle\n"
            "rect = np.array([[0, 0], [6, 0], [6, 2], [0, 2]], float)\n"
            "c = largest_inscribed_circle(rect, seed_xy=[(12.0, 9.0)])\n"
            "print(c.x, c.y, c.r)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    x, y, r = (float(v) for v in out)
    # 6 x 2 rectangle: r = 1 (half the short side), the centre on the line y = 1 with
    # 1 <= x <= 5 (every such centre is a maximum)
    assert r == pytest.approx(1.0, abs=1e-4)
    assert y == pytest.approx(1.0, abs=1e-4)
    assert 1.0 - 1e-4 <= x <= 5.0 + 1e-4


def test_fit_circle_on_a_short_noisy_arc():
    rng = np.random.default_rng(1)
    t = np.linspace(0.2, 1.4, 60)  # 69 degrees of arc
    xy = np.column_stack([5 + 20 * np.cos(t), -3 + 20 * np.sin(t)])
    c = fit_circle(xy + rng.normal(0, 0.02, xy.shape))
    assert c.r == pytest.approx(20, rel=0.01)


def test_smoothing_is_start_point_invariant():
    g = rounded_rectangle(2.0, 1.0, 0.2)
    xy = resample_closed(g.outline, 0.01)
    a = smooth_closed(xy, 3.0)
    b = smooth_closed(np.roll(xy, 137, axis=0), 3.0)
    assert np.abs(np.roll(a, 137, axis=0) - b).max() < 1e-12


def test_curvature_of_a_stadium_end_is_one_over_its_radius():
    g = stadium(3.0, 1.0)
    ds = 0.005
    xy = resample_closed(g.outline, ds)
    k = curvature_closed(xy, 2.0, ds)
    # the ends are half circles of radius 1, the sides straight (curvature 0)
    assert np.percentile(k, 90) == pytest.approx(1.0, abs=0.02)
    assert np.percentile(k, 10) == pytest.approx(0.0, abs=0.02)


def test_corners_of_a_rounded_rectangle_outline():
    # half sides 2 x 1 with rc = 0.4: four corner circles of radius 0.4, R = 0.4 / 1
    g = rounded_rectangle(2.0, 1.0, 0.4)
    ds = 0.004
    xy = resample_closed(g.outline, ds)
    cs = corner_circles(xy, ds, 1.0, noise=1e-4)
    assert len(cs) == 4
    assert [c.r for c in cs] == pytest.approx([0.4] * 4, rel=0.02)
    assert roundness_from_corners(cs, 1.0) == pytest.approx(0.4, abs=0.008)


def test_corners_do_not_depend_on_the_start_point():
    g = rounded_rectangle(1.7, 1.0, 0.3)
    ds = 0.004
    xy = resample_closed(g.outline, ds)
    r = [roundness_from_corners(corner_circles(np.roll(xy, s, axis=0), ds, 1.0, noise=1e-4),
                                1.0) for s in (0, 50, 333, 801)]
    assert max(r) - min(r) < 1e-3
