import math

import numpy as np
import pytest

from labkit.repose.synth import model_pile_along_flanks, pile_photo


def test_photo_is_reproducible_and_seed_dependent():
    a, ta = pile_photo(30.0, 32.0, seed=3, size=(400, 300))
    b, tb = pile_photo(30.0, 32.0, seed=3, size=(400, 300))
    c, _ = pile_photo(30.0, 32.0, seed=4, size=(400, 300))
    assert a.shape == (300, 400, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b) and ta == tb
    assert not np.array_equal(a, c)
    assert ta["mean_deg"] == 31.0
    # default scale: the plate's 360 mm span fills the 400 px width
    assert ta["px_per_mm"] == pytest.approx(400 / 360)


def test_photo_kinds_checked():
    with pytest.raises(ValueError, match="kind"):
        pile_photo(30.0, kind="three_piles")


def test_model_surface_disks_touch_the_flank_lines():
    # no disk pokes above either flank line; the surface chain touches them (gap ~ 0)
    left, right, h = 28.0, 37.0, 0.04
    x, y, r = model_pile_along_flanks(left, right, height=h, radius=1e-3, seed=2)
    tl, tr = math.tan(math.radians(left)), math.tan(math.radians(right))
    # distance of each centre below each flank line, normal to it; a disk inside the pile
    # has both >= r, and a surface disk tangent to its flank has one == r
    dl = (h + tl * x - y) / math.hypot(1.0, tl)
    dr = (h - tr * x - y) / math.hypot(1.0, tr)
    gap = np.minimum(dl, dr) - r
    away = np.abs(x) > 5e-3  # at the apex a disk tangent to one flank crosses the other
    assert gap[away].min() >= -1e-12
    assert (np.abs(gap) < 1e-12).sum() >= 20  # the surface chains on both flanks
    assert (y - r).min() >= -1e-12  # nothing below the base


def test_strays_added():
    x, y, r = model_pile_along_flanks(30.0, 30.0, n_strays=4, seed=0)
    x0, _, _ = model_pile_along_flanks(30.0, 30.0, n_strays=0, seed=0)
    assert x.size == x0.size + 5  # 4 on the plate + 1 in the air
