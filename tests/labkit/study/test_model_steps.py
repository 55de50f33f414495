"""The study's model steps without a DEM run: the cohesion candidate's bounds."""

import pytest

from labkit.simulate import bond_surface_energy
from labkit.study.model_steps import (
    COHESION_PROBE_BOND,
    COHESION_UPPER_BOND,
    cohesion_bounds,
)


def test_bond_surface_energy_is_pull_off_over_weight():
    # gamma = Bo rho g r^2 / 1.5; 0.21-0.42 mm: D50 0.315 mm, r = 0.1575 mm
    # 2650 * 9.81 * 1.575e-4^2 / 1.5 = 4.2992e-4 J/m^2
    assert bond_surface_energy(1.0, ((0.21, 0.42, 1.0),)) == pytest.approx(4.2992e-4, rel=1e-4)
    # sieve opening read as a radius: r twice as large, gamma four times
    assert bond_surface_energy(1.0, ((0.21, 0.42, 1.0),), "radius") == pytest.approx(
        4 * 4.2992e-4, rel=1e-4)
    # linear in Bo and in density
    assert bond_surface_energy(10.0, ((0.21, 0.42, 1.0),), density_kg_m3=1325.0) == \
        pytest.approx(5 * 4.2992e-4, rel=1e-4)


def test_cohesion_bounds_follow_the_median_and_the_finest_sample():
    # Bond-1 energies 2.808e-3 (0.42-1.19 mm) and 4.299e-4 J/m^2 (0.21-0.42 mm): median
    # 1.619e-3, probe 3 * 1.619e-3 = 4.86e-3; upper max(30 * 4.299e-4, 3 * 4.86e-3) = 0.0146
    assert (COHESION_PROBE_BOND, COHESION_UPPER_BOND) == (3.0, 30.0)
    b = cohesion_bounds([{"gradation": ((0.42, 1.19, 1.0),)},
                         {"gradation": ((0.21, 0.42, 1.0),)}])
    assert b == {"probe": 0.00486, "upper": 0.0146}
    # one coarse sand read as radii, density 2650: 4 * 2.808e-3 = 1.1231e-2 at Bo 1
    b = cohesion_bounds([{"gradation": ((0.42, 1.19, 1.0),), "size_convention": "radius",
                          "density_kg_m3": 2650.0}])
    assert b == {"probe": 0.0337, "upper": 0.337}
    with pytest.raises(ValueError):
        cohesion_bounds([])
