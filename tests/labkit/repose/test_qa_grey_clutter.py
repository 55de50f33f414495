"""Issue 17: a grey sand on a cluttered wall. The colour-free segmentation must not say the
pile is cut by the image edge when nothing pile-shaped reached an edge."""

import numpy as np
import pytest

import labkit.repose.synth as synth
from labkit.repose.pipeline import measure_photo
from labkit.repose.segment import NoPileError, PileCutError


@pytest.fixture
def grey_sand(monkeypatch):
    monkeypatch.setitem(synth.SAND_RGB, "Grey", (150, 150, 150))


def _photo(seed):
    g = np.random.default_rng(seed)
    left = 20 + 25 * g.random()
    right = float(np.clip(left + g.uniform(-2, 2), 20, 45))
    return synth.pile_photo(left, right, sand="Grey", seed=seed)


def test_unfound_grey_pile_is_not_reported_as_cut(grey_sand):
    # seed 503: the pile stands clear of every edge; a grey box and a cyan shape touch its
    # left flank, so no colour-free candidate is pile-shaped (before the fix: "the pile is
    # cut by the image edge; frame the whole pile")
    img, truth = _photo(503)
    with pytest.raises(NoPileError) as exc:
        measure_photo(img, source="grey.png")
    assert not isinstance(exc.value, PileCutError)
    assert "cut by the image edge" not in str(exc.value)
    assert "no colour-free candidate is a single pile" in str(exc.value)


def test_grey_pile_clear_of_clutter_is_measured(grey_sand):
    img, truth = _photo(500)
    r = measure_photo(img, source="grey.png").result
    # measured 34.6 / 35.4 deg for 34.2 / 35.6
    assert r.left_deg == pytest.approx(truth["left_deg"], abs=1.0)
    assert r.right_deg == pytest.approx(truth["right_deg"], abs=1.0)
