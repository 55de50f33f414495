"""labkit validate / diagnose / synth through the CLI, with the analytic toy model of
tests/labkit/validation/validation_toy.py in place of the DEM (the DEM path is tested in
tests/labkit/validation/test_hidden_dem.py)."""

import itertools
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from validation_toy import toy_predict  # noqa: E402

from labkit.cli import main  # noqa: E402

MODEL = """seeds = [1, 2]

[setup]
friction = 0.5

[conditions.columns]
balls_per_clump = "balls_per_clump"
d50_mm = "d50_mm"
drop_height_mm = "drop_height_mm"

[[calibrate]]
name = "friction"
start = 0.5
step = 0.05
lower = 0.05
upper = 2.0

[[candidates]]
name = "rolling_resistance"
param = "effects.rolling_resistance.mu_r"
probe = 0.05
lower = 0.0
upper = 1.0

[[candidates]]
name = "cohesion"
param = "effects.cohesion.gamma"
probe = 0.2
lower = 0.0
upper = 5.0
"""

TRUTH = """seeds = [1, 2]

[setup]
friction = 0.7

[effects.rolling_resistance]
mu_r = 0.1

[conditions.columns]
balls_per_clump = "balls_per_clump"
d50_mm = "d50_mm"
drop_height_mm = "drop_height_mm"
"""


@pytest.fixture
def files(tmp_path, monkeypatch):
    import labkit.cli.synth as synth_cli
    import labkit.cli.validate as validate_cli

    monkeypatch.setattr(validate_cli, "make_predictor", lambda args: toy_predict)
    monkeypatch.setattr(synth_cli, "make_predictor", lambda args: toy_predict)
    rows = [{"balls_per_clump": b, "d50_mm": d, "drop_height_mm": h}
            for b, d, h in itertools.product([1, 4], [0.3, 1.2], [100, 200])]
    (tmp_path / "design.csv").write_text(pd.DataFrame(rows).to_csv(index=False))
    (tmp_path / "model.toml").write_text(MODEL)
    (tmp_path / "truth.toml").write_text(TRUTH)
    return tmp_path


