"""The virtual angle-of-repose test: grains poured from a funnel onto a base plate.

Built only on the public :mod:`dem` API (``docs/dem_api.md``). Procedure (thesis Sections 5.2
and 7.4):

1. Funnel walls as in the lab (``FunnelGeometry``: 9 mm tip, 100 mm top, 95 mm high with a
   35 mm tip, tip 200 mm above the plate), extended upward by vertical hopper walls so that a
   sample larger than the funnel fits; a horizontal gate closes the tip (the finger of
   Section 5.2).
2. Fill: the grains are packed in rows on the gate, each with its own width, in random order
   and with random orientations, and settle onto the gate until the fill is quiet.
3. Pour: the gate is removed. If the stream stops while grains remain in the funnel (an arch
   over the tip, frequent in 2D where the tip is only a few grains wide), the funnel is tapped:
   its walls are shaken sideways by about one grain radius and come back. Taps are counted;
   after ``max_taps`` of them the funnel is lifted away (its walls removed) so that the last
   grains reach the pile.
4. Settle: once the funnel is empty the run stops when the kinetic energy falls below
   ``settle_ke_fraction`` times the potential energy released since the gate opened, or at
   ``max_time``.

Grains that roll off the plate fall into V-shaped catch troughs beyond its ends (so they come to
rest and do not keep the kinetic energy up); they are reported as lost, and so is a grain
thrown over a trough, which is deleted.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FunnelGeometry", "GrainSet", "PourResult", "ContactSpec", "funnel_pour",
           "template_bounding_radius"]


@dataclass(frozen=True)
class FunnelGeometry:
    """Funnel and base plate, metres (defaults: ``test_setup.csv``, Section 5.2).

    ``drop_height`` is the tip's height above the plate; ``plate_half_width`` the plate's
    half length (the lab plate's size is not given; 0.2 m holds a 2,000-grain pile).
    """

    tip_diameter: float = 9.0e-3
    top_diameter: float = 100.0e-3
    height: float = 95.0e-3
    tip_length: float = 35.0e-3
    drop_height: float = 200.0e-3
    plate_half_width: float = 0.2
    tray_depth: float = 0.03

    def half_width_at(self, y: float) -> float:
        """Inner half width of the funnel at height ``y`` above the plate (hopper above)."""
        y0 = self.drop_height
        y1 = y0 + self.tip_length
        y2 = y0 + self.height
        if y <= y1:
            return 0.5 * self.tip_diameter
        if y >= y2:
            return 0.5 * self.top_diameter
        f = (y - y1) / (y2 - y1)
        return 0.5 * (self.tip_diameter + f * (self.top_diameter - self.tip_diameter))


@dataclass(frozen=True)
class ContactSpec:
    """Contact law, stiffness, damping and time step (SI)."""

    law: str = "hertz"
    youngs_modulus: float = 1.0e7
    poisson: float = 0.3
    restitution: float = 0.5
    dt: float | None = 3.5e-6
    tangential_damping: float = 0.0
    local_damping: float = 0.0

    def material_kwargs(self) -> dict:
        """Keyword arguments of ``Simulation.add_material`` for this contact law."""
        g_mod = self.youngs_modulus / (2.0 * (1.0 + self.poisson))
        if self.law == "hertz":
            return dict(shear_modulus=g_mod, poisson=self.poisson)
        return dict(kn=self.youngs_modulus, ks=g_mod)

    def simulation(self, radius, *, inertia, threads, seed, skin=None, max_overlap=0.5):
        """A gravity-loaded ``dem.Simulation`` for grains of these radii (m)."""
        import dem

        if skin is None:
            # the engine's default (0.2 x smallest radius) rebuilds the neighbour list almost
            # every step while grains fall, and no fixed multiple of the radius serves a
            # 200 mm stream, a 20 mm one and a resting heap alike (dem.skin)
            skin = "auto"
        return dem.Simulation(contact=self.law, gravity=(0.0, -9.81), dt=self.dt,
                              local_damping=self.local_damping, inertia=inertia,
                              threads=threads, seed=seed,
                              tangential_damping=self.tangential_damping, skin=skin,
                              max_overlap=max_overlap)


@dataclass(frozen=True)
class GrainSet:
    """The grains of a sample.

    Attributes
    ----------
    radius : ndarray (n,)
        Equivalent radius of each grain, m: a clump has the area of the ball of this radius.
    template : ndarray of int (n,)
        Index into ``templates`` per grain, or -1 for a plain ball.
    templates : tuple of ndarray (m, 3)
        Clump templates ``[x, y, r]`` in the grain's frame, centroid at the origin, unit area
        (``docs/dem_api.md``, clump library format).
    density : float
        Grain density, kg/m^3.
    """

    radius: np.ndarray
    template: np.ndarray
    templates: tuple = ()
    density: float = 2650.0


@dataclass(frozen=True)
class PourResult:
    """Final state and statistics of one pour (SI).

    ``x, y, r, clump`` list every disk (clump members included) at the end; ``on_plate`` marks
    the disks resting above the plate (not on the catch tray). ``settled`` is False when the run
    hit ``max_time`` first; ``jammed`` when grains were left in the funnel. ``peak_overlap`` is the
    largest contact overlap of the run as a fraction of the smaller body radius;
    ``funnel_lifted`` says the funnel was taken away after ``max_taps`` taps left grains in it:
    then ``left_in_funnel`` counts the grains in the region it held, which are part of the heap
    (``on_plate``), and ``jammed`` is False.
    ``phase_wall_s`` splits the wall time: set-up and fill, pour (gate open to funnel empty),
    settle, and after the gate the engine's stepping against this scenario's checks.
    """

    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    clump: np.ndarray
    on_plate: np.ndarray
    n_grains: int
    n_disks: int
    steps: int
    dt: float
    simulated_s: float
    fill_s: float
    pour_s: float
    settle_s: float
    taps: int
    lost: int
    left_in_funnel: int
    settled: bool
    jammed: bool
    ke_final: float
    pe_released: float
    wall_s: float
    steps_per_s: float
    snapshot: object = field(default=None, repr=False)
    log: tuple = ()
    phase_wall_s: dict = field(default_factory=dict)
    peak_overlap: float = math.nan
    funnel_lifted: bool = False


def template_bounding_radius(disks) -> float:
    """Radius of the circle about the template origin that contains all its disks."""
    d = np.asarray(disks, dtype=float)
    return float(np.max(np.hypot(d[:, 0], d[:, 1]) + d[:, 2]))


def _shelf_fill(geom: FunnelGeometry, bound: np.ndarray, rng, y_start: float,
                gap: float):
    """Centres for grains of bounding radii ``bound`` (m), packed in rows on the gate.

    Grains are taken in a random order and set side by side, each with its own width, in
    rows from the gate upward (a shelf packing); a row is as tall as its largest grain. A
    lattice with the largest grain's pitch would spread a well-graded sample (sizes 10:1)
    over a column ten times taller, and its grains would reach the tip at free-fall speed
    instead of resting on the gate as the lab's sand rests on the finger. A row's slack is
    shared out at random between its gaps.

    Returns
    -------
    ndarray (n, 2)
        Centres, m, in the order of ``bound``.
    """
    b = np.asarray(bound, dtype=float)
    n = b.size
    order = rng.permutation(n)
    pts = np.empty((n, 2))
    y0 = y_start
    k = 0
    while k < n:
        # the funnel narrows downward, so a row's width is read at its bottom
        half = geom.half_width_at(y0) - gap
        row = []
        width = gap
        while k < n:
            w = 2.0 * b[order[k]] + gap
            if row and width + w > 2.0 * half:
                break
            row.append(order[k])
            width += w
            k += 1
        if 2.0 * b[row[0]] + 2.0 * gap > 2.0 * (geom.half_width_at(y0)):
            raise ValueError("a grain is wider than the funnel tip")
        height = 2.0 * float(b[row].max())
        slack = max(2.0 * half - width, 0.0)
        cuts = np.sort(rng.uniform(0.0, slack, len(row)))
        extra = np.diff(np.concatenate([[0.0], cuts]))
        x = -half + gap
        for i, e in zip(row, extra, strict=True):
            x += e
            pts[i] = (x + b[i], y0 + gap + b[i])
            x += 2.0 * b[i] + gap
        y0 += height + gap
    return pts


def grain_simulation(grains: GrainSet, contact: ContactSpec, friction: float,
                     surfaces: dict, effects: dict | None, **sim_kw):
    """A simulation for ``grains`` with a "sand" material and one material per surface.

    ``surfaces`` maps each surface material's name to its grain-surface friction (in
    order); grain-grain friction is ``friction``, every pair has ``contact.restitution``;
    ``effects`` are switched on by name. ``sim_kw`` go to :meth:`ContactSpec.simulation`.
    Returns ``(sim, sand, [surface material ids])``.
    """
    sim = contact.simulation(np.asarray(grains.radius, dtype=float), **sim_kw)
    mat_kw = contact.material_kwargs()
    sand = sim.add_material("sand", density=grains.density, **mat_kw)
    ids = [sim.add_material(name, density=grains.density, **mat_kw) for name in surfaces]
    e = contact.restitution
    sim.set_pair(sand, sand, friction=friction, restitution=e)
    for mat, mu in zip(ids, surfaces.values(), strict=True):
        sim.set_pair(sand, mat, friction=mu, restitution=e)
    for name, params in (effects or {}).items():
        sim.add_effect(name, **dict(params))
    return sim, sand, ids


def bounding_radii(grains: GrainSet) -> tuple[np.ndarray, np.ndarray]:
    """(bounding radius, template scale) per grain, m: a clump's circle about its origin
    that holds all its disks, and the factor that gives its unit-area template the area
    ``pi r^2``; a plain ball's own radius (and the same factor, unused)."""
    radius = np.asarray(grains.radius, dtype=float)
    tmpl = np.asarray(grains.template, dtype=np.int64)
    scale = math.sqrt(math.pi) * radius
    bound = radius.copy()
    if len(grains.templates):
        brad = np.array([template_bounding_radius(t) for t in grains.templates])
        bound = np.where(tmpl >= 0, brad[np.clip(tmpl, 0, None)] * scale, radius)
    return bound, scale


