"""A real DEM pile: the LAMMPS pour of shared/peers/repose_lammps.in (mu 0.6, rolling
resistance sds 0.1), shipped in samples/piles/model/. The peers' analyze_pile.py (2 mm bins,
highest disk top per bin, flank points chosen by their own height in 25-75 %) prints
left 23.7, right 22.8 deg for it (shared/peers/README.md table, reproduced here)."""

from pathlib import Path

import pytest

from labkit.errors import InputError
from labkit.repose import measure_model_pile, read_lammps_dump

DUMP = Path(__file__).resolve().parents[3] / "samples" / "piles" / "model" / "pile_mu06r.dump"


@pytest.fixture(scope="module")
def pile():
    return read_lammps_dump(DUMP)


def test_dump_read(pile):
    x, y, r = pile
    # ITEM: NUMBER OF ATOMS 1979; radii from the pour's diameter range 0.84-2.38 mm
    assert x.size == 1979
    assert r.min() >= 0.42e-3 - 1e-9 and r.max() <= 1.19e-3 + 1e-9


def test_agrees_with_the_reference_script(pile):
    res = measure_model_pile(*pile, base_y=0.0)
    assert res.left_deg == pytest.approx(23.7, abs=1.0)
    assert res.right_deg == pytest.approx(22.8, abs=1.0)
    assert res.mean_deg == pytest.approx(0.5 * (23.7 + 22.8), abs=0.5)
    # the reference reports the pile 36.1 mm high
    assert res.height * 1e3 == pytest.approx(36.1, abs=0.1)


def test_rolled_away_grains_do_not_set_the_base(pile):
    x, y, r = pile
    res = measure_model_pile(x, y, r, base_y=0.0)
    lifted = (y - r) > 5e-3  # grains resting on others, 5 mm above the plate
    assert res.toe_left_x <= x[lifted].min() and x[lifted].max() <= res.toe_right_x
    # the reference's x range of all disks is -236.7 .. 266.5 mm (503 mm)
    assert res.base_width < 0.6 * 0.5032
    assert res.inputs["n_left_out"] > 0


def test_bad_dump(tmp_path):
    p = tmp_path / "x.dump"
    p.write_text("ITEM: TIMESTEP\n0\n")
    with pytest.raises(InputError, match="ITEM: ATOMS"):
        read_lammps_dump(p)
