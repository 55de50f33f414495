"""`labkit repose` on a folder of a grey-sand photo and a yellow-sand photo: the default
(auto) segmentation measures both, naming the method in repose.csv; asking for the
colour segmentation (or giving a hue band) keeps the colour-only behaviour."""

import importlib.util
import json
from pathlib import Path

import cv2
import pandas as pd

from labkit.cli import main
from labkit.repose.synth import pile_photo

_spec = importlib.util.spec_from_file_location(
    "qa_photos", Path(__file__).resolve().parents[1] / "repose" / "test_qa_photos.py")
qa = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(qa)


def test_grey_sand_folder_auto_and_colour(tmp_path, capsys):
    photos = tmp_path / "photos"
    photos.mkdir()
    grey = qa.render(33.0, 29.0, seed=5, **qa.GREY)
    cv2.imwrite(str(photos / "grey.png"), grey[..., ::-1])
    yellow, truth = pile_photo(31.0, 31.0, seed=3, size=(800, 540))
    cv2.imwrite(str(photos / "yellow.png"), yellow[..., ::-1])
    code = main(["repose", str(photos), "--out", str(tmp_path / "a"), "--no-figures",
                 "--json"])
    assert code == 0
    rows = {Path(r["image"]).name: r for r in json.loads(capsys.readouterr().out)["results"]}
    # grey: drawn at 33 / 29 deg (mean 31); yellow: the generator's 31 / 31 deg
    assert abs(rows["grey.png"]["mean_deg"] - 31.0) <= 0.8
    assert abs(rows["yellow.png"]["mean_deg"] - truth["mean_deg"]) <= 0.8
    table = pd.read_csv(tmp_path / "a" / "repose.csv", keep_default_na=False).set_index(
        "image")
    assert table.loc["yellow.png", "segmentation"] == "colour"
    assert table.loc["grey.png", "segmentation"] not in ("colour", "")
    assert "without colour" in table.loc["grey.png", "warnings"]
    # colour only: the grey photo fails with the colour message, the yellow one is measured
    code = main(["repose", str(photos), "--segmentation", "colour", "--out",
                 str(tmp_path / "b"), "--no-figures"])
    assert code == 2
    assert "grey.png: no pile found: nothing sand-coloured" in capsys.readouterr().err
