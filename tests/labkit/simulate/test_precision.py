"""Seeds until the seed-mean angle is precise enough (labkit.simulate.precision), and the
standard preset's heap check."""

import math
from types import SimpleNamespace

import pytest

from labkit.errors import InputError
from labkit.simulate import ReposeConfig
from labkit.simulate import precision as P
from labkit.simulate.config import heap_height_d50, mass_median_mm
from labkit.simulate.runner import check_heap, flank_band


def fake_runs(angles, calls, height_mm=14.0):
    """A run_many stand-in: seed s has angle ``angles[s]``; records the seeds asked for."""

    def run_many(configs, seeds, workers=None, **kw):
        calls.append(list(seeds))
        return [SimpleNamespace(mean_deg=angles[s], left_deg=angles[s], right_deg=angles[s],
                                wall_s=1.0, particles=100, seed=s, height_mm=height_mm)
                for s in seeds]
    return run_many


def test_stops_as_soon_as_the_standard_error_is_reached(monkeypatch):
    # seeds 0-5: 30, 32, 30, 32, 30, 32 -> sd = 1.0954 (n-1), se = 0.447 <= 0.5 at once
    angles = [30.0, 32.0] * 10
    calls = []
    monkeypatch.setattr(P, "run_many", fake_runs(angles, calls))
    runs, s = P.run_to_precision(ReposeConfig(preset="standard"), workers=2)
    assert calls == [[0, 1, 2, 3, 4, 5]]
    assert s["reached"] and s["seeds"] == 6 and s["se_deg"] == pytest.approx(0.4472, abs=1e-4)


def test_adds_a_batch_of_seeds_per_worker_until_the_target(monkeypatch):
    # alternating 28 / 34: sd ~ 3.2, se = 3.2 / sqrt(n) <= 0.5 needs n >= 41 -> stops at max
    angles = [28.0, 34.0] * 20
    calls = []
    monkeypatch.setattr(P, "run_many", fake_runs(angles, calls))
    runs, s = P.run_to_precision(ReposeConfig(preset="standard"), workers=4)
    assert calls[0] == [0, 1, 2, 3, 4, 5]
    assert calls[1] == [6, 7, 8, 9] and calls[-1] == [14, 15]
    assert [r.seed for r in runs] == list(range(16)) and not s["reached"]
    assert s["batches"] == 4


def test_a_seed_policy_without_a_target_runs_its_minimum(monkeypatch):
    calls = []
    monkeypatch.setattr(P, "run_many", fake_runs([30.0, 35.0, 40.0], calls))
    runs, s = P.run_to_precision(ReposeConfig(preset="quick"))
    assert calls == [[0, 1, 2]] and s["target_se_deg"] is None and not s["reached"]


def test_a_carpet_is_refused_after_the_first_batch(monkeypatch):
    # piles 6.7 mm high over D50 = 0.805 mm (Sile uniform): 8.3 diameters, below the 12 of
    # a heap -> no angle, and no more seeds than the first six
    calls = []
    monkeypatch.setattr(P, "run_many", fake_runs([10.0, 14.0] * 10, calls, height_mm=6.7))
    runs, s = P.run_to_precision(ReposeConfig(preset="standard"), workers=2)
    assert calls == [[0, 1, 2, 3, 4, 5]]
    assert s["heap"]["carpet"] and s["heap"]["height_d50"] == pytest.approx(6.7 / 0.805)
    assert math.isnan(s["mean_deg"]) and not s["reached"] and "carpet" in s["refused"]


def test_bad_seed_bounds_are_input_errors():
    with pytest.raises(InputError, match="seeds_min"):
        P.run_to_precision(ReposeConfig(preset="standard"), seeds_min=5, seeds_max=3)
    with pytest.raises(InputError, match="target_se_deg"):
        P.run_to_precision(ReposeConfig(preset="standard"), target_se_deg=0.0)


def test_mass_median_and_expected_heap_height():
    # equal thirds of 0.21-0.42, 0.42-1.19, 1.19-2.0 mm: half the mass passes at the middle
    # of the middle bin, 0.42 + 0.77 * 0.5 = 0.805 mm
    well = ((0.21, 0.42, 1 / 3), (0.42, 1.19, 1 / 3), (1.19, 2.0, 1 / 3))
    assert mass_median_mm(well) == pytest.approx(0.805)
    assert mass_median_mm(well, "radius") == pytest.approx(1.61)
    # the height grows as sqrt(count): four times the grains, twice the height
    assert heap_height_d50(well, 2000) == pytest.approx(2 * heap_height_d50(well, 500))


def test_standard_preset_refuses_a_carpet_and_names_the_count_it_needs():
    # 150 uniform grains: 9.6 D50 expected against the 12 needed; (12 / 9.57)^2 * 150 = 236
    # grains, rounded up to 250
    with pytest.raises(InputError, match=r"carpet, not a heap; set particle_count >= 250"):
        check_heap(ReposeConfig(preset="standard", particle_count=150))
    check_heap(ReposeConfig(preset="standard"))                    # 500 grains: 17.5 D50
    check_heap(ReposeConfig(preset="standard", grading="well", sand="Meric"))   # 15.1 D50
    check_heap(ReposeConfig(preset="quick", particle_count=40))      # quick does not check


def test_flank_band_follows_the_preset():
    assert flank_band(ReposeConfig(preset="standard")) == (0.10, 0.90)
    assert flank_band(ReposeConfig(preset="quick")) == (0.25, 0.75)
    assert flank_band(ReposeConfig(preset="paper")) == (0.25, 0.75)


def test_warm_kernels_loads_each_kernel_once_per_law_and_effect_set():
    # in a fresh interpreter, so that no earlier test has loaded a kernel
    import subprocess
    import sys

    code = """
from dem import _codegen
from labkit.simulate import ReposeConfig
from labkit.simulate.runner import warm_kernels
a = ReposeConfig(preset="quick", friction=0.4)
b = ReposeConfig(preset="quick", friction=0.9)
c = ReposeConfig(preset="quick", effects={"rolling_resistance": {"mu_r": 0.1}})
warm_kernels([a, b]); n1 = len(_codegen._LOADED)
warm_kernels([c]); n2 = len(_codegen._LOADED)
warm_kernels([a, b, c]); n3 = len(_codegen._LOADED)
print(n1, n2, n3)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    # a and b share the plain Hertz kernel, rolling resistance is a second one, and a
    # second pass loads nothing new
    assert out == ["1", "2", "2"]
