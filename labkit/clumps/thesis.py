"""The thesis's hand-made four-ball clumps (Table 7.1) and the shape means they stand for.

Section 7.2: four circles placed by eye on the chart silhouette of each sand's measured R and
S; radii and centres in relative units ("the volume of the clump will be equal to the volume
of the ball it replaces"). The shape means are those of uniformly graded No.16-No.40 grains
(Table 4.2), the grading the thesis's clump models were run for (Table 7.2).
"""

from __future__ import annotations

import numpy as np

__all__ = ["THESIS_CLUMPS", "THESIS_SHAPE_NO16_40", "thesis_clump", "thesis_templates"]

#: Table 7.1: ``sand -> [[x, y, r], ...]`` (relative units).
THESIS_CLUMPS: dict[str, list[list[float]]] = {
    "Sile": [[0.0, 4.0, 7.5], [10.0, 8.0, 7.3], [10.0, 0.0, 6.0], [17.0, 7.0, 7.5]],
    "Silivri": [[0.0, 0.0, 9.3], [13.0, 0.0, 6.5], [9.7, 8.7, 5.5], [3.0, 11.0, 5.0]],
    "Crushed": [[0.0, 4.5, 7.3], [9.0, 8.0, 4.0], [7.0, 0.0, 6.5], [17.0, 4.0, 6.5]],
    "Meric": [[0.0, 4.0, 8.5], [8.0, 11.0, 7.5], [9.0, 0.0, 6.0], [16.0, 8.0, 8.5]],
    "Sakarya": [[0.0, 2.0, 8.5], [9.0, 10.0, 8.5], [8.0, 0.0, 9.0], [17.0, 8.0, 8.3]],
}

#: Table 4.2: mean (roundness, sphericity) of 30 grains, No.16-No.40 sieves.
THESIS_SHAPE_NO16_40: dict[str, tuple[float, float]] = {
    "Sile": (0.46, 0.65),
    "Silivri": (0.41, 0.76),
    "Crushed": (0.39, 0.62),
    "Meric": (0.54, 0.78),
    "Sakarya": (0.58, 0.76),
}


def thesis_clump(sand: str) -> np.ndarray:
    """Table 7.1 clump of ``sand`` as ``[x, y, r]`` rows (relative units).

    Examples
    --------
    >>> thesis_clump("Sile")[0].tolist()
    [0.0, 4.0, 7.5]
    """
    from labkit.errors import InputError

    if sand not in THESIS_CLUMPS:
        raise InputError(f"no thesis clump for {sand!r} (have {', '.join(THESIS_CLUMPS)})",
                         field="sand")
    return np.array(THESIS_CLUMPS[sand], dtype=float)


def thesis_templates(inertia: str = "sphere") -> dict:
    """The thesis clumps as library templates (normalised: unit area, centroid at origin),
    ``sand -> [ClumpTemplate]``, with the sand's measured means as the source."""
    from labkit.clumps.disks import normalise_disks
    from labkit.clumps.library import make_template

    out = {}
    for sand in THESIS_CLUMPS:
        d, _, _ = normalise_disks(thesis_clump(sand))
        r, s = THESIS_SHAPE_NO16_40[sand]
        out[sand] = [make_template(f"thesis_{sand}", d, inertia=inertia,
                                   source={"roundness": r, "sphericity": s,
                                           "reference": "thesis Table 7.1; Table 4.2"})]
    return out
