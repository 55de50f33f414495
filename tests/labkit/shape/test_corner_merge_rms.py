"""Issue 17, round 5: two neighbouring corners are merged into one circle only while the
RMS distance from it stays at the outline's roughness (``corners.MERGE_RMS_FACTOR``,
``corners.MERGE_RMS_FLOOR``), not only while the largest distance is within the
tolerance: a rough rounded hexagon's systematic departure from one circle is smaller than
its roughness's largest deviation, but raises the RMS. And the whole outline is one circle
where a circle fits it as a merge must and no low harmonic stands above the roughness
(``corners._one_circle``, ``corners._polygon_order``)."""

import numpy as np
import pytest

from labkit.shape.corners import _polygon_order, outline_roughness
from labkit.shape.geometry import Circle
from labkit.shape.measure import measure_image
from labkit.shape.synth import disc, render_photo, rounded_ngon


def _rough(grain, seed):
    return render_photo([grain], [(150, 150)], (300, 300), angles=[0.3 * seed],
                        rim_roughness=1.0, rim_correlation_px=3.0, seed=seed)


def test_a_rough_rounded_hexagon_is_not_one_circle():
    R = [measure_image(_rough(rounded_ngon(6, 1.0, 0.65).scaled(70.0), seed).image,
                       10.0).grains[0].roundness for seed in range(6)]
    # true R 0.65, 1 px RMS roughness at 70 px: measured 0.55 0.57 0.78 0.63 0.81 0.70,
    # mean abs(R error) 0.090 (without the RMS test: 0.85 0.79 1.00 1.00 0.81 1.00, 0.258;
    # three of six read as one circle)
    assert max(R) < 0.9
    assert np.mean(np.abs(np.array(R) - 0.65)) < 0.15


def test_a_rough_disc_is_still_one_circle():
    R = [measure_image(_rough(disc(70.0), seed).image, 10.0).grains[0].roundness
         for seed in range(20)]
    # corners stopped at the roughness's bumps left small "corners" between them: seeds
    # 1, 9, 13, 15, 17 read 0.77 0.75 0.63 0.79 0.74 and 12, 18, 19 0.93-0.94 (mean 0.924)
    # before the whole outline was tested as one circle (corners._one_circle); now 1.00
    assert min(R) >= 0.99


def test_a_rounded_polygon_is_told_from_roughness_by_its_harmonic():
    t = np.linspace(0, 2 * np.pi, 1400, endpoint=False)
    rng = np.random.default_rng(3)
    # roughness: white noise smoothed over 9 points, 0.49 px RMS at 70 px; its power is
    # spread over every order (orders 2-10: median 1.4e3, the largest 3.0 medians)
    w = np.convolve(np.tile(rng.standard_normal(t.size), 3), np.ones(9) / 9, "same")
    w = w[t.size:2 * t.size] * 1.5
    circle = Circle(0.0, 0.0, 70.0)

    def outline(r):
        return np.column_stack([r * np.cos(t), r * np.sin(t)])

    assert _polygon_order(outline(70.0 + w), circle) == 0
    # a rounded hexagon of R 0.8 departs from its circle by about +-0.015 r_in in order 6:
    # +-1 px at 70 px, a power (1400 * 1.0 / 2)^2 = 4.9e5, 360 medians
    assert _polygon_order(outline(70.0 + w + 1.0 * np.cos(6 * t)), circle) == 6


def test_outline_roughness_is_the_rms_about_short_circles():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    rng = np.random.default_rng(1)
    r = 50.0 + 0.3 * rng.standard_normal(t.size)
    xy = np.column_stack([r * np.cos(t), r * np.sin(t)])
    ds = 2 * np.pi * 50 / t.size
    # white radial noise of 0.3 px: a circle fitted over +-0.2 r leaves about that RMS
    assert outline_roughness(xy, ds, 50.0) == pytest.approx(0.3, rel=0.1)


def test_arcs_a_bump_parted_by_a_few_points_are_one_corner():
    # benchmarks/shape_real_photos.py's rough-rim photo 7403: the stadium's rough end grew
    # as arcs of 66, 16 and 42 px (9 points between the last two) for a 69 px end, so R
    # read 0.70 for 1.00; merged across the gap (corners.MERGE_GAP) it reads 0.98
    assert _rough_photo_grain(7403, False, "stadium").roundness > 0.95


def test_a_rough_disc_with_a_chance_order_2_is_still_one_circle():
    from labkit.shape.corners import ELLIPSE_AMPLITUDE

    # benchmarks/shape_real_photos.py's rough-rim photo 195200 (drawn after the code was
    # frozen, session 24): its disc's rim carries an order 2 of 0.49 px at r_in 69 px
    # (31 median powers, a shape by POLYGON_POWER), so it was no rough disc and read two
    # corners, R 0.863 for 1.00. An ellipse of that amplitude has b / a = 1 - 2 * 0.49 / 69
    # = 0.986, so one circle (R 1) is within 0.02 of it
    assert 0.49 / 69 < ELLIPSE_AMPLITUDE
    assert _rough_photo_grain(195200, True, "disc").roundness > 0.95


def _rough_photo_grain(seed, dark_on_light, kind):
    """The measured grain nearest the first truth grain of ``kind`` on the benchmark's
    rough-rim photo ``seed`` (1 px RMS at 70 px inscribed radius)."""
    from labkit.shape.synth import random_photo

    p = random_photo(seed, inscribed_px=70.0, shape=(1000, 1400), dark_on_light=dark_on_light,
                     rim_roughness=1.0)
    t = next(t for t in p.truth if t["kind"] == kind)
    res = measure_image(p.image, 10.0)
    return min(res.grains, key=lambda g: np.hypot(g.centroid_x_px - t["x_px"],
                                                  g.centroid_y_px - t["y_px"]))
