"""Segmentation: polarity, uneven light, touching grains, border grains, specks, holes,
bit depth and colour."""

import numpy as np
import pytest

from labkit.shape.measure import measure_image
from labkit.shape.segment import detect_polarity, segment_image, to_gray
from labkit.shape.synth import disc, render_photo, rounded_rectangle


def _photo(**kw):
    grains = [rounded_rectangle(1.4, 1.0, 0.3).scaled(50), disc(45.0)]
    return render_photo(grains, [(150, 150), (380, 160)], (320, 520), angles=[0.3, 0], **kw)


@pytest.mark.parametrize("dark", [True, False])
def test_polarity_is_detected(dark):
    p = _photo(dark_on_light=dark)
    assert detect_polarity(to_gray(p.image)) == ("dark_on_light" if dark else "light_on_dark")
    assert len(segment_image(p.image).grains) == 2


def test_strong_uneven_light_still_gives_the_disc():
    # illumination changes by 60 % across the image
    p = _photo(light_gradient=0.6, seed=5)
    res = measure_image(p.image, 1.0)
    d = min(res.grains, key=lambda g: abs(g.centroid_x_px - 380))
    assert d.roundness == pytest.approx(1.0, abs=0.01)
    assert d.sphericity == pytest.approx(1.0, abs=0.006)
    assert d.equivalent_diameter_mm == pytest.approx(90.0, rel=0.005)


@pytest.mark.parametrize("bits,color", [(16, False), (8, True), (16, True)])
def test_bit_depth_and_colour_give_the_same_result(bits, color):
    base = measure_image(_photo(seed=2).image, 1.0).grains
    other = measure_image(_photo(seed=2, bit_depth=bits, color=color).image, 1.0).grains
    assert [g.sphericity for g in other] == pytest.approx([g.sphericity for g in base],
                                                           abs=0.003)


def test_touching_discs_are_split_and_cut_corners_excluded():
    # two discs of 40 and 36 px radius overlapping by 1 px
    g1, g2 = disc(40.0), disc(36.0)
    p = render_photo([g1, g2], [(150, 150), (150 + 40 + 36 - 1, 150)], (300, 320), seed=9)
    res = measure_image(p.image, 1.0)
    assert len(res.grains) == 2
    assert all(g.split for g in res.grains)
    assert all(g.corners_excluded >= 1 for g in res.grains)
    # each keeps R = 1 from its round side; the cut flattens it a little so S < 1
    assert [g.roundness for g in res.grains] == pytest.approx([1.0, 1.0], abs=0.01)
    assert sorted(g.equivalent_diameter_mm for g in res.grains) == pytest.approx(
        [72.0, 80.0], rel=0.03)


def test_an_elongated_grain_is_not_split():
    p = render_photo([rounded_rectangle(3.0, 1.0, 0.9).scaled(30)], [(160, 100)], (200, 320))
    res = measure_image(p.image, 1.0)
    assert len(res.grains) == 1 and not res.grains[0].split


def test_border_grains_and_specks_are_excluded_and_counted():
    grains = [disc(40.0), disc(40.0), disc(4.0), disc(5.0)]
    # grain 2 is cut by the left border; 3 and 4 are specks (area 50 and 79 px < 300)
    p = render_photo(grains, [(200, 150), (20, 150), (330, 60), (330, 250)], (300, 400))
    res = measure_image(p.image, 1.0)
    assert len(res.grains) == 1
    assert res.excluded_border == 1
    assert res.excluded_specks == 2


def test_holes_are_filled():
    img = np.full((200, 200), 220, np.uint8)
    yy, xx = np.mgrid[0:200, 0:200]
    img[(xx - 100) ** 2 + (yy - 100) ** 2 <= 60 ** 2] = 40
    img[(xx - 100) ** 2 + (yy - 100) ** 2 <= 10 ** 2] = 220  # a bright hole
    res = measure_image(img, 1.0)
    assert len(res.grains) == 1
    # area of the full disc, pi 60^2 (the hole is filled)
    assert res.grains[0].area_mm2 == pytest.approx(np.pi * 60**2, rel=0.01)


def test_blank_image_has_no_grain():
    assert measure_image(np.full((100, 100), 128, np.uint8), 1.0).grains == []


@pytest.mark.parametrize("dark", [True, False])
def test_faint_shadows_do_not_move_the_outline(dark):
    # a shadow 25 % as deep as the grain contrast, offset (5, 7) px, blurred 6 px
    g = rounded_rectangle(1.4, 1.0, 0.3)
    p = render_photo([g.scaled(72.0)], [(200, 200)], (420, 420), angles=[0.5], shadow=0.25,
                     dark_on_light=dark)
    m = measure_image(p.image, 1.0).grains
    assert len(m) == 1
    assert m[0].roundness == pytest.approx(0.3, abs=0.02)
    assert m[0].sphericity == pytest.approx(g.sphericity, abs=0.003)


def test_a_waisted_grain_is_not_split_but_two_touching_grains_are():
    # two discs of r = 40 whose centres are 40 apart make one peanut-shaped grain: its
    # waist half-width is 40 sin(60 deg) = 34.6 >= 0.7 x 40, so it stays whole ...
    peanut = render_photo([disc(40.0), disc(40.0)], [(130, 120), (170, 120)], (240, 300))
    res = measure_image(peanut.image, 1.0)
    assert len(res.grains) == 1 and not res.grains[0].split
    # ... while centres 78 apart leave a waist of sqrt(40^2 - 39^2) = 8.9 < 28: two grains
    pair = render_photo([disc(40.0), disc(40.0)], [(110, 120), (188, 120)], (240, 300))
    assert len(measure_image(pair.image, 1.0).grains) == 2
