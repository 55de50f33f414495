"""Run virtual angle-of-repose tests: one (:func:`run_repose`) or many (:func:`run_many`).

``labkit`` reaches the engine only through :mod:`dem.scenarios` (a data contract: radii in m,
unit-area clump templates, density, friction, contact, effects) and measures the final pile
with :func:`labkit.repose.measure_model_pile`, the function used on the lab photos' profiles.

Many runs: each (configuration, seed) is an independent task. By default a local process pool
over all cores runs them; with ``scheduler=ADDRESS`` (or a ``dask.distributed.Client``) the same
tasks go to a Dask cluster. Results are written to a :class:`~labkit.simulate.store.RunStore`
by this process as they finish, so an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from labkit.errors import ComputationError, InputError
from labkit.simulate.config import (
    DEFAULT_FLANK_BAND,
    PRESETS,
    ReposeConfig,
    config_hash,
    heap_height_d50,
    mass_median_mm,
    preset_value,
)
from labkit.simulate.sample import sample_radii
from labkit.simulate.store import RunStore, code_version, run_key

__all__ = ["ReposeRun", "run_repose", "run_many", "thesis_clump", "summarise_seeds",
           "pour_grains", "flank_band", "check_heap", "warm_kernels"]

#: Peak contact overlap (fraction of the smaller grain radius) above which a run is flagged:
#: a third of a radius is far beyond the few percent of a well-resolved contact (quick-preset
#: uniform pours peak near 0.2, well-graded ones near 0.6).
PEAK_OVERLAP_WARN = 0.35


@dataclass(frozen=True, eq=False)
class ReposeRun:
    """One finished virtual test (angles in degrees, lengths in mm, times in s).

    ``particles`` counts the grains in the measured pile, ``particles_total`` all grains;
    ``simulated_s`` is the physical time simulated, ``settle_s`` the time from opening the gate
    to the energy criterion, ``wall_s`` the run's wall-clock time and ``phase_wall_s`` where
    it went (fill, pour, settle; engine against scenario checks). ``cached`` is True when the
    run came from the store. ``x_m, y_m, r_m, clump`` hold the final disks (every clump member)
    when kept.
    """

    config: ReposeConfig
    seed: int
    key: str
    config_hash: str
    mean_deg: float
    left_deg: float
    right_deg: float
    mean_se_deg: float
    height_mm: float
    base_width_mm: float
    particles: int
    particles_total: int
    disks: int
    lost: int
    left_in_funnel: int
    taps: int
    settled: bool
    jammed: bool
    steps: int
    dt_s: float
    simulated_s: float
    fill_s: float
    pour_s: float
    settle_s: float
    wall_s: float
    steps_per_s: float
    ke_final_j: float
    pe_released_j: float
    code_version: str
    warnings: tuple = ()
    log: tuple = ()
    phase_wall_s: dict = field(default_factory=dict)
    peak_overlap: float = math.nan
    cached: bool = False
    x_m: np.ndarray | None = field(default=None, repr=False)
    y_m: np.ndarray | None = field(default=None, repr=False)
    r_m: np.ndarray | None = field(default=None, repr=False)
    clump: np.ndarray | None = field(default=None, repr=False)
    on_plate: np.ndarray | None = field(default=None, repr=False)

    _ARRAYS = ("x_m", "y_m", "r_m", "clump", "on_plate")

    def to_dict(self, arrays: bool = False) -> dict:
        """JSON-ready dict (config as its dict; arrays only if asked)."""
        d = {}
        for f in dataclasses.fields(self):
            if f.name in self._ARRAYS and not arrays:
                continue
            v = getattr(self, f.name)
            d[f.name] = v.to_dict() if f.name == "config" else v
        return d

    @classmethod
    def from_record(cls, rec: dict) -> ReposeRun:
        """Rebuild from a :class:`RunStore` record."""
        res = dict(rec["result"])
        res.pop("config", None)
        for k in ("warnings", "log"):
            res[k] = tuple(res.get(k) or ())
        for k in ("mean_deg", "left_deg", "right_deg", "mean_se_deg", "height_mm",
                  "base_width_mm", "pour_s", "peak_overlap"):
            if res.get(k) is None:
                res[k] = math.nan
        arrays = rec.get("arrays") or {}
        res.update({k: arrays.get(k) for k in cls._ARRAYS})
        res["cached"] = True
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(config=ReposeConfig.from_dict(rec["config"]),
                   **{k: v for k, v in res.items() if k in names and k != "config"})


# ----------------------------------------------------------------------------- grains
#: The built-in two-ball clump, thesis Section 7.3 clump 1: two equal balls, centre distance =
#: radius (sphericity 0.80), ``[x, y, r]`` rows.
TWO_BALL_CLUMP = ((0.0, 0.0, 1.0), (1.0, 0.0, 1.0))

def thesis_clump(sand: str) -> np.ndarray:
    """The thesis's 4-ball clump of ``sand`` (Table 7.1) as ``[x, y, r]`` rows, relative
    units.

    Examples
    --------
    >>> thesis_clump("Sile")[:, 2].tolist()
    [7.5, 7.3, 6.0, 7.5]
    """
    rows = []
    with resources.files("labkit.simulate").joinpath("data/clumps_thesis.csv").open() as fh:
        for row in csv.DictReader(fh):
            if row["sand"] == sand:
                rows.append([float(row["x"]), float(row["y"]), float(row["radius"])])
    if not rows:
        raise InputError(f"no thesis clump (Table 7.1) for sand {sand!r}", field="sand")
    return np.array(rows)


def _unit_area(disks) -> np.ndarray:
    """Template moved to its centroid and scaled to unit area (the dem clump contract)."""
    import dem

    d = np.asarray(disks, dtype=float)
    area, centroid, _ = dem.clump_mass_properties(d, 1.0, inertia="disk")
    out = d.copy()
    out[:, :2] -= np.asarray(centroid)
    return out / math.sqrt(area)


def _templates(cfg: ReposeConfig):
    """(names, unit-area templates, weights) the grains of ``cfg`` are drawn from.

    A library template's ``weight`` is the share of the sample's grains it stands for
    (``labkit clumps``); the weights are renormalised over the templates kept. Built-in
    clumps have weight 1.
    """
    if cfg.shape == "balls" or cfg.balls_per_clump == 1:
        return (), (), ()
    if cfg.clump_library:
        import dem

        try:
            # the sand's own library when the file holds one per sample, else every template
            try:
                lib = dem.load_clump_library(cfg.clump_library, sample=cfg.sand)
            except ValueError:
                lib = dem.load_clump_library(cfg.clump_library)
        except (OSError, ValueError) as exc:
            raise InputError(str(exc), file=cfg.clump_library, field="clump_library") from None
        if cfg.clump_templates:
            want = set(cfg.clump_templates)
            lib = [t for t in lib if t.name in want]
            missing = want - {t.name for t in lib}
            if missing:
                raise InputError(f"templates {sorted(missing)} not in the library",
                                 file=cfg.clump_library, field="clump_templates")
        if cfg.balls_per_clump:
            sized = [t for t in lib if len(t.disks) == cfg.balls_per_clump]
            lib = sized or lib
        if not lib:
            raise InputError("the clump library has no templates", file=cfg.clump_library,
                             field="clump_library")
        w = np.array([t.weight for t in lib])     # finite and >= 0 (the loader checks)
        w = w / w.sum() if w.sum() > 0 else np.full(len(lib), 1.0 / len(lib))
        return (tuple(t.name for t in lib), tuple(_unit_area(t.disks) for t in lib),
                tuple(float(v) for v in w))
    if cfg.balls_per_clump == 4:
        return (f"{cfg.sand}_table7.1",), (_unit_area(thesis_clump(cfg.sand)),), (1.0,)
    # 2: without a library ReposeConfig admits only 1, 2 and 4 balls
    return ("two_ball_S0.80",), (_unit_area(TWO_BALL_CLUMP),), (1.0,)


def pour_grains(cfg: ReposeConfig, seed: int):
    """The :class:`dem.scenarios.GrainSet` of a resolved configuration and seed."""
    from dem.scenarios import GrainSet

    rng = np.random.default_rng([int(seed), 7919])
    radius = sample_radii(cfg.gradation, cfg.particle_count, rng, cfg.size_convention)
    names, templates, weights = _templates(cfg)
    if templates:
        # each template stands for its weight's share of the grains
        template = rng.choice(len(templates), size=radius.size, p=np.asarray(weights))
    else:
        template = np.full(radius.size, -1, dtype=np.int64)
    return GrainSet(radius=radius, template=template, templates=templates,
                    density=float(cfg.density_kg_m3))


def flank_band(cfg: ReposeConfig) -> tuple[float, float]:
    """Height band (fractions of the pile height) the flanks of ``cfg``'s piles are fitted
    over: the preset's ``flank_band``, else
    :data:`labkit.simulate.config.DEFAULT_FLANK_BAND`.

    The ``standard`` preset fits 10-90 %. A band half the flank long (25-75 %, the
    thesis's "near mid-height") is moved by single grains at its ends: on 16 seeds of a
    500-grain uniform pile the seed-to-seed sd of the mean angle was 3.07 deg over 25-75 %
    and 1.42 deg over 15-85 % (``benchmarks/funnel_standard.py --estimators``). Over six
    sets of piles at rest (Sile and Meric uniform, Meric well graded, 8-16 piles each,
    before and after the engine change of 2026-12-17 evening) 10-90 % scattered less than
    15-85 % in five (sd 4-24 % lower) and 3 % more in the sixth, reading 0.14-0.48 deg
    lower: the crown and the toe's last grains stay out, and a longer flank averages more
    of its grains. Seeds needed go with the variance: 0.57-1.07 times, 0.80 on average.
    """
    return tuple(preset_value(cfg.preset, "flank_band", DEFAULT_FLANK_BAND))


def check_heap(cfg: ReposeConfig) -> None:
    """Refuse a sample that its preset cannot pile into a heap (an :class:`InputError`).

    Only presets with a ``min_heap_d50`` check: the expected height
    (:func:`labkit.simulate.config.heap_height_d50`, in mass-median grain diameters) must
    reach it, or the pour would spread into a carpet a few grains thick whose angle follows
    the grain count rather than the grains.
    """
    cfg = cfg.resolved()
    need = preset_value(cfg.preset, "min_heap_d50")
    if need is None or cfg.geometry != "funnel":
        return
    have = heap_height_d50(cfg.gradation, cfg.particle_count, cfg.size_convention)
    if have < need:
        # the height grows as the square root of the count
        n_need = int(math.ceil(cfg.particle_count * (need / have) ** 2 / 50.0)) * 50
        raise InputError(
            f"{cfg.label()}: {cfg.particle_count} grains would pile only {have:.1f} grain "
            f"diameters (D50) high, preset {cfg.preset!r} needs {need:g}: a carpet, not a "
            f"heap; set particle_count >= {n_need}", field="particle_count")


# ----------------------------------------------------------------------------- one run
def run_repose(config: ReposeConfig, seed: int = 0, *, keep_arrays: bool = True,
               vtk_stem=None, png_path=None, threads: int = 1) -> ReposeRun:
    """Run one virtual angle-of-repose test and measure the pile.

    Parameters
    ----------
    config : ReposeConfig
        The test (unset values are filled from its preset).
    seed : int
        Seeds the sample (sizes, clump choice) and the fill lattice; same seed, same run.
    keep_arrays : bool
        Keep the final disk positions and radii in the result.
    vtk_stem : path-like, optional
        Write the final state as VTK (``<stem>_balls.vtu``, ``<stem>_walls.vtu``).
    png_path : path-like, optional
        Write an image of the pile with the fitted flank lines.

    Returns
    -------
    ReposeRun
        Angles from :func:`labkit.repose.measure_model_pile` on the grains resting on the plate
        (over the preset's :func:`flank_band` of the height); NaN angles with a warning if no
        pile formed.
    """
    from dem.scenarios import FunnelGeometry, PeersGeometry, funnel_pour, peers_pour

    cfg = config.resolved()
    seed = int(seed)
    check_heap(cfg)
    grains = pour_grains(cfg, seed)
    spec = _contact_spec(cfg)
    effects = {name: dict(params) for name, params in cfg.effects}
    if cfg.geometry == "drum":
        return _drum_run(config, cfg, seed, grains, spec, effects, keep_arrays=keep_arrays,
                         png_path=png_path, threads=threads)
    try:
        if cfg.geometry == "funnel":
            pour = funnel_pour(grains, friction=cfg.friction, base_friction=cfg.base_friction,
                               wall_friction=cfg.wall_friction, contact=spec,
                               geometry=FunnelGeometry(drop_height=cfg.drop_height_mm * 1e-3),
                               effects=effects, settle_ke_fraction=cfg.settle_ke_fraction,
                               max_time=cfg.max_simulated_s, seed=seed, threads=threads,
                               fill_time_max=PRESETS[cfg.preset]["fill_time_s"],
                               keep_snapshot=vtk_stem is not None)
        else:
            if grains.templates:
                raise InputError("the peers' pour is of plain disks: use shape 'balls'",
                                 field="geometry")
            top = cfg.drop_height_mm * 1e-3
            pour = peers_pour(grains.radius, density=grains.density, friction=cfg.friction,
                              base_friction=cfg.base_friction, contact=spec,
                              geometry=PeersGeometry(region_bottom=top, region_top=top + 0.05),
                              effects=effects, settle_ke_fraction=cfg.settle_ke_fraction,
                              max_time=cfg.max_simulated_s, seed=seed, threads=threads,
                              keep_snapshot=vtk_stem is not None)
    except InputError:
        raise
    except Exception as exc:  # the engine's InstabilityError and friends
        raise ComputationError(f"{cfg.label()} seed {seed}: {type(exc).__name__}: {exc}") \
            from exc

    warnings = []
    if not pour.settled:
        warnings.append(f"not settled within {cfg.max_simulated_s} s (KE {pour.ke_final:.2e} J"
                        f" = {pour.ke_final / max(pour.pe_released, 1e-300):.1e} of PE released)")
    if pour.jammed:
        warnings.append(f"{pour.left_in_funnel} grain(s) left in the funnel (jammed)")
    if pour.funnel_lifted:
        warnings.append(f"funnel lifted away after {pour.taps} taps could not clear an arch")
    warnings += _overlap_warning(pour.peak_overlap)
    sel = pour.on_plate
    angles = dict(mean_deg=math.nan, left_deg=math.nan, right_deg=math.nan,
                  mean_se_deg=math.nan, height_mm=math.nan, base_width_mm=math.nan)
    n_pile = 0
    res = None
    try:
        from labkit.repose import measure_model_pile

        res = measure_model_pile(pour.x[sel], pour.y[sel], pour.r[sel], band=flank_band(cfg),
                                 base_y=0.0, source=f"{cfg.label()} seed {seed}")
        _refuse_carpet(cfg, res.height)
        angles = dict(mean_deg=res.mean_deg, left_deg=res.left_deg, right_deg=res.right_deg,
                      mean_se_deg=res.mean_se_deg, height_mm=res.height * 1e3,
                      base_width_mm=res.base_width * 1e3)
        n_disk_pile = int(res.inputs.get("n_pile_particles", sel.sum()))
        n_pile = int(round(n_disk_pile * pour.n_grains / max(pour.n_disks, 1)))
        warnings += list(res.warnings)
    except InputError as exc:
        warnings.append(f"no angle: {exc}")
    if png_path is not None and res is not None:
        from labkit.repose import plot_model_pile

        plot_model_pile(pour.x[sel], pour.y[sel], pour.r[sel], res, png_path)
    if vtk_stem is not None and pour.snapshot is not None:
        import dem

        Path(vtk_stem).parent.mkdir(parents=True, exist_ok=True)
        dem.write_vtk(pour.snapshot, str(vtk_stem))
    h = config_hash(cfg)
    version = code_version()
    keep = keep_arrays
    return ReposeRun(
        config=config, seed=seed, key=run_key(h, seed, version), config_hash=h, **angles,
        particles=n_pile, particles_total=pour.n_grains, disks=pour.n_disks, lost=pour.lost,
        left_in_funnel=pour.left_in_funnel, taps=pour.taps, settled=pour.settled,
        jammed=pour.jammed, steps=pour.steps, dt_s=pour.dt, simulated_s=pour.simulated_s,
        fill_s=pour.fill_s, pour_s=pour.pour_s, settle_s=pour.settle_s, wall_s=pour.wall_s,
        steps_per_s=pour.steps_per_s, ke_final_j=pour.ke_final,
        pe_released_j=pour.pe_released, code_version=version, warnings=tuple(warnings),
        log=tuple(pour.log), phase_wall_s=dict(pour.phase_wall_s),
        peak_overlap=float(pour.peak_overlap),
        x_m=pour.x if keep else None, y_m=pour.y if keep else None,
        r_m=pour.r if keep else None, clump=pour.clump if keep else None,
        on_plate=pour.on_plate if keep else None)


def _contact_spec(cfg: ReposeConfig):
    """The :class:`dem.scenarios.ContactSpec` of a resolved configuration."""
    from dem.scenarios import ContactSpec

    c = cfg.contact
    return ContactSpec(law=c.model, youngs_modulus=c.youngs_modulus_pa, poisson=c.poisson,
                       restitution=c.restitution, dt=c.time_step_s or None,
                       tangential_damping=1.0 if cfg.geometry == "peers" else 0.0,
                       local_damping=c.local_damping)


def warm_kernels(configs) -> float:
    """Load the compiled step kernels that ``configs``' runs use into this process; returns
    the seconds it took.

    A forked worker inherits what its parent has loaded. Without this each new pool's
    workers loaded the kernel from Numba's disk cache themselves, about 3 s a run in the
    ``standard`` preset's batches of one seed per worker. One kernel per contact law and set
    of effects (:mod:`dem._codegen`): a two-grain simulation (a ball and a two-ball clump
    over a wall, so every argument has the types of a real run) takes one step.
    """
    import time as _time

    from dem.scenarios import GrainSet
    from dem.scenarios.funnel import add_grains, bounding_radii, grain_simulation

    t0 = _time.perf_counter()
    pair = _unit_area(TWO_BALL_CLUMP)
    seen = set()
    for config in configs:
        cfg = config.resolved()
        key = (cfg.contact.model, tuple(name for name, _ in cfg.effects))
        if key in seen:
            continue
        seen.add(key)
        grains = GrainSet(radius=np.array([1e-3, 1e-3]), template=np.array([-1, 0]),
                          templates=(pair,), density=float(cfg.density_kg_m3))
        effects = {name: dict(params) for name, params in cfg.effects}
        sim, sand, (plate,) = grain_simulation(grains, _contact_spec(cfg), cfg.friction,
                                               {"plate": cfg.base_friction}, effects,
                                               inertia="sphere", threads=1, seed=0)
        sim.add_wall((-0.05, 0.0), (0.05, 0.0), material=plate)
        _, scale = bounding_radii(grains)
        add_grains(sim, grains, np.array([[-3e-3, 2e-3], [3e-3, 2e-3]]), scale,
                   np.random.default_rng(0), sand)
        sim.run(steps=1)
    return _time.perf_counter() - t0


def _refuse_carpet(cfg: ReposeConfig, height_m: float) -> None:
    """An :class:`InputError` (reported as "no angle") for a measured pile lower than
    0.6 of the preset's ``min_heap_d50`` grain diameters (D50): the pre-run estimate
    (:func:`check_heap`) assumes a 30 deg heap, and a pile that spread much flatter than
    that is a carpet."""
    need = preset_value(cfg.preset, "min_heap_d50")
    if need is None:
        return
    h = height_m * 1e3 / mass_median_mm(cfg.gradation, cfg.size_convention)
    if h < 0.6 * need:
        raise InputError(f"the pile is {height_m * 1e3:.1f} mm high, {h:.1f} grain "
                         f"diameters (D50): a carpet, not a heap (needs "
                         f"{0.6 * need:.1f})", field="particle_count")


def _overlap_warning(peak: float) -> list[str]:
    """The warning of a run whose largest contact overlap (fraction of the smaller radius)
    is above :data:`PEAK_OVERLAP_WARN`, or none."""
    if peak > PEAK_OVERLAP_WARN:
        return [f"contacts soft for this sample: a grain was squeezed by {peak:.2f} of its "
                f"radius (above {PEAK_OVERLAP_WARN}); raise contact.youngs_modulus_pa"]
    return []


def _drum_run(config, cfg, seed, grains, spec, effects, *, keep_arrays, png_path, threads):
    """:func:`run_repose` for ``geometry="drum"``: the drum's mean bed tilt (dynamic angle).

    ``mean_deg`` is the mean over the measured turns and ``mean_se_deg`` its batch-means
    standard error (:func:`dem.scenarios.rotating_drum`; the surface line fit's mean is in
    the run's log); ``left_deg``/``right_deg`` the means of the first and second half of the
    samples (their difference shows a drift); pile height and width do not apply (NaN).
    """
    from dem.scenarios import DrumGeometry, rotating_drum

    geom = DrumGeometry(fill_fraction=cfg.drum_fill, froude=cfg.drum_froude)
    try:
        res = rotating_drum(grains, friction=cfg.friction, wall_friction=cfg.base_friction,
                            contact=spec, geometry=geom, effects=effects,
                            measure_turns=cfg.drum_turns, seed=seed, threads=threads)
    except Exception as exc:  # the engine's InstabilityError, a fill that does not fit
        # the engine names its own argument; the user sets labkit's option
        text = str(exc).replace("lower fill_fraction", "lower drum_fill (now "
                                f"{geom.fill_fraction:g})")
        raise ComputationError(f"{cfg.label()} seed {seed}: {type(exc).__name__}: {text}") \
            from exc
    warnings = _overlap_warning(res.peak_overlap)
    if not math.isfinite(res.mean_deg):
        warnings.append("no angle: no sample of the bed gave a finite tilt")
    halves = np.array_split(res.angles_deg, 2)
    if png_path is not None:
        from labkit.repose.figures import plot_drum_run

        plot_drum_run(res, png_path, title=f"{cfg.label()} seed {seed}")
    h = config_hash(cfg)
    version = code_version()
    keep = keep_arrays
    return ReposeRun(
        config=config, seed=seed, key=run_key(h, seed, version), config_hash=h,
        mean_deg=res.mean_deg, left_deg=float(np.nanmean(halves[0])),
        right_deg=float(np.nanmean(halves[1])), mean_se_deg=res.mean_se_deg,
        height_mm=math.nan, base_width_mm=2e3 * res.radius, particles=res.n_grains,
        particles_total=res.n_grains, disks=res.n_disks, lost=0, left_in_funnel=0, taps=0,
        settled=True, jammed=False, steps=res.steps, dt_s=res.dt,
        simulated_s=res.simulated_s, fill_s=res.fill_s, pour_s=math.nan,
        settle_s=res.simulated_s - res.fill_s, wall_s=res.wall_s,
        steps_per_s=res.steps_per_s, ke_final_j=math.nan, pe_released_j=math.nan,
        code_version=version, warnings=tuple(warnings),
        log=res.log + (f"surface line fit: mean {res.surface_mean_deg:.3f} deg",),
        phase_wall_s={}, peak_overlap=res.peak_overlap,
        x_m=res.x if keep else None, y_m=res.y if keep else None,
        r_m=res.r if keep else None, clump=res.clump if keep else None,
        on_plate=np.ones(res.x.size, bool) if keep else None)


def _task(payload):
    """Worker entry point: (config dict, seed[, threads]) -> (result dict, arrays, log
    text)."""
    cfg_dict, seed, *rest = payload
    threads = int(rest[0]) if rest else 1
    os.environ.setdefault("LABKIT_PROGRESS", "0")
    t0 = time.perf_counter()
    try:
        run = run_repose(ReposeConfig.from_dict(cfg_dict), seed, threads=threads)
    except Exception as exc:  # reported, not stored: a failed run is retried next time
        return {"error": f"{type(exc).__name__}: {exc}", "seed": seed,
                "wall_s": time.perf_counter() - t0}, None, ""
    arrays = {k: getattr(run, k) for k in ReposeRun._ARRAYS if getattr(run, k) is not None}
    return run.to_dict(), arrays, "\n".join(run.log)


# ----------------------------------------------------------------------------- many runs
def run_many(configs, seeds, scheduler=None, store=None, progress: bool = True, *,
             workers: int | None = None, log_dir=None, fail_fast: bool = False,
             task=None, threads: int = 1) -> list[ReposeRun]:
    """Run every configuration with every seed; reuse stored runs; return in input order.

    Parameters
    ----------
    configs : ReposeConfig or sequence of ReposeConfig
    seeds : int or sequence of int
        An int ``n`` means seeds ``0 .. n-1``.
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``tcp://host:8786``) or a client: tasks go to that cluster.
        Default: a local process pool (``workers`` processes, default all cores; 1 = in this
        process).
    store : RunStore or path-like, optional
        Finished runs are looked up here first and written here as they finish.
    progress : bool
        Show a bar over runs with ETA (stderr).
    log_dir : path-like, optional
        Keep each run's log as ``<log_dir>/<key>.log``.
    fail_fast : bool
        Raise on the first failed run; otherwise failed runs are left out of the result
        and listed in the ComputationError raised at the end (after the others finished).
    task : callable, optional
        Replaces the worker function (payload -> (result, arrays, log)); for engines other
        than :func:`run_repose`.
    threads : int
        Threads of each run (default 1). One thread a run and a run a core pay most when
        several runs are queued (two processes 2.0x on the 2-core machine, two threads
        1.6x on the paper pour); more threads shorten a single large run. A run's result
        depends on its thread count (the order its forces sum in), so the store keeps runs
        of other thread counts apart, and ``workers`` defaults to the cores over
        ``threads``.

    Returns
    -------
    list of ReposeRun
        ``len(configs) * len(seeds)`` runs, configs outer, seeds inner.
    """
    from labkit.progress import progress as bar

    if isinstance(configs, ReposeConfig):
        configs = [configs]
    configs = list(configs)
    seeds = list(range(int(seeds))) if isinstance(seeds, (int, np.integer)) else list(seeds)
    if store is not None and not isinstance(store, RunStore):
        store = RunStore(store)
    task = task or _task
    threads = int(threads)
    if threads < 1:
        raise InputError(f"threads must be >= 1, got {threads}", field="threads")
    version = code_version()
    jobs = []
    for cfg in configs:
        h = config_hash(cfg)
        # a run on several threads sums its forces in another order: its own key (one
        # thread keeps the key it always had)
        kh = h if threads == 1 else f"{h}/threads={threads}"
        for s in seeds:
            jobs.append((cfg, int(s), h, run_key(kh, s, version)))
    results: dict[int, ReposeRun] = {}
    todo = []
    for i, (_cfg, _s, _h, key) in enumerate(jobs):
        rec = store.get(key) if store is not None else None
        if rec is not None:
            results[i] = ReposeRun.from_record(rec)
        else:
            todo.append(i)
    failures = []
    pbar = bar(total=len(jobs), desc="repose runs", unit="run",
               initial=len(jobs) - len(todo)) if progress else None

    def finish(i, out):
        result, arrays, log = out
        cfg, s, h, key = jobs[i]
        if "error" in result:
            failures.append(f"{cfg.label()} seed {s}: {result['error']}")
            if fail_fast:
                raise ComputationError(failures[-1])
        else:
            if store is not None:
                store.put(key, config_hash=h, seed=s, version=version,
                          config=cfg.to_dict(), result=result, arrays=arrays, log=log,
                          wall_s=result.get("wall_s"))
            if log_dir is not None:
                from labkit.fileio import write_text

                write_text(Path(log_dir) / f"{key}.log", log + "\n")
            results[i] = ReposeRun.from_record({"config": cfg.to_dict(), "result": result,
                                                "arrays": arrays})
            results[i] = dataclasses.replace(results[i], cached=False)
        if pbar is not None:
            pbar.update(1)

    payloads = {i: (jobs[i][0].to_dict(), jobs[i][1]) + ((threads,) if threads > 1 else ())
                for i in todo}
    try:
        if todo:
            if scheduler is not None:
                _run_dask(scheduler, task, payloads, finish)
            else:
                n_work = min(workers or max(1, (os.cpu_count() or 1) // threads), len(todo))
                if n_work <= 1:
                    for i in todo:
                        finish(i, task(payloads[i]))
                else:
                    if task is _task:
                        _warm_before_fork([jobs[i][0] for i in todo])
                    _run_pool(n_work, task, payloads, finish)
    finally:
        if pbar is not None:
            pbar.close()
    if failures:
        raise ComputationError(f"{len(failures)} of {len(jobs)} run(s) failed: "
                               + "; ".join(failures[:5]))
    return [results[i] for i in range(len(jobs))]


def _warm_before_fork(configs) -> None:
    """:func:`warm_kernels` where the pool forks (workers then inherit the kernels); a
    configuration that cannot be warmed is left to fail, or not, in its own run."""
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():
        return
    try:
        warm_kernels(configs)
    except Exception:  # noqa: BLE001 - the runs themselves report what is wrong
        pass


def _run_pool(n_work, task, payloads, finish):
    import concurrent.futures as cf
    import multiprocessing as mp

    # fork where there is one: scripts then need no ``if __name__ == "__main__"`` guard, and
    # workers inherit the compiled kernels; the engine starts no threads of its own (threads=1)
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("fork" if "fork" in methods else "spawn")
    with cf.ProcessPoolExecutor(max_workers=n_work, mp_context=ctx) as ex:
        futs = {ex.submit(task, p): i for i, p in payloads.items()}
        try:
            for fut in cf.as_completed(futs):
                finish(futs[fut], fut.result())
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _run_dask(scheduler, task, payloads, finish):
    from dask.distributed import Client, as_completed

    own = not hasattr(scheduler, "submit")
    client = Client(scheduler) if own else scheduler
    try:
        idx = list(payloads)
        futs = client.map(task, [payloads[i] for i in idx], pure=False)
        where = {f.key: i for f, i in zip(futs, idx, strict=True)}
        for fut in as_completed(futs):
            finish(where[fut.key], fut.result())
    finally:
        if own:
            client.close()


def summarise_seeds(runs) -> dict:
    """Mean, seed-to-seed standard deviation and count of the angles of some runs.

    ``spread_deg`` is the sample standard deviation (n - 1) of the mean angles of the seeds
    (NaN angles left out); ``se_deg = spread_deg / sqrt(n)``.

    Examples
    --------
    >>> from types import SimpleNamespace as R
    >>> rs = [R(mean_deg=a, left_deg=a - 1, right_deg=a + 1, wall_s=1.0, particles=100)
    ...       for a in (30.0, 32.0, 34.0)]
    >>> s = summarise_seeds(rs)
    >>> s["mean_deg"], s["spread_deg"], round(s["se_deg"], 4), s["seeds"]
    (32.0, 2.0, 1.1547, 3)
    """
    a = np.array([r.mean_deg for r in runs], dtype=float)
    ok = np.isfinite(a)
    n = int(ok.sum())

    def mean_of(name):
        v = np.array([getattr(r, name) for r in runs], dtype=float)
        v = v[np.isfinite(v)]
        return float(v.mean()) if v.size else math.nan

    spread = float(np.std(a[ok], ddof=1)) if n > 1 else math.nan
    return {"mean_deg": float(a[ok].mean()) if n else math.nan, "spread_deg": spread,
            "se_deg": spread / math.sqrt(n) if n > 1 else math.nan, "seeds": n,
            "runs": len(runs), "left_deg": mean_of("left_deg"),
            "right_deg": mean_of("right_deg"), "particles": mean_of("particles"),
            "wall_s": float(sum(r.wall_s for r in runs))}
