"""The rotating-drum test: the dynamic angle of repose of grains in a slowly turning drum.

Many powder and sand labs measure the angle of repose in a rotating drum (the "dynamic"
angle, the free surface's slope while the bed rolls). For a model it has one property a
static heap lacks: the angle is a time average over many avalanches of one run, so a run
of 150 grains gives it to about half a degree, where a 150-grain 2D heap scatters by 3-6
degrees from seed to seed (its flank ends wherever the last avalanche stopped).

Built only on the public :mod:`dem` API. The drum stands still and gravity turns at the
drum's angular speed ``omega`` instead: in the drum's frame that is the same motion, less
the centrifugal and Coriolis forces, which are ``Fr = omega^2 R / g`` (0.025 by default,
the rolling regime) and less of gravity.

Procedure:

1. Drum: a circle of ``segments`` wall segments (its own material, ``wall_friction``) of
   radius ``radius`` (default: the radius the grains fill to ``fill_fraction``).
2. Fill: grains packed in rows from the bottom of the drum upward (the funnel's shelf
   fill), each with its own width, random order and orientation, into the lower half and
   a vertical chimney above it; they settle into the lower half, the chimney goes and the
   drum is closed.
3. Turn: gravity turns at ``omega``; after ``spin_up_turns`` revolutions the free surface's
   angle is sampled every ``sample_turns`` revolutions for ``measure_turns`` revolutions.
4. The angle of a sample is the bed's tilt: the angle between straight down and the line
   from the drum's centre to the bed's centroid (:func:`bed_tilt`). Under a straight free
   surface the centroid lies on the chord's perpendicular bisector, so this is the
   surface's slope; it is what a torque-measuring drum reads, and it averages every grain.
   The result is the mean over the samples, with the standard error of batch means. The
   slope of a line fitted to the surface's upper envelope in the drum's central ``band``
   (what a camera reads, :func:`drum_surface_angle`) is kept too (``surface_deg``): it
   scattered more from seed to seed (measured, 4 seeds each of 6 cases, 150 grains, one
   turn: sd 0.35-1.22 deg against 0.25-0.86 for the tilt).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from dem.scenarios.funnel import (
    ContactSpec,
    GrainSet,
    _shelf_fill,
    add_grains,
    bounding_radii,
    cap_time_step,
    grain_simulation,
)

__all__ = ["DrumGeometry", "DrumResult", "rotating_drum", "drum_radius", "bed_tilt",
           "drum_surface_angle"]

G = 9.81


@dataclass(frozen=True)
class DrumGeometry:
    """Drum, metres; speed as a Froude number ``omega^2 R / g``."""

    radius: float | None = None
    fill_fraction: float = 0.35
    froude: float = 0.025
    segments: int = 72
    band: float = 0.6

    def omega(self, radius: float) -> float:
        """Angular speed, rad/s, for this Froude number at ``radius`` (m)."""
        return math.sqrt(self.froude * G / radius)


@dataclass(frozen=True)
class DrumResult:
    """Angles and statistics of one drum run (SI; angles in degrees).

    ``angles_deg`` are the sampled bed tilts (:func:`bed_tilt`); ``mean_deg`` their mean
    and ``mean_se_deg`` its standard error from ``batches`` batch means (neighbouring
    samples are correlated); ``surface_deg`` the sampled envelope slopes
    (:func:`drum_surface_angle`) and ``surface_mean_deg`` their mean. ``x, y, r, clump``
    are the disks at the end, in the drum frame (origin at the drum's centre).
    """

    mean_deg: float
    mean_se_deg: float
    angles_deg: np.ndarray
    times_s: np.ndarray
    surface_deg: np.ndarray
    surface_mean_deg: float
    radius: float
    omega: float
    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    clump: np.ndarray
    n_grains: int
    n_disks: int
    steps: int
    dt: float
    simulated_s: float
    fill_s: float
    wall_s: float
    steps_per_s: float
    peak_overlap: float
    batches: int = 5
    log: tuple = ()
    snapshot: object = field(default=None, repr=False)


def drum_radius(area: float, fill_fraction: float, solid_fraction: float = 0.8) -> float:
    """Radius (m) of a drum that grains of total area ``area`` (m^2) fill to
    ``fill_fraction`` of its cross-section at ``solid_fraction``.

    >>> round(drum_radius(1e-4, 0.35) * 1e3, 3)   # sqrt(1e-4 / (0.8 * 0.35 * pi)) m
    10.662
    """
    return math.sqrt(area / (solid_fraction * fill_fraction * math.pi))


def _envelope_bin(r) -> float:
    """Width (m) of the surface envelope's bins: one median disk diameter."""
    return 2.0 * float(np.median(r))


def drum_surface_angle(x, y, r, radius: float, band: float = 0.6,
                       bin_width: float | None = None) -> float:
    """Slope angle (deg, >= 0) of the upper envelope of disks ``x, y, r`` (m, gravity along
    -y, drum centre at the origin), fitted over ``|x| < band * radius``.

    The envelope is the highest disk top in each bin ``bin_width`` wide (default one median
    diameter), at that disk's x; bins without a disk are skipped. The slope is the
    least-squares line's.

    >>> import numpy as np
    >>> x = np.linspace(-5, 5, 41); y = 0.5 * x           # a 26.57 deg surface of unit disks
    >>> round(drum_surface_angle(x, y, np.ones(41), 10.0, band=0.6), 2)
    26.57
    """
    x, y, r = (np.asarray(v, dtype=float) for v in (x, y, r))
    half = band * radius
    dx = _envelope_bin(r) if bin_width is None else float(bin_width)
    m = np.abs(x) < half
    xs, top = x[m], y[m] + r[m]
    b = np.floor((xs + half) / dx).astype(np.int64)
    # the highest disk of each bin, at its own x
    order = np.lexsort((top, b))
    last = np.r_[b[order][1:] != b[order][:-1], True]
    pick = order[last]
    if pick.size < 3:
        return math.nan
    # the least-squares slope in closed form (np.polyfit's lstsq was a sixth of a drum
    # run's time outside the kernel, called for each of its 125 samples)
    u = xs[pick] - xs[pick].mean()
    slope = float(np.dot(u, top[pick])) / float(np.dot(u, u))
    return abs(math.degrees(math.atan(slope)))


def bed_tilt(x, y, r) -> float:
    """Angle (deg, >= 0) of the bed's centroid from straight below the drum's centre (gravity
    along -y, centre at the origin), disks weighted by area.

    For a bed under a straight surface the centroid lies on the perpendicular bisector of
    the chord, so this is the surface's inclination; for a curved surface it is the mean
    one, and it averages every grain rather than the envelope's few.

    >>> import numpy as np
    >>> t = np.radians(30.0)          # two disks on a chord tilted by 30 deg
    >>> round(bed_tilt([np.sin(t) - 0.1, np.sin(t) + 0.1], [-np.cos(t)] * 2, [1, 1]), 6)
    30.0
    """
    x, y, r = (np.asarray(v, dtype=float) for v in (x, y, r))
    w = r * r
    return abs(math.degrees(math.atan2(float(np.sum(w * x)), -float(np.sum(w * y)))))


class _Chimney:
    """The shelf fill's width function: the drum's lower half, a vertical chimney above."""

    def __init__(self, radius):
        self.radius = radius

    def half_width_at(self, y):
        # a row is laid on its bottom, the narrowest part of a lower half circle
        return math.sqrt(max(self.radius**2 - y**2, 0.0)) if y < 0.0 else self.radius


def rotating_drum(grains: GrainSet, *, friction: float, wall_friction: float,
                  contact: ContactSpec = ContactSpec(),  # noqa: B008 - frozen
                  geometry: DrumGeometry = DrumGeometry(), effects: dict | None = None,
                  spin_up_turns: float = 0.3, measure_turns: float = 0.64,
                  sample_turns: float = 0.008, batches: int = 5,
                  fill_time: float = 0.05, dt_fraction: float = 0.3,
                  inertia: str = "sphere", skin: float | None = None,
                  max_overlap: float = 0.9, seed: int = 0, threads: int = 1,
                  keep_snapshot: bool = False) -> DrumResult:
    """Fill a drum with ``grains``, turn it and measure the free surface's mean angle.

    Parameters
    ----------
    grains : GrainSet
        Sizes, shapes and density of the grains.
    friction, wall_friction : float
        Sliding friction grain-grain and grain-drum wall.
    contact : ContactSpec
        Contact law, stiffness, restitution, local damping and time step.
    geometry : DrumGeometry
        Radius (or fill fraction), speed (Froude number), wall segments, measuring band.
    effects : dict of {name: {param: value}}, optional
        Engine effects switched on by name (``dem.available_effects()``).
    spin_up_turns, measure_turns, sample_turns : float
        Revolutions before measuring, measured, and between samples.
    batches : int
        Batches of the samples for the standard error.
    fill_time : float
        Simulated time the fill settles before the drum turns, s.
    dt_fraction, inertia, skin, max_overlap, seed, threads
        As in :func:`dem.scenarios.funnel_pour`.

    Returns
    -------
    DrumResult
    """
    t_wall = time.perf_counter()
    rng = np.random.default_rng(seed)
    radius = np.asarray(grains.radius, dtype=float)
    n = radius.size
    log = []
    sim, sand, (wall,) = grain_simulation(
        grains, contact, friction, {"drum": wall_friction}, effects, inertia=inertia,
        threads=threads, seed=seed, skin=skin, max_overlap=max_overlap)

    bound, scale = bounding_radii(grains)
    R = geometry.radius or drum_radius(float(np.sum(np.pi * radius**2)),
                                       geometry.fill_fraction)
    half = geometry.segments // 2
    lower = np.linspace(math.pi, 2.0 * math.pi, half + 1)
    sim.add_polyline(list(zip(R * np.cos(lower), R * np.sin(lower), strict=True)),
                     material=wall)
    bmax = float(bound.max())
    gap = 0.05 * float(np.median(bound))
    # rows from three grains wide (a circle's bottom is narrower than a grain) upward,
    # into a chimney above the drum's lower half if a loose fill needs the room
    y0 = -math.sqrt(max(R**2 - (3.0 * bmax) ** 2, 0.0))
    pts = _shelf_fill(_Chimney(R - gap), bound, rng, y0, gap)
    chimney_top = float((pts[:, 1] + bound).max()) + 2.0 * bmax
    chimney = [sim.add_wall((s * R, 0.0), (s * R, max(chimney_top, gap)), material=wall)
               for s in (-1.0, 1.0)]
    add_grains(sim, grains, pts, scale, rng, sand)
    cap_time_step(sim, contact, dt_fraction, log)
    # fill: the rows fall into the lower half and settle (at least fill_time, then until
    # the kinetic energy is below 1 % of the potential energy released)
    pe0 = sim.potential_energy()
    while True:
        sim.run(steps=max(1, int(round(0.01 / sim.dt))))
        released = pe0 - sim.potential_energy()
        if sim.time >= fill_time and sim.kinetic_energy() < 0.01 * max(released, 1e-30):
            break
        if sim.time > 20 * fill_time:
            break
    snap = sim.snapshot(contacts=False)
    # settled contacts overlap the wall by a little: a quarter of the smallest radius
    tol = 0.25 * float(radius.min())
    if np.any(np.hypot(snap.x, snap.y) + snap.r > R + tol) or np.any(snap.y + snap.r > tol):
        raise ValueError(f"the grains do not settle into the lower half of a {2e3 * R:.2f} "
                         "mm drum: lower fill_fraction or give a larger radius")
    for w in chimney:
        sim.remove_wall(w)
    upper = np.linspace(0.0, math.pi, half + 1)
    sim.add_polyline(list(zip(R * np.cos(upper), R * np.sin(upper), strict=True)),
                     material=wall)
    fill_s = sim.time

    omega = geometry.omega(R)
    per_sample = 2.0 * math.pi * sample_turns / omega
    steps_per = max(1, int(round(per_sample / sim.dt)))
    n_spin = int(round(spin_up_turns / sample_turns))
    n_meas = max(batches, int(round(measure_turns / sample_turns)))
    log.append(f"drum R={R * 1e3:.2f} mm, omega={omega:.3f} rad/s (Fr {geometry.froude}), "
               f"{n_spin} + {n_meas} samples of {steps_per} steps")
    phi = 0.0
    angles, times, surface = [], [], []
    bin_width = _envelope_bin(snap.r)   # once: the disks' sizes do not change
    for k in range(n_spin + n_meas):
        # gravity turns with the drum's angle at the middle of the interval
        mid = phi + 0.5 * omega * steps_per * sim.dt
        sim.gravity = (G * math.sin(mid), -G * math.cos(mid))
        sim.run(steps=steps_per)
        phi += omega * steps_per * sim.dt
        if k >= n_spin:
            s = sim.snapshot(contacts=False)
            c, sn = math.cos(phi), math.sin(phi)
            xg = s.x * c + s.y * sn
            yg = -s.x * sn + s.y * c
            surface.append(drum_surface_angle(xg, yg, s.r, R, geometry.band, bin_width))
            angles.append(bed_tilt(xg, yg, s.r))
            times.append(sim.time)
    a = np.array(angles)
    ok = np.isfinite(a)
    mean = float(a[ok].mean()) if ok.any() else math.nan
    parts = [p[np.isfinite(p)] for p in np.array_split(a, batches)]
    bm = np.array([p.mean() for p in parts if p.size])
    se = float(bm.std(ddof=1) / math.sqrt(bm.size)) if bm.size > 1 else math.nan
    snap = sim.snapshot()
    wall_s = time.perf_counter() - t_wall
    return DrumResult(
        mean_deg=mean, mean_se_deg=se, angles_deg=a, times_s=np.array(times), radius=R,
        surface_deg=np.array(surface), surface_mean_deg=float(np.nanmean(surface)),
        omega=omega, x=np.array(snap.x), y=np.array(snap.y), r=np.array(snap.r),
        clump=np.array(snap.clump), n_grains=n, n_disks=int(snap.x.size),
        steps=int(sim.step), dt=float(sim.dt), simulated_s=float(sim.time),
        fill_s=float(fill_s), wall_s=wall_s, steps_per_s=sim.step / max(wall_s, 1e-9),
        peak_overlap=float(sim.peak_overlap()), batches=batches, log=tuple(log),
        snapshot=snap if keep_snapshot else None)
