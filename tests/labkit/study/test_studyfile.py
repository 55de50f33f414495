import tomllib
from pathlib import Path

import pytest

from labkit.errors import InputError
from labkit.study import ModelSpec, Study, load_study

TOML = """
[study]
name = "two sands"
seed = 7
preset = "paper"
reference = "ref"

[measurements]
file = "lab.csv"
repeatability_deg = 0.75

[model]
calibrate = "friction"
per = "global"
bounds = [0.2, 0.9]
balls_per_clump = 6
templates = 3
effects = ["rolling_resistance"]

[[sand]]
name = "Sile"
sieve_sheet = "sheets/sieve.csv"
sieve_samples = { uniform = "Sile uniform", well = "Sile well" }
gs_sheet = "sheets/pyc.csv"
grain_photos = { "No.16-No.40" = "grains/Sile/16-40" }
px_per_mm = 50.0
pile_photos = "piles/Sile"

[[sand]]
name = "Crushed"
gs_sheet = "sheets/pyc.csv"
gs_sample = "Crushed stone"
"""


def test_study_file_round_trips_and_resolves_paths(tmp_path):
    (tmp_path / "study.toml").write_text(TOML)
    s = load_study(tmp_path)
    assert s.name == "two sands" and s.seed == 7 and s.preset == "paper"
    assert s.measurements == tmp_path.resolve() / "lab.csv"
    assert s.repeatability_deg == 0.75
    assert s.model.per == "global" and s.model.bounds == (0.2, 0.9)
    assert s.model.balls_per_clump == 6 and s.model.effects == ("rolling_resistance",)
    sile = s.sand("Sile")
    assert sile.grain_photos == {"No.16-No.40": tmp_path.resolve() / "grains/Sile/16-40"}
    assert sile.sieve_samples["well"] == "Sile well"
    # gs_sample defaults to the sand's name when a sheet is given
    assert sile.gs_sample == "Sile"
    assert s.sand("Crushed").gs_sample == "Crushed stone"
    # from_dict(to_dict()) gives the same study (the GrainLearning habit)
    again = Study.from_dict(s.to_dict(), root=s.root)
    assert again == s
    # and to_dict is TOML-shaped: relative paths
    assert s.to_dict()["sand"][0]["sieve_sheet"] == "sheets/sieve.csv"


def test_model_defaults_are_the_thesis_choices():
    m = ModelSpec.from_dict({}, Path("."))
    assert m.calibrate == "friction" and m.per == "sand"
    assert m.balls_per_clump == 4  # thesis sec. 7.2: 4-ball clumps
    assert m.max_effects == 1      # the loop adds one effect unless told more
    assert ModelSpec.from_dict({"max_effects": 0}, Path(".")).max_effects == 0


@pytest.mark.parametrize("patch, field", [
    ({"study": {"preset": "fast"}}, "preset"),
    ({"model": {"per": "each"}}, "per"),
    ({"model": {"bounds": [0.9, 0.2]}}, "bounds"),
    ({"model": {"balls_per_clump": 2.5}}, "balls_per_clump"),
    ({"model": {"colour": "red"}}, "colour"),
    ({"model": {"max_effects": -1}}, "max_effects"),
    ({"study": {"preset": "standard "}}, "preset"),
    ({"measurements": {"repeatability_deg": "half"}}, "repeatability_deg"),
])
def test_bad_values_name_the_field(tmp_path, patch, field):
    d = tomllib.loads(TOML)
    for table, kv in patch.items():
        d[table].update(kv)
    with pytest.raises(InputError) as e:
        Study.from_dict(d, root=tmp_path, file=tmp_path / "study.toml")
    assert e.value.field == field
    assert "study.toml" in str(e.value)


def test_bad_sands(tmp_path):
    d = tomllib.loads(TOML)
    d["sand"][1]["name"] = "Sile"
    with pytest.raises(InputError, match="listed twice"):
        Study.from_dict(d, root=tmp_path)
    d = tomllib.loads(TOML)
    d["sand"][0]["sieve_samples"] = {"gap": "x"}
    with pytest.raises(InputError, match="unknown grading 'gap'"):
        Study.from_dict(d, root=tmp_path)
    with pytest.raises(InputError, match="at least one"):
        Study.from_dict({"study": {}}, root=tmp_path)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(InputError, match="no study file"):
        load_study(tmp_path)
    (tmp_path / "study.toml").write_text("[study\nname=1")
    with pytest.raises(InputError, match="not valid TOML"):
        load_study(tmp_path)
