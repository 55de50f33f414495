"""Chart cells as outlines: a grain shape with a given roundness R and sphericity S.

The Krumbein-Sloss chart as reproduced by Cho, Dodds & Santamarina (2006) spans
R = 0.1-0.9 and S = 0.3-0.9 (its 5 x 4 grid, thesis Fig. 4.1). ``--roundness R
--sphericity S`` asks for the clump of a grain with that shape; the grain is the analytic
shape of :func:`labkit.shape.synth.grain_outline_for` (a convex core dilated by a disc: a
rounded rectangle, or a stretched rounded polygon at high S), whose R and S are exact.
"""

from __future__ import annotations

import numpy as np

from labkit.errors import InputError

__all__ = ["CHART_ROUNDNESS", "CHART_SPHERICITY", "check_chart_target", "chart_outline"]

#: Range of the chart's roundness axis (Cho et al. 2006; thesis Fig. 4.1).
CHART_ROUNDNESS = (0.1, 0.9)
#: Range of the chart's sphericity axis.
CHART_SPHERICITY = (0.3, 0.9)


def check_chart_target(roundness: float, sphericity: float) -> None:
    """Raise :class:`InputError` when (R, S) lies outside the chart.

    Examples
    --------
    >>> check_chart_target(0.5, 0.7)
    >>> check_chart_target(0.05, 0.7)
    Traceback (most recent call last):
    ...
    labkit.errors.InputError: roundness 0.05 is outside the chart's range 0.1-0.9
    """
    for value, (lo, hi), name in ((roundness, CHART_ROUNDNESS, "roundness"),
                                  (sphericity, CHART_SPHERICITY, "sphericity")):
        try:
            ok = bool(np.isfinite(value) and lo <= value <= hi)
        except TypeError:
            ok = False
        if not ok:
            raise InputError(f"{name} {value:g} is outside the chart's range {lo:g}-{hi:g}"
                             if isinstance(value, (int, float)) else
                             f"{name}: expected a number in {lo:g}-{hi:g}, got {value!r}")


def chart_outline(roundness: float, sphericity: float, n_points: int | None = None):
    """Outline (x right, y up, centroid at the origin, inscribed radius 1) of a grain with
    exactly the chart cell's R and S.

    Returns
    -------
    labkit.shape.synth.SynthGrain
        ``.outline`` and the exact ``.roundness``, ``.sphericity``.

    Examples
    --------
    >>> g = chart_outline(0.3, 0.6)
    >>> round(g.roundness, 6), round(g.sphericity, 6)
    (0.3, 0.6)
    """
    from labkit.shape.synth import grain_outline_for

    check_chart_target(roundness, sphericity)
    return grain_outline_for(roundness, sphericity)
