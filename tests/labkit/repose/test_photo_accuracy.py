"""Accuracy on freshly generated photos (issue 4 targets: mean |error| <= 0.3 deg, max <= 0.8
deg over 20-45 deg). The truth is the angle the generator drew; see synth.pile_photo."""

import numpy as np
import pytest

from labkit.repose.pipeline import measure_photo
from labkit.repose.synth import SAND_RGB, pile_photo

SANDS = sorted(SAND_RGB)
# 20-45 deg in 2.5 deg steps; the right flank differs by -1.5..+1.5 deg
CASES = [(20.0 + 2.5 * k, 20.0 + 2.5 * k + (1.5 if k % 3 == 0 else -1.0 if k % 3 == 1 else 0.0))
         for k in range(11)]
CASES[-1] = (45.0, 43.5)


@pytest.fixture(scope="module")
def measured():
    out = []
    for k, (left, right) in enumerate(CASES):
        img, truth = pile_photo(left, right, sand=SANDS[k % len(SANDS)], seed=1000 + k)
        m = measure_photo(img, px_per_mm=truth["px_per_mm"], source=f"case{k}")
        out.append((truth, m))
    return out


def test_flank_angles_within_targets(measured):
    err = np.array([[m.result.left_deg - t["left_deg"], m.result.right_deg - t["right_deg"]]
                    for t, m in measured]).ravel()
    assert np.abs(err).mean() <= 0.3
    assert np.abs(err).max() <= 0.8


def test_mean_angle_within_targets(measured):
    err = np.array([m.result.mean_deg - t["mean_deg"] for t, m in measured])
    assert np.abs(err).mean() <= 0.3
    assert np.abs(err).max() <= 0.8


def test_tilt_levelled_and_height_in_mm(measured):
    for t, m in measured:
        assert m.baseline.tilt_deg == pytest.approx(t["tilt_deg"], abs=0.1)
        # the crest height of the drawn surface (roughness +-0.5 mm on top)
        assert m.result_mm.height == pytest.approx(t["height_mm"], abs=1.5)
        assert m.result_mm.unit == "mm"
        # the cross-check atan(2H/D) is below the flank angle: the toe is concave
        assert m.result.cross_check_deg < m.result.mean_deg
