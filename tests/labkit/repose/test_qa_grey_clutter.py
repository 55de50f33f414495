"""Issue 17: a grey sand on a cluttered wall (the pile renderer's wall, sand RGB 150).
Without colour the pile is told from clutter by its grain-scale speckle; clutter touching a
flank or a box edge crossing the pile must not stop it or move the plate line."""

import cv2
import numpy as np
import pytest

import labkit.repose.synth as synth
from labkit.repose.pipeline import measure_photo
from labkit.repose.segment import NoPileError, PileCutError


@pytest.fixture
def grey_sand(monkeypatch):
    monkeypatch.setitem(synth.SAND_RGB, "Grey", (150, 150, 150))


@pytest.fixture
def black_sand(monkeypatch):
    monkeypatch.setitem(synth.SAND_RGB, "Black", (70, 68, 66))


def _photo(seed, sand="Grey"):
    g = np.random.default_rng(seed)
    left = 20 + 25 * g.random()
    right = float(np.clip(left + g.uniform(-2, 2), 20, 45))
    return synth.pile_photo(left, right, sand=sand, seed=seed)


def test_grey_pile_with_clutter_on_its_flank_is_measured(grey_sand):
    # seed 503: a grey box and a cyan shape touch the left flank, so no brighter / darker /
    # textured candidate is pile-shaped (before the speckle candidate: not measured);
    # measured -0.24 / -0.10 deg off the drawn 30.29 / 29.28
    img, truth = _photo(503)
    r = measure_photo(img, source="grey.png").result
    assert r.inputs["segmentation"] == "speckled"
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_box_edge_across_the_pile_is_not_taken_for_the_plate(grey_sand):
    # seed 532: a dark box's top edge meets the left flank at mid-height; edges were tried
    # top to bottom, so the pile's top above that line was measured (-2.39 / +2.40 deg,
    # 20,396 px of a 79,000 px pile). The bright-below plate edge found first is tried first.
    img, truth = _photo(532)
    m = measure_photo(img, source="grey.png")
    assert m.baseline.row_at(600) == pytest.approx(truth["base_row"], abs=2.0)
    assert m.result.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert m.result.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_unfound_grey_pile_is_not_reported_as_cut(grey_sand):
    # the same photo out of focus (Gaussian sigma 3 px): no speckle is left, the clutter on
    # the flank spoils every other candidate, and nothing pile-shaped reached an edge
    img, truth = _photo(503)
    img = cv2.GaussianBlur(img, (0, 0), 3.0)
    with pytest.raises(NoPileError) as exc:
        measure_photo(img, source="grey.png")
    assert not isinstance(exc.value, PileCutError)
    assert "cut by the image edge" not in str(exc.value)
    assert "no colour-free candidate is a single pile" in str(exc.value)


def test_grey_pile_clear_of_clutter_is_measured(grey_sand):
    img, truth = _photo(500)
    r = measure_photo(img, source="grey.png").result
    # measured +0.28 / -0.34 deg off the drawn 34.17 / 35.58
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_black_pile_with_a_coloured_disc_behind_its_flank_is_measured(black_sand):
    # seed 522: a blue disc, as dark as the sand, stands behind the right flank, so the
    # darker candidate steps by 20 % of the height at the disc; the black sand's speckle is
    # too faint against the wall's for the speckled one (before the one-colour fallback:
    # "no pile found"). Measured +0.07 / -0.23 deg off the drawn 20.30 / 20.92
    img, truth = _photo(522, "Black")
    r = measure_photo(img, source="black.png").result
    assert r.inputs["segmentation"] == "darker, one colour"
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_wall_strip_between_flank_and_clutter_is_not_taken_for_sand(grey_sand):
    # seed 633: a dark maroon box lies a few px above the lower left flank, with a strip of
    # wall as bright as the sand between them, and a navy triangle stands behind the upper
    # flank. The brightness snap took the strip for sand (the background ring is darkened
    # by the box): -1.75 deg on the left before the speckle check; measured -0.88 / +0.20
    # deg off the drawn 22.09 / 23.19 with it
    img, truth = _photo(633)
    r = measure_photo(img, source="grey.png").result
    assert r.inputs["segmentation"] == "speckled"
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_black_pile_with_a_dark_box_behind_its_toe_is_measured(black_sand):
    # seed 532: a near-black box, as dark as the sand, stands behind the lower left flank;
    # the speckle mask spread 7 px into it (-1.74 deg before the speckle check); measured
    # -0.48 / +0.01 deg off the drawn 24.13 / 22.49
    img, truth = _photo(532, "Black")
    r = measure_photo(img, source="black.png").result
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


@pytest.fixture
def white_sand(monkeypatch):
    monkeypatch.setitem(synth.SAND_RGB, "White", (215, 215, 210))


def test_dark_cable_along_a_black_flank_is_dropped(black_sand):
    # seed 822: a dark green-grey cable, as dark as the sand, lies along the lower right
    # flank; the darker candidate took it (-4.84 deg on the right). The cable has none of
    # the sand's specks: measured -0.07 / -0.47 deg off the drawn 32.33 / 31.47
    img, truth = _photo(822, "Black")
    r = measure_photo(img, source="black.png").result
    assert r.inputs["segmentation"] == "darker"
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)


def test_bright_patch_of_wall_beside_a_white_flank_is_dropped(white_sand):
    # seed 811: a patch of wall lit above the brighter cut bulges out of the right flank
    # (-1.97 deg); it is smooth and of the wall's tint: measured +0.02 / +0.30 deg off the
    # drawn 39.69 / 40.13
    img, truth = _photo(811, "White")
    r = measure_photo(img, source="white.png").result
    assert r.inputs["segmentation"] == "brighter"
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)
