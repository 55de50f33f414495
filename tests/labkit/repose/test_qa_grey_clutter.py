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


def _photo(seed, sand="Grey"):
    g = np.random.default_rng(seed)
    left = 20 + 25 * g.random()
    right = float(np.clip(left + g.uniform(-2, 2), 20, 45))
    return synth.pile_photo(left, right, sand=sand, seed=seed)


#: Sand colours the cases set in the renderer (its defaults differ).
SANDS = {"Grey": (150, 150, 150), "Black": (70, 68, 66), "White": (215, 215, 210)}

#: (seed, sand, segmentation expected or None): each is measured within 1 deg of the drawn
#: flanks. What each guards, with its error before the change that fixed it and after:
#: - grey 503: a grey box and a cyan shape touch the left flank, so no brighter / darker /
#:   textured candidate is pile-shaped (not measured before the speckle candidate);
#:   -0.24 / -0.10 deg off the drawn 30.29 / 29.28.
#: - grey 500: clear of clutter; +0.28 / -0.34 deg off 34.17 / 35.58.
#: - black 522: a blue disc as dark as the sand behind the right flank steps the darker
#:   candidate by 20 % of the height, and the sand's speckle is too faint for the speckled
#:   one ("no pile found" before the one-colour fallback); +0.07 / -0.23 off 20.30 / 20.92.
#: - grey 633: a strip of wall as bright as the sand between the lower left flank and a
#:   maroon box, taken for sand by the brightness snap (-1.75 deg before the speckle check);
#:   -0.88 / +0.20 off 22.09 / 23.19.
#: - black 532: a near-black box behind the lower left flank, into which the speckle mask
#:   spread 7 px (-1.74 deg before the speckle check); -0.48 / +0.01 off 24.13 / 22.49.
#: - black 822: a dark cable along the lower right flank, taken by the darker candidate
#:   (-4.84 deg) and dropped for having none of the sand's specks (-0.07 / -0.47 off
#:   32.33 / 31.47); the strip of it left on the flank is then cut on the speckle:
#:   -0.10 / -0.37.
#: - white 811: a lit patch of wall bulging out of the right flank (-1.97 deg), smooth and
#:   of the wall's tint (+0.02 / +0.30 off 39.69 / 40.13; after the strip cut on the
#:   speckle +0.03 / +0.18).
#: - grey 722: the speckle frays the shaded lower right flank (bites 30 px deep: a step of
#:   15 % of the height), so no candidate passed the shape checks on its raw outline ("no
#:   pile found"); judged after the brightness snap and clean-up, -0.37 / +0.31 off
#:   31.77 / 33.35 (-0.35 / +0.31 after the strip cut on the speckle).
#: - black 1533: a purple-grey disc as dark as the sand, 4-6 chroma units from it (the
#:   one-colour tolerance is 6), behind the lower left flank; a strip of it 7-10 px deep
#:   stayed on the flank, thinner than the clean-up's windows (-2.35 deg before the strip
#:   cut on the speckle); measured -0.78 / -0.25 off 21.35 / 20.00.
#: (", rim on the speckle": the strip cut of :func:`labkit.repose.rim.cut_smooth_strips`)
RIM = ", rim on the speckle"
MEASURED = [(503, "Grey", "speckled"), (500, "Grey", None), (522, "Black", "darker, one colour"),
            (633, "Grey", "speckled"), (532, "Black", None), (822, "Black", "darker" + RIM),
            (811, "White", "brighter" + RIM), (722, "Grey", "speckled, cleaned" + RIM),
            (1533, "Black", "darker, one colour" + RIM)]


@pytest.mark.parametrize("seed,sand,method", MEASURED,
                         ids=[f"{s.lower()}-{n}" for n, s, _ in MEASURED])
def test_pile_beside_clutter_is_measured(monkeypatch, seed, sand, method):
    monkeypatch.setitem(synth.SAND_RGB, sand, SANDS[sand])
    img, truth = _photo(seed, sand)
    r = measure_photo(img, source=f"{sand.lower()}.png").result
    if method is not None:
        assert r.inputs["segmentation"] == method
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
    # the reason on the plate's top edge, not on the table's edge tried last
    msg = str(exc.value)
    assert "on the plate edge at row" in msg and "the nearest" in msg
    assert "spans the image width" not in msg and "\n" not in msg
