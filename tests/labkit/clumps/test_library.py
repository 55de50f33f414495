"""Clump library JSON: round trip, validation, and the DEM reads it."""

import json
import math

import numpy as np
import pytest

from labkit.clumps.disks import normalise_disks
from labkit.clumps.library import make_template, read_library, validate_library, write_library
from labkit.errors import InputError


def templates():
    a, _, _ = normalise_disks([[0, 0, 1.0], [1.1, 0.2, 0.7]])
    b, _, _ = normalise_disks([[0, 0, 1.0], [0.9, 0, 1.0], [0.4, 0.8, 0.6]])
    return [make_template("two", a, weight=0.25, source={"roundness": 0.4, "sphericity": 0.6,
                                                         "image": "a.png", "grain": 3},
                          fidelity={"iou": 0.93, "n_balls": 2}),
            make_template("three", b, weight=0.75)]


def test_round_trip_keeps_disks_weights_volumes_and_metadata(tmp_path):
    lib = {"Sile": templates(), "Meric": templates()[:1]}
    path = write_library(tmp_path / "clumps.json", lib, generator={"seed": 3})
    got = read_library(path)
    assert list(got) == ["Sile", "Meric"]
    for a, b in zip(lib["Sile"], got["Sile"], strict=True):
        assert b.name == a.name
        np.testing.assert_allclose(b.disks, a.disks, rtol=0, atol=1e-12)
        assert b.weight == a.weight
        assert b.volume == pytest.approx(a.volume, rel=1e-12)
    assert got["Sile"][0].source["grain"] == 3
    assert got["Sile"][0].fidelity["iou"] == 0.93
    doc = json.loads(path.read_text())
    assert doc["normalisation"]["inertia"] == "sphere"
    # unit_volume_scale = volume^(-1/3): a template so scaled has volume 1
    t = doc["libraries"]["Sile"]["templates"][0]
    assert t["unit_volume_scale"] ** 3 * t["volume"] == pytest.approx(1.0)
    assert read_library(path, sample="Meric")[0].name == "two"


def test_one_disk_volume_is_a_sphere_of_unit_disk_area(tmp_path):
    r = 1 / math.sqrt(math.pi)
    t = make_template("disc", [[0, 0, r]])
    assert t.volume == pytest.approx(4 / 3 * math.pi * r**3, rel=1e-3)
    d = make_template("disc", [[0, 0, r]], inertia="disk")
    assert d.volume == pytest.approx(1.0, rel=1e-9)


def test_dem_loads_what_labkit_writes(tmp_path):
    dem = pytest.importorskip("dem")
    path = write_library(tmp_path / "clumps.json", {"Sile": templates()})
    loaded = dem.load_clump_library(path, sample="Sile")
    assert [t.name for t in loaded] == ["two", "three"]
    np.testing.assert_allclose(loaded[1].disks, templates()[1].disks, atol=1e-12)


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d.update(version=2), "version"),
    (lambda d: d["libraries"]["S"]["templates"][0].update(disks=[[0, 0, -1]]), "disks"),
    (lambda d: d["libraries"]["S"]["templates"][0].update(disks=[[0, 0, 1.0]]), "disks"),
    (lambda d: d["libraries"]["S"]["templates"][0].update(weight=-1), "weight"),
    (lambda d: d["libraries"]["S"].update(templates=[]), "templates"),
])
def test_bad_documents_name_the_field(tmp_path, edit, field):
    path = write_library(tmp_path / "c.json", {"S": templates()})
    doc = json.loads(path.read_text())
    edit(doc)
    with pytest.raises(InputError, match=field):
        validate_library(doc, file="c.json")


def test_missing_sample_and_unreadable_file(tmp_path):
    path = write_library(tmp_path / "c.json", {"S": templates()})
    with pytest.raises(InputError, match="no sample 'X'"):
        read_library(path, sample="X")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(InputError, match="cannot read"):
        read_library(tmp_path / "bad.json")
