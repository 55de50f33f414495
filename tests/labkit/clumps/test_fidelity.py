"""Clump silhouettes measured by the photo code."""

import math

import pytest

from labkit.clumps.fidelity import clump_fidelity, measure_clump


def test_single_disk_is_round_and_spherical():
    m = measure_clump([[0.3, -0.2, 0.5]])
    assert m.roundness == pytest.approx(1.0, abs=0.01)
    assert m.sphericity == pytest.approx(1.0, abs=0.01)


def test_two_equal_disks_sphericity_is_r_over_enclosing_radius():
    # disks of radius 1 with centres 1.2 apart: largest inscribed circle = one disk (r = 1),
    # smallest enclosing circle r = 0.6 + 1 = 1.6, so S = 1 / 1.6 = 0.625 (thesis eq. 7.1)
    m = measure_clump([[0.0, 0.0, 1.0], [1.2, 0.0, 1.0]])
    assert m.sphericity == pytest.approx(0.625, abs=0.005)


def test_thesis_two_ball_clumps_of_fig_7_6():
    # thesis eqs. 7.2-7.3: S = 2/2.5 = 0.8 and S = 2/3 = 0.67 for two unit balls whose
    # enclosing diameters are 2.5 and 3 (centres 0.5 and 1.0 apart)
    assert measure_clump([[0, 0, 1], [0.5, 0, 1]]).sphericity == pytest.approx(0.8, abs=0.005)
    assert measure_clump([[0, 0, 1], [1.0, 0, 1]]).sphericity == pytest.approx(2 / 3, abs=0.005)


def test_fidelity_errors_are_clump_minus_target():
    r = 1 / math.sqrt(math.pi)
    f = clump_fidelity([[0, 0, r]], target_roundness=0.4, target_sphericity=0.7, iou=0.9)
    assert f.n_balls == 1 and f.iou == 0.9
    assert f.roundness_error == pytest.approx(f.roundness - 0.4)
    assert f.sphericity_error == pytest.approx(f.sphericity - 0.7)
    assert f.regularity == pytest.approx((f.roundness + f.sphericity) / 2)
