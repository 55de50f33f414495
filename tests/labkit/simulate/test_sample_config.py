"""Sample generation and configuration: values worked by hand."""

import math

import numpy as np
import pytest

from labkit.errors import InputError
from labkit.simulate import ReposeConfig, config_hash
from labkit.simulate.sample import (
    bin_counts,
    density_from_gs,
    gradation_from_range,
    gradation_from_sieve,
    sample_radii,
    thesis_gradation,
)


def test_uniform_range_is_thesis_openings():
    # thesis Section 7.4: No.16 = 1.19 mm, No.40 = 0.42 mm
    assert gradation_from_range("No.16", "No.40") == ((0.42, 1.19, 1.0),)
    assert gradation_from_range("16", "no 40") == ((0.42, 1.19, 1.0),)
    with pytest.raises(InputError):
        gradation_from_range("No.40", "No.16")


def test_well_graded_mix_equal_masses_and_sile_exception():
    # Section 5.3: 250 g each of three ranges; Sile 375 g each of two
    assert [b[:2] for b in thesis_gradation("Crushed", "well")] == [
        (0.21, 0.42), (0.42, 1.19), (1.19, 2.00)]
    assert thesis_gradation("Sile", "well") == ((0.21, 0.42, 0.5), (0.42, 1.19, 0.5))


def test_gradation_from_sieve_curve():
    # percent finer 100, 90, 40, 10, 0 on 2.0, 1.19, 0.42, 0.21, 0.075 mm:
    # bins hold 10, 50, 30, 10 % of the mass
    bins = gradation_from_sieve([2.0, 1.19, 0.42, 0.21, 0.075], [100, 90, 40, 10, 0])
    assert [round(b[2], 6) for b in bins] == [0.1, 0.3, 0.5, 0.1]
    with pytest.raises(InputError):
        gradation_from_sieve([2.0, 1.0], [50, 80])  # finer on the coarser sieve is wrong


def test_bin_counts_give_equal_model_mass():
    bins = ((0.21, 0.42, 0.5), (0.42, 1.19, 0.5))
    counts = bin_counts(bins, 10000)
    assert counts.sum() == 10000
    # model mass per bin ~ count * E[d^2]: equal within rounding
    ed2 = [(a * a + a * b + b * b) / 3 for a, b, _ in bins]
    m = counts * np.array(ed2)
    assert abs(m[0] / m[1] - 1) < 1e-3


def test_sample_radii_diameter_and_radius_conventions():
    rng = np.random.default_rng(3)
    r = sample_radii(((0.42, 1.19, 1.0),), 4000, rng)
    # diameters uniform in [0.42, 1.19] mm -> radii in [0.21, 0.595] mm, mean 0.4025 mm
    assert r.min() >= 0.21e-3 and r.max() <= 0.595e-3
    assert abs(r.mean() - 0.4025e-3) < 0.005e-3
    r2 = sample_radii(((0.42, 1.19, 1.0),), 4000, np.random.default_rng(3), "radius")
    np.testing.assert_allclose(r2, 2 * r)


def test_density_from_gs():
    # 2.63 x 998.2 kg/m^3 (water at 20 degC)
    assert math.isclose(density_from_gs(2.63), 2625.266, rel_tol=1e-9)
    with pytest.raises(InputError):
        density_from_gs(0.5)


def test_config_dict_round_trip_and_keywords_equal_dict():
    c = ReposeConfig(sand="Crushed", grading="well", friction=0.7, base_friction=0.3,
                     effects={"rolling_resistance": {"mu_r": 0.1}, "cohesion": {
                         "surface_energy": 0.02}}, preset="paper")
    assert ReposeConfig.from_dict(c.to_dict()) == c
    assert ReposeConfig(**c.to_dict()) == c


def test_resolved_counts_density_and_presets():
    r = ReposeConfig(sand="Crushed", grading="well", preset="paper").resolved()
    assert r.particle_count == 1251                    # Section 7.4
    assert math.isclose(r.density_kg_m3, 2.84 * 998.2)  # Table 3.4
    assert ReposeConfig(preset="paper").resolved().particle_count == 2000
    # sample mass scales the paper count: 2000 x 300 / 750 = 800
    assert ReposeConfig(sample_mass_g=300).resolved().particle_count == 800
    assert ReposeConfig(preset="paper").resolved().drop_height_mm == 200.0


def test_dotted_names_every_parameter():
    c = ReposeConfig()
    c2 = c.with_params({"friction": 0.9, "base_friction": 0.2, "balls_per_clump": 2,
                        "drop_height_mm": 100, "sample_mass_g": 375,
                        "effects.rolling_resistance.mu_r": 0.05,
                        "effects.cohesion.surface_energy": 0.01,
                        "contact.youngs_modulus_pa": 2e6})
    assert c2.get("friction") == 0.9 and c2.get("base_friction") == 0.2
    assert c2.get("effects.cohesion.surface_energy") == 0.01
    assert c2.get("contact.youngs_modulus_pa") == 2e6
    assert "effects.rolling_resistance.mu_r" in c2.parameter_names()
    with pytest.raises(InputError):
        c.with_params({"frictoin": 0.5})
    with pytest.raises(InputError):
        c.get("effects.rolling_resistance")


def test_hash_is_stable_and_sensitive():
    a = ReposeConfig(friction=0.5)
    # an explicit preset value hashes like the preset default
    assert config_hash(a) == config_hash(ReposeConfig(friction=0.5, particle_count=200))
    assert config_hash(a) != config_hash(a.with_params({"friction": 0.51}))
    assert config_hash(a) != config_hash(
        a.with_params({"effects.rolling_resistance.mu_r": 0.0}))
    assert len(a.hash()) == 16


def test_bad_config_values_name_the_field():
    with pytest.raises(InputError, match="preset"):
        ReposeConfig(preset="fast")
    with pytest.raises(InputError, match="grading"):
        ReposeConfig(grading="gap")
    with pytest.raises(InputError) as exc:
        ReposeConfig.from_dict({"friction": 0.5, "colour": "red"})
    assert exc.value.field == "colour"
