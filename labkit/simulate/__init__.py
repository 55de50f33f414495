"""The virtual angle-of-repose test (thesis Chapters 7-8): funnel pour in the :mod:`dem`
engine, sweeps, calibration, on one machine or a Dask cluster, with a resumable store.

Public API
----------
``ReposeConfig(**fields)`` / ``ReposeConfig.from_dict(d)`` / ``cfg.to_dict()``
    Frozen configuration of one test. Every model parameter has a dotted name:
    ``cfg.get("effects.rolling_resistance.mu_r")``, ``cfg.with_params({"friction": 0.8,
    "base_friction": 0.3, "effects.cohesion.surface_energy": 0.01, "balls_per_clump": 2,
    "drop_height_mm": 100, "sample_mass_g": 375, "contact.restitution": 0.4})``;
    ``cfg.parameter_names()`` lists them. ``cfg.hash()`` is stable across processes.
``run_repose(config, seed=0) -> ReposeRun``
    One pour and its measurement: ``mean_deg, left_deg, right_deg`` (deg), ``particles``,
    ``steps``, ``simulated_s``, ``settle_s``, ``wall_s``, ``taps``, ``lost``, ``settled``,
    ``warnings``; final disks in ``x_m, y_m, r_m``.
``run_many(configs, seeds, scheduler=None, store=None, progress=True, workers=None)``
    Every config x seed (``seeds`` an int n means 0..n-1), configs outer, seeds inner. Local
    process pool over all cores by default; ``scheduler="tcp://host:8786"`` or a
    ``dask.distributed.Client`` sends the same tasks to a cluster. ``store`` (a path or a
    :class:`RunStore`) makes reruns and interrupted sweeps resume without recomputation.
``summarise_seeds(runs)``
    Mean angle, seed-to-seed spread (sd), standard error, count.
``grid``, ``run_sweep``, ``summary_frame``, ``thesis_table``, ``plot_sweep``
    Sweeps and the thesis's Tables 7.2/7.3 and Figures 7.9/7.10 beside PFC2D.
``calibrate(evaluate, target_deg, bracket)``, ``calibrate_config``, ``calibrate_table``,
``calibration_ridge``, ``ridge_config``
    Parameter calibration against the lab angle with uncertainty (Tables 8.2/8.3), and the
    two-parameter ridge statement.
``sample_radii``, ``thesis_gradation``, ``gradation_from_sieve``, ``gradation_from_sheet``,
``gradation_from_range``,
``density_from_gs``
    Sample generation from lab data (sieve openings are diameters unless
    ``size_convention="radius"``, the thesis's convention).

Presets
-------
``quick`` (default): 200 grains, Hertz E = 5e6 Pa, restitution 0.3, dt = 6e-6 s, 20 mm drop
(raised to 1.5 pile heights for coarse samples), local damping 0.2,
settle at KE < 1e-3 of the potential energy released (max 4 s simulated): for tests, demos
and diagnosis (see :mod:`labkit.simulate.config` for the reasons and the measured cost).
``paper``: 2,000 grains uniform / 1,251 well graded (Section 7.4), 200 mm drop,
Hertz E = 1e7 Pa, nu = 0.3, restitution 0.5, dt = 3.5e-6 s
(the LAMMPS reference pour's contact), settle at KE < 1e-5 of the PE released (max 12 s).
``standard``: the quick preset's contact and procedure with heaps large enough to calibrate on
(500 grains uniform, 1,000 well graded; a sample expected to pile lower than 12 D50 is refused
as a carpet), flanks fitted over 10-90 % of the height, and seeds run until the seed-mean
angle's standard error is <= 0.5 deg (6-16 seeds; :func:`run_to_precision`).

Examples
--------
>>> cfg = ReposeConfig(sand="Meric", friction=0.8).with_params(
...     {"effects.rolling_resistance.mu_r": 0.05})
>>> cfg.resolved().particle_count, cfg.get("effects.rolling_resistance.mu_r")
(200, 0.05)
"""

from labkit.simulate.calibrate import (
    MEASUREMENT_SD_DEG,
    Calibration,
    Ridge,
    calibrate,
    calibrate_config,
    calibrate_table,
    calibration_ridge,
    pfc2d_calibrated,
    ridge_config,
)
from labkit.simulate.config import (
    PRESETS,
    ContactParams,
    ReposeConfig,
    bond_surface_energy,
    config_hash,
)
from labkit.simulate.precision import run_to_precision, seed_policy
from labkit.simulate.runner import (
    ReposeRun,
    check_heap,
    flank_band,
    run_many,
    run_repose,
    summarise_seeds,
)
from labkit.simulate.sample import (
    SANDS,
    density_from_gs,
    gradation_from_range,
    gradation_from_sheet,
    gradation_from_sieve,
    sample_radii,
    thesis_gradation,
)
from labkit.simulate.store import RunStore, code_version, run_key
from labkit.simulate.sweep import (
    grid,
    lab_angles,
    pfc2d_reference,
    plot_sweep,
    run_sweep,
    summary_frame,
    sweep_frame,
    thesis_table,
    write_sweep_outputs,
)

__all__ = [
    "ReposeConfig", "ContactParams", "PRESETS", "config_hash", "bond_surface_energy",
    "ReposeRun", "run_repose", "run_many", "summarise_seeds", "run_to_precision",
    "seed_policy", "check_heap", "flank_band",
    "RunStore", "code_version", "run_key",
    "grid", "run_sweep", "sweep_frame", "summary_frame", "thesis_table", "plot_sweep",
    "write_sweep_outputs", "pfc2d_reference", "lab_angles",
    "Calibration", "Ridge", "calibrate", "calibrate_config", "calibrate_table",
    "calibration_ridge", "ridge_config", "pfc2d_calibrated", "MEASUREMENT_SD_DEG",
    "SANDS", "sample_radii", "thesis_gradation", "gradation_from_sieve",
    "gradation_from_range", "gradation_from_sheet", "density_from_gs",
]
