"""Exact union area and centroid of disks; rasterisation; normalisation."""

import math

import numpy as np
import pytest

from labkit.clumps.disks import (
    bounding_radius,
    normalise_disks,
    rasterise_disks,
    rotate_disks,
    union_area_centroid,
)


def lens_area(r1, r2, d):
    """Area of the intersection of two circles (standard formula)."""
    a = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    b = r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    c = 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
    return a + b - c


def test_two_unequal_disks_area_is_sum_minus_lens():
    r1, r2, d = 1.0, 0.6, 1.2
    area, c = union_area_centroid([[0, 0, r1], [d, 0, r2]])
    assert area == pytest.approx(math.pi * (r1**2 + r2**2) - lens_area(r1, r2, d), rel=1e-12)
    assert c[1] == pytest.approx(0.0, abs=1e-12)


def test_disjoint_and_nested_disks():
    # disjoint: areas add, centroid is the area-weighted mean: (pi*0 + 4pi*10)/(5pi) = 8
    area, c = union_area_centroid([[0, 0, 1], [10, 0, 2]])
    assert area == pytest.approx(5 * math.pi)
    assert c[0] == pytest.approx(8.0)
    # a disk inside another adds nothing; identical disks count once
    assert union_area_centroid([[0, 0, 2], [0.5, 0, 1]])[0] == pytest.approx(4 * math.pi)
    assert union_area_centroid([[1, 1, 1], [1, 1, 1]])[0] == pytest.approx(math.pi)


def test_three_disk_centroid_matches_a_fine_raster():
    d = np.array([[0, 0, 1], [1.5, 0.3, 0.7], [0.2, 1.1, 0.5]])
    area, c = union_area_centroid(d)
    m = rasterise_disks(d, 300, (-1.5, -1.5), (1200, 1200))
    ys, xs = np.nonzero(m)
    assert m.sum() / 300**2 == pytest.approx(area, rel=1e-3)
    assert c == pytest.approx([(-1.5 + (xs + 0.5) / 300).mean(), (-1.5 + (ys + 0.5) / 300).mean()],
                              abs=2e-3)


def test_normalise_gives_unit_area_and_origin_centroid():
    d, scale, c0 = normalise_disks([[3, 1, 1], [4, 1, 1]])
    area, c = union_area_centroid(d)
    assert area == pytest.approx(1.0, rel=1e-12)
    assert np.abs(c).max() < 1e-12
    assert c0 == pytest.approx([3.5, 1.0])


def test_rotation_keeps_radii_and_bounding_radius():
    d = np.array([[1.0, 0.0, 0.5], [0.0, 0.0, 0.3]])
    q = rotate_disks(d, math.pi / 2)
    assert q[0] == pytest.approx([0.0, 1.0, 0.5])
    assert bounding_radius(q) == pytest.approx(1.5)


def test_union_area_is_invariant_and_bounded_property():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    disk = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(0.1, 1.5))

    @settings(max_examples=40, deadline=None)
    @given(st.lists(disk, min_size=1, max_size=6), st.floats(0, 2 * math.pi),
           st.floats(-5, 5), st.floats(-5, 5))
    def check(ds, angle, tx, ty):
        d = np.array(ds)
        area, c = union_area_centroid(d)
        # max single disk <= union <= sum of disks
        assert area <= math.pi * np.sum(d[:, 2] ** 2) * (1 + 1e-9)
        assert area >= math.pi * np.max(d[:, 2]) ** 2 * (1 - 1e-9)
        # a rigid motion moves the centroid with it and keeps the area
        q = rotate_disks(d, angle)
        q[:, 0] += tx
        q[:, 1] += ty
        a2, c2 = union_area_centroid(q)
        assert a2 == pytest.approx(area, rel=1e-9)
        rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        assert c2 == pytest.approx(rot @ c + [tx, ty], abs=1e-9)

    check()
