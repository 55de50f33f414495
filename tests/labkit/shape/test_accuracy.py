"""The issue's accuracy targets, on freshly generated photos of analytic grains.

Truth: rounded rectangles R = rc/b, S = b/(sqrt((a-rc)^2+(b-rc)^2)+rc); rounded n-gons
R = rc/h, S = h/((h-rc)/cos(pi/n)+rc); stadiums R = 1, S = b/a; discs 1, 1; random convex
cores dilated by rc: R = rc/r_in, S = r_in/r_circ (see labkit.shape.synth).
Targets (issue 3): at >= 70 px inscribed radius mean |R err| <= 0.03, |bias| <= 0.02,
worst <= 0.10 for R >= 0.2, mean |S err| <= 0.004, change under rotation <= 0.02;
at 30 px mean |R err| <= 0.06, mean |S err| <= 0.015.
"""

import numpy as np
import pytest

from labkit.shape.measure import measure_image
from labkit.shape.synth import random_photo, render_photo, rounded_ngon, rounded_rectangle


def _errors(photos):
    eR, eS, R0 = [], [], []
    for p in photos:
        res = measure_image(p.image, 10.0)
        assert len(res.grains) == len(p.truth)
        for t in p.truth:
            g = min(res.grains, key=lambda g: (g.centroid_x_px - t["x_px"]) ** 2
                    + (g.centroid_y_px - t["y_px"]) ** 2)
            # the centroid is found to well under a pixel
            assert abs(g.centroid_x_px - t["x_px"]) < 0.2
            assert abs(g.centroid_y_px - t["y_px"]) < 0.2
            eR.append(g.roundness - t["roundness"])
            eS.append(g.sphericity - t["sphericity"])
            R0.append(t["roundness"])
    return np.array(eR), np.array(eS), np.array(R0)


def test_accuracy_at_70_px_inscribed_radius():
    photos = [random_photo(7000 + i, inscribed_px=72.0, dark_on_light=i % 2 == 0,
                           bit_depth=16 if i == 3 else 8, color=i == 4) for i in range(5)]
    eR, eS, R0 = _errors(photos)
    assert len(eR) == 30
    assert np.abs(eR).mean() <= 0.03
    assert abs(eR.mean()) <= 0.02
    assert np.abs(eR[R0 >= 0.2]).max() <= 0.10
    assert np.abs(eS).mean() <= 0.004


def test_accuracy_at_30_px_inscribed_radius():
    photos = [random_photo(7100 + i, inscribed_px=30.0, shape=(520, 720),
                           dark_on_light=i % 2 == 1) for i in range(4)]
    eR, eS, _ = _errors(photos)
    assert np.abs(eR).mean() <= 0.06
    assert np.abs(eS).mean() <= 0.015


@pytest.mark.parametrize("grain", [rounded_rectangle(1.6, 1.0, 0.3), rounded_ngon(6, 1.0, 0.25),
                                   rounded_ngon(3, 1.0, 0.4)], ids=["rect", "hexagon", "tri"])
def test_rotation_changes_roundness_by_at_most_0_02(grain):
    g = grain.scaled(72.0)
    R, S = [], []
    for k, ang in enumerate(np.radians([0, 13, 31, 45, 62, 87])):
        p = render_photo([g], [(230.4, 221.7)], (460, 460), angles=[ang], seed=40 + k)
        m = measure_image(p.image, 10.0).grains[0]
        R.append(m.roundness)
        S.append(m.sphericity)
    assert max(R) - min(R) <= 0.02
    assert max(S) - min(S) <= 0.004
    assert np.mean(R) == pytest.approx(grain.roundness, abs=0.03)


def test_roundness_does_not_change_with_resolution():
    # the same rounded rectangle at 40, 80 and 160 px inscribed radius
    g = rounded_rectangle(1.5, 1.0, 0.35)
    R = []
    for rin in (40.0, 80.0, 160.0):
        size = int(rin * 4.2)
        p = render_photo([g.scaled(rin)], [(size / 2, size / 2)], (size, size), angles=[0.4],
                         seed=3)
        R.append(measure_image(p.image, 10.0).grains[0].roundness)
    assert max(R) - min(R) <= 0.03
    assert np.mean(R) == pytest.approx(0.35, abs=0.02)


def test_mottled_grains_at_70_px():
    # grain interiors mottled with a smooth random field of std 10 % of the contrast: the
    # outline gets rough at the texture's scale, which is roughness, not corners
    photos = [random_photo(7300 + i, inscribed_px=72.0, texture=0.1, dark_on_light=i % 2 == 0)
              for i in range(3)]
    eR, eS, _ = _errors(photos)
    assert np.abs(eR).mean() <= 0.03
    assert abs(eR.mean()) <= 0.02
    assert np.abs(eS).mean() <= 0.004
