"""QA: very elongated grains (S = 0.3, the chart's lowest row). The least-squares refinement
used to pull a 2-disk clump of such a grain apart into two separate disks (one per end),
so the library build failed with "clump silhouette measured as 2 grains" for every chart
cell of S = 0.3."""

import numpy as np
import pytest

from labkit.clumps.build import build_chart_cell
from labkit.clumps.generate import ClumpPacker


def _stadium(a, b, n=400):
    """Stadium of half-length a and half-width b (x right, y up), CCW, n points evenly
    spaced along it: two half circles of radius b centred at (+-(a - b), 0) joined by
    straight sides. S = b / a (inscribed radius b, enclosing radius a), R = 1."""
    c = a - b
    arc, side = np.pi * b, 2 * c
    s = np.linspace(0.0, 2 * (arc + side), n, endpoint=False)
    pts = []
    for u in s:
        if u < arc:  # right end, from (c, -b) to (c, b)
            t = -np.pi / 2 + u / b
            pts.append((c + b * np.cos(t), b * np.sin(t)))
        elif u < arc + side:  # top side, right to left
            pts.append((c - (u - arc), b))
        elif u < 2 * arc + side:  # left end, from (-c, b) to (-c, -b)
            t = np.pi / 2 + (u - arc - side) / b
            pts.append((-c + b * np.cos(t), b * np.sin(t)))
        else:  # bottom side, left to right
            pts.append((-c + (u - 2 * arc - side), -b))
    return np.array(pts)


def _connected(disks, min_overlap):
    """True when the disks form one body, each link overlapping by >= min_overlap x the
    smaller radius (the generator's documented rule)."""
    d = np.asarray(disks)
    n = len(d)
    seen, todo = {0}, [0]
    while todo:
        i = todo.pop()
        for j in range(n):
            if j in seen:
                continue
            dist = np.hypot(*(d[i, :2] - d[j, :2]))
            if d[i, 2] + d[j, 2] - dist >= min_overlap * min(d[i, 2], d[j, 2]) - 1e-9:
                seen.add(j)
                todo.append(j)
    return len(seen) == n


def test_refined_clumps_of_an_s_0_3_stadium_stay_one_body():
    # stadium a = 1, b = 0.3: S = 0.3 / 1 = 0.3
    p = ClumpPacker(_stadium(1.0, 0.3), min_radius=0.15)
    ious = []
    for n in range(1, 7):
        disks, iou = p.fit(n)
        assert _connected(disks, p.min_overlap), n
        ious.append(iou)
    assert np.all(np.diff(ious) >= -1e-12)  # fidelity never falls as N grows


@pytest.mark.parametrize("roundness", [0.1, 0.9])
def test_chart_cells_of_sphericity_0_3_build(roundness):
    lib = build_chart_cell(roundness, 0.3, n_balls=8)
    t = lib.templates[0]
    assert len(t.disks) == 8
    # the clump silhouette is one grain, and it must stay as elongated as its target: a
    # lab's requirement of |S_clump - S_grain| <= 0.05 at 8 balls (an S = 0.35 clump of an
    # S = 0.3 grain would overstate the sphericity by a sixth); IoU >= 0.9 at 8 balls
    assert t.fidelity["iou"] >= 0.9
    assert t.fidelity["sphericity"] == pytest.approx(0.3, abs=0.05)