def add_grains(sim, grains: GrainSet, pts: np.ndarray, scale: np.ndarray, rng,
               material: int) -> None:
    """Add ``grains`` at centres ``pts`` (m): balls as they are, clumps at random
    orientations (one draw of ``rng`` per clump, in grain order)."""
    radius = np.asarray(grains.radius, dtype=float)
    tmpl = np.asarray(grains.template, dtype=np.int64)
    ball = tmpl < 0
    if ball.any():
        sim.add_balls(pts[ball, 0], pts[ball, 1], radius[ball], material=material)
    if (~ball).any():
        angle = rng.uniform(0.0, 2.0 * math.pi, int((~ball).sum()))
        sim.add_clumps([np.asarray(t, dtype=float) for t in grains.templates], tmpl[~ball],
                       pts[~ball, 0], pts[~ball, 1], angle=angle, scale=scale[~ball],
                       material=material)


def cap_time_step(sim, contact: ContactSpec, dt_fraction: float, log: list) -> None:
    """Cap a fixed ``contact.dt`` at ``dt_fraction`` of the engine's critical step (fine
    gradations, small clump members), logging it, so one preset serves every sample."""
    crit = sim.critical_time_step()
    if contact.dt and contact.dt > dt_fraction * crit:
        sim.set_dt(dt_fraction * crit)
        log.append(f"time step {contact.dt:.3g} s capped at {dt_fraction} x critical "
                   f"{crit:.3g} s")