def test_synth_validate_with_effect_and_history(files, capsys):
    d = files
    assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                 str(d / "design.csv"), "--noise", "0.5", "--out", str(d / "meas.csv")]) == 0
    meas = pd.read_csv(d / "meas.csv")
    assert "repose_deg" in meas and "mu_r" not in " ".join(meas.columns)
    out = d / "out"
    capsys.readouterr()
    assert main(["validate", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["diagnosis"]["verdict"] == "effect"
    assert doc["diagnosis"]["best"] == "rolling_resistance"
    rmse0 = doc["summary"]["rmse_deg"]
    assert main(["validate", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--with", "rolling_resistance", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["label"] for s in doc["steps"]] == ["base", "+rolling_resistance"]
    assert doc["summary"]["rmse_deg"] < rmse0
    assert doc["summary"]["rmse_deg"] <= 0.75
    for name in ("report.html", "parity.png", "residuals.png", "rmse_by_step.png",
                 "predictions.csv", "history.json", "model_used.toml"):
        assert (out / name).stat().st_size > 0, name
    # the written model file runs as it is ("or the model file"): same step, not a new base
    capsys.readouterr()
    assert main(["validate", str(d / "meas.csv"), "--model", str(out / "model_used.toml"),
                 "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["label"] for s in doc["steps"]] == ["base", "+rolling_resistance"]
    assert doc["summary"]["rmse_deg"] <= 0.75
    assert main(["diagnose", str(d / "meas.csv"), "--model", str(out / "model_used.toml"),
                 "--out", str(d / "diag")]) == 0
    text = capsys.readouterr().out
    assert "cohesion" in text
    assert (d / "diag" / "diagnosis.csv").is_file()
    # a validation in the same folder writes its own diagnosis beside diagnose's
    before = (d / "diag" / "diagnosis.json").read_bytes()
    assert main(["validate", str(d / "meas.csv"), "--model", str(out / "model_used.toml"),
                 "--out", str(d / "diag")]) == 0
    assert (d / "diag" / "diagnosis.json").read_bytes() == before
    assert (d / "diag" / "validation_diagnosis.json").stat().st_size > 0


def test_bad_input_exit_codes(files, capsys):
    d = files
    (d / "bad.csv").write_text("balls_per_clump,repose_deg\n1,120\n")
    assert main(["validate", str(d / "bad.csv"), "--model", str(d / "model.toml"),
                 "--out", str(d / "o")]) == 2
    assert "repose_deg" in capsys.readouterr().err
    assert main(["validate", str(d / "design.csv"), "--model", str(d / "nope.toml"),
                 "--out", str(d / "o")]) == 2
    (d / "ok.csv").write_text("balls_per_clump,d50_mm,drop_height_mm,repose_deg\n"
                              "1,0.3,100,30\n4,1.2,200,32\n")
    capsys.readouterr()
    assert main(["validate", str(d / "ok.csv"), "--model", str(d / "model.toml"),
                 "--out", str(d / "o"), "--with", "no_such_effect"]) == 2
    assert "no_such_effect" in capsys.readouterr().err


def test_seeds_mean_a_count_as_in_dem_repose_or_a_list():
    from labkit.cli.validate import _seeds
    from labkit.errors import InputError

    assert _seeds("3") == [0, 1, 2]          # labkit dem repose --seeds 3: seeds 0, 1, 2
    assert _seeds("1,2,5") == [1, 2, 5]
    assert _seeds("7,") == [7]               # one given seed
    for bad in ("0", "a,b", "-1,2"):
        with pytest.raises(InputError, match="--seeds"):
            _seeds(bad)


def test_diagnose_proposes_the_next_tests_on_a_confounded_design(files, capsys):
    # shape and size move together (1 ball with 0.3 mm, 4 balls with 1.2 mm): rolling
    # resistance and cohesion cannot be told apart, so diagnose proposes where to measure
    d = files
    rows = [{"balls_per_clump": b, "d50_mm": s, "drop_height_mm": 100}
            for b, s in [(1, 0.3), (4, 1.2)] * 4]
    (d / "conf.csv").write_text(pd.DataFrame(rows).to_csv(index=False))
    assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                 str(d / "conf.csv"), "--noise", "0.5", "--out", str(d / "m.csv")]) == 0
    capsys.readouterr()
    assert main(["diagnose", str(d / "m.csv"), "--model", str(d / "model.toml"),
                 "--next-tests", "2", "--out", str(d / "dg")]) == 0
    text = capsys.readouterr().out
    assert "next tests to run" in text
    nt = pd.read_csv(d / "dg" / "next_tests.csv")
    assert set(zip(nt["balls_per_clump"], nt["d50_mm"], strict=True)) == {(1, 1.2), (4, 0.3)}
    assert (nt["gain"] > 4).all()
    assert main(["diagnose", str(d / "m.csv"), "--model", str(d / "model.toml"),
                 "--next-tests", "-1", "--out", str(d / "dg")]) == 2


def test_diagnose_then_validate_with_take_one_path(files, capsys):
    # diagnose records the base step (with every candidate's fitted strength); validate
    # --with in the same folder starts the effect there and appends its step; the written
    # model shows the fitted strength under [effects], not the probe (0.05)
    import tomllib

    d = files
    assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                 str(d / "design.csv"), "--noise", "0.5", "--out", str(d / "meas.csv")]) == 0
    out = d / "one"
    assert main(["diagnose", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--out", str(out)]) == 0
    hist = json.loads((out / "history.json").read_text())["steps"]
    assert [s["label"] for s in hist] == ["base"]
    diagnosed = hist[0]["strengths"]["rolling_resistance"]
    assert 0.03 < diagnosed < 0.2          # truth 0.1; the linear estimate
    capsys.readouterr()
    assert main(["validate", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--with", "rolling_resistance", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["label"] for s in doc["steps"]] == ["base", "+rolling_resistance"]
    fitted = doc["summary"]["parameters"]["effects.rolling_resistance.mu_r"]
    assert fitted == pytest.approx(0.1, rel=0.3)
    used = tomllib.loads((out / "model_used.toml").read_text())
    assert used["effects"]["rolling_resistance"]["mu_r"] == pytest.approx(fitted)


def test_max_iter_default_is_the_library_s_and_the_benchmark_s():
    # the CLI keeps the literal (importing the workflow costs 1.3 s at start-up); the
    # randomized benchmark's defaults are the same MAX_ITER, so it scores the users' path
    import inspect

    from labkit.cli import build_parser
    from labkit.validation.randomized import run_randomized
    from labkit.validation.workflow import MAX_ITER

    parser = build_parser()
    for cmd in ("validate", "diagnose"):
        args = parser.parse_args([cmd, "--model", "m.toml", "t.csv"])
        assert args.max_iter == MAX_ITER == 6
    sig = inspect.signature(run_randomized)
    assert sig.parameters["base_iter"].default == sig.parameters["after_iter"].default == MAX_ITER


def test_validate_compare_ranks_refits_and_says_when_the_tests_cannot_tell(files, capsys):
    # truth: rolling resistance 0.1 at friction 0.7. On the confounded design (1 ball with
    # 0.3 mm, 4 balls with 1.2 mm) cohesion (2 gamma / d50) fits the same two row groups
    # as rolling resistance (9 mu_r / (mu_r + 0.15) / bpc): a tie, with the two unmeasured
    # combinations proposed; on the full design rolling resistance wins outright
    d = files
    rows = [{"balls_per_clump": b, "d50_mm": s, "drop_height_mm": 100}
            for b, s in [(1, 0.3), (4, 1.2)] * 4]
    (d / "conf.csv").write_text(pd.DataFrame(rows).to_csv(index=False))
    for design, meas in (("conf.csv", "mc.csv"), ("design.csv", "mf.csv")):
        assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                     str(d / design), "--noise", "0.5", "--out", str(d / meas)]) == 0
    capsys.readouterr()
    assert main(["validate", str(d / "mc.csv"), "--model", str(d / "model.toml"),
                 "--compare", "rolling_resistance,cohesion", "--next-tests", "2",
                 "--out", str(d / "cc")]) == 0
    text = capsys.readouterr().out
    assert "do not tell them apart" in text and "next tests to run" in text
    cmp_ = pd.read_csv(d / "cc" / "compare.csv")
    assert set(cmp_["effect"]) == {"rolling_resistance", "cohesion"}
    assert cmp_["tied_with_best"].all() and (cmp_["delta_bic"] < 2.0).all()
    nt = pd.read_csv(d / "cc" / "next_tests.csv")
    assert set(zip(nt["balls_per_clump"], nt["d50_mm"], strict=True)) == {(1, 1.2), (4, 0.3)}
    assert (nt["gain"] > 4).all()
    assert not (d / "cc" / "history.json").exists()      # a comparison is not a step
    assert main(["validate", str(d / "mf.csv"), "--model", str(d / "model.toml"),
                 "--compare", "rolling_resistance", "--compare", "cohesion",
                 "--out", str(d / "cf"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["best"] == "rolling_resistance" and doc["tied"] == ["rolling_resistance"]
    second = doc["alternatives"][1]
    assert second["effect"] == "cohesion" and second["delta_bic"] > 10
    fitted = doc["alternatives"][0]["strength"]
    assert fitted.startswith("effects.rolling_resistance.mu_r = ")
    assert float(fitted.split("= ")[1].split(" ")[0]) == pytest.approx(0.1, rel=0.3)
    assert main(["validate", str(d / "mf.csv"), "--model", str(d / "model.toml"),
                 "--compare", "rolling_resistance", "--out", str(d / "c1")]) == 2
    assert main(["validate", str(d / "mf.csv"), "--model", str(d / "model.toml"),
                 "--compare", "rolling_resistance,no_such", "--out", str(d / "c1")]) == 2
    assert main(["validate", str(d / "mf.csv"), "--model", str(d / "model.toml"),
                 "--with", "cohesion", "--compare", "rolling_resistance,cohesion",
                 "--out", str(d / "c1")]) == 2
    assert "already switched on" in capsys.readouterr().err


def test_validate_compare_restarts_each_refit_from_the_model_files_starts(files, capsys,
                                                                          monkeypatch):
    # after a base step the history holds friction's fitted value (friction alone absorbs
    # the rolling resistance: about 1.08 against the file's start 0.5): each alternative
    # starts there, and its second start (restart) is the file's 0.5 and the effect's
    # probe, not the warm values again
    import labkit.validation.compare as compare_mod

    d = files
    assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                 str(d / "design.csv"), "--noise", "0.5", "--out", str(d / "m.csv")]) == 0
    assert main(["validate", str(d / "m.csv"), "--model", str(d / "model.toml"),
                 "--no-diagnose", "--out", str(d / "o")]) == 0
    steps = json.loads((d / "o" / "history.json").read_text())["steps"]
    warm = steps[-1]["start_values"]["friction"]
    seen = {}
    real = compare_mod.validate

    def spy(predict, model, table, **kw):
        name = model.added[-1]
        seen[name] = (model.start_values(), kw["restart"])
        return real(predict, model, table, **kw)

    monkeypatch.setattr(compare_mod, "validate", spy)
    capsys.readouterr()
    assert main(["validate", str(d / "m.csv"), "--model", str(d / "model.toml"),
                 "--compare", "rolling_resistance,cohesion", "--out", str(d / "o")]) == 0
    assert set(seen) == {"rolling_resistance", "cohesion"}
    for name, probe in (("rolling_resistance", 0.05), ("cohesion", 0.2)):
        start, restart = seen[name]
        assert restart["friction"] == 0.5                    # the file's start
        assert start["friction"] == warm and warm > 0.9
        assert list(restart.values())[-1] == probe
