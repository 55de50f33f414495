import math

import numpy as np
import pytest

from labkit.errors import InputError
from labkit.repose.model import disk_envelope, measure_model_pile, pile_particles
from labkit.repose.synth import model_pile_along_flanks


@pytest.mark.parametrize("left,right", [(20.0, 20.0), (30.0, 30.0), (45.0, 45.0),
                                        (24.0, 38.0), (41.0, 29.0)])
def test_particles_along_straight_flanks_within_half_degree(left, right):
    x, y, r = model_pile_along_flanks(left, right, height=0.05, radius=1e-3, seed=11)
    res = measure_model_pile(x, y, r)
    assert abs(res.left_deg - left) <= 0.5
    assert abs(res.right_deg - right) <= 0.5
    assert res.unit == "m"
    # apex height: the surface disks touch the flank lines, which meet 50 mm above the base
    assert res.height == pytest.approx(0.05, abs=2e-3)


def test_stray_particles_do_not_set_the_toe():
    # 30/30 pile, 50 mm high: toes at +-0.05/tan30 = +-86.6 mm; strays 17-87 mm further out
    x, y, r = model_pile_along_flanks(30.0, 30.0, height=0.05, radius=1e-3, n_strays=8,
                                      seed=5)
    res = measure_model_pile(x, y, r)
    toe = 0.05 / math.tan(math.radians(30.0))
    assert res.toe_left_x == pytest.approx(-toe, abs=4e-3)
    assert res.toe_right_x == pytest.approx(toe, abs=4e-3)
    assert res.base_width == pytest.approx(2 * toe, abs=8e-3)
    assert res.inputs["n_left_out"] == 9  # 8 on the plate + 1 in the air
    assert abs(res.mean_deg - 30.0) <= 0.5
    # the base is the pile's lowest disk bottom (0), not a grain that fell off the plate
    x2, y2, r2 = np.r_[x, 0.3], np.r_[y, -0.2], np.r_[r, 1e-3]
    res2 = measure_model_pile(x2, y2, r2)
    assert res2.base_y == pytest.approx(0.0, abs=1e-12)


def test_given_base_level_used():
    x, y, r = model_pile_along_flanks(30.0, 30.0, height=0.05, radius=1e-3, seed=2)
    res = measure_model_pile(x, y + 0.01, r, base_y=0.01)
    assert res.base_y == 0.01
    assert res.height == pytest.approx(0.05, abs=2e-3)


def test_envelope_of_one_disk():
    # top of a unit disk at u from its centre is sqrt(1 - u^2)
    gx, env = disk_envelope([0.0], [2.0], [1.0], 0.25)
    assert gx[0] == -1.0 and gx[-1] == 1.0
    assert env[gx.tolist().index(0.5)] == pytest.approx(2.0 + math.sqrt(0.75))


def test_largest_cluster_is_the_pile():
    # two touching pairs and a chain of 5: the chain is the pile
    x = np.r_[0.0, 2.0, 10.0, 12.0, 20.0, 22.0, 24.0, 26.0, 28.0]
    m = pile_particles(x, np.zeros(9), np.ones(9))
    assert m.tolist() == [False] * 4 + [True] * 5


def test_bad_radii():
    with pytest.raises(InputError, match="radii"):
        measure_model_pile(np.arange(12.0), np.zeros(12), np.r_[np.ones(11), -1.0])


def test_result_to_dict_roundtrip():
    x, y, r = model_pile_along_flanks(33.0, 33.0, height=0.03, radius=1e-3, seed=4)
    d = measure_model_pile(x, y, r).to_dict()
    assert d["left_fit"]["angle_deg"] == pytest.approx(d["left_deg"])
    assert len(d["profile_x"]) == len(d["profile_y"]) > 10


def test_plot_model_pile(tmp_path):
    from labkit.repose import plot_model_pile

    x, y, r = model_pile_along_flanks(30.0, 35.0, height=0.03, radius=1e-3, n_strays=2,
                                      seed=4)
    res = measure_model_pile(x, y, r)
    p = plot_model_pile(x, y, r, res, tmp_path / "pile.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
