"""Angle of repose of a model (DEM) pile from its particles: the upper envelope of the
disks is the surface profile, measured by the same code as a photo's silhouette."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from labkit.errors import InputError
from labkit.repose.profile import DEFAULT_BAND, DIFF_LIMIT_DEG, measure_profile
from labkit.repose.result import ReposeResult

__all__ = ["measure_model_pile", "pile_particles", "disk_envelope", "read_lammps_dump",
           "CONTACT_TOL_FRACTION",
           "GRID_FRACTION"]

#: Two disks belong to the same pile when their gap is at most this fraction of the median
#: radius (settled DEM contacts overlap slightly, so a small positive tolerance is enough).
CONTACT_TOL_FRACTION = 0.05
#: Envelope grid spacing as a fraction of the median radius.
GRID_FRACTION = 0.25


def _validate(x, y, r, source):
    arrs = []
    for name, v in (("x", x), ("y", y), ("r", r)):
        a = np.asarray(v, dtype=float).ravel()
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} must be finite numbers (metres)", file=source, field=name)
        arrs.append(a)
    x, y, r = arrs
    if not (x.size == y.size == r.size):
        raise InputError(f"x, y, r must have the same length, got {x.size}, {y.size}, "
                         f"{r.size}", file=source, field="x")
    if x.size < 10:
        raise InputError(f"a model pile needs at least 10 particles, got {x.size}",
                         file=source, field="x")
    if np.any(r <= 0):
        raise InputError("radii must be > 0 (metres)", file=source, field="r")
    return x, y, r


def pile_particles(x, y, r, *, contact_tol: float | None = None) -> np.ndarray:
    """Boolean mask of the particles that form the pile.

    The pile is the largest cluster of touching disks (gap <= ``contact_tol``, default
    ``CONTACT_TOL_FRACTION`` times the median radius). Grains that rolled away along the
    plate, fell off its ends or are still in the air form other clusters and are left out;
    the plate itself does not connect grains.

    Examples
    --------
    Ten touching disks in a row and one lone disk far away:

    >>> import numpy as np
    >>> x = np.r_[np.arange(10) * 2.0, 50.0]
    >>> m = pile_particles(x, np.ones(11), np.ones(11))
    >>> int(m.sum()), bool(m[-1])
    (10, False)
    """
    x, y, r = (np.asarray(v, dtype=float) for v in (x, y, r))
    tol = CONTACT_TOL_FRACTION * float(np.median(r)) if contact_tol is None else contact_tol
    pts = np.column_stack([x, y])
    tree = cKDTree(pts)
    pairs = tree.query_pairs(2.0 * float(r.max()) + tol, output_type="ndarray")
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        d = np.hypot(x[i] - x[j], y[i] - y[j])
        keep = d <= r[i] + r[j] + tol
        i, j = i[keep], j[keep]
    else:
        i = j = np.zeros(0, dtype=int)
    n = x.size
    g = coo_matrix((np.ones(i.size), (i, j)), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    counts = np.bincount(labels)
    return labels == int(np.argmax(counts))


def disk_envelope(x, y, r, dx: float, x0: float | None = None, x1: float | None = None):
    """Upper envelope ``max_i (y_i + sqrt(r_i^2 - (X - x_i)^2))`` of disks on a grid.

    Returns the grid ``X`` (spacing ``dx`` from ``x0`` to ``x1``, default the disks'
    extent) and the envelope, NaN where no disk covers ``X``.

    Examples
    --------
    >>> X, E = disk_envelope([0.0], [0.0], [1.0], 0.5)
    >>> X.tolist(), E.round(4).tolist()
    ([-1.0, -0.5, 0.0, 0.5, 1.0], [0.0, 0.866, 1.0, 0.866, 0.0])
    """
    x, y, r = (np.asarray(v, dtype=float) for v in (x, y, r))
    x0 = float((x - r).min()) if x0 is None else float(x0)
    x1 = float((x + r).max()) if x1 is None else float(x1)
    n = int(np.floor((x1 - x0) / dx + 1e-9)) + 1
    grid = x0 + dx * np.arange(n)
    lo = np.clip(np.ceil((x - r - x0) / dx - 1e-9).astype(np.int64), 0, n - 1)
    hi = np.clip(np.floor((x + r - x0) / dx + 1e-9).astype(np.int64), 0, n - 1)
    cnt = np.maximum(hi - lo + 1, 0)
    owner = np.repeat(np.arange(x.size), cnt)
    start = np.repeat(lo - np.cumsum(np.r_[0, cnt[:-1]]), cnt)
    idx = start + np.arange(cnt.sum())
    u = grid[idx] - x[owner]
    top = y[owner] + np.sqrt(np.clip(r[owner] ** 2 - u ** 2, 0.0, None))
    env = np.full(n, -np.inf)
    np.maximum.at(env, idx, top)
    env[~np.isfinite(env)] = np.nan
    return grid, env


def measure_model_pile(x, y, r, *, band=DEFAULT_BAND, base_y=None, dx: float | None = None,
                       contact_tol: float | None = None,
                       diff_limit_deg: float = DIFF_LIMIT_DEG,
                       source: str = "model pile") -> ReposeResult:
    """Measure the angle of repose of a 2D model pile from particle positions and radii.

    Parameters
    ----------
    x, y : array_like
        Particle centres, metres (``y`` up).
    r : array_like
        Particle radii, metres.
    band : (float, float)
        Height band of the flank fits, fractions of the pile height.
    base_y : float, optional
        Level of the base plate, metres. Default: the lowest disk bottom of the pile.
    dx : float, optional
        Envelope grid spacing, metres (default ``GRID_FRACTION`` x median radius).
    contact_tol : float, optional
        Largest gap between two disks of the same cluster, metres (see
        :func:`pile_particles`).
    diff_limit_deg : float
        Left-right difference that sets ``diff_flag``.

    Returns
    -------
    ReposeResult
        Lengths in metres; ``inputs`` records the particle counts used and left out.

    Notes
    -----
    1. The pile is the largest cluster of touching disks (:func:`pile_particles`), so grains
       that rolled away across the plate or off its ends do not set the toe or the base.
    2. The surface is the upper envelope of the pile's disks (:func:`disk_envelope`), the
       outline an observer sees in the thesis's pile figures (Fig. 7.8).
    3. :func:`labkit.repose.measure_profile` then finds apex, toes and the band, and fits a
       robust line per flank, as for a photo.

    Examples
    --------
    Disks of radius 1 mm tangent to two 30-degree flanks over a filled core:

    >>> import numpy as np
    >>> from labkit.repose.synth import model_pile_along_flanks
    >>> x, y, r = model_pile_along_flanks(30.0, 30.0, height=0.05, radius=1e-3, seed=1)
    >>> res = measure_model_pile(x, y, r)
    >>> abs(res.left_deg - 30.0) < 0.5 and abs(res.right_deg - 30.0) < 0.5
    True
    """
    x, y, r = _validate(x, y, r, source)
    if base_y is not None:
        base_y = float(base_y)
    mask = pile_particles(x, y, r, contact_tol=contact_tol)
    xp, yp, rp = x[mask], y[mask], r[mask]
    if xp.size < 10:
        raise InputError(f"the largest cluster of touching disks has only {xp.size} "
                         "particles; no pile", file=source, field="x")
    warn = []
    n_out = int(x.size - xp.size)
    if n_out:
        warn.append(f"{n_out} particle(s) not touching the pile left out")
    base = float((yp - rp).min()) if base_y is None else base_y
    step = GRID_FRACTION * float(np.median(rp)) if dx is None else float(dx)
    if not step > 0:
        raise InputError(f"dx must be > 0 metres, got {dx!r}", field="dx")
    gx, env = disk_envelope(xp, yp, rp, step)
    # a covered grid point at or below the base is not a surface (tangent of a base disk)
    env = np.where(env > base, env, np.nan)
    return measure_profile(
        gx, env, band=band, base_y=base, unit="m", smooth=4.0 * float(np.median(rp)),
        diff_limit_deg=diff_limit_deg, source=source, warnings=warn,
        inputs={"n_particles": int(x.size), "n_pile_particles": int(xp.size),
                "n_left_out": n_out, "grid_dx": step,
                "contact_tol": (CONTACT_TOL_FRACTION * float(np.median(r))
                                if contact_tol is None else float(contact_tol))})


def read_lammps_dump(path):
    """Particle centres and radii (metres) from the last snapshot of a LAMMPS text dump.

    The ``ITEM: ATOMS`` header must name ``x``, ``y`` and ``radius`` (or ``diameter``)
    columns, as the dumps of ``shared/peers/repose_lammps.in`` do (``id x y radius``).

    Returns
    -------
    x, y, r : ndarray
    """
    from pathlib import Path

    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise InputError(f"cannot read the dump: {exc.strerror}", file=path) from None
    starts = [i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS")]
    if not starts:
        raise InputError("no 'ITEM: ATOMS' section (not a LAMMPS text dump)", file=path)
    head = lines[starts[-1]].split()[2:]
    try:
        ix, iy = head.index("x"), head.index("y")
    except ValueError:
        raise InputError(f"the ATOMS header must name x and y, got {head}", file=path,
                         field="ITEM: ATOMS") from None
    if "radius" in head:
        ir, fac = head.index("radius"), 1.0
    elif "diameter" in head:
        ir, fac = head.index("diameter"), 0.5
    else:
        raise InputError(f"the ATOMS header must name radius or diameter, got {head}",
                         file=path, field="ITEM: ATOMS")
    rows = []
    for k, ln in enumerate(lines[starts[-1] + 1:], start=1):
        if ln.startswith("ITEM:"):
            break
        parts = ln.split()
        if not parts:
            continue
        try:
            rows.append((float(parts[ix]), float(parts[iy]), float(parts[ir]) * fac))
        except (ValueError, IndexError):
            raise InputError(f"expected {len(head)} numbers, got {ln!r}", file=path,
                             row=k) from None
    a = np.array(rows, dtype=float).reshape(-1, 3)
    return a[:, 0], a[:, 1], a[:, 2]
