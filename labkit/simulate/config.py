"""The configuration of one virtual angle-of-repose test: :class:`ReposeConfig`.

Every model parameter has a dotted name (``friction``, ``base_friction``,
``contact.restitution``, ``effects.rolling_resistance.mu_r``, ...) that
:meth:`ReposeConfig.get` reads and :meth:`ReposeConfig.with_params` sets; sweeps, calibration
and the diagnosis workflow address parameters only through these names.

Presets
-------
``quick``
    200 grains, Hertz contacts with Young's modulus 5e6 Pa (half the paper's), restitution
    0.3, time step 6e-6 s capped at 0.3 of the engine's critical step, a 20 mm drop raised to
    1.5 times the expected pile height for coarse samples (:func:`pile_height_mm`; a pile
    that grows up to the tip stops the flow), a 0.03 s fill, settling at KE < 1e-3 of the
    potential energy released, and PFC local damping 0.2 (PFC2D's default is 0.7): without it
    the first grains of so small a pour spread into a carpet a few grains thick. For demos,
    tests and the many runs of a diagnosis: angles follow the trends, not the paper values (a
    200-grain uniform pile is only about 9 mm high). Stiffness: at 2e6 Pa a small grain of a
    well-graded sample (sizes 10:1) caught between two large ones in the falling stream was
    squeezed by 0.6-0.9 of its radius (one run in 21 stopped); at 5e6 Pa the peak is 0.2 for
    uniform and 0.5-0.6 for well-graded samples (``ReposeRun.peak_overlap``). Measured cost on
    the 2-core machine with one other job running: 1.6-2.1 s a uniform run (48,000 steps),
    3.5-3.9 s with the thesis's radius convention, 4.3-5.0 s a well-graded one.
    Seed-to-seed spread: 0.2-5 deg uniform, 5-7 deg well graded (3 seeds; a 200-grain
    well-graded pile is only a few of its largest grains high, so its angle is a rough one).
``standard``
    The quick preset's contact law and procedure (funnel, gate, pour, photo-style
    measurement), settled to rest (KE < 1e-5 of the PE released, as the paper preset: at
    the quick preset's 1e-3 the last avalanche is still running, and the angle was 2.6 deg
    steeper on 8 seeds of Meric uniform at friction 0.6), with heaps large enough to
    calibrate on: 500 grains uniform, 1,000 well graded. A sample expected to pile lower
    than 12 mass-median diameters (:func:`heap_height_d50`) is refused as a carpet, and so
    is a configuration whose measured piles average lower than that
    (:func:`labkit.simulate.precision.heap_verdict`). The flanks are fitted over 10-90 % of
    the height (:func:`labkit.simulate.runner.flank_band` says why), and seeds are added
    until the seed-mean angle's standard error is <= 0.5 deg (6 to 16 seeds,
    :func:`labkit.simulate.precision.run_to_precision`). Measured on the 2-core machine
    (``benchmarks/funnel_standard.py``, ``benchmarks/README.md``, 2026-12-17 evening, two
    runs at a time): uniform, the five sands at friction 0.2 / 0.6 / 1.0, seed sd 0.7-1.8
    deg, 6-14 seeds, 25-105 s a configuration (58 s on average); well graded about 36 s a
    run. With the automatic neighbour skin (2026-12-18, LAMMPS at 1.11e7 disk-steps/s on
    the machine that hour against 6.8e6 that evening): Sile uniform 0.5 in 34 s (8 seeds),
    Meric uniform 0.6 in 51 s (12), Meric well graded 0.5 in 119 s (8 seeds, 28.6 s a run).
    Scalings against the lab, each measured there: the grain count (the angle still grows
    with the heap: Sile uniform at friction 0.5 settled to 1e-3 stood at 23.8 deg with 150
    grains, 35.5 with 500, 40.9 with 1,000), the drop height (20 mm, or 1.5 pile heights;
    the lab's 200 mm gave 5.9 deg less), stiffness (E = 5e6 Pa; 1e7 gave 1.5 deg more) and
    local damping 0.2 (none spreads a carpet, PFC's 0.7 doubles the angle).
``paper``
    The thesis's counts (2,000 grains uniform, 1,251 well graded, Section 7.4) and the contact
    stiffness of the LAMMPS reference pour (Hertz, E = 1e7 Pa, nu = 0.3, restitution 0.5,
    dt = 3.5e-6 s; ``../shared/peers/README.md``), a 200 mm drop, no local damping (set
    ``contact.local_damping=0.7`` to mimic PFC2D's default).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np

from labkit.errors import InputError
from labkit.simulate.sample import (
    SANDS,
    THESIS_SPECIFIC_GRAVITY,
    bin_mean_d2,
    density_from_gs,
    normalise_gradation,
    number_fractions,
    thesis_gradation,
)

__all__ = ["ContactParams", "ReposeConfig", "PRESETS", "DEFAULT_FLANK_BAND", "config_hash",
           "pile_height_mm", "preset_value", "heap_height_d50", "mass_median_mm",
           "bond_surface_energy"]


def _positive(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}", field=name) from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be > 0, got {value!r}", field=name)
    return v


@dataclass(frozen=True)
class ContactParams:
    """Contact law and integration (SI).

    Attributes
    ----------
    model : {"hertz", "linear"}
        Normal contact law (tangential: Mindlin / linear spring with Coulomb limit).
    youngs_modulus_pa : float
        Young's modulus of the grains, Pa (Hertz); linear springs use
        ``k_n = youngs_modulus_pa * 1 m`` per unit thickness.
    poisson : float
        Poisson's ratio.
    restitution : float
        Normal coefficient of restitution (0 < e <= 1).
    time_step_s : float
        Integration time step, s (0: the engine's stable estimate).
    local_damping : float
        PFC local (non-viscous) damping coefficient alpha in [0, 1); PFC2D's default is 0.7
        and damps free fall too, so 0 (off) unless reproducing PFC2D.
    """

    model: str = "hertz"
    youngs_modulus_pa: float = 1.0e7
    poisson: float = 0.3
    restitution: float = 0.5
    time_step_s: float = 3.5e-6
    local_damping: float = 0.0

    def __post_init__(self):
        if self.model not in ("hertz", "linear"):
            raise InputError(f"contact.model must be 'hertz' or 'linear', got {self.model!r}",
                             field="contact.model")
        _positive("contact.youngs_modulus_pa", self.youngs_modulus_pa)
        if not 0.0 <= float(self.poisson) < 0.5:
            raise InputError(f"contact.poisson must be in [0, 0.5), got {self.poisson}",
                             field="contact.poisson")
        if not 0.0 < float(self.restitution) <= 1.0:
            raise InputError(f"contact.restitution must be in (0, 1], got {self.restitution}",
                             field="contact.restitution")
        if not 0.0 <= float(self.local_damping) < 1.0:
            raise InputError("contact.local_damping must be in [0, 1)",
                             field="contact.local_damping")
        if float(self.time_step_s) < 0:
            raise InputError("contact.time_step_s must be >= 0", field="contact.time_step_s")


#: Preset values that fill what a config leaves unset (None). See the module docstring.
_QUICK = {
    "count_uniform": 200, "count_well": 200,
    "contact": ContactParams(model="hertz", youngs_modulus_pa=5.0e6, poisson=0.3,
                             restitution=0.3, time_step_s=6.0e-6, local_damping=0.2),
    "settle_ke_fraction": 1.0e-3, "max_simulated_s": 4.0, "drop_height_mm": 20.0,
    "drop_over_pile": 1.5, "fill_time_s": 0.03,
    "drum_froude": 0.025, "drum_fill": 0.35, "drum_turns": 0.64,
}

PRESETS = {
    "quick": _QUICK,
    "paper": {
        "count_uniform": 2000, "count_well": 1251,
        "contact": ContactParams(),
        "settle_ke_fraction": 1.0e-5, "max_simulated_s": 12.0, "drop_height_mm": 200.0,
        "drop_over_pile": 1.5, "fill_time_s": 0.3,
        "drum_froude": 0.025, "drum_fill": 0.35, "drum_turns": 2.0,
    },
    # the quick preset's contact and procedure, larger heaps, settled to rest: at 1e-3 of
    # the PE released the last avalanche is still running (Meric uniform, friction 0.6,
    # 8 seeds: 2.6 deg steeper than at 1e-5)
    "standard": {
        **_QUICK,
        "count_uniform": 500, "count_well": 1000, "settle_ke_fraction": 1.0e-5,
        "flank_band": (0.10, 0.90), "min_heap_d50": 12.0,
        "seeds_min": 6, "seeds_max": 16, "target_se_deg": 0.5,
    },
}

#: Height band of the flank fits, fractions of the pile height, where a preset names none:
#: "near the mid-height of the slope" (thesis Section 5.3; the peers' analyze_pile.py uses
#: 25-75 % too).
DEFAULT_FLANK_BAND = (0.25, 0.75)


def preset_value(preset: str, key: str, default=None):
    """A preset's setting, or ``default`` where the preset has none (see :data:`PRESETS`).

    Examples
    --------
    >>> preset_value("standard", "flank_band"), preset_value("quick", "flank_band")
    ((0.1, 0.9), None)
    """
    return PRESETS[preset].get(key, default)

#: Mass of the lab sample the paper counts stand for (Section 5.2), g.
LAB_SAMPLE_MASS_G = 750.0


def pile_height_mm(gradation, count: int, size_convention: str = "diameter",
                   angle_deg: float = 45.0, solid_fraction: float = 0.8) -> float:
    """Height (mm) of a 2D triangular pile of ``count`` grains drawn from ``gradation``.

    The grains' total area ``A = count * pi/4 * E[d^2]`` (E over the number distribution of
    :func:`labkit.simulate.sample.bin_counts`) heaped at ``angle_deg`` with
    ``solid_fraction`` of its area solid: ``H = sqrt(A tan(angle) / solid_fraction)``. The
    presets keep the funnel tip at least ``drop_over_pile`` pile heights above the plate,
    or a pile of coarse grains would grow up to the tip and stop the flow.

    Examples
    --------
    200 grains of 0.42-1.19 mm: E[d^2] = (0.1764 + 0.4998 + 1.4161) / 3 = 0.6974 mm^2,
    A = 200 * 0.7854 * 0.6974 = 109.5 mm^2, H = sqrt(109.5 / 0.8) = 11.7 mm:

    >>> round(pile_height_mm(((0.42, 1.19, 1.0),), 200), 1)
    11.7
    """
    bins = normalise_gradation(gradation)
    mean_d2 = float(np.dot(number_fractions(bins), bin_mean_d2(bins)))
    if size_convention == "radius":
        mean_d2 *= 4.0
    area = count * math.pi / 4.0 * mean_d2
    return math.sqrt(area * math.tan(math.radians(angle_deg)) / solid_fraction)


def mass_median_mm(gradation, size_convention: str = "diameter") -> float:
    """D50 of a gradation, mm: the size with half the mass finer, linear inside a bin
    (the model spreads sizes uniformly between a bin's openings); doubled under the
    thesis's radius convention.

    Examples
    --------
    >>> round(mass_median_mm(((0.42, 1.19, 1.0),)), 3)
    0.805
    >>> round(mass_median_mm(((0.21, 0.42, 0.5), (0.42, 1.19, 0.5))), 3)
    0.42
    """
    bins = sorted(normalise_gradation(gradation))
    total = sum(b[2] for b in bins)
    acc = 0.0
    d50 = bins[-1][1]
    for lo, hi, w in bins:
        if acc + w >= 0.5 * total and w > 0:
            d50 = lo + (hi - lo) * (0.5 * total - acc) / w
            break
        acc += w
    return d50 * (2.0 if size_convention == "radius" else 1.0)


def bond_surface_energy(bond: float, gradation, size_convention: str = "diameter",
                        density_kg_m3: float = 2650.0, gravity_m_s2: float = 9.81) -> float:
    """Surface energy (J/m^2) at which the cohesion effect's pull-off between two grains of
    the mass-median size is ``bond`` times one grain's weight (the granular Bond number).

    The effect's DMT pull-off is ``F_c = 4 pi gamma R*`` with ``R* = r / 2`` for two equal
    grains of radius ``r``, so ``F_c = 2 pi gamma r``; the engine weighs a grain as a
    sphere, ``W = rho g 4/3 pi r^3``. ``Bo = F_c / W = 1.5 gamma / (rho g r^2)``, hence
    ``gamma = Bo rho g r^2 / 1.5``. One surface energy means very different cohesion for
    fine and coarse sands (``Bo`` goes as ``1 / r^2``); a Bond number means the same.

    Parameters
    ----------
    bond : float
        Bond number ``F_c / W``, dimensionless.
    gradation : sequence of (lo_mm, hi_mm, mass_fraction)
        The grains' gradation; ``r`` is half its mass-median size (:func:`mass_median_mm`).
    size_convention : {"diameter", "radius"}
        Sieve opening = grain diameter or radius (the thesis).
    density_kg_m3, gravity_m_s2 : float
        Grain density, kg/m^3, and gravity, m/s^2.

    Examples
    --------
    Uniform No.16-40 (0.42-1.19 mm): D50 = 0.805 mm, r = 0.4025 mm;
    gamma = 1 * 2650 * 9.81 * (4.025e-4)^2 / 1.5 = 2.808e-3 J/m^2:

    >>> round(bond_surface_energy(1.0, ((0.42, 1.19, 1.0),)), 6)
    0.002808
    """
    r = 0.5e-3 * mass_median_mm(gradation, size_convention)
    return float(bond) * float(density_kg_m3) * float(gravity_m_s2) * r * r / 1.5


def heap_height_d50(gradation, count: int, size_convention: str = "diameter") -> float:
    """Expected pile height in mass-median grain diameters (D50).

    :func:`pile_height_mm` at a 30 deg heap (the low end of sand piles, so the estimate
    errs on the side of refusing) over :func:`mass_median_mm`. The ``standard`` preset
    refuses a sample below its ``min_heap_d50``: such a pile is a layer a few grains thick,
    and its flank angle follows the grain count rather than the grains (150 uniform grains,
    9.6 D50 expected: 23.8 deg against 35.5 deg at 500 grains, 17.5 D50;
    ``benchmarks/funnel_standard.py``).

    Examples
    --------
    500 grains of 0.42-1.19 mm: 14.1 mm high at 30 deg, 17.5 diameters of 0.805 mm:

    >>> round(heap_height_d50(((0.42, 1.19, 1.0),), 500), 1)
    17.5
    """
    return (pile_height_mm(gradation, count, size_convention, angle_deg=30.0)
            / mass_median_mm(gradation, size_convention))


def _freeze_effects(effects):
    """{name: {param: value}} -> sorted tuple of (name, ((param, value), ...))."""
    if effects is None:
        return ()
    if isinstance(effects, tuple):
        effects = {name: dict(params) for name, params in effects}
    if not isinstance(effects, dict):
        raise InputError("effects must map an effect name to its parameters", field="effects")
    out = []
    for name, params in sorted(effects.items()):
        params = {} if params is None else dict(params)
        frozen = []
        for k, v in sorted(params.items()):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"effect parameter must be a number, got {v!r}",
                                 field=f"effects.{name}.{k}")
            frozen.append((str(k), float(v)))
        out.append((str(name), tuple(frozen)))
    return tuple(out)


@dataclass(frozen=True)
class ReposeConfig:
    """One virtual angle-of-repose test (lab units in names; converted to SI at the run).

    Attributes
    ----------
    sand : str
        Sand name (thesis: Sile, Silivri, Crushed, Meric, Sakarya), used for G_s and the clump.
    grading : {"uniform", "well", "custom"}
        Thesis gradation (Section 5.3); "custom" needs ``gradation``.
    gradation : tuple of (d_lo_mm, d_hi_mm, mass_fraction), optional
        Explicit gradation (e.g. from a sieve sheet); overrides ``grading``'s default.
    size_convention : {"diameter", "radius"}
        Sieve opening = grain diameter (default) or radius (the thesis's convention).
    specific_gravity, density_kg_m3 : float, optional
        Density is ``density_kg_m3`` if set, else G_s * rho_w(20 degC) with G_s from
        ``specific_gravity`` or thesis Table 3.4.
    shape : {"clumps", "balls"}
        Grains as rigid clumps of balls, or plain balls.
    clump_library : str, optional
        A clump library file (``labkit clumps`` format); default the thesis's Table 7.1 clumps.
    clump_templates : tuple of str, optional
        Template names to draw from; default the sand's own clump.
    balls_per_clump : int
        Balls per clump (1 = plain balls; 4 = the thesis's hand-made clumps).
    friction : float
        Grain-grain sliding friction coefficient.
    base_friction : float, optional
        Grain-base plate friction (plastic plate, Section 5.2); None = same as ``friction``.
    wall_friction : float
        Grain-funnel wall friction.
    effects : dict of {name: {param: value}}
        Extra physical effects of the engine by name (e.g. rolling_resistance, cohesion).
    drop_height_mm : float, optional
        Funnel tip above the base plate (200 mm in the lab; the paper preset's value; the
        quick preset drops from 20 mm so that soft contacts survive the impact).
    particle_count : int, optional
        Number of grains; default from the preset and grading, or from ``sample_mass_g``.
    sample_mass_g : float, optional
        Lab sample mass; the count is the paper count times ``sample_mass_g / 750 g``.
    preset : {"quick", "paper", "standard"}
        Fills the unset values (count, contact, settling).
    geometry : {"funnel", "peers", "drum"}
        The thesis's funnel pour; the peers' plain pour from a 9 mm wide region 200-250 mm
        above a 600 mm floor (``../shared/peers/repose_lammps.in``); or a rotating drum
        (:func:`dem.scenarios.rotating_drum`: the dynamic angle of repose, a time average
        that scatters far less from seed to seed than a small 2D heap). In the drum the
        lining plays the base plate's part: ``base_friction`` is the grain-lining friction.
    drum_froude, drum_fill, drum_turns : float, optional
        Drum only: speed as the Froude number ``omega^2 R / g``, the fraction of the drum
        the grains fill (it sets the drum's radius), and the revolutions measured (after a
        spin-up of 0.3); defaults from the preset (0.025, 0.35; 0.64 quick, 2 paper).
    contact : ContactParams, optional
        Contact law and time step; default from the preset.
    settle_ke_fraction : float, optional
        The run ends when kinetic energy < this fraction of the potential energy released.
    max_simulated_s : float, optional
        Cap on simulated time, s.
    """

    sand: str = "Sile"
    grading: str = "uniform"
    gradation: tuple | None = None
    size_convention: str = "diameter"
    specific_gravity: float | None = None
    density_kg_m3: float | None = None
    shape: str = "clumps"
    clump_library: str | None = None
    clump_templates: tuple | None = None
    balls_per_clump: int = 4
    friction: float = 0.5
    base_friction: float | None = None
    wall_friction: float = 0.3
    effects: tuple = field(default=())
    drop_height_mm: float | None = None
    particle_count: int | None = None
    sample_mass_g: float | None = None
    preset: str = "quick"
    geometry: str = "funnel"
    drum_froude: float | None = None
    drum_fill: float | None = None
    drum_turns: float | None = None
    contact: ContactParams | None = None
    settle_ke_fraction: float | None = None
    max_simulated_s: float | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "effects", _freeze_effects(self.effects))
        if isinstance(self.contact, dict):
            set_(self, "contact", _contact_from_dict(self.contact))
        if self.gradation is not None:
            set_(self, "gradation", normalise_gradation(self.gradation))
        if self.clump_templates is not None:
            names = ((self.clump_templates,) if isinstance(self.clump_templates, str)
                     else self.clump_templates)
            set_(self, "clump_templates", tuple(str(t) for t in names))
        if self.preset not in PRESETS:
            raise InputError(f"preset must be one of {sorted(PRESETS)}, got {self.preset!r}",
                             field="preset")
        if self.grading not in ("uniform", "well", "custom"):
            raise InputError(f"grading must be 'uniform', 'well' or 'custom', got "
                             f"{self.grading!r}", field="grading")
        if self.grading == "custom" and self.gradation is None:
            raise InputError("grading 'custom' needs a gradation", field="gradation")
        if self.shape not in ("clumps", "balls"):
            raise InputError(f"shape must be 'clumps' or 'balls', got {self.shape!r}",
                             field="shape")
        if self.geometry not in ("funnel", "peers", "drum"):
            raise InputError(f"geometry must be 'funnel', 'peers' or 'drum', got "
                             f"{self.geometry!r}", field="geometry")
        if self.drum_fill is not None and not 0.0 < float(self.drum_fill) <= 0.5:
            raise InputError(f"drum_fill must be in (0, 0.5], got {self.drum_fill}",
                             field="drum_fill")
        if self.size_convention not in ("diameter", "radius"):
            raise InputError("size_convention must be 'diameter' or 'radius'",
                             field="size_convention")
        for name in ("friction", "wall_friction"):
            if not 0.0 <= float(getattr(self, name)) < 100:
                raise InputError(f"{name} must be >= 0", field=name)
        if self.base_friction is not None and float(self.base_friction) < 0:
            raise InputError("base_friction must be >= 0", field="base_friction")
        if int(self.balls_per_clump) < 1:
            raise InputError("balls_per_clump must be >= 1", field="balls_per_clump")
        set_(self, "balls_per_clump", int(self.balls_per_clump))
        if (self.shape == "clumps" and self.clump_library is None
                and self.balls_per_clump not in (1, 2, 4)):
            # checked here, before any run, so a bad value is bad input (exit 2) and not a
            # failed run in a worker
            raise InputError(f"no built-in clump with {self.balls_per_clump} balls: give a "
                             "clump_library (labkit clumps) or use 1, 2 or 4",
                             field="balls_per_clump")
        if self.particle_count is not None:
            if int(self.particle_count) < 1:
                raise InputError("particle_count must be >= 1", field="particle_count")
            set_(self, "particle_count", int(self.particle_count))
        for name in ("drop_height_mm", "sample_mass_g", "density_kg_m3", "specific_gravity",
                     "settle_ke_fraction", "max_simulated_s", "drum_froude", "drum_fill",
                     "drum_turns"):
            if getattr(self, name) is not None:
                set_(self, name, _positive(name, getattr(self, name)))
        if (self.specific_gravity is None and self.density_kg_m3 is None
                and self.sand not in THESIS_SPECIFIC_GRAVITY):
            raise InputError(f"sand {self.sand!r} has no G_s in the thesis table "
                             f"({', '.join(SANDS)}); give specific_gravity or density_kg_m3",
                             field="sand")

    # ------------------------------------------------------------------ dicts
    def to_dict(self) -> dict:
        """Plain-JSON dictionary (effects as {name: {param: value}}); inverse of from_dict.

        Examples
        --------
        >>> c = ReposeConfig(friction=0.8, effects={"rolling_resistance": {"mu_r": 0.1}})
        >>> ReposeConfig.from_dict(c.to_dict()) == c
        True
        """
        d = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "effects":
                v = {name: dict(params) for name, params in v}
            elif f.name == "contact" and v is not None:
                v = dataclasses.asdict(v)
            elif f.name == "gradation" and v is not None:
                v = [list(b) for b in v]
            elif f.name == "clump_templates" and v is not None:
                v = list(v)
            d[f.name] = v
        return d

    @classmethod
    def from_dict(cls, data: dict, *, file=None) -> ReposeConfig:
        """Build from a dictionary (unknown keys are an :class:`InputError`)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError(f"unknown configuration key(s) {unknown}; expected some of "
                             f"{sorted(names)}", file=file, field=unknown[0])
        data = dict(data)
        if data.get("gradation") is not None:
            data["gradation"] = tuple(tuple(b) for b in data["gradation"])
        if data.get("clump_templates") is not None:
            data["clump_templates"] = tuple(data["clump_templates"])
        return cls(**data)

    # ------------------------------------------------------------ dotted names
    def get(self, name: str):
        """Value of a dotted parameter name (``effects.cohesion.energy``; None if unset).

        Examples
        --------
        >>> ReposeConfig(effects={"rolling_resistance": {"mu_r": 0.1}}).get(
        ...     "effects.rolling_resistance.mu_r")
        0.1
        >>> ReposeConfig(preset="paper").resolved().get("contact.time_step_s")
        3.5e-06
        """
        parts = name.split(".")
        if parts[0] == "effects":
            if len(parts) != 3:
                raise InputError(f"effect parameters are named effects.<effect>.<param>, got "
                                 f"{name!r}", field=name)
            return dict(dict(self.effects).get(parts[1], ())).get(parts[2])
        if parts[0] == "contact" and len(parts) == 2:
            contact = self.contact or PRESETS[self.preset]["contact"]
            if parts[1] not in {f.name for f in dataclasses.fields(ContactParams)}:
                raise InputError(f"unknown contact parameter {name!r}", field=name)
            return getattr(contact, parts[1])
        if len(parts) != 1 or parts[0] not in {f.name for f in dataclasses.fields(self)}:
            raise InputError(f"unknown parameter {name!r}; expected one of "
                             f"{self.parameter_names()}", field=name)
        return getattr(self, name)

    def with_params(self, params: dict | None = None, **kwargs) -> ReposeConfig:
        """A copy with dotted-name parameters set (``{"effects.cohesion.energy": 0.1}``).

        Examples
        --------
        >>> c = ReposeConfig().with_params({"friction": 0.9, "contact.restitution": 0.4,
        ...                                 "effects.rolling_resistance.mu_r": 0.05})
        >>> (c.friction, c.contact.restitution, c.get("effects.rolling_resistance.mu_r"))
        (0.9, 0.4, 0.05)
        """
        params = dict(params or {}, **kwargs)
        d = self.to_dict()
        for name, value in params.items():
            parts = name.split(".")
            if parts[0] == "effects":
                if len(parts) != 3:
                    raise InputError(f"effect parameters are named effects.<effect>.<param>, "
                                     f"got {name!r}", field=name)
                d["effects"].setdefault(parts[1], {})[parts[2]] = value
            elif parts[0] == "contact" and len(parts) == 2:
                contact = d["contact"] or dataclasses.asdict(PRESETS[self.preset]["contact"])
                if parts[1] not in contact:
                    raise InputError(f"unknown contact parameter {name!r}", field=name)
                contact[parts[1]] = value
                d["contact"] = contact
            elif len(parts) == 1 and parts[0] in d:
                d[name] = value
            else:
                raise InputError(f"unknown parameter {name!r}; expected one of "
                                 f"{self.parameter_names()}", field=name)
        return ReposeConfig.from_dict(d)

    def parameter_names(self) -> list[str]:
        """Dotted names of every settable parameter of this configuration."""
        names = [f.name for f in dataclasses.fields(self) if f.name not in ("effects",
                                                                             "contact")]
        names += [f"contact.{f.name}" for f in dataclasses.fields(ContactParams)]
        names += [f"effects.{n}.{p}" for n, params in self.effects for p, _ in params]
        return names

    # -------------------------------------------------------------- resolution
    def resolved(self) -> ReposeConfig:
        """A copy with every preset-filled value made explicit (what the run uses).

        Examples
        --------
        >>> r = ReposeConfig(sand="Meric", grading="well", preset="paper").resolved()
        >>> (r.particle_count, r.base_friction == r.friction, len(r.gradation))
        (1251, True, 3)
        >>> ReposeConfig(preset="paper", sample_mass_g=375).resolved().particle_count
        1000
        """
        p = PRESETS[self.preset]
        count = self.particle_count
        if count is None:
            base = p["count_uniform"] if self.grading != "well" else p["count_well"]
            if self.sample_mass_g is not None:
                base = PRESETS["paper"]["count_uniform" if self.grading != "well"
                                        else "count_well"]
                count = max(1, int(round(base * self.sample_mass_g / LAB_SAMPLE_MASS_G)))
            else:
                count = base
        gradation = self.gradation
        if gradation is None:
            gradation = thesis_gradation(self.sand, self.grading)
        density = self.density_kg_m3
        if density is None:
            gs = self.specific_gravity or THESIS_SPECIFIC_GRAVITY[self.sand]
            density = density_from_gs(gs)
        return dataclasses.replace(
            self, particle_count=count, gradation=gradation, density_kg_m3=density,
            base_friction=self.friction if self.base_friction is None else self.base_friction,
            contact=self.contact or p["contact"],
            settle_ke_fraction=self.settle_ke_fraction or p["settle_ke_fraction"],
            max_simulated_s=self.max_simulated_s or p["max_simulated_s"],
            drum_froude=self.drum_froude or p["drum_froude"],
            drum_fill=self.drum_fill or p["drum_fill"],
            drum_turns=self.drum_turns or p["drum_turns"],
            drop_height_mm=self.drop_height_mm or max(
                p["drop_height_mm"],
                p["drop_over_pile"] * pile_height_mm(gradation, count, self.size_convention)),
            effects={name: dict(params) for name, params in self.effects})

    def hash(self) -> str:
        """Stable 16-hex-digit hash of the resolved configuration (see :func:`config_hash`)."""
        return config_hash(self)

    def label(self) -> str:
        """Short human label: sand, grading, friction and the set effects."""
        eff = ",".join(f"{n}.{k}={v:g}" for n, ps in self.effects for k, v in ps)
        return (f"{self.sand}/{self.grading}/mu={self.friction:g}"
                + (f"/{eff}" if eff else ""))


def _contact_from_dict(d):
    names = {f.name for f in dataclasses.fields(ContactParams)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise InputError(f"unknown contact key(s) {unknown}", field=f"contact.{unknown[0]}")
    return ContactParams(**d)


def _canonical(obj):
    if isinstance(obj, float):
        return float(repr(obj)) if math.isfinite(obj) else repr(obj)
    if isinstance(obj, dict):
        return {k: _canonical(v) for k, v in sorted(obj.items())}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    return obj


def config_hash(config: ReposeConfig, *extra) -> str:
    """SHA-256 (first 16 hex digits) of the resolved configuration as canonical JSON, plus
    any ``extra`` strings (code version, seed).

    Two configurations that resolve to the same run have the same hash whatever they left
    to the preset.

    Examples
    --------
    >>> config_hash(ReposeConfig(preset="paper")) == config_hash(
    ...     ReposeConfig(preset="paper", particle_count=2000))
    True
    >>> config_hash(ReposeConfig()) == config_hash(ReposeConfig(friction=0.6))
    False
    """
    d = _canonical(config.resolved().to_dict())
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    text += "|" + "|".join(str(e) for e in extra)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
