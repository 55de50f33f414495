import math

import numpy as np
import pytest

from labkit.errors import InputError
from labkit.repose.baseline import Baseline, find_baseline


def edge_image(row0, slope, shape=(300, 500), seed=0):
    # dark textured wall above the line row = row0 + slope * col, bright plate below;
    # anti-aliased by the pixel coverage of the area below the line
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    d = rows - (row0 + slope * cols)
    cover = np.clip(d + 0.5, 0.0, 1.0)
    img = 80.0 + 20.0 * rng.random(shape) + cover * 140.0
    return img


@pytest.mark.parametrize("tilt", [-2.5, 0.0, 1.3])
def test_tilted_edge_recovered(tilt):
    slope = -math.tan(math.radians(tilt))
    b = find_baseline(edge_image(200.3, slope))
    assert b.tilt_deg == pytest.approx(tilt, abs=0.05)
    assert b.row_at(250.0) == pytest.approx(200.3 + slope * 250.0, abs=0.3)


def test_no_edge():
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="no plate edge"):
        find_baseline(100.0 + rng.random((200, 300)) * 5.0)


def test_frame_roundtrip_and_levelling():
    b = Baseline(row0=100.0, slope=-math.tan(math.radians(2.0)))
    u, v = b.to_level(50.0, b.row_at(50.0) - 10.0)  # 10 rows above the edge
    # 10 rows straight up is 10 cos(2 deg) = 9.9939 px above the tilted edge
    assert v == pytest.approx(10.0 * math.cos(math.radians(2.0)), abs=1e-9)
    c, r = b.to_image(u, v)
    assert (c, r) == pytest.approx((50.0, b.row_at(50.0) - 10.0))


def test_light_wall_barely_darker_than_the_plate():
    # regression: benchmark seed 165, a pale wall (edge contrast ~30 levels against the
    # plate, less than the sand texture's); an earlier 300-trial RANSAC missed the edge
    from labkit.repose.synth import pile_photo

    img, t = pile_photo(31.567, 31.877, sand="Crushed", seed=165)
    b = find_baseline(img.astype(np.float32).mean(axis=2))
    assert b.tilt_deg == pytest.approx(t["tilt_deg"], abs=0.05)
    assert b.row_at(600.0) == pytest.approx(t["base_row"], abs=0.5)
