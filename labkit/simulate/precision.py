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

from labkit.errors import InputError
from labkit.simulate.config import ReposeConfig, preset_value
from labkit.simulate.runner import run_many, summarise_seeds

__all__ = ["run_to_precision", "seed_policy"]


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
        ``target_se_deg``, ``reached`` (bool) and ``batches`` added.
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
    while target is not None and len(runs) < hi and not (s["se_deg"] <= target):
        more = list(range(len(runs), min(hi, len(runs) + batch)))
        runs += run_many([config], more, workers=workers, **run_kw)
        batches += 1
        s = summarise_seeds(runs)
    s = dict(s, target_se_deg=target, batches=batches,
             reached=bool(target is not None and s["se_deg"] <= target))
    return runs, s
