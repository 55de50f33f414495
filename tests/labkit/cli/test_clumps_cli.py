"""`labkit clumps`: chart cells, outline folders, bad input."""

import json

import numpy as np
import pytest

from labkit.cli import main
from labkit.shape.measure import measure_outline
from labkit.shape.outlines import outline_record, write_outlines
from labkit.shape.synth import grain_outline_for


def shape_out(folder, bad=False):
    recs = []
    for k, (r, s) in enumerate([(0.3, 0.6), (0.6, 0.75)], start=1):
        recs.append(outline_record(measure_outline(grain_outline_for(r, s).outline,
                                                   sample="Sile", image="s.png", grain=k)))
    rec = outline_record(measure_outline(grain_outline_for(0.4, 0.7).outline, sample="Open",
                                         image="o.png", grain=1))
    if bad:
        rec["outline_mm"] = rec["outline_mm"][: len(rec["outline_mm"]) // 2]  # half a contour
    recs.append(rec)
    folder.mkdir(parents=True, exist_ok=True)
    write_outlines(folder / "outlines.json", recs)
    return folder


def test_chart_cell_writes_library_and_figures(tmp_path, capsys):
    out = tmp_path / "lib" / "cell.json"
    code = main(["clumps", "--roundness", "0.4", "--sphericity", "0.65", "--balls", "3",
                 "--out", str(out), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["library"] == str(out)
    (sample,) = doc["samples"]
    assert sample["templates"][0]["n_balls"] == 3
    assert len(doc["figures"]) == 2
    for f in doc["figures"]:
        assert (tmp_path / "lib" / f.split("/")[-1]).stat().st_size > 1000
    lib = json.loads(out.read_text())
    assert lib["format"] == "dem-clump-library"
    t = lib["libraries"][sample["sample"]]["templates"][0]
    assert len(t["disks"]) == 3 and t["source"]["roundness"] == pytest.approx(0.4)


def test_folder_with_one_bad_sample_writes_the_rest_and_exits_2(tmp_path, capsys):
    folder = shape_out(tmp_path / "shape", bad=True)
    code = main(["clumps", str(folder), "--balls", "2", "--templates", "0", "--no-figures",
                 "--out", str(tmp_path / "out")])
    assert code == 2
    err = capsys.readouterr().err
    assert "Open" in err and "not closed" in err
    lib = json.loads((tmp_path / "out" / "clumps.json").read_text())
    assert list(lib["libraries"]) == ["Sile"]
    assert len(lib["libraries"]["Sile"]["templates"]) == 2


def test_fidelity_target_and_dem_reads_the_file(tmp_path, capsys):
    dem = pytest.importorskip("dem")
    folder = shape_out(tmp_path / "shape")
    code = main(["clumps", str(folder / "outlines.json"), "--fidelity", "0.95", "--templates",
                 "1", "--no-figures", "--out", str(tmp_path / "c.json"), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    for s in doc["samples"]:
        for t in s["templates"]:
            assert t["iou"] >= 0.95
    loaded = dem.load_clump_library(tmp_path / "c.json")
    assert len(loaded) == 2 and np.all(loaded[0].disks[:, 2] > 0)


@pytest.mark.parametrize("argv, message", [
    (["--roundness", "0.95", "--sphericity", "0.5"], "outside the chart"),
    (["--roundness", "0.5"], "both --roundness and --sphericity"),
    ([], "either SHAPE_OUT_DIR"),
    (["--roundness", "0.5", "--sphericity", "0.7", "--balls", "0"], "--balls"),
])
def test_bad_requests_exit_2_and_write_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "x.json"
    assert main(["clumps", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
