"""From an outline file (as `labkit shape` writes it) to per-sample templates."""

import json

import numpy as np
import pytest

from labkit.clumps.build import build_chart_cell, build_from_outlines, select_representatives
from labkit.errors import InputError
from labkit.shape.measure import measure_outline
from labkit.shape.outlines import outline_record, write_outlines
from labkit.shape.synth import grain_outline_for


def write_sample_file(path, bad_grain=False):
    recs = []
    for k, (r, s) in enumerate([(0.3, 0.6), (0.32, 0.62), (0.7, 0.8)], start=1):
        m = measure_outline(grain_outline_for(r, s).outline, sample="good", image="a.png",
                            grain=k)
        recs.append(outline_record(m))
    m = measure_outline(grain_outline_for(0.5, 0.7).outline, sample="bad", image="b.png",
                        grain=1)
    rec = outline_record(m)
    if bad_grain:
        xy = np.array(rec["outline_mm"])
        xy[[10, 40]] = xy[[40, 10]]  # swapping two vertices makes edges cross
        rec["outline_mm"] = xy.tolist()
    recs.append(rec)
    write_outlines(path, recs)
    return path


def test_representatives_cover_the_groups_and_weights_sum_to_one():
    r = [0.2, 0.22, 0.21, 0.8, 0.79, 0.81, 0.5]
    s = [0.5, 0.52, 0.51, 0.9, 0.88, 0.9, 0.7]
    picks = select_representatives(r, s, 3, seed=0)
    assert sum(w for _, w in picks) == pytest.approx(1.0)
    assert sorted(round(w * 7) for _, w in picks) == [1, 3, 3]
    assert select_representatives(r, s, 0) == [(i, 1 / 7) for i in range(7)]


def test_bad_grain_fails_only_its_sample(tmp_path):
    path = write_sample_file(tmp_path / "outlines.json", bad_grain=True)
    results, failures = build_from_outlines(tmp_path, n_balls=2, templates=2, curve_ns=())
    assert [r.sample for r in results] == ["good"]
    assert len(failures) == 1 and "'bad'" in failures[0] and "self-intersecting" in failures[0]
    good = results[0]
    assert good.n_grains == 3
    assert len(good.templates) == 2
    assert sum(t.weight for t in good.templates) == pytest.approx(1.0)
    for t in good.templates:
        assert t.n_balls == 2
        assert 0.8 < t.fidelity["iou"] <= 1.0
        assert t.source["image"] == "a.png"
    assert str(path) in good.meta["source_file"]


def test_missing_outline_file(tmp_path):
    with pytest.raises(InputError, match="outlines.json"):
        build_from_outlines(tmp_path, n_balls=2)


def test_chart_cell_clump_has_the_cell_as_source_and_a_fidelity_curve():
    res = build_chart_cell(0.5, 0.7, n_balls=4, curve_ns=(1, 2, 4))
    t = res.templates[0]
    assert t.source["roundness"] == pytest.approx(0.5)
    assert t.source["sphericity"] == pytest.approx(0.7)
    assert [c["n_balls"] for c in t.fidelity["curve"]] == [1, 2, 4]
    # one disk of a grain with S = 0.7 is the inscribed disk moved onto the outline: S ~ 1
    assert t.fidelity["curve"][0]["sphericity"] > 0.95
    assert abs(t.fidelity["sphericity"] - 0.7) < 0.1
    with pytest.raises(InputError, match="outside the chart"):
        build_chart_cell(0.5, 0.95, n_balls=4)


def test_outline_file_round_trips_through_json(tmp_path):
    path = write_sample_file(tmp_path / "outlines.json")
    doc = json.loads(path.read_text())
    assert {g["sample"] for g in doc["grains"]} == {"good", "bad"}


def test_grain_few_pixels_across_is_too_small_for_many_disks():
    from labkit.clumps.build import GrainInput, build_sample

    g = grain_outline_for(0.3, 0.6)
    area = abs(0.5 * np.sum(g.outline[:, 0] * np.roll(g.outline[:, 1], -1)
                            - np.roll(g.outline[:, 0], -1) * g.outline[:, 1]))
    req = np.sqrt(area / np.pi)
    # 4 px of equivalent radius (a grain of 50 px^2): every disk must cover a photo pixel
    # not covered yet, 1/(pi 4^2) = 2 % of the grain, and be at least 1 px = r_eq / 4
    tiny = GrainInput(g.outline, 0.3, 0.6, image="t.png", grain=1, px_per_mm=4.0 / req)
    with pytest.raises(InputError, match="too small for 16 disks"):
        build_sample("tiny", [tiny], n_balls=16, curve_ns=())
    # the same outline photographed at 100 px of equivalent radius takes 16
    sharp = GrainInput(g.outline, 0.3, 0.6, image="t.png", grain=1, px_per_mm=100.0 / req)
    assert build_sample("sharp", [sharp], n_balls=16, curve_ns=()).templates[0].n_balls == 16


def test_unreadable_shape_values_do_not_break_the_selection():
    picks = select_representatives([0.2, np.nan, 0.8, 0.81], [0.5, 0.6, np.nan, 0.9], 2)
    assert sum(w for _, w in picks) == pytest.approx(1.0)