def _energy_released(sim, pe0):
    return pe0 - sim.potential_energy()


def funnel_pour(grains: GrainSet, *, friction: float, base_friction: float,
                wall_friction: float = 0.3, contact: ContactSpec = ContactSpec(),
                geometry: FunnelGeometry = FunnelGeometry(), effects: dict | None = None,
                settle_ke_fraction: float = 1e-4, max_time: float = 10.0,
                fill_time_max: float = 0.5, check_interval: float = 0.01,
                jam_window: float = 0.06, max_taps: int = 8, tap_speed: float | None = None,
                tap_duration: float = 0.005, dt_fraction: float = 0.3,
                inertia: str = "sphere", skin: float | None = None,
                max_overlap: float = 0.9, seed: int = 0,
                threads: int = 1, keep_snapshot: bool = True) -> PourResult:
    """Pour ``grains`` through the funnel onto the plate and let the pile settle.

    Parameters
    ----------
    grains : GrainSet
        Sizes, shapes and density of the grains.
    friction, base_friction, wall_friction : float
        Sliding friction grain-grain, grain-plate and grain-funnel.
    contact : ContactSpec
        Contact law, stiffness, restitution and time step.
    geometry : FunnelGeometry
        Funnel, drop height and plate.
    effects : dict of {name: {param: value}}, optional
        Engine effects switched on by name (``dem.available_effects()``).
    settle_ke_fraction : float
        Stop when KE < this fraction of the potential energy released since the gate opened
        (checked only once the funnel is empty).
    max_time : float
        Cap on simulated time after the gate opens, s.
    tap_speed, tap_duration : float
        A tap moves the funnel walls sideways at ``tap_speed`` (m/s; default: the median grain
        bounding radius per ``tap_duration``) for ``tap_duration`` s, back twice as far and
        forward again; taps start when no grain has left for ``jam_window`` s.
    dt_fraction : float
        A given ``contact.dt`` is capped at this fraction of the engine's critical step.
    max_overlap : float
        The engine's overlap limit (fraction of the smaller body radius) beyond which the run
        stops as unstable. 0.9 rather than the engine's 0.5: in a well-graded stream a small
        grain caught between two large ones is squeezed by tenths of its radius at moderate
        stiffness, a bounded and local effect (``PourResult.peak_overlap`` reports it)
        rather than a numerical blow-up.
    seed : int
        Seeds the lattice jitter and the orientations (same seed, same pour).

    Returns
    -------
    PourResult
    """

    t_wall = time.perf_counter()
    rng = np.random.default_rng(seed)
    radius = np.asarray(grains.radius, dtype=float)
    n = radius.size
    log = []

    sim, sand, (plate, funnel) = grain_simulation(
        grains, contact, friction, {"plate": base_friction, "funnel": wall_friction},
        effects, inertia=inertia, threads=threads, seed=seed, skin=skin,
        max_overlap=max_overlap)

    # -- walls: plate, catch tray, funnel (with hopper extension), gate
    g = geometry
    L = g.plate_half_width
    sim.add_wall((-L, 0.0), (L, 0.0), material=plate)
    _add_troughs(sim, L, g.tray_depth, plate)

    bound, scale = bounding_radii(grains)
    spacing = 2.0 * float(bound.max()) * 1.02
    gap = 0.05 * float(np.median(bound))
    # a tap shakes the funnel by about one median grain radius, whatever the grain size
    tap_v = tap_speed if tap_speed is not None else float(np.median(bound)) / tap_duration
    pts = _shelf_fill(g, bound, rng, g.drop_height, gap)
    py = pts[:, 1]
    top_fill = float((py + bound).max()) + spacing
    y_top = g.drop_height + g.height
    hopper_top = max(y_top, top_fill) + spacing
    walls = []
    for s in (-1.0, 1.0):
        poly = [(s * 0.5 * g.tip_diameter, g.drop_height),
                (s * 0.5 * g.tip_diameter, g.drop_height + g.tip_length),
                (s * 0.5 * g.top_diameter, y_top)]
        if hopper_top > y_top:
            poly.append((s * 0.5 * g.top_diameter, hopper_top))
        walls += list(sim.add_polyline(poly, material=funnel))
    gate = sim.add_wall((-0.5 * g.tip_diameter - spacing, g.drop_height),
                        (0.5 * g.tip_diameter + spacing, g.drop_height), material=funnel)

    add_grains(sim, grains, pts, scale, rng, sand)

    def steps_for(t):
        return max(1, int(round(t / sim.dt)))

    # a fixed step is capped at dt_fraction of the critical one (fine gradations, small
    # clump members), so one preset serves every sample
    cap_time_step(sim, contact, dt_fraction, log)
    # -- fill: grains settle on the gate
    sim.run(steps=1)
    dt = sim.dt
    pe_start = sim.potential_energy()
    t = 0.0
    while t < fill_time_max:
        sim.run(steps=steps_for(check_interval))
        t = sim.time
        released = pe_start - sim.potential_energy()
        if t >= min(0.05, fill_time_max) and sim.kinetic_energy() < 0.01 * max(released, 1e-30):
            break
    fill_s = sim.time
    wall_fill = time.perf_counter() - t_wall
    wall_engine = 0.0
    wall_checks = 0.0
    wall_pour = math.nan
    log.append(f"fill: {fill_s:.3f} s simulated, {sim.step} steps")

    # -- pour; on several threads the grains are renumbered along space at each check, so a
    # thread's contacts mostly involve the grains it advances itself (dem.renumber)
    renumber = threads > 1
    if renumber:
        sim.renumber()
    sim.remove_wall(gate)
    t_open = sim.time
    pe_open = sim.potential_energy()
    taps = 0
    pour_s = math.nan
    settled = False
    last_count, last_change = n, t_open
    y_gate = g.drop_height
    mask_in = None
    lifted = False
    escape = _escape_box(L, g.tray_depth, hopper_top + 0.5)
    escaped = 0
    while sim.time - t_open < max_time:
        t_a = time.perf_counter()
        sim.run(steps=steps_for(check_interval))
        escaped += sum(sim.remove_outside(*escape))
        if renumber:
            sim.renumber()
        t_b = time.perf_counter()
        snap = sim.snapshot(contacts=False)
        mask_in = (snap.y > y_gate - 0.5 * spacing) & (np.abs(snap.x) < 0.5 * g.top_diameter
                                                      + spacing)
        grains_in = _count_grains(snap, mask_in)
        now = sim.time
        wall_engine += t_b - t_a
        wall_checks += time.perf_counter() - t_b
        if grains_in != last_count:
            last_count, last_change = grains_in, now
        if grains_in == 0 or lifted:
            # once the funnel is lifted away its region may hold the top of the heap (or a
            # cohesive plug that came down with it), so the pile settles with grains there
            if grains_in == 0 and math.isnan(pour_s):
                pour_s = now - t_open
                wall_pour = time.perf_counter() - t_wall - wall_fill
                log.append(f"funnel empty after {pour_s:.3f} s, {taps} tap(s)")
            released = pe_open - sim.potential_energy()
            if released > 0 and sim.kinetic_energy() < settle_ke_fraction * released:
                settled = True
                break
        elif now - last_change > jam_window and not lifted:
            if taps >= max_taps:
                # an arch of a few large grains across the tip can outlast any tap (in 2D
                # the tip is only a few grains wide): lift the funnel away, as the lab
                # would clear it, so the pile receives the whole sample
                for wl in walls:
                    sim.remove_wall(wl)
                lifted = True
                log.append(f"funnel lifted away: {grains_in} grain(s) still in it after "
                           f"{taps} taps")
                continue
            _tap(sim, walls, tap_v, tap_duration, steps_for)
            taps += 1
            last_change = sim.time
    settle_s = sim.time - t_open
    snap = sim.snapshot()
    ke = sim.kinetic_energy()
    released = pe_open - sim.potential_energy()
    in_funnel = (snap.y > y_gate - 0.5 * spacing) & (np.abs(snap.x) < 0.5 * g.top_diameter
                                                     + spacing)
    left = _count_grains(snap, in_funnel)
    on_plate = (snap.y > 0.0) & (np.abs(snap.x) <= L)
    if not lifted:
        # with the funnel gone, grains in its region are the top of the heap: measured with it
        on_plate &= ~in_funnel
    lost = _count_grains(snap, snap.y < 0.0) + escaped
    log.append(f"end: t={sim.time:.3f} s, steps={sim.step}, KE={ke:.3e} J, "
               f"PE released={released:.3e} J, settled={settled}, lost={lost}")
    wall = time.perf_counter() - t_wall
    phases = {"setup_and_fill_s": wall_fill,
              "pour_s": wall_pour if math.isfinite(wall_pour) else wall - wall_fill,
              "settle_s": (wall - wall_fill - wall_pour) if math.isfinite(wall_pour) else 0.0,
              "engine_after_gate_s": wall_engine, "checks_after_gate_s": wall_checks}
    return PourResult(
        x=np.array(snap.x), y=np.array(snap.y), r=np.array(snap.r),
        clump=np.array(snap.clump), on_plate=on_plate, n_grains=n, n_disks=int(snap.x.size),
        phase_wall_s=phases, peak_overlap=float(sim.peak_overlap()), funnel_lifted=lifted,
        steps=int(sim.step), dt=float(dt), simulated_s=float(sim.time), fill_s=float(fill_s),
        pour_s=float(pour_s), settle_s=float(settle_s), taps=taps, lost=lost,
        left_in_funnel=left, settled=settled, jammed=left > 0 and not lifted, ke_final=float(ke),
        pe_released=float(released), wall_s=wall, steps_per_s=sim.step / max(wall, 1e-9),
        snapshot=snap if keep_snapshot else None, log=tuple(log))


