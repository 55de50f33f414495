"""Issue 17, round 2: what counts as a corner on a rough or lumpy rim.

A bump on a rim turns the outline and turns it back on its flanks, so it is not a corner
(``corners.NET_TURN``); an arc whose trimmed remainder is a wiggle far sharper than the arc
grown round it is not a corner either (``corners.TRIM_GUARD``)."""

import numpy as np
import pytest

from labkit.shape.contour import resample_closed
from labkit.shape.measure import measure_contour, measure_image
from labkit.shape.synth import disc, render_photo, rounded_rectangle


@pytest.mark.parametrize("height, width", [(3.0, 4.0), (4.0, 5.0)])
def test_a_burr_on_a_straight_side_is_not_a_corner(height, width):
    g = rounded_rectangle(1.6, 1.0, 0.4).scaled(60.0)
    xy = resample_closed(g.outline, 0.25)
    upper = (xy[:, 1] > 0.5 * xy[:, 1].max()) & (np.abs(xy[:, 0]) < 40)
    burred = xy.copy()
    burred[:, 1] += height * np.exp(-0.5 * (xy[:, 0] / width) ** 2) * upper
    m = measure_contour(burred, 1.0)
    # measured 4 corners, R 0.396 / 0.394 (before round 2: a fifth corner of radius
    # 0.15 r_in on the burr, R 0.347)
    assert m.corners == 4
    assert m.roundness == pytest.approx(0.4, abs=0.01)


@pytest.mark.parametrize("r_in, least", [(70.0, 0.93), (105.0, 0.99)])
def test_a_disc_with_a_rough_rim_reads_round_at_two_sizes(r_in, least):
    R = []
    for seed in range(6):
        size = int(r_in * 4)
        p = render_photo([disc(r_in)], [(size / 2, size / 2)], (size, size),
                         rim_roughness=1.0, rim_correlation_px=3.0, seed=seed)
        R.append(measure_image(p.image, 10.0).grains[0].roundness)
    # 1 px RMS roughness (correlation 3 px): measured mean R 0.954 at 70 px (before round
    # 2: 0.821, three of six discs with a spurious corner of 0.1-0.45 r_in where the disc's
    # big arc ended) and 1.000 at 105 px
    assert np.mean(R) >= least
