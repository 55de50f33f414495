"""The orchestrator: bodies, walls, materials, effects, and the run loop.

Validation and bookkeeping happen here in plain Python; the time stepping happens in one
composed Numba kernel (``dem._codegen``) called for blocks of many steps.
"""

import json
import math
import os
import time as _time
import warnings

import numpy as np

from dem import _codegen
from dem.clumps import clump_mass_properties
from dem.contact_laws import hertz_alpha, zeta_from_restitution
from dem.effects import get_effect
from dem.errors import DEMInputError, InstabilityError
from dem.snapshot import Snapshot
from dem.threads import ThreadChooser, cores_free

_BETA = {"sphere": 0.4, "disk": 0.5}
_NP = 5  # pair-table columns: kcoef, scoef, mu, damping factor D, tangential damping fraction
#: An automatic skin stays within these multiples of the median ball radius, and is
#: re-chosen every this many steps (or four rebuilds, if sooner).
AUTO_SKIN_RANGE = (0.05, 2.0)
AUTO_SKIN_WINDOW = 3000
_CORE_HIST = 2  # history slots of the core: shear force, last normal force


def _arr(v, n, name, default=0.0):
    if v is None:
        return np.full(n, float(default))
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    a = a.reshape(-1)
    if a.shape[0] != n:
        raise DEMInputError(f"{name}: expected {n} values, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise DEMInputError(f"{name}: values must be finite")
    return a


class Simulation:
    """A 2D DEM simulation (see docs/dem_api.md for the whole API).

    Parameters
    ----------
    contact : {"hertz", "linear"}
        Normal law: Hertz-Mindlin from (G, nu) or linear springs (kn, ks).
    gravity : (float, float)
        Body-force acceleration, m/s^2.
    local_damping : float
        PFC local damping coefficient alpha in [0, 1) (0 = off).
    dt : float or None
        Time step, s; None = ``dt_safety * critical_time_step()``.
    dt_safety : float
        Factor on the critical time step (default 0.1).
    inertia : {"sphere", "disk"}
        Mass and moment of inertia of spheres (PFC default) or of unit-thickness disks.
    skin : float, "auto" or None
        Verlet skin, m (default 0.2 * smallest radius); "auto" starts at half the median
        radius and re-chooses it as the run goes from its rebuild rate and listed pairs
        (:mod:`dem.skin`; the result is the same whatever the skin).
    threads : int
        Number of fixed force chunks (1 = serial kernel; 2 = two-thread kernel). The result
        depends on this number only; each kernel call runs the chunks on all the threads
        or on one, whichever the run has timed faster (:mod:`dem.threads`,
        :meth:`thread_use`).
    seed : int
        Recorded with the state (the engine itself draws no random numbers).
    max_overlap : float
        Overlap / smaller body radius above which the run stops as unstable (a clump
        member is measured against its clump's largest member, not its own radius).
    tangential_damping : float
        Viscous shear damping as a fraction of the normal damping coefficient.

    Examples
    --------
    >>> sim = Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-5)
    >>> m = sim.add_material("glass", density=2500.0, kn=1e5, ks=1e5)
    >>> ids = sim.add_balls([0.0], [0.0], [1e-3], material=m, vx=[1.0])
    >>> sim.run(steps=100)
    100
    >>> round(float(sim.snapshot().x[0]), 6)  # x = v t = 1 m/s * 100 * 1e-5 s
    0.001
    """

    def __init__(self, contact="hertz", gravity=(0.0, -9.81), local_damping=0.0, dt=None,
                 dt_safety=0.1, inertia="sphere", skin=None, threads=1, seed=0,
                 max_overlap=0.5, tangential_damping=0.0):
        if contact not in ("hertz", "linear"):
            raise DEMInputError(f"contact: expected 'hertz' or 'linear', got {contact!r}")
        if inertia not in _BETA:
            raise DEMInputError(f"inertia: expected 'sphere' or 'disk', got {inertia!r}")
        if not 0.0 <= local_damping < 1.0:
            raise DEMInputError("local_damping: expected 0 <= alpha < 1")
        if dt is not None and not dt > 0:
            raise DEMInputError("dt: expected a positive time step in s or None")
        if int(threads) < 1:
            raise DEMInputError("threads: expected >= 1")
        if not (skin is None or skin == "auto" or (isinstance(skin, (int, float)) and skin > 0)):
            raise DEMInputError(f"skin: expected a positive length in m, 'auto' or None, "
                                f"got {skin!r}")
        if int(threads) > 1:
            # A step has two parallel regions tens of microseconds apart. A thread done
            # first either sleeps (OMP_WAIT_POLICY=PASSIVE: a wake-up each time, two threads
            # 0.69-1.09x of one idle) or spins, holding its core. Beside one other busy
            # process a partner descheduled from the other core then finishes only when the
            # spinner's time slice ends: spinning 100,000 iterations (the setting until
            # 2026-12-23) ran two threads at 0.02-0.03x of one there, 1,000 at 0.38-0.45x,
            # while idle 1,000 kept most of the gain (1.17-1.41x against 1.13-1.62x; N
            # 2,000-8,000 disks, benchmarks/omp_wait.py, benchmarks/README.md). GNU and
            # LLVM/Intel OpenMP read different variables; a user's own settings win. Only
            # effective before the first parallel kernel runs in this process.
            if "OMP_WAIT_POLICY" not in os.environ:
                os.environ.setdefault("GOMP_SPINCOUNT", "1000")
                os.environ.setdefault("KMP_BLOCKTIME", "1")
        self.contact = contact
        self.gravity = (float(gravity[0]), float(gravity[1]))
        self.local_damping = float(local_damping)
        self._dt_user = dt
        self.dt = dt
        self.dt_safety = float(dt_safety)
        self.inertia = inertia
        self.skin = skin
        self.threads = int(threads)
        self.seed = int(seed)
        self.max_overlap = float(max_overlap)
        self.tangential_damping = float(tangential_damping)
        self.step = 0
        self.time = 0.0
        self._materials = []
        self._pairs = {}
        self._coef = {}
        self._effects = []
        z = np.zeros(0)
        zi = np.zeros(0, np.int64)
        # balls (every disk, free or clump member)
        # rchk: the radius the overlap check measures against: the ball's own for a free
        # ball, its clump's largest member for a clump member (a small member half buried
        # in its own clump may legitimately overlap a neighbour by more than its radius)
        self._b = {k: z.copy() for k in ("x", "y", "vx", "vy", "w", "th", "r", "rchk", "inv_m",
                                           "inv_I", "mb", "m_el", "I_el", "xref", "yref",
                                           "ih2", "dx0", "dy0")}
        self._b["mat"] = zi.copy()
        self._b["clump"] = zi.copy()
        # ccs, csn: cos and sin of cth, advanced with the angle (dem.integration.rotate)
        self._c = {k: z.copy() for k in ("cx", "cy", "cvx", "cvy", "cw", "cth", "ccs", "csn",
                                           "c_inv_m", "c_inv_I", "c_mass", "c_I")}
        self._c["c_start"] = zi.copy()
        self._c["c_count"] = zi.copy()
        self._c["c_members"] = zi.copy()
        self._w = {k: z.copy() for k in ("wax", "way", "wbx", "wby", "wvx", "wvy", "wdisp")}
        for k in ("wmat", "wprev", "wnext", "wact"):
            self._w[k] = zi.copy()
        self._nh = _CORE_HIST
        self._lists = [zi.copy(), zi.copy(), np.zeros((0, self._nh)),
                       zi.copy(), zi.copy(), np.zeros((0, self._nh))]
        self._force_rebuild = True
        self._kernel = None
        self._dirty = True
        self._wf = np.zeros((1, 0, 2))
        self._stats = {"rebuilds": 0, "peak_overlap": 0.0}
        self._chooser = None

    # ------------------------------------------------------------------ sizes
    @property
    def n_balls(self):
        return self._b["x"].shape[0]

    @property
    def n_clumps(self):
        return self._c["cx"].shape[0]

    @property
    def n_walls(self):
        return self._w["wax"].shape[0]

    # ------------------------------------------------------------- materials
    def add_material(self, name, density, shear_modulus=None, poisson=0.3,
                     youngs_modulus=None, kn=None, ks=None):
        """Add a material; returns its id. See docs/dem_api.md (Materials and pairs)."""
        if not density > 0:
            raise DEMInputError(f"material {name!r}: density must be > 0 kg/m^3")
        if self.contact == "hertz":
            if shear_modulus is None and youngs_modulus is None:
                raise DEMInputError(
                    f"material {name!r}: the hertz law needs shear_modulus or youngs_modulus (Pa)")
            if not -1.0 < poisson < 0.5:
                raise DEMInputError(f"material {name!r}: poisson must be in (-1, 0.5)")
            if shear_modulus is None:
                shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson))
            if not shear_modulus > 0:
                raise DEMInputError(f"material {name!r}: shear_modulus must be > 0 Pa")
        else:
            if kn is None or ks is None or not (kn > 0 and ks >= 0):
                raise DEMInputError(
                    f"material {name!r}: the linear law needs kn > 0 and ks >= 0 (N/m)")
        self._materials.append({"name": str(name), "density": float(density),
                                "G": None if shear_modulus is None else float(shear_modulus),
                                "nu": float(poisson), "kn": kn, "ks": ks})
        self._dirty = True
        return len(self._materials) - 1

    def _material_id(self, m):
        if isinstance(m, str):
            for k, mat in enumerate(self._materials):
                if mat["name"] == m:
                    return k
            raise DEMInputError(f"material: no material named {m!r}")
        m = int(m)
        if not 0 <= m < len(self._materials):
            raise DEMInputError(f"material: id {m} not defined (add_material first)")
        return m

    def set_pair(self, a, b, friction=0.5, restitution=1.0, damping=None, normal_coef=None,
                 shear_coef=None):
        """Friction coefficient and restitution of the material pair (a, b), symmetric.

        ``damping`` overrides the damping factor D of ``c_n = D sqrt(m* k)`` (Hertz: alpha;
        linear: 2 zeta) instead of deriving it from ``restitution``. ``normal_coef`` and
        ``shear_coef`` override the pair stiffness coefficients mixed from the materials
        (Hertz: E* and G* in Pa; linear: kn and ks in N/m), e.g. to reproduce another code's
        convention.
        """
        a, b = self._material_id(a), self._material_id(b)
        if not friction >= 0:
            raise DEMInputError("set_pair: friction must be >= 0")
        if not 0.0 < restitution <= 1.0:
            raise DEMInputError("set_pair: restitution must be in (0, 1]")
        if damping is not None and not damping >= 0:
            raise DEMInputError("set_pair: damping must be >= 0")
        for name, v in (("normal_coef", normal_coef), ("shear_coef", shear_coef)):
            if v is not None and not v > 0:
                raise DEMInputError(f"set_pair: {name} must be > 0")
        key = (min(a, b), max(a, b))
        self._pairs[key] = (float(friction), float(restitution),
                            None if damping is None else float(damping))
        self._coef[key] = (normal_coef, shear_coef)
        self._dirty = True

    def _pair_props(self, a, b):
        return self._pairs.get((min(a, b), max(a, b)), (0.5, 1.0, None))

    def _pair_table(self):
        nm = len(self._materials)
        P = np.zeros((max(nm, 1), max(nm, 1), _NP))
        for a in range(nm):
            for b in range(nm):
                A, B = self._materials[a], self._materials[b]
                mu, e, damping = self._pair_props(a, b)
                if self.contact == "hertz":
                    ea = 2.0 * A["G"] * (1.0 + A["nu"])
                    eb = 2.0 * B["G"] * (1.0 + B["nu"])
                    P[a, b, 0] = 1.0 / ((1.0 - A["nu"] ** 2) / ea + (1.0 - B["nu"] ** 2) / eb)
                    P[a, b, 1] = 1.0 / ((2.0 - A["nu"]) / A["G"] + (2.0 - B["nu"]) / B["G"])
                    P[a, b, 3] = hertz_alpha(e) if damping is None else damping
                else:
                    P[a, b, 0] = A["kn"] * B["kn"] / (A["kn"] + B["kn"])
                    sa, sb = A["ks"], B["ks"]
                    P[a, b, 1] = 0.0 if sa + sb == 0 else sa * sb / (sa + sb)
                    P[a, b, 3] = 2.0 * zeta_from_restitution(e)
                kc, sc = self._coef.get((min(a, b), max(a, b)), (None, None))
                if kc is not None:
                    P[a, b, 0] = kc
                if sc is not None:
                    P[a, b, 1] = sc
                P[a, b, 2] = mu
                P[a, b, 4] = self.tangential_damping
        return P

    # ----------------------------------------------------------------- balls
    def _mass(self, r, rho):
        if self.inertia == "sphere":
            m = rho * 4.0 / 3.0 * math.pi * r**3
        else:
            m = rho * math.pi * r**2
        return m, _BETA[self.inertia] * m * r**2

    def _append_balls(self, x, y, r, mat, clump, vx, vy, w, th, mb, inv_m, inv_I, m_el, I_el,
                      dx0, dy0, rchk=None):
        b = self._b
        new = {"x": x, "y": y, "r": r, "rchk": r if rchk is None else rchk, "vx": vx,
               "vy": vy, "w": w, "th": th, "mb": mb,
               "inv_m": inv_m, "inv_I": inv_I, "m_el": m_el, "I_el": I_el, "xref": x.copy(),
               "yref": y.copy(), "ih2": np.zeros(x.shape[0]), "dx0": dx0, "dy0": dy0,
               "mat": np.full(x.shape[0], mat, np.int64), "clump": clump.astype(np.int64)}
        start = self.n_balls
        for k, v in new.items():
            b[k] = np.concatenate([b[k], np.asarray(v, dtype=b[k].dtype)])
        self._force_rebuild = True
        self._dirty = True
        return np.arange(start, self.n_balls)

    def add_balls(self, x, y, r, material, vx=None, vy=None, omega=None, beta=None):
        """Add free balls (disks) at (x, y) m with radii r m; returns their ids.

        ``beta`` overrides the inertia factor ``I = beta m r^2`` (default 2/5 for spheres, 1/2
        for disks; LAMMPS ``fix nve/sphere disc`` uses sphere mass with beta = 1/2).
        """
        mat = self._material_id(material)
        x = np.atleast_1d(np.asarray(x, dtype=float)).reshape(-1)
        n = x.shape[0]
        y = _arr(y, n, "y")
        r = _arr(r, n, "r")
        x = _arr(x, n, "x")
        if np.any(r <= 0):
            raise DEMInputError("r: radii must be > 0 m")
        m, inertia = self._mass(r, self._materials[mat]["density"])
        if beta is not None:
            if not beta > 0:
                raise DEMInputError("beta: must be > 0")
            inertia = float(beta) * m * r**2
        return self._append_balls(x, y, r, mat, np.full(n, -1), _arr(vx, n, "vx"),
                                  _arr(vy, n, "vy"), _arr(omega, n, "omega"), np.zeros(n), m,
                                  1.0 / m, 1.0 / inertia, m, inertia, np.zeros(n), np.zeros(n))

    def add_clumps(self, templates, template_index, x, y, angle=0.0, scale=1.0, material=0,
                   vx=None, vy=None, omega=None):
        """Add rigid clumps built from member-disk templates; returns clump ids.

        See docs/dem_api.md. Mass and inertia are those of the union of the members
        (:func:`dem.clump_mass_properties`); members of one clump never contact each other.
        """
        mat = self._material_id(material)
        rho = self._materials[mat]["density"]
        tpl = []
        for k, t in enumerate(templates):
            a = np.asarray(t, dtype=float)
            if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 1 or np.any(a[:, 2] <= 0):
                raise DEMInputError(f"templates[{k}]: expected an (n, 3) array of [x, y, r>0]")
            tpl.append(a)
        ti = np.atleast_1d(np.asarray(template_index, dtype=np.int64)).reshape(-1)
        n = ti.shape[0]
        if np.any(ti < 0) or np.any(ti >= len(tpl)):
            raise DEMInputError("template_index: values must index templates")
        x = _arr(x, n, "x")
        y = _arr(y, n, "y")
        ang = _arr(angle, n, "angle")
        sc = _arr(scale, n, "scale", 1.0)
        if np.any(sc <= 0):
            raise DEMInputError("scale: values must be > 0")
        vx, vy, om = _arr(vx, n, "vx"), _arr(vy, n, "vy"), _arr(omega, n, "omega")
        props = [clump_mass_properties(t, 1.0, inertia=self.inertia) for t in tpl]
        # mass scales with length^2 (disk) or length^3 (sphere); inertia with one power more
        pm = 2 if self.inertia == "disk" else 3
        first = self.n_clumps
        for k in range(n):
            t = tpl[ti[k]]
            m1, cen, i1 = props[ti[k]]
            s = sc[k]
            mass = rho * m1 * s**pm
            inert = rho * i1 * s ** (pm + 2)
            off = (t[:, :2] - cen) * s
            rr = t[:, 2] * s
            cs, sn = math.cos(ang[k]), math.sin(ang[k])
            ox = cs * off[:, 0] - sn * off[:, 1]
            oy = sn * off[:, 0] + cs * off[:, 1]
            cid = self.n_clumps
            nm = t.shape[0]
            m_el, I_el = self._mass(rr, rho)
            ids = self._append_balls(
                x[k] + ox, y[k] + oy, rr, mat, np.full(nm, cid), vx[k] - om[k] * oy,
                vy[k] + om[k] * ox, np.full(nm, om[k]), np.full(nm, ang[k]),
                np.full(nm, mass), np.zeros(nm), np.zeros(nm), m_el, I_el, off[:, 0],
                off[:, 1], rchk=np.full(nm, rr.max()))
            c = self._c
            vals = {"cx": x[k], "cy": y[k], "cvx": vx[k], "cvy": vy[k], "cw": om[k],
                    "cth": ang[k], "ccs": cs, "csn": sn, "c_inv_m": 1.0 / mass,
                    "c_inv_I": 1.0 / inert,
                    "c_mass": mass, "c_I": inert, "c_start": c["c_members"].shape[0],
                    "c_count": nm}
            for key, v in vals.items():
                c[key] = np.concatenate([c[key], np.asarray([v], dtype=c[key].dtype)])
            c["c_members"] = np.concatenate([c["c_members"], ids.astype(np.int64)])
        return np.arange(first, self.n_clumps)

    def clump_members(self, cid):
        """Ball ids of the members of clump ``cid``."""
        c = self._c
        s = int(c["c_start"][cid])
        return c["c_members"][s:s + int(c["c_count"][cid])].copy()

    def renumber(self):
        """Renumber the balls and clumps along space, row by row (:mod:`dem.renumber`).

        Ball and clump ids change (a clump's members stay together); positions, velocities,
        the neighbour lists and their contact history are carried over. Worth it on several
        threads, where a thread's contacts then mostly involve the balls it advances itself.
        A run renumbered at the same points gives the same result.

        Returns
        -------
        numpy.ndarray
            The new id of every old ball.
        """
        from dem.renumber import renumber

        return renumber(self)

    def remove_balls(self, ids):
        """Delete free balls (e.g. ones that left the region of interest); returns how many.

        Ball ids above a removed one shift down (ids are array positions); clump members
        cannot be removed this way (use :meth:`remove_clumps`).
        """
        ids = np.unique(np.asarray(ids, dtype=np.int64).reshape(-1))
        if ids.size == 0:
            return 0
        if ids.min() < 0 or ids.max() >= self.n_balls:
            raise DEMInputError("remove_balls: ids out of range")
        if np.any(self._b["clump"][ids] >= 0):
            raise DEMInputError("remove_balls: clump members; use remove_clumps")
        keep = np.ones(self.n_balls, bool)
        keep[ids] = False
        self._compact(keep, np.ones(self.n_clumps, bool))
        return int(ids.size)

    def remove_clumps(self, cids):
        """Delete whole clumps (and their member balls); returns how many."""
        cids = np.unique(np.asarray(cids, dtype=np.int64).reshape(-1))
        if cids.size == 0:
            return 0
        if cids.min() < 0 or cids.max() >= self.n_clumps:
            raise DEMInputError("remove_clumps: ids out of range")
        keep_c = np.ones(self.n_clumps, bool)
        keep_c[cids] = False
        keep = ~np.isin(self._b["clump"], cids)
        self._compact(keep, keep_c)
        return int(cids.size)

    def _compact(self, keep, keep_c):
        b, c = self._b, self._c
        newid = np.cumsum(keep) - 1
        newcid = np.cumsum(keep_c) - 1
        for k in b:
            b[k] = b[k][keep].copy()
        cl = b["clump"]
        if newcid.size:
            b["clump"] = np.where(cl >= 0, newcid[np.maximum(cl, 0)], -1).astype(np.int64)
        counts = c["c_count"][keep_c]
        members = []
        for k in np.flatnonzero(keep_c):
            s = c["c_start"][k]
            members.append(newid[c["c_members"][s:s + c["c_count"][k]]])
        for k in c:
            if k not in ("c_start", "c_members"):
                c[k] = c[k][keep_c].copy()
        c["c_count"] = counts.astype(np.int64)
        c["c_start"] = (np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
                        if counts.size else np.zeros(0, np.int64))
        c["c_members"] = (np.concatenate(members).astype(np.int64) if members
                          else np.zeros(0, np.int64))
        pi, pj, ph, qi, qw, qh = self._lists
        sp = keep[pi] & keep[pj] if pi.size else np.zeros(0, bool)
        sq = keep[qi] if qi.size else np.zeros(0, bool)
        self._lists = [newid[pi[sp]].astype(np.int64), newid[pj[sp]].astype(np.int64),
                       ph[sp].copy(), newid[qi[sq]].astype(np.int64), qw[sq].copy(),
                       qh[sq].copy()]
        self._force_rebuild = True
        self._dirty = True

    def remove_outside(self, xmin, ymin, xmax, ymax):
        """Delete free balls and clumps whose centre is outside the box; returns (balls, clumps).

        Call it from ``run(until=...)`` to drop grains that rolled off a plate (they would
        otherwise fall for ever and stretch the neighbour grid).
        """
        b, c = self._b, self._c
        out = (b["x"] < xmin) | (b["x"] > xmax) | (b["y"] < ymin) | (b["y"] > ymax)
        nb = self.remove_balls(np.flatnonzero(out & (b["clump"] < 0)))
        oc = (c["cx"] < xmin) | (c["cx"] > xmax) | (c["cy"] < ymin) | (c["cy"] > ymax)
        nc = self.remove_clumps(np.flatnonzero(oc))
        return nb, nc

    # ----------------------------------------------------------------- walls
    def add_wall(self, p0, p1, material, velocity=(0.0, 0.0)):
        """Add a two-sided line-segment wall from p0 to p1 (m); returns its id."""
        return self._add_segments([p0, p1], material, velocity)[0]

    def add_polyline(self, points, material, velocity=(0.0, 0.0)):
        """Add joined segments through ``points``; returns their wall ids (thesis Fig. 6.3)."""
        if len(points) < 2:
            raise DEMInputError("add_polyline: points needs at least two (x, y) points")
        return self._add_segments(points, material, velocity)

    def _add_segments(self, pts, material, velocity):
        mat = self._material_id(material)
        pts = np.asarray(pts, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
            raise DEMInputError("wall points: expected finite (x, y) pairs in m")
        v = np.asarray(velocity, dtype=float).reshape(2)
        ids = []
        w = self._w
        for k in range(pts.shape[0] - 1):
            a, b = pts[k], pts[k + 1]
            if np.hypot(*(b - a)) == 0:
                raise DEMInputError("wall points: a segment has zero length")
            wid = self.n_walls
            prev = wid - 1 if k > 0 else -1
            if prev >= 0:
                w["wnext"][prev] = wid
            vals = {"wax": a[0], "way": a[1], "wbx": b[0], "wby": b[1], "wvx": v[0],
                    "wvy": v[1], "wdisp": 0.0, "wmat": mat, "wprev": prev, "wnext": -1,
                    "wact": 1}
            for key, val in vals.items():
                w[key] = np.concatenate([w[key], np.asarray([val], dtype=w[key].dtype)])
            ids.append(wid)
        self._force_rebuild = True
        self._dirty = True
        return ids

    def remove_wall(self, wall):
        """Deactivate a wall: it stops interacting from the next step (contacts dropped)."""
        wall = int(wall)
        if not 0 <= wall < self.n_walls:
            raise DEMInputError(f"remove_wall: no wall {wall}")
        w = self._w
        w["wact"][wall] = 0
        # neighbours no longer share this joint
        p, q = w["wprev"][wall], w["wnext"][wall]
        if p >= 0:
            w["wnext"][p] = -1
        if q >= 0:
            w["wprev"][q] = -1
        w["wprev"][wall] = -1
        w["wnext"][wall] = -1
        self._force_rebuild = True

    def set_wall_velocity(self, wall, velocity):
        """Prescribe the velocity (m/s) of a wall from the next step on."""
        v = np.asarray(velocity, dtype=float).reshape(2)
        self._w["wvx"][int(wall)] = v[0]
        self._w["wvy"][int(wall)] = v[1]

    # --------------------------------------------------------------- effects
    def add_effect(self, name, **params):
        """Switch on a registered effect by name (see ``dem.available_effects()``)."""
        cls = get_effect(name)
        eff = cls(**params)
        if cls.kind == "config":
            eff.configure(self)
        self._effects.append(eff)
        self._dirty = True
        nh = _CORE_HIST + sum(e.n_history for e in self._effects if e.kind == "contact")
        if nh != self._nh:
            pad = nh - self._nh
            L = self._lists
            L[2] = np.concatenate([L[2], np.zeros((L[2].shape[0], pad))], axis=1)
            L[5] = np.concatenate([L[5], np.zeros((L[5].shape[0], pad))], axis=1)
            self._nh = nh
        return eff

    # ------------------------------------------------------------- time step
    def critical_time_step(self):
        """Critical time step, s.

        Linear law: ``min sqrt(m / kn_max)`` over bodies (PFC's estimate), kn_max the stiffest
        pair the body's material takes part in. Hertz law: the smallest Rayleigh time
        ``pi r sqrt(rho_eff / G) / (0.1631 nu + 0.8766)`` over balls, where a free ball has
        ``rho_eff = rho``. A clump member is not a free sphere of its own size: a force on its
        surface moves the whole clump, whose effective mass there is
        ``m_eff = 1 / (1/M + d^2/I)`` (M, I the clump's mass and inertia, d the distance from
        the clump's centroid to the member's far edge), so ``rho_eff = rho m_eff / m_own``
        (``m_own`` the member's mass as a free ball). The time step scales as ``sqrt(m/k)``,
        hence as ``sqrt(rho_eff)``; without this a small member of a large clump would set a
        step several times too short (Rayleigh-time rule: Li et al. 2005, Powder Technol.).
        """
        if self.n_balls == 0:
            raise DEMInputError("critical_time_step: no balls")
        b = self._b
        mats = self._materials
        if self.contact == "hertz":
            r = b["r"]
            rho = np.array([mats[m]["density"] for m in b["mat"]])
            g_mod = np.array([mats[m]["G"] for m in b["mat"]])
            nu = np.array([mats[m]["nu"] for m in b["mat"]])
            m_own = self._mass(r, rho)[0]
            m_eff = m_own.copy()
            mem = b["clump"] >= 0
            if mem.any():
                c = self._c
                k = b["clump"][mem]
                d = np.hypot(b["x"][mem] - c["cx"][k], b["y"][mem] - c["cy"][k]) + r[mem]
                m_eff[mem] = 1.0 / (1.0 / c["c_mass"][k] + d * d / c["c_I"][k])
            rho_eff = rho * m_eff / m_own
            tr = math.pi * r * np.sqrt(rho_eff / g_mod) / (0.1631 * nu + 0.8766)
            return float(tr.min())
        P = self._pair_table()
        kmax = P[:, :, 0].max(axis=1)
        k_ball = kmax[b["mat"]]
        m_ball = b["mb"]
        dt = np.sqrt(m_ball / k_ball).min()
        # rotation of clumps: I / (k r_max^2)
        for k in range(self.n_clumps):
            mem = self.clump_members(k)
            dist = np.hypot(b["x"][mem] - self._c["cx"][k], b["y"][mem] - self._c["cy"][k])
            rr = (dist + b["r"][mem]).max()
            dt = min(dt, math.sqrt(self._c["c_I"][k] / (k_ball[mem].max() * rr * rr)))
        return float(dt)

    def set_dt(self, dt):
        """Set the time step (s) explicitly."""
        if not dt > 0:
            raise DEMInputError("set_dt: dt must be > 0 s")
        self._dt_user = float(dt)
        self.dt = float(dt)

    def _build(self):
        if not self._materials:
            raise DEMInputError("no materials: call add_material first")
        self._P = self._pair_table()
        kern_eff = []
        base = _CORE_HIST
        for e in self._effects:
            if e.kind in ("contact", "body"):
                kern_eff.append((_Spec(e.kind, e.kernel, e.kernel_path), base))
                if e.kind == "contact":
                    base += e.n_history
        self._kernel = _codegen.compose(self.contact, kern_eff, self.threads)
        # the serial kernel runs the same chunks one after the other, bit for bit the same
        # result (dem.threads); Numba loads or compiles each at its first call, which the
        # chooser does not time
        self._serial = None
        if self.threads > 1:
            self._serial = _codegen.compose(self.contact, kern_eff, 1)
            if self._chooser is None:
                # on all the threads where the cores are free now, else on one; the
                # chooser's timings correct either start
                self._chooser = ThreadChooser(
                    self.threads, start=self.threads if cores_free(self.threads) else 1)
            else:
                self._chooser.restart()
            self._loaded = False
            load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
            if load > (os.cpu_count() or 1):
                warnings.warn(
                    f"threads={self.threads} with load average {load:.1f} above the "
                    f"{os.cpu_count()} cores: the per-step thread synchronisation is slower "
                    "than one thread on a busy machine; the run will time both and keep to "
                    "one thread while that is faster (the result is the same)",
                    RuntimeWarning, stacklevel=3)
        self._eff_params = tuple(e.pack(self) for e in self._effects
                                 if e.kind in ("contact", "body"))
        n = self.n_balls
        C = self.threads
        self._fx = np.zeros((C, n))
        self._fy = np.zeros((C, n))
        self._mz = np.zeros((C, n))
        self._wf = np.zeros((C, self.n_walls, 2))
        from dem.neighbours import pair_chunks

        self._pbounds = np.zeros(C + 1, np.int64)
        pair_chunks(self._lists[2], C, self._pbounds)
        if self._dt_user is None:
            self.dt = self.dt_safety * self.critical_time_step()
        if self.skin is None:
            self._skin = 0.2 * float(self._b["r"].min())
        elif self.skin == "auto":
            r_med = float(np.median(self._b["r"]))
            self._skin_range = (AUTO_SKIN_RANGE[0] * r_med, AUTO_SKIN_RANGE[1] * r_med)
            # a wall removed or balls added keep the skin the run has found
            old = getattr(self, "_skin", None)
            self._skin = self._clip_skin(0.5 * r_med if old is None else old)
            if getattr(self, "_skin_window", None) is None:
                self._skin_window = [0, 0]
        else:
            self._skin = float(self.skin)
        self._dirty = False

    # ------------------------------------------------------------------- run
    def run(self, steps=None, until=None, check_every=1000, progress=False):
        """Advance the simulation; returns the number of steps done.

        Parameters
        ----------
        steps : int or None
            Most steps to run.
        until : callable(sim) -> bool or None
            Stop when it returns True (called every ``check_every`` steps).
        check_every : int
            Steps per kernel call (and between ``until`` calls and energy checks).
        progress : bool
            Show a tqdm bar (stderr) with simulated time and steps/s.

        Raises
        ------
        InstabilityError
            Overlap beyond ``max_overlap``, NaN, or an energy blow-up (names step and cause).
        """
        if steps is None and until is None:
            raise DEMInputError("run: give steps, until, or both")
        if steps is not None and int(steps) < 0:
            raise DEMInputError("run: steps must be >= 0")
        if self.n_balls == 0:
            raise DEMInputError("run: no balls")
        check_every = max(1, int(check_every))
        if self._dirty or self._kernel is None or self._fx.shape[1] != self.n_balls \
                or self._wf.shape[1] != self.n_walls:
            self._build()
        total = None if steps is None else int(steps)
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=total, unit="step", dynamic_ncols=True, mininterval=0.5)
        moving = bool(np.any(self._w["wvx"] != 0) or np.any(self._w["wvy"] != 0))
        check_energy = not moving and self._effects_conservative()
        e_ref = None
        if check_energy:
            if self._force_rebuild:
                self._rebuild_lists()          # so the initial strain energy is counted
            e_ref = self._mech_energy()
        done = 0
        t0 = _time.perf_counter()
        try:
            while total is None or done < total:
                nb = check_every if total is None else min(check_every, total - done)
                k = self._call(nb)
                done += k
                if self.skin == "auto":
                    self._adapt_skin(k)
                if bar is not None:
                    bar.update(k)
                    rate = done / max(_time.perf_counter() - t0, 1e-9)
                    bar.set_postfix_str(f"t={self.time:.4g} s, {rate:.3g} steps/s")
                if check_energy:
                    self._check_energy(e_ref)
                if until is not None and until(self):
                    break
        finally:
            if bar is not None:
                bar.close()
        return done

    def _kernel_on(self, threads):
        """The step kernel for a call on ``threads`` threads: the parallel one, or for one
        thread the serial kernel over the same chunks (the parallel kernel on one thread
        ran 0.75-0.80x of it: each region's launch costs, N 2,000-8,000 disks)."""
        return self._kernel if threads > 1 else self._serial

    def _rebuild_lists(self):
        """Build the neighbour lists now, exactly as the kernel does at a rebuild."""
        from dem.neighbours import ball_skins, build_pairs_eff, build_wall_pairs_eff, pair_chunks

        b, w = self._b, self._w
        L = self._lists
        e = np.empty(self.n_balls)
        reach = np.empty(self.n_balls)
        ball_skins(b["vx"], b["vy"], b["r"], 0.5 * self._skin, self.dt, e, reach, b["ih2"])
        L[0], L[1], L[2] = build_pairs_eff(b["x"], b["y"], e, b["clump"], L[0], L[1], L[2])
        pair_chunks(L[2], self.threads, self._pbounds)
        L[3], L[4], L[5] = build_wall_pairs_eff(b["x"], b["y"], reach, w["wax"], w["way"],
                                                w["wbx"], w["wby"], w["wact"], L[3], L[4],
                                                L[5])
        b["xref"][:] = b["x"]
        b["yref"][:] = b["y"]
        w["wdisp"][:] = 0.0
        self._stats["rebuilds"] += 1
        self._force_rebuild = False

    def _clip_skin(self, skin):
        """An automatic skin kept within :data:`AUTO_SKIN_RANGE` of the median radius, m."""
        lo, hi = self._skin_range
        return min(max(skin, lo), hi)

    def _adapt_skin(self, steps):
        """Re-choose an automatic skin from the last few thousand steps (:mod:`dem.skin`)."""
        from dem.skin import skin_factor, touching_pairs

        win = self._skin_window
        win[0] += steps
        win[1] += self._last_rebuilds
        if win[0] < AUTO_SKIN_WINDOW and win[1] < 4:
            return
        b = self._b
        pi, pj = self._lists[0], self._lists[1]
        touching = touching_pairs(b["x"], b["y"], b["r"], pi, pj)
        f = skin_factor(win[0], win[1], self.n_balls, len(pi), touching)
        self._skin_window = [0, 0]
        new = self._clip_skin(self._skin * f)
        if abs(new / self._skin - 1.0) > 0.1:
            # the lists were built for the old skin: a wider one must not be trusted with them
            self._skin = new
            self._force_rebuild = True

    def _effects_conservative(self):
        return all(e.dissipative for e in self._effects)

    def _kernel_args(self, nsteps, status):
        """The step kernel's arguments for a call of ``nsteps`` steps writing ``status``."""
        b, c, w = self._b, self._c, self._w
        L = self._lists
        return (
            int(nsteps), self.dt, self.gravity[0], self.gravity[1], self.local_damping,
            self.max_overlap, self._skin,
            b["x"], b["y"], b["vx"], b["vy"], b["w"], b["th"], b["r"], b["rchk"], b["inv_m"],
            b["inv_I"],
            b["mb"], b["mat"], b["clump"], b["m_el"], b["I_el"], b["xref"], b["yref"],
            b["ih2"], self._fx, self._fy, self._mz,
            c["cx"], c["cy"], c["cvx"], c["cvy"], c["cw"], c["cth"], c["ccs"], c["csn"],
            c["c_inv_m"],
            c["c_inv_I"], c["c_start"], c["c_count"], c["c_members"], b["dx0"], b["dy0"],
            w["wax"], w["way"], w["wbx"], w["wby"], w["wvx"], w["wvy"], w["wmat"], w["wprev"],
            w["wnext"], w["wact"], w["wdisp"], self._wf,
            self._P, L[0], L[1], L[2], L[3], L[4], L[5], self._pbounds, self._force_rebuild,
            status,
            *self._eff_params)

    def _call(self, nsteps):
        status = np.zeros(7)
        args = self._kernel_args(nsteps, status)
        if self._chooser is None:
            out = self._kernel(*args)
        else:
            if not self._loaded:
                # each kernel once for no step (nothing moves, no list is built): what
                # Numba loads or compiles at a first call is then out of the timings, and
                # the chooser times the first call on either setting
                zero = self._kernel_args(0, np.zeros(7))
                self._kernel(*zero)
                self._serial(*zero)
                self._chooser.loaded()
                self._loaded = True
            # all the chunks on all the threads or on one, whichever has been faster: the
            # same result either way (dem.threads)
            out = self._chooser.timed(int(nsteps), lambda k: self._kernel_on(k)(*args))
        self._lists = list(out[:6])
        done = int(out[6])
        self._last_rebuilds = int(out[7])
        self._stats["rebuilds"] += self._last_rebuilds
        self.step += done
        self.time += done * self.dt
        self._force_rebuild = bool(status[5] != 0.0)
        self._stats["peak_overlap"] = max(self._stats["peak_overlap"], float(status[6]))
        if status[0] != 0.0:
            # the step stopped before its law of motion cleared the force buffers
            for buf in (self._fx, self._fy, self._mz):
                buf[:] = 0.0
            self._raise(status)
        return done

    def _raise(self, status):
        code = int(status[0])
        step = self.step + 1
        if code == 1:
            i, j, f = int(status[2]), int(status[3]), status[4]
            msg = (f"DEM unstable at step {step}: overlap of balls {i} and {j} is {f:.2f} of the "
                   f"smaller body radius (limit {self.max_overlap}; a clump member counts its "
                   "clump's largest member); likely cause: time step "
                   f"{self.dt:.3g} s too large for the contact stiffness or impact speed "
                   f"(critical step {self.critical_time_step():.3g} s) or overlapping initial "
                   "positions")
            cause = "overlap"
        elif code == 2:
            i, wl, f = int(status[2]), int(status[3]), status[4]
            msg = (f"DEM unstable at step {step}: ball {i} overlaps wall {wl} by {f:.2f} of its "
                   f"body radius (limit {self.max_overlap}); likely cause: time step "
                   f"{self.dt:.3g} s too large, a wall moving too fast, or a ball placed "
                   "through a wall")
            cause = "overlap"
        else:
            msg = (f"DEM unstable at step {step}: a position became NaN/inf; likely cause: "
                   f"time step {self.dt:.3g} s far above the critical step "
                   f"{self.critical_time_step():.3g} s, or a zero mass/radius")
            cause = "nan"
        raise InstabilityError(msg, step=step, cause=cause)

    def _mech_energy(self):
        return self.kinetic_energy() + self.potential_energy() + self.strain_energy()

    def _check_energy(self, e_ref):
        ke = self.kinetic_energy()
        avail = e_ref - self.potential_energy()
        scale = max(abs(e_ref), abs(self.potential_energy()), 1e-300)
        # without energy input KE cannot exceed what gravity and springs released; a blow-up
        # grows exponentially, so a loose bound catches it without false alarms
        if ke > 10.0 * max(avail, 0.0) + 1e-3 * scale:
            raise InstabilityError(
                f"DEM unstable at step {self.step}: kinetic energy {ke:.3g} J exceeds the "
                f"energy available {avail:.3g} J (energy blow-up); likely cause: time step "
                f"{self.dt:.3g} s too large (critical {self.critical_time_step():.3g} s)",
                step=self.step, cause="energy")

    # -------------------------------------------------------------- energies
    def kinetic_energy(self):
        """Translational + rotational kinetic energy of all bodies, J (half-step velocities)."""
        b, c = self._b, self._c
        free = b["clump"] < 0
        m = 1.0 / b["inv_m"][free]
        inertia = 1.0 / b["inv_I"][free]
        ke = 0.5 * np.sum(m * (b["vx"][free] ** 2 + b["vy"][free] ** 2))
        ke += 0.5 * np.sum(inertia * b["w"][free] ** 2)
        ke += 0.5 * np.sum(c["c_mass"] * (c["cvx"] ** 2 + c["cvy"] ** 2))
        ke += 0.5 * np.sum(c["c_I"] * c["cw"] ** 2)
        return float(ke)

    def translational_kinetic_energy(self):
        """Translational kinetic energy only, J (what LAMMPS reports as ``ke``)."""
        b, c = self._b, self._c
        free = b["clump"] < 0
        ke = 0.5 * np.sum((b["vx"][free] ** 2 + b["vy"][free] ** 2) / b["inv_m"][free])
        ke += 0.5 * np.sum(c["c_mass"] * (c["cvx"] ** 2 + c["cvy"] ** 2))
        return float(ke)

    def potential_energy(self):
        """Gravitational potential energy ``-sum m g.x`` relative to the origin, J."""
        b, c = self._b, self._c
        gx, gy = self.gravity
        free = b["clump"] < 0
        m = 1.0 / b["inv_m"][free]
        pe = -np.sum(m * (gx * b["x"][free] + gy * b["y"][free]))
        pe -= np.sum(c["c_mass"] * (gx * c["cx"] + gy * c["cy"]))
        return float(pe)

    def strain_energy(self):
        """Elastic energy stored in the contact springs, J.

        Linear: ``kn ov^2 / 2``; Hertz: ``2/5 Fn_el ov`` (integral of 4/3 E* sqrt(R*) ov^1.5);
        shear spring ``Fs^2 / (2 ks)`` with the current ks.
        """
        if self._dirty or self._kernel is None:
            if not self._materials or self.n_balls == 0:
                return 0.0
            self._P = self._pair_table()
        geo = self._contact_geometry(full=False)
        if geo is None:
            return 0.0
        ov, reff, ma, mb, fs = geo["ov"], geo["reff"], geo["ma"], geo["mb"], geo["fs"]
        P = self._P
        kc, sc = P[ma, mb, 0], P[ma, mb, 1]
        if self.contact == "hertz":
            a = np.sqrt(reff * ov)
            en = 0.4 * (4.0 / 3.0) * kc * a * ov * ov
            ks = 8.0 * sc * a
        else:
            en = 0.5 * kc * ov * ov
            ks = sc
        es = np.where(ks > 0, 0.5 * fs * fs / np.where(ks > 0, ks, 1.0), 0.0)
        return float(np.sum(en + es))

    def _contact_geometry(self, full=True):
        """Current touching contacts (vectorised numpy, for output only).

        ``full=False`` gives what the strain energy needs (``ov, reff, ma, mb, fs``): the
        energy check runs it at every ``run`` call, and a drum measurement calls ``run``
        for each of its 100-step samples.
        """
        b, w = self._b, self._w
        L = self._lists
        pi, pj, ph, qi, qw, qh = L
        x, y, r = b["x"], b["y"], b["r"]
        keys = ("i", "j", "ov", "reff", "ma", "mb", "fs", "fn", "cx", "cy") if full \
            else ("ov", "reff", "ma", "mb", "fs")
        out = {k: [] for k in keys}
        if pi.shape[0]:
            dx = x[pj] - x[pi]
            dy = y[pj] - y[pi]
            d = np.hypot(dx, dy)
            ri, rj = r[pi], r[pj]
            ov = ri + rj - d
            s = ov > 0
            ri, rj, ovs = ri[s], rj[s], ov[s]
            out["ov"].append(ovs)
            out["reff"].append(ri * rj / (ri + rj))
            out["ma"].append(b["mat"][pi[s]])
            out["mb"].append(b["mat"][pj[s]])
            out["fs"].append(ph[s, 0])
            if full:
                dd = d[s]
                nx, ny = dx[s] / dd, dy[s] / dd
                li = ri - 0.5 * ovs
                out["i"].append(pi[s])
                out["j"].append(pj[s])
                out["fn"].append(ph[s, 1])
                out["cx"].append(x[pi[s]] + li * nx)
                out["cy"].append(y[pi[s]] + li * ny)
        if qi.shape[0]:
            px, py = x[qi], y[qi]
            ax, ay, bx, by = w["wax"][qw], w["way"][qw], w["wbx"][qw], w["wby"][qw]
            ex, ey = bx - ax, by - ay
            t = np.clip(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            qx, qy = ax + t * ex, ay + t * ey
            d = np.hypot(qx - px, qy - py)
            ov = r[qi] - d
            # the kernel zeroes the history of pairs it does not count (region logic)
            s = (ov > 0) & (w["wact"][qw] != 0) & ((qh[:, 1] != 0) | (qh[:, 0] != 0))
            out["ov"].append(ov[s])
            out["reff"].append(r[qi[s]])
            out["ma"].append(b["mat"][qi[s]])
            out["mb"].append(w["wmat"][qw[s]])
            out["fs"].append(qh[s, 0])
            if full:
                out["i"].append(qi[s])
                out["j"].append(-1 - qw[s])
                out["fn"].append(qh[s, 1])
                out["cx"].append(qx[s])
                out["cy"].append(qy[s])
        if not out["ov"]:
            return None
        return {k: np.concatenate(v) for k, v in out.items()}

    def wall_forces(self):
        """Force (N) the balls exert on each wall in the last step, shape (n_walls, 2)."""
        return self._wf.sum(axis=0).copy()

    def thread_use(self):
        """How the run's threads were used: the chunks it was built with (``threads``), the
        setting now (``active``), steps run on each number of threads, trials of the other
        setting and switches (:class:`dem.threads.ThreadChooser`); None with one thread."""
        return None if self._chooser is None else self._chooser.summary()

    def rebuild_count(self):
        """Number of neighbour-list rebuilds so far (a performance diagnostic)."""
        return self._stats["rebuilds"]

    def peak_overlap(self, reset=False):
        """Largest overlap seen so far, as a fraction of the smaller body radius.

        Measured the way the ``max_overlap`` check measures it (a clump member counts its
        clump's largest member; against a wall, the ball's body radius), over every contact of
        every step run so far. Overlaps of a few percent are usual; tenths mean the contacts
        are soft for the sample's size ratio or impact speed.

        Parameters
        ----------
        reset : bool
            Start a new maximum after reading this one.
        """
        peak = self._stats["peak_overlap"]
        if reset:
            self._stats["peak_overlap"] = 0.0
        return peak

    # ------------------------------------------------------------- snapshots
    def snapshot(self, contacts=True):
        """The current state as a :class:`dem.Snapshot` (copies).

        Parameters
        ----------
        contacts : bool
            Also list the touching contacts (the ``contact_*`` fields; empty without them).
            A loop that reads positions only (a drum's surface samples, a funnel's fill
            checks) skips their vectorised geometry, most of a snapshot's cost.
        """
        b, c, w = self._b, self._c, self._w
        if not contacts or not self._materials or self.n_balls == 0:
            geo = None
        else:
            if self._dirty or self._kernel is None:
                self._P = self._pair_table()
            geo = self._contact_geometry()
        ei = np.zeros(0, np.int64)
        ef = np.zeros(0)
        return Snapshot(
            step=int(self.step), time=float(self.time), seed=self.seed,
            x=b["x"].copy(), y=b["y"].copy(), r=b["r"].copy(), vx=b["vx"].copy(),
            vy=b["vy"].copy(), omega=b["w"].copy(), theta=b["th"].copy(),
            material=b["mat"].copy(), clump=b["clump"].copy(),
            clump_x=c["cx"].copy(), clump_y=c["cy"].copy(), clump_angle=c["cth"].copy(),
            clump_vx=c["cvx"].copy(), clump_vy=c["cvy"].copy(), clump_omega=c["cw"].copy(),
            wall_p0=np.column_stack([w["wax"], w["way"]]),
            wall_p1=np.column_stack([w["wbx"], w["wby"]]),
            wall_active=w["wact"] != 0,
            contact_i=ei if geo is None else geo["i"], contact_j=ei if geo is None else geo["j"],
            contact_fn=ef if geo is None else geo["fn"],
            contact_fs=ef if geo is None else geo["fs"],
            contact_x=ef if geo is None else geo["cx"],
            contact_y=ef if geo is None else geo["cy"],
        )

    # ----------------------------------------------------------- checkpoints
    def _config(self):
        return {
            "contact": self.contact, "gravity": list(self.gravity),
            "local_damping": self.local_damping, "dt_user": self._dt_user, "dt": self.dt,
            "dt_safety": self.dt_safety, "inertia": self.inertia, "skin": self.skin,
            "threads": self.threads, "seed": self.seed, "max_overlap": self.max_overlap,
            "tangential_damping": self.tangential_damping, "step": self.step,
            "time": self.time, "materials": self._materials,
            "pairs": [[a, b, mu, e, dmp] for (a, b), (mu, e, dmp) in self._pairs.items()],
            "coef": [[a, b, kc, sc] for (a, b), (kc, sc) in self._coef.items()],
            "effects": [e.to_dict() for e in self._effects],
            "force_rebuild": self._force_rebuild, "nh": self._nh,
            "skin_now": getattr(self, "_skin", None) if self.skin == "auto" else None,
            "skin_window": list(getattr(self, "_skin_window", [0, 0])),
            "rebuilds": self._stats["rebuilds"],
            "peak_overlap": self._stats["peak_overlap"],
        }

    def save_checkpoint(self, path):
        """Write the full state (bodies, walls, contact lists and history, settings) to .npz."""
        arrays = {}
        for prefix, d in (("b_", self._b), ("c_", self._c), ("w_", self._w)):
            for k, v in d.items():
                arrays[prefix + k] = v
        for k, v in enumerate(self._lists):
            arrays[f"list{k}"] = v
        if getattr(self, "_pbounds", None) is not None:
            arrays["pbounds"] = self._pbounds
        arrays["config"] = np.frombuffer(json.dumps(self._config()).encode(), dtype=np.uint8)
        tmp = str(path) + ".tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, path)

    @classmethod
    def load_checkpoint(cls, path):
        """Rebuild a simulation from :meth:`save_checkpoint`; resuming is bit-identical."""
        with np.load(path) as z:
            cfg = json.loads(bytes(z["config"]).decode())
            sim = cls(contact=cfg["contact"], gravity=cfg["gravity"],
                      local_damping=cfg["local_damping"], dt=cfg["dt_user"],
                      dt_safety=cfg["dt_safety"], inertia=cfg["inertia"], skin=cfg["skin"],
                      threads=cfg["threads"], seed=cfg["seed"], max_overlap=cfg["max_overlap"],
                      tangential_damping=cfg["tangential_damping"])
            sim._materials = cfg["materials"]
            sim._pairs = {(a, b): (mu, e, dmp) for a, b, mu, e, dmp in cfg["pairs"]}
            sim._coef = {(a, b): (kc, sc) for a, b, kc, sc in cfg["coef"]}
            for e in cfg["effects"]:
                eff = get_effect(e["name"])(**e["params"])
                sim._effects.append(eff)
            # a checkpoint from before the clumps carried cos and sin of their angle
            derived = {} if "c_ccs" in z else {"c_ccs": np.cos, "c_csn": np.sin}
            for prefix, d in (("b_", sim._b), ("c_", sim._c), ("w_", sim._w)):
                for k in list(d):
                    if prefix + k in derived:
                        d[k] = derived[prefix + k](z["c_cth"])
                    elif prefix + k == "b_ih2" and "b_ih2" not in z:
                        # a checkpoint from before each ball had its own share of the skin:
                        # its lists are rebuilt on resuming
                        d[k] = np.zeros(z["b_x"].shape[0])
                        cfg["force_rebuild"] = True
                    else:
                        d[k] = z[prefix + k].copy()
            sim._lists = [z[f"list{k}"].copy() for k in range(6)]
            pbounds = z["pbounds"].copy() if "pbounds" in z else None
        sim._nh = cfg["nh"]
        sim.step = cfg["step"]
        sim.time = cfg["time"]
        sim.dt = cfg["dt"]
        sim._force_rebuild = cfg["force_rebuild"]
        sim._stats["rebuilds"] = cfg["rebuilds"]
        sim._stats["peak_overlap"] = float(cfg.get("peak_overlap", 0.0))
        sim._build()
        sim.dt = cfg["dt"]
        # the force chunks and an automatic skin as they were, so a resumed run with
        # several threads sums its forces as the uninterrupted one
        if pbounds is not None and pbounds.shape == sim._pbounds.shape:
            sim._pbounds[:] = pbounds
        if cfg.get("skin_now") is not None and sim.skin == "auto":
            sim._skin = cfg["skin_now"]
            sim._skin_window = list(cfg["skin_window"])
        return sim


class _Spec:
    def __init__(self, kind, kernel, kernel_path):
        self.kind = kind
        self.kernel = kernel
        self.kernel_path = kernel_path
