import numpy as np
import pytest

from labkit.errors import InputError
from labkit.repose.pipeline import measure_photo
from labkit.repose.segment import refine_outline
from labkit.repose.synth import pile_photo


@pytest.mark.parametrize("kind,message", [
    ("no_pile", "no pile found"),
    ("cut", "cut by the image edge"),
    ("two_piles", "two piles"),
    ("dark", "too dark"),
])
def test_bad_photos_rejected_with_a_clear_message(kind, message):
    img, _ = pile_photo(32.0, kind=kind, seed=7, size=(800, 540))
    with pytest.raises(InputError, match=message) as e:
        measure_photo(img, source=f"{kind}.png")
    assert str(e.value).startswith(f"{kind}.png: ")


def test_refine_outline_finds_half_way_colour():
    # green background above row 10.3, sand below: each pixel the coverage-weighted mix
    rows = np.arange(30, dtype=float)[:, None] * np.ones((1, 4))
    a = np.clip(rows - 10.3 + 0.5, 0.0, 1.0)[..., None]
    green, sand = np.array([40.0, 160.0, 60.0]), np.array([200.0, 165.0, 110.0])
    img = a * sand + (1 - a) * green
    out = refine_outline(img, np.arange(4), np.full(4, 10.0))
    # the edge (coverage 0.5) is at row 10.3 - 0.5 + 0.5 = 10.3 in pixel-centre rows
    assert out == pytest.approx(np.full(4, 10.3), abs=0.05)
