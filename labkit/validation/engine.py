"""The DEM predictor: flat configurations -> angles of repose by :mod:`labkit.simulate`.

This is the only module of :mod:`labkit.validation` that knows the DEM; the calibration
and the diagnosis see a plain callable (:data:`labkit.validation.fit.Predictor`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from labkit.errors import ComputationError, InputError

__all__ = ["DemPredictor", "dem_predictor", "RETRY_SEED_STEP"]

#: Offset of the seeds that replace a run the engine could not finish.
RETRY_SEED_STEP = 100_003


@dataclass
class DemPredictor:
    """Callable ``predict(configs, seeds)`` running the virtual repose test.

    Parameters
    ----------
    store : path or RunStore, optional
        SQLite store of runs; a run already there is reused (same configuration, code
        version and seed), so signatures and sensitivities shared between analyses are
        computed once.
    scheduler : str, optional
        Dask scheduler address; default a local process pool.
    workers : int, optional
        Local processes (1 = in this process, needed for effects registered at run time).
    progress : bool
        Progress bar over runs (stderr).

    retries : int
        A run the engine cannot finish (an instability), or whose pile gives no angle (too
        few profile points on a flank of a small pile), is replaced by the same
        configuration with seed ``seed + RETRY_SEED_STEP * k``, k = 1..retries; each
        replacement is listed in ``substitutions`` (and so in the report). With none
        left, the predictor raises :class:`ComputationError`.

    Attributes ``runs_new``, ``runs_cached`` and ``wall_s`` count what it did;
    ``rows_shared`` the rows served by another row's identical configuration.
    """

    store: object = None
    scheduler: object = None
    workers: int | None = None
    progress: bool = True
    retries: int = 2
    runs_new: int = 0
    runs_cached: int = 0
    rows_shared: int = 0
    wall_s: float = 0.0
    substitutions: list = field(default_factory=list)

    def __call__(self, configs, seeds) -> np.ndarray:
        from labkit.simulate.config import ReposeConfig
        from labkit.simulate.runner import run_many

        cfgs = []
        for i, flat in enumerate(configs):
            try:
                cfgs.append(ReposeConfig().with_params(_clean(flat)))
            except InputError as exc:
                raise InputError(f"configuration of row {i + 1}: {exc.message}",
                                 field=exc.field) from None
        t0 = time.perf_counter()
        seeds = [int(x) for x in seeds]
        # rows whose configurations are identical (they differ only in columns the model
        # does not use) are simulated once and share the angles
        from labkit.simulate.config import config_hash

        keys = [config_hash(c) for c in cfgs]
        first = {}
        for i, k in enumerate(keys):
            first.setdefault(k, i)
        uniq = list(first.values())
        self.rows_shared += len(cfgs) - len(uniq)
        ucfgs = [cfgs[i] for i in uniq]
        try:
            runs = run_many(ucfgs, seeds, scheduler=self.scheduler, store=self.store,
                            progress=self.progress, workers=self.workers)
        except ComputationError:
            if self.store is None:
                raise
            # the finished runs are in the store; redo the failed ones with other seeds
            runs = [self._one(c, sd) for c in ucfgs for sd in seeds]
        self.wall_s += time.perf_counter() - t0
        for r in runs:
            if r.cached:
                self.runs_cached += 1
            else:
                self.runs_new += 1
        out = np.array([r.mean_deg for r in runs], float).reshape(len(ucfgs), len(seeds))
        for i, s in np.argwhere(~np.isfinite(out)):
            run = runs[i * len(seeds) + s]
            why = "; ".join(run.warnings)   # the runner's "no angle: ..." is among them
            out[i, s] = self._one(ucfgs[i], seeds[s], first=1, why=why).mean_deg
        row = {k: j for j, k in enumerate(first)}
        return out[[row[k] for k in keys]]

    def _one(self, cfg, seed, first=0, why=None):
        """The run of ``cfg`` at ``seed``, or at the next replacement seed that finishes with
        an angle (``first`` = 1 when ``seed`` itself is known to have failed for ``why``)."""
        from labkit.simulate.runner import run_many

        last = why
        for k in range(first, self.retries + 1):
            s = seed + RETRY_SEED_STEP * k
            try:
                (run,) = run_many([cfg], [s], scheduler=self.scheduler, store=self.store,
                                  progress=False, workers=1)
            except ComputationError as exc:
                last = exc
                continue
            if not np.isfinite(run.mean_deg):
                last = "; ".join(run.warnings)
                continue
            if k:
                self.substitutions.append(f"{cfg.label()} seed {seed} -> {s} ({last})")
            return run
        raise ComputationError(f"{cfg.label()} seed {seed}: no run finished after "
                               f"{self.retries} other seeds: {last}")

    def stats(self) -> dict:
        return {"runs_new": self.runs_new, "runs_cached": self.runs_cached,
                "rows_shared": self.rows_shared,
                "dem_wall_s": self.wall_s, "substituted_runs": list(self.substitutions)}


def _clean(flat: dict) -> dict:
    out = {}
    for k, v in flat.items():
        if hasattr(v, "item"):
            v = v.item()
        if k == "balls_per_clump" or k == "particle_count":
            v = int(round(float(v)))
        elif k.startswith("effects.") and isinstance(v, int):
            v = float(v)
        out[k] = v
    return out


def dem_predictor(*, store=None, scheduler=None, workers=None, progress=True) -> DemPredictor:
    """A :class:`DemPredictor` (see there)."""
    return DemPredictor(store=store, scheduler=scheduler, workers=workers, progress=progress)
