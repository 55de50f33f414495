"""The peers' plain-disk pile pour (``shared/peers/repose_lammps.in``), on the dem API.

Disks (radius uniform in 0.42-1.19 mm by default) are inserted in batches into a 9 mm wide
region 200-250 mm above a 600 mm floor, moving down at 2 m/s, as LAMMPS ``fix pour`` does
(about 27 disks per insertion, one insertion every 6,752 steps of 3.5e-6 s = 23.6 ms). A batch
is inserted only when the previous one has left the region. After the last batch the pile
settles until the kinetic energy is below ``settle_ke_fraction`` of the potential energy
released (LAMMPS stops at 1e-11 J per disk instead; both are reported).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from dem.scenarios.funnel import (
    ContactSpec,
    PourResult,
    _add_troughs,
    _count_grains,
    _escape_box,
)

__all__ = ["PeersGeometry", "peers_pour"]


@dataclass(frozen=True)
class PeersGeometry:
    """Release region and floor of the LAMMPS reference pour, metres."""

    region_half_width: float = 4.5e-3
    region_bottom: float = 0.200
    region_top: float = 0.250
    floor_half_width: float = 0.300
    insert_every: float = 6752 * 3.5e-6
    batch: int = 27
    insert_speed: float = 2.0
    tray_depth: float = 0.03


def peers_pour(radius, *, density: float = 2650.0, friction: float = 0.6,
               base_friction: float | None = None, contact: ContactSpec | None = None,
               geometry: PeersGeometry = PeersGeometry(),
               effects: dict | None = None, settle_ke_fraction: float = 1e-5,
               max_time: float = 6.0, check_interval: float = 0.01, inertia: str = "sphere",
               skin: float | None = None, dt_fraction: float = 0.3,
               seed: int = 0, threads: int = 1, keep_snapshot: bool = True) -> PourResult:
    """Pour plain disks of the given radii (m) as the peers' LAMMPS script does.

    ``inertia="sphere"``: LAMMPS gives the disks sphere masses (4/3 pi r^3 rho, atom_style
    sphere); it integrates them with ``fix nve/sphere disc`` (I = m r^2 / 2) where ours uses
    I = 2/5 m r^2 (the engine's "disk" mode would give unit-thickness disk masses instead,
    1,700 times heavier at these sizes, so it is not the same pour).
    """

    contact = ContactSpec(tangential_damping=1.0) if contact is None else contact
    t_wall = time.perf_counter()
    rng = np.random.default_rng(seed)
    radius = np.asarray(radius, dtype=float)
    n = radius.size
    g = geometry
    sim = contact.simulation(radius, inertia=inertia, threads=threads, seed=seed, skin=skin)
    mat_kw = contact.material_kwargs()
    sand = sim.add_material("disk", density=density, **mat_kw)
    floor = sim.add_material("floor", density=density, **mat_kw)
    sim.set_pair(sand, sand, friction=friction, restitution=contact.restitution)
    sim.set_pair(sand, floor, friction=friction if base_friction is None else base_friction,
                 restitution=contact.restitution)
    for name, params in (effects or {}).items():
        sim.add_effect(name, **dict(params))
    L = g.floor_half_width
    sim.add_wall((-L, 0.0), (L, 0.0), material=floor)
    _add_troughs(sim, L, g.tray_depth, floor)

    cell = 2.0 * float(radius.max()) * 1.02
    ncol = max(1, int(2 * g.region_half_width // cell))
    nrow = max(1, int((g.region_top - g.region_bottom) // cell))
    xs = (np.arange(ncol) - 0.5 * (ncol - 1)) * cell
    ys = g.region_bottom + (np.arange(nrow) + 0.5) * cell
    cells = np.array([(x, y) for y in ys for x in xs])
    batch = min(g.batch, len(cells))

    log = []
    placed = 0
    next_insert = 0.0
    pe_released = 0.0
    pe_last = None
    settled = False
    pour_s = math.nan
    escape = _escape_box(L, g.tray_depth, g.region_top + 0.5)
    escaped = 0
    while True:
        if placed < n and sim.time >= next_insert - 1e-12:
            if sim.n_balls:
                snap = sim.snapshot(contacts=False)
                busy = bool(np.any(snap.y + snap.r > g.region_bottom - cell))
            else:
                busy = False
            if not busy:
                k = min(batch, n - placed)
                pick = rng.choice(len(cells), size=k, replace=False)
                r = radius[placed:placed + k]
                room = 0.5 * cell - r
                x = cells[pick, 0] + rng.uniform(-1, 1, k) * room
                y = cells[pick, 1] + rng.uniform(-1, 1, k) * room
                if pe_last is not None:
                    pe_released += pe_last - sim.potential_energy()
                sim.add_balls(x, y, r, material=sand, vx=np.zeros(k),
                              vy=np.full(k, -g.insert_speed))
                if placed == 0 and contact.dt:
                    crit = sim.critical_time_step()
                    if contact.dt > dt_fraction * crit:
                        sim.set_dt(dt_fraction * crit)
                        log.append(f"time step capped at {dt_fraction} x critical {crit:.3g} s")
                pe_last = sim.potential_energy()
                placed += k
                next_insert = sim.time + g.insert_every
                if placed == n:
                    pour_s = sim.time
        if sim.step == 0 and sim.n_balls == 0:  # pragma: no cover - n == 0 guarded by caller
            break
        sim.run(steps=max(1, int(round(check_interval / (sim.dt or contact.dt)))))
        # LAMMPS deletes atoms that leave its box; a disk thrown over a trough here would fall
        # for ever, keep the kinetic energy above the settle criterion and stretch the grid
        escaped += sum(sim.remove_outside(*escape))
        if placed == n:
            released = pe_released + (pe_last - sim.potential_energy())
            if released > 0 and sim.kinetic_energy() < settle_ke_fraction * released:
                settled = True
                break
            if sim.time - pour_s > max_time:
                break
    snap = sim.snapshot()
    ke = sim.kinetic_energy()
    released = pe_released + (pe_last - sim.potential_energy())
    on_plate = (snap.y > 0.0) & (np.abs(snap.x) <= L)
    lost = _count_grains(snap, snap.y < 0.0) + escaped
    log.append(f"pour done at {pour_s:.3f} s; end t={sim.time:.3f} s, steps={sim.step}, "
               f"KE={ke:.3e} J (per disk {ke / n:.2e}), settled={settled}, lost={lost}")
    wall = time.perf_counter() - t_wall
    return PourResult(
        x=np.array(snap.x), y=np.array(snap.y), r=np.array(snap.r),
        clump=np.array(snap.clump), on_plate=on_plate, n_grains=n, n_disks=int(snap.x.size),
        steps=int(sim.step), dt=float(sim.dt), simulated_s=float(sim.time), fill_s=0.0,
        pour_s=float(pour_s), settle_s=float(sim.time), taps=0, lost=lost, left_in_funnel=0,
        settled=settled, jammed=False, ke_final=float(ke), pe_released=float(released),
        wall_s=wall, steps_per_s=sim.step / max(wall, 1e-9),
        snapshot=snap if keep_snapshot else None, log=tuple(log),
        peak_overlap=float(sim.peak_overlap()))
