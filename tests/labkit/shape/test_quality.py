"""Issue 17: per-grain quality flags, image warnings, and segmentation that keeps rim
texture and highlights from biting into the outline."""

import numpy as np
import pytest

from labkit.shape.measure import CSV_FIELDS, measure_image, quality_flag
from labkit.shape.segment import segment_image
from labkit.shape.synth import disc, random_photo, render_photo, rounded_ngon


def test_quality_flag_rules():
    assert quality_flag(0.0005, 1.0, 90.0, False, False) == "ok"
    assert quality_flag(0.0041, 1.0, 90.0, False, False) == "rough"
    assert quality_flag(0.001, 0.39, 90.0, False, False) == "low contrast"
    assert quality_flag(0.001, 1.0, 9.9, False, True) == "low contrast;touching"
    # a split grain is touching by construction: one flag, "split"
    assert quality_flag(0.001, 1.0, 90.0, True, True) == "split"
    # a mask has no contrast (NaN): no flag from it
    assert quality_flag(0.001, float("nan"), float("nan"), False, False) == "ok"


def test_grains_csv_has_the_quality_columns():
    for k in ("rim_departure", "contrast", "contrast_noise_ratio", "touching", "quality"):
        assert k in CSV_FIELDS


def test_touching_discs_are_flagged_split_and_a_lone_grain_ok():
    p = random_photo(11, n_grains=3, inscribed_px=60.0, shape=(700, 900), touching=True)
    res = measure_image(p.image, 10.0)
    flags = sorted(g.quality for g in res.grains)
    assert flags.count("split") == 2
    assert "ok" in flags
    lone = [g for g in res.grains if g.quality == "ok"][0]
    assert lone.contrast == pytest.approx(1.0, abs=0.1)
    assert lone.contrast_noise_ratio > 10


@pytest.mark.parametrize("dark", [True, False])
def test_highlights_and_texture_do_not_bite_into_the_outline(dark):
    g = rounded_ngon(6, 1.0, 0.4).scaled(70.0)
    p = render_photo([g], [(200, 200)], (400, 420), texture=0.2, highlights=10, seed=4,
                     dark_on_light=dark)
    m = measure_image(p.image, 10.0).grains[0]
    # S = 0.9151, measured 0.9131 (dark grains) and 0.9026 (light grains); a highlight
    # reaching a dark grain's rim used to cut a notch into its mask
    assert m.sphericity == pytest.approx(g.sphericity, abs=0.015)
    assert m.roundness == pytest.approx(0.4, abs=0.05)


def test_a_dim_grain_is_found_whole():
    # one grain at 35 % of the other's contrast: below the photo's 1/2 level in most of
    # its area, found by the hysteresis (a region above 0.3 that reaches 1/2)
    a = render_photo([disc(50.0)], [(150, 150)], (300, 600), seed=1, light_gradient=0)
    b = render_photo([disc(50.0)], [(450, 150)], (300, 600), seed=2, light_gradient=0,
                     contrast=0.55 * 0.6)
    img = np.minimum(a.image, b.image)
    seg = segment_image(img)
    areas = sorted(r.area_px for r in seg.grains)
    assert len(areas) == 2
    assert areas[0] == pytest.approx(np.pi * 50**2, rel=0.05)


def test_a_grain_below_the_photos_half_level_everywhere_is_found():
    # three grains at full contrast and one at 45 % of it: the dim one's grain field is
    # about 0.44 everywhere (the field's 1 is the median grain pixel's level), never 1/2;
    # it is found as a compact region above GROW_LEVEL
    a = render_photo([disc(50.0)] * 3, [(120, 150), (300, 150), (480, 150)], (300, 800),
                     seed=1, light_gradient=0)
    b = render_photo([disc(50.0)], [(680, 150)], (300, 800), seed=2, light_gradient=0,
                     contrast=0.55 * 0.45)
    res = measure_image(np.minimum(a.image, b.image), 10.0)
    assert len(res.grains) == 4
    dim = max(res.grains, key=lambda g: g.centroid_x_px)
    assert dim.centroid_x_px == pytest.approx(680, abs=0.5)
    assert dim.sphericity == pytest.approx(1.0, abs=0.01)
    assert dim.roundness == pytest.approx(1.0, abs=0.01)
    assert dim.contrast == pytest.approx(0.44, abs=0.05)
    assert dim.contrast_noise_ratio > 10


@pytest.mark.parametrize("seed", [2001, 2003])
def test_every_grain_is_found_on_a_background_that_brightens_across_the_photo(seed):
    # light grains on a backdrop that brightens by 0.4 of full scale across the photo: at
    # the bright end a grain's ratio to the background is about 1.3 (the benchmark's
    # gradient photos, these among them: 21 of 24 grains found before issue 17, 24 after)
    p = random_photo(seed, inscribed_px=70.0, dark_on_light=False, background_ramp=0.4)
    res = measure_image(p.image, 10.0)
    assert len(res.grains) == len(p.truth) == 6
    for t in p.truth:
        g = min(res.grains, key=lambda g: (g.centroid_x_px - t["x_px"]) ** 2
                + (g.centroid_y_px - t["y_px"]) ** 2)
        assert abs(g.centroid_x_px - t["x_px"]) < 1.0 and abs(g.centroid_y_px - t["y_px"]) < 1.0
        assert g.sphericity == pytest.approx(t["sphericity"], abs=0.01)


def test_a_photo_breaking_into_specks_warns():
    rng = np.random.default_rng(0)
    img = np.full((400, 400), 200, np.uint8)
    yy, xx = np.mgrid[0:400, 0:400]
    img[(xx - 200) ** 2 + (yy - 200) ** 2 < 40**2] = 60
    for _ in range(400):  # dark specks of 3 x 3 px
        r, c = rng.integers(5, 395, 2)
        img[r - 1:r + 2, c - 1:c + 2] = 60
    seg = segment_image(img)
    assert seg.speck_fraction > 0.3
    assert seg.warnings and "specks" in seg.warnings[0]
    clean = segment_image(np.where((xx - 200) ** 2 + (yy - 200) ** 2 < 40**2, 60,
                                   200).astype(np.uint8))
    assert clean.warnings == ()


def test_a_large_share_in_fragments_of_split_groups_warns():
    # a disc of 80 px with one of 30 px pressed into it: the watershed splits off a part
    # of 2,872 px against 20,381 (14 %, under FRAGMENT_FRACTION = 15 %), 12 % of the
    # foreground: more than SPECK_WARN_FRACTION
    img = np.full((400, 400), 200, np.uint8)
    yy, xx = np.mgrid[0:400, 0:400]
    img[(xx - 170) ** 2 + (yy - 200) ** 2 < 80**2] = 60
    img[(xx - 278) ** 2 + (yy - 200) ** 2 < 30**2] = 60
    seg = segment_image(img)
    assert len(seg.grains) == 2
    assert any("fragments" in w for w in seg.warnings)
    # two equal touching discs split into halves: no fragment, no warning
    img2 = np.full((400, 500), 200, np.uint8)
    yy, xx = np.mgrid[0:400, 0:500]
    img2[((xx - 170) ** 2 + (yy - 200) ** 2 < 70**2)
         | ((xx - 305) ** 2 + (yy - 200) ** 2 < 70**2)] = 60
    seg2 = segment_image(img2)
    assert len(seg2.grains) == 2
    assert seg2.warnings == ()
