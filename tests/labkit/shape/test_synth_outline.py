"""Analytic grains and the outline measure (no image): the truths are the closed-form
formulas of the issue, evaluated here by hand."""

import math

import numpy as np
import pytest

from labkit.shape import grain_outline_for, measure_outline
from labkit.shape.synth import disc, rounded_ngon, rounded_rectangle, stadium


def test_rounded_rectangle_truth_is_the_formula():
    a, b, rc = 1.8, 1.0, 0.35
    g = rounded_rectangle(a, b, rc)
    assert g.roundness == pytest.approx(rc / b)
    assert g.sphericity == pytest.approx(b / (math.hypot(a - rc, b - rc) + rc))


def test_rounded_ngon_truth_is_the_formula():
    n, h, rc = 6, 1.0, 0.3
    g = rounded_ngon(n, h, rc)
    assert g.roundness == pytest.approx(rc / h)
    assert g.sphericity == pytest.approx(h / ((h - rc) / math.cos(math.pi / n) + rc))


def test_stadium_and_disc():
    assert (stadium(2.5, 1.0).roundness, stadium(2.5, 1.0).sphericity) == (1.0, 0.4)
    assert (disc(3.0).roundness, disc(3.0).sphericity) == (1.0, 1.0)


@pytest.mark.parametrize("R,S", [(0.1, 0.3), (0.3, 0.6), (0.5, 0.85), (0.7, 0.95),
                                 (0.9, 0.9), (1.0, 0.7), (1.0, 1.0), (0.2, 0.75)])
def test_grain_outline_for_hits_the_targets(R, S):
    g = grain_outline_for(R, S, inscribed_radius=2.0)
    assert g.roundness == pytest.approx(R, abs=1e-9)
    assert g.sphericity == pytest.approx(S, abs=1e-6)
    assert g.inscribed_radius == pytest.approx(2.0)
    # the outline is counter-clockwise and centred on its centroid
    x, y = g.outline.T
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
    assert abs(x.mean()) < 0.05 and abs(y.mean()) < 0.05


@pytest.mark.parametrize("R,S", [(0.2, 0.45), (0.5, 0.85), (0.8, 0.9), (1.0, 0.6)])
def test_measure_outline_recovers_analytic_values(R, S):
    g = grain_outline_for(R, S, inscribed_radius=0.7)
    m = measure_outline(g.outline)
    assert m.roundness == pytest.approx(R, abs=0.02)
    assert m.sphericity == pytest.approx(S, abs=0.002)
    assert m.inscribed_radius_mm == pytest.approx(0.7, rel=0.003)


def test_measure_outline_does_not_depend_on_start_point_or_direction():
    g = grain_outline_for(0.35, 0.62)
    ref = measure_outline(g.outline)
    for shift in (17, 250, 1111):
        m = measure_outline(np.roll(g.outline, shift, axis=0))
        assert m.roundness == pytest.approx(ref.roundness, abs=2e-3)
        assert m.sphericity == pytest.approx(ref.sphericity, abs=1e-4)
    m = measure_outline(g.outline[::-1])  # clockwise input
    assert m.roundness == pytest.approx(ref.roundness, abs=2e-3)


@pytest.mark.parametrize("scale,angle,shift", [(0.01, 0.3, (5.0, -2.0)), (100.0, 2.1, (1e3, 4e3)),
                                               (1.0, -0.7, (0.0, 0.0))])
def test_measure_outline_is_invariant_to_similarity_transforms(scale, angle, shift):
    g = grain_outline_for(0.45, 0.7)
    ref = measure_outline(g.outline)
    c, s = math.cos(angle), math.sin(angle)
    xy = scale * g.outline @ np.array([[c, s], [-s, c]]) + shift
    m = measure_outline(xy)
    assert m.roundness == pytest.approx(ref.roundness, abs=0.005)
    assert m.sphericity == pytest.approx(ref.sphericity, abs=2e-4)
    assert m.inscribed_radius_mm == pytest.approx(scale * ref.inscribed_radius_mm, rel=1e-3)
