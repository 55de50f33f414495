import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from labkit.cli import main

SAMPLES = Path(__file__).resolve().parents[3] / "samples" / "piles"


def test_samples_measured_against_truth(tmp_path, capsys):
    code = main(["repose", str(SAMPLES), "--manifest", str(SAMPLES / "manifest.csv"),
                 "--out", str(tmp_path), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["failures"] == []
    df = pd.read_csv(tmp_path / "repose.csv")
    truth = pd.read_csv(SAMPLES / "truth.csv").set_index("image")
    assert {"image", "left_deg", "right_deg", "mean_deg", "height_mm", "base_width_mm",
            "sand", "grading", "left_se_deg", "left_right_diff_deg",
            "cross_check_deg"} <= set(df.columns)
    assert len(df) == len(truth) == 5
    for _, row in df.iterrows():
        t = truth.loc[row["image"]]
        assert abs(row["left_deg"] - t["left_deg"]) <= 0.8
        assert abs(row["right_deg"] - t["right_deg"]) <= 0.8
        assert abs(row["mean_deg"] - t["mean_deg"]) <= 0.8
        assert row["height_mm"] == pytest.approx(t["height_mm"], abs=1.5)
        assert (tmp_path / row["annotated"]).is_file()
    # sand and grading come from the manifest: the Table 5.1 form
    assert set(zip(df["sand"], df["grading"], strict=True)) >= {("Sile", "uniform"),
                                                                 ("Silivri", "well")}


def test_bad_photos_reported_others_measured(tmp_path, capsys):
    d = tmp_path / "mixed"
    d.mkdir()
    shutil.copy(SAMPLES / "sile_uniform.jpg", d)
    for f in (SAMPLES / "bad").glob("*.jpg"):
        shutil.copy(f, d)
    code = main(["repose", str(d), "--out", str(tmp_path / "out"), "--no-figures"])
    captured = capsys.readouterr()
    assert code == 2
    assert "two_piles.jpg: two piles" in captured.err
    assert "dark.jpg: image too dark" in captured.err
    df = pd.read_csv(tmp_path / "out" / "repose.csv")
    assert df["image"].tolist() == ["sile_uniform.jpg"]
    assert df["height_mm"].isna().all()  # no manifest, no scale: mm left empty
    fails = pd.read_csv(tmp_path / "out" / "repose_failures.csv")
    assert len(fails) == 2


def test_bad_band_is_usage_error(tmp_path, capsys):
    code = main(["repose", str(SAMPLES), "--band", "0.8", "0.3", "--out", str(tmp_path)])
    assert code == 2
    assert "--band" in capsys.readouterr().err


def test_band_option_reaches_the_fit(tmp_path, capsys):
    code = main(["repose", str(SAMPLES / "sile_uniform.jpg"), "--band", "0.4", "0.6",
                 "--out", str(tmp_path), "--no-figures", "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    row = doc["results"][0]
    assert (row["band_lo"], row["band_hi"]) == (0.4, 0.6)
    truth = pd.read_csv(SAMPLES / "truth.csv").set_index("image").loc["sile_uniform.jpg"]
    # a narrower band: fewer points, still on the straight part of the flanks
    assert abs(row["mean_deg"] - truth["mean_deg"]) <= 0.8


def test_sand_colour_options_reach_the_segmentation(tmp_path, capsys):
    # a blue hue band: the (yellow-brown) sand of the sample is no longer sand
    code = main(["repose", str(SAMPLES / "sile_uniform.jpg"), "--sand-hue", "200", "260",
                 "--out", str(tmp_path), "--no-figures"])
    assert code == 2
    assert "no pile found" in capsys.readouterr().err and "hue 200-260" in \
        (tmp_path / "repose_failures.csv").read_text()
    code = main(["repose", str(SAMPLES), "--min-saturation", "1.5", "--out", str(tmp_path)])
    assert code == 2
    assert "--min-saturation" in capsys.readouterr().err