def _trough_width(depth):
    """Width of one catch trough, m (it also sets how far out a grain has escaped)."""
    return max(0.15, 5 * depth)


def _add_troughs(sim, half_width, depth, material):
    """V-shaped catch troughs beyond both plate ends: a grain that leaves the plate drops in
    and wedges at the bottom (on a flat tray a plain disk would roll for ever and keep the
    kinetic energy up)."""
    w = _trough_width(depth)
    for s in (-1.0, 1.0):
        x0 = s * half_width
        sim.add_polyline([(x0, -1e-3), (x0 + s * 0.5 * w, -depth - 0.5 * w),
                          (x0 + s * w, -1e-3), (x0 + s * w, 0.5 * w)], material=material)


def _escape_box(half_width, depth, top):
    """(xmin, ymin, xmax, ymax), m: beyond it a grain has cleared the catch troughs and would
    fall for ever (it would keep the kinetic energy up and stretch the neighbour grid)."""
    w = _trough_width(depth)
    reach = half_width + w + 0.05
    return (-reach, -depth - w - 0.05, reach, top)


def _count_grains(snap, mask) -> int:
    """Grains (a clump counts once) among the disks selected by ``mask``."""
    clump = np.asarray(snap.clump)[mask]
    return int(np.sum(clump < 0) + np.unique(clump[clump >= 0]).size)


def _tap(sim, walls, speed, duration, steps_for):
    """Shake the funnel sideways (+v, -v, -v, +v) and bring it back where it was."""
    for v in (speed, -speed, -speed, speed):
        for w in walls:
            sim.set_wall_velocity(w, (v, 0.0))
        sim.run(steps=steps_for(duration))
    for w in walls:
        sim.set_wall_velocity(w, (0.0, 0.0))
