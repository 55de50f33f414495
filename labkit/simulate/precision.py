"""Seeds until the seed-mean angle is precise enough: :func:`run_to_precision`.

A virtual heap's angle scatters from seed to seed (a 500-grain uniform pile by about 1.4 deg
over the ``standard`` preset's flank band), so one configuration's answer is the mean over
seeds with its standard error. The ``standard`` preset asks for a standard error of at most
``target_se_deg`` (0.5 deg): seeds are added a batch at a time, as many as there are workers,
until the standard error is there or ``seeds_max`` is reached. Seeds are consecutive from 0,
so a configuration run twice (or two configurations compared) share their first seeds and a
stored run is reused.
"""

from __future__ import annotations

import math
import os

import numpy as np

from labkit.errors import InputError
from labkit.simulate.config import ReposeConfig, mass_median_mm, preset_value
from labkit.simulate.runner import run_many, summarise_seeds

__all__ = ["run_to_precision", "seed_policy", "heap_verdict"]


def heap_verdict(config: ReposeConfig, runs) -> dict:
    """Whether the seeds' piles are heaps: their mean measured height in mass-median grain
    diameters against the preset's ``min_heap_d50`` (the bar the expected height must clear
    before a run, :func:`labkit.simulate.runner.check_heap`).

    Returns ``{"height_d50": float, "min_heap_d50": float or None, "carpet": bool,
    "reason": str}``; ``carpet`` is False where the preset sets no bar. Decided on the
    configuration, not per seed, so that no seed is dropped for being low (that would bias
    the mean upward). Measured: Meric uniform at friction 0.6 without local damping spread
    500 grains into piles 6.7 mm (8.3 D50) high at 10.4 deg, against 14.3 mm (17.8 D50)
    and 35.0 deg with the preset's 0.2.

    Examples
    --------
    >>> from types import SimpleNamespace as R
    >>> v = heap_verdict(ReposeConfig(preset="standard"), [R(height_mm=6.7)] * 3)
    >>> round(v["height_d50"], 1), v["carpet"]
    (8.3, True)
    """
    cfg = config.resolved()
    need = preset_value(cfg.preset, "min_heap_d50")
    h = np.array([getattr(r, "height_mm", math.nan) for r in runs], dtype=float)
    h = h[np.isfinite(h)]
    d50 = mass_median_mm(cfg.gradation, cfg.size_convention)
    hd = float(h.mean() / d50) if h.size else math.nan
    carpet = bool(need is not None and not hd >= need)
    reason = ""
    if carpet:
        reason = (f"the piles are {hd:.1f} grain diameters (D50) high on average, below the "
                  f"{need:g} of a heap: a carpet, no angle reported (raise particle_count "
                  "or check what spreads the grains)")
    return {"height_d50": hd, "min_heap_d50": need, "carpet": carpet, "reason": reason}


def seed_policy(cfg: ReposeConfig) -> dict:
    """The preset's seed policy: ``{"seeds_min", "seeds_max", "target_se_deg"}``; presets
    without one run a fixed 3 seeds (``target_se_deg`` None).

    Examples
    --------
    >>> seed_policy(ReposeConfig(preset="standard"))
    {'seeds_min': 6, 'seeds_max': 16, 'target_se_deg': 0.5}
    >>> seed_policy(ReposeConfig(preset="quick"))["target_se_deg"] is None
    True
    """
    p = cfg.preset
    return {"seeds_min": int(preset_value(p, "seeds_min", 3)),
            "seeds_max": int(preset_value(p, "seeds_max", 3)),
            "target_se_deg": preset_value(p, "target_se_deg")}


def run_to_precision(config: ReposeConfig, *, target_se_deg: float | None = None,
                     seeds_min: int | None = None, seeds_max: int | None = None,
                     workers: int | None = None, **run_kw):
    """Run seeds 0, 1, ... of ``config`` until the seed-mean angle's standard error is at
    most ``target_se_deg`` (deg) or ``seeds_max`` seeds have run.

    Parameters
    ----------
    config : ReposeConfig
    target_se_deg, seeds_min, seeds_max : optional
        Default: the preset's (:func:`seed_policy`).
    workers : int, optional
        Local processes; each later batch is this many seeds (default all cores).
    **run_kw
        Passed to :func:`labkit.simulate.run_many` (``store``, ``scheduler``, ...).

    Returns
    -------
    (list of ReposeRun, dict)
        The runs, seeds in order, and :func:`summarise_seeds` of them with
        ``target_se_deg``, ``reached`` (bool), ``batches`` and ``heap``
        (:func:`heap_verdict`) added; for a carpet ``mean_deg`` and ``se_deg`` are NaN,
        ``refused`` says why, and no seeds beyond the first batch are run.
    """
    pol = seed_policy(config)
    target = pol["target_se_deg"] if target_se_deg is None else float(target_se_deg)
    lo = pol["seeds_min"] if seeds_min is None else int(seeds_min)
    hi = pol["seeds_max"] if seeds_max is None else int(seeds_max)
    if lo < 2 or hi < lo:
        raise InputError(f"need 2 <= seeds_min <= seeds_max, got {lo} and {hi}",
                         field="seeds")
    if target is not None and not (math.isfinite(target) and target > 0):
        raise InputError(f"target_se_deg must be > 0, got {target}", field="target_se_deg")
    batch = max(1, int(workers or os.cpu_count() or 1))
    runs = list(run_many([config], list(range(lo)), workers=workers, **run_kw))
    batches = 1
    s = summarise_seeds(runs)
    heap = heap_verdict(config, runs)
    while (target is not None and len(runs) < hi and not (s["se_deg"] <= target)
           and not heap["carpet"]):
        more = list(range(len(runs), min(hi, len(runs) + batch)))
        runs += run_many([config], more, workers=workers, **run_kw)
        batches += 1
        s = summarise_seeds(runs)
        heap = heap_verdict(config, runs)
    s = dict(s, target_se_deg=target, batches=batches, heap=heap,
             reached=bool(target is not None and s["se_deg"] <= target
                          and not heap["carpet"]))
    if heap["carpet"]:
        # the preset refuses to give a carpet an angle
        s.update(mean_deg=math.nan, se_deg=math.nan, refused=heap["reason"])
    return runs, s
