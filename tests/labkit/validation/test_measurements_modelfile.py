import math

import pandas as pd
import pytest

from labkit.errors import InputError
from labkit.validation.measurements import MeasurementTable, read_measurements
from labkit.validation.modelfile import ModelFile, read_model, to_toml, write_model


def test_defaults_and_covariates(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("sand,drop_height_mm,repose_deg,repose_sd_deg\nSile,200,31.0,\n"
                 "Meric,150,36.0,0.8\n")
    t = read_measurements(p)
    assert t.sigma.tolist() == [0.5, 0.8]       # stated repeatability where missing
    assert t.ids == ["row1", "row2"]
    assert t.covariates == ["sand", "drop_height_mm"]
    t2 = read_measurements(p, repeatability_deg=1.0)
    assert t2.sigma.tolist() == [1.0, 0.8]


@pytest.mark.parametrize("body, row, field", [
    ("sand,repose_deg\nSile,95\n", 1, "repose_deg"),
    ("sand,repose_deg\nSile,abc\n", 1, "repose_deg"),
    ("sand,repose_deg,repose_sd_deg\nSile,30,-1\n", 1, "repose_sd_deg"),
    ("sand,sample_mass_g,repose_deg\nSile,0,30\n", 1, "sample_mass_g"),
    ("sand,repose_deg\nSile,30\n,31\n", 2, "sand"),
    ("test_id,repose_deg\na,30\na,31\n", 2, "test_id"),
])
def test_bad_rows_name_row_and_column(tmp_path, body, row, field):
    p = tmp_path / "m.csv"
    p.write_text(body)
    with pytest.raises(InputError) as exc:
        read_measurements(p)
    assert exc.value.row == row and exc.value.field == field
    assert str(p) in str(exc.value)


def test_missing_angle_column():
    with pytest.raises(InputError, match="repose_deg"):
        MeasurementTable.from_frame(pd.DataFrame({"sand": ["Sile"]}))


MODEL = {
    "seeds": [3, 4],
    "setup": {"preset": "quick", "friction": 0.5, "contact": {"restitution": 0.3}},
    "effects": {"cohesion": {"surface_energy": 0.01}},
    "conditions": {"columns": {"sand": "sand"},
                   "lookup": {"base_material": {"glass": {"base_friction": 0.2}}}},
    "calibrate": [{"name": "friction", "per": "sand", "start": 0.5, "step": 0.05,
                   "lower": 0.05, "upper": 1.5}],
    "candidates": [{"name": "rolling_resistance", "param": "effects.rolling_resistance.mu_r",
                    "probe": 0.05, "lower": 0.0, "upper": 0.5,
                    "separate_by": ["balls_per_clump"]},
                   {"name": "base_friction", "param": "base_friction", "off": "friction",
                    "probe": 0.2, "per": "base_material"}],
}


def test_dict_and_toml_round_trip(tmp_path):
    m = ModelFile.from_dict(MODEL)
    assert ModelFile.from_dict(m.to_dict()) == m
    p = write_model(m, tmp_path / "m.toml")
    m2 = read_model(p)
    assert m2.to_dict() == m.to_dict()
    assert m.fixed_config()["contact.restitution"] == 0.3
    assert m.fixed_config()["effects.cohesion.surface_energy"] == 0.01
    assert m.row_config({"sand": "Sile", "base_material": "glass"}) == {
        "sand": "Sile", "base_friction": 0.2}


def test_unknown_label_in_lookup_is_input_error():
    m = ModelFile.from_dict(MODEL)
    with pytest.raises(InputError, match="steel"):
        m.row_config({"base_material": "steel"})


def test_with_effect_moves_candidate_to_calibrated():
    m = ModelFile.from_dict(MODEL).with_effect("rolling_resistance", start=0.12)
    assert m.effects["rolling_resistance"] == {"mu_r": 0.12}
    p = m.calibrate[-1]
    assert (p.name, p.start, p.lower, p.upper) == ("effects.rolling_resistance.mu_r", 0.12,
                                                   0.0, 0.5)
    assert p.step == pytest.approx(0.025)         # half the probe-off distance
    assert [c.name for c in m.candidates] == ["base_friction"]
    assert m.added == ("rolling_resistance",)
    # a start outside the bounds is clipped to them
    assert ModelFile.from_dict(MODEL).with_effect("rolling_resistance", 9).calibrate[-1] \
        .start == 0.5
    # per-label starts stay per label
    mb = ModelFile.from_dict(MODEL).with_effect("base_friction", {"glass": 0.1, "pvc": 0.3})
    assert mb.calibrate[-1].start == {"glass": 0.1, "pvc": 0.3}
    assert mb.calibrate[-1].start_for("pvc") == 0.3
    assert mb.calibrate[-1].start_for("steel") == pytest.approx(0.2)


@pytest.mark.parametrize("patch, field", [
    ({"seeds": [-1]}, "seeds"),
    ({"calibrate": [{"name": "friction"}]}, "calibrate[0].start"),
    ({"calibrate": [{"name": "friction", "start": 2.0, "upper": 1.0}]}, "calibrate[0].start"),
    ({"candidates": [{"name": "x", "param": "y", "probe": 0.0}]}, "candidates[0].probe"),
    ({"bogus": 1}, "model.bogus"),
])
def test_bad_model_names_the_key(patch, field):
    with pytest.raises(InputError) as exc:
        ModelFile.from_dict({**MODEL, **patch}, source="m.toml")
    assert exc.value.field == field


def test_bad_toml_is_input_error(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text("seeds = [1,\n")
    with pytest.raises(InputError, match="TOML"):
        read_model(p)


def test_toml_writer_handles_infinite_and_quotes():
    text = to_toml({"a": math.inf, "b": 'say "x"'})
    assert "a = inf" in text and 'b = "say \\"x\\""' in text
