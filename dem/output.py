"""Output of snapshots: VTK files for ParaView and PNG renderings (matplotlib, Agg)."""

import os

import numpy as np


def write_vtk(snap, path_stem):
    """Write ``<stem>_balls.vtu`` (points) and, if there are walls, ``<stem>_walls.vtu``.

    Ball point data: ``radius`` (m), ``velocity`` (m/s, 3-vector), ``omega`` (rad/s),
    ``theta`` (rad), ``clump``, ``material``. In ParaView: Glyph, sphere, scale by ``radius``
    (factor 2, since glyph size is a diameter). Returns the paths written.
    """
    from pyevtk.hl import linesToVTK, pointsToVTK

    stem = str(path_stem)
    d = os.path.dirname(stem)
    if d:
        os.makedirs(d, exist_ok=True)
    n = snap.x.shape[0]
    z = np.zeros(n)
    data = {
        "radius": np.ascontiguousarray(snap.r, dtype=float),
        "velocity": (np.ascontiguousarray(snap.vx, dtype=float),
                     np.ascontiguousarray(snap.vy, dtype=float), z.copy()),
        "omega": np.ascontiguousarray(snap.omega, dtype=float),
        "theta": np.ascontiguousarray(snap.theta, dtype=float),
        "clump": np.ascontiguousarray(snap.clump, dtype=float),
        "material": np.ascontiguousarray(snap.material, dtype=float),
    }
    out = [pointsToVTK(stem + "_balls", np.ascontiguousarray(snap.x, dtype=float),
                       np.ascontiguousarray(snap.y, dtype=float), z, data=data)]
    act = np.asarray(snap.wall_active, dtype=bool)
    if act.any():
        p0, p1 = snap.wall_p0[act], snap.wall_p1[act]
        m = p0.shape[0]
        lx = np.empty(2 * m)
        ly = np.empty(2 * m)
        lx[0::2], lx[1::2] = p0[:, 0], p1[:, 0]
        ly[0::2], ly[1::2] = p0[:, 1], p1[:, 1]
        out.append(linesToVTK(stem + "_walls", lx, ly, np.zeros(2 * m),
                              cellData={"wall": np.flatnonzero(act).astype(float)}))
    return out


def render_png(snap, path, dpi=150, color_by="clump", title=None, size_in=6.0):
    """Draw balls (filled circles) and active walls of a snapshot to a PNG file.

    ``color_by``: ``"clump"`` (one colour per clump, grey free balls), ``"speed"`` or
    ``"material"``. Returns the path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle

    if color_by == "speed":
        vals = np.hypot(snap.vx, snap.vy)
    elif color_by == "material":
        vals = snap.material.astype(float)
    elif color_by == "clump":
        vals = np.where(snap.clump >= 0, (snap.clump * 0.618034) % 1.0, np.nan)
    else:
        raise ValueError(f"color_by: expected 'clump', 'speed' or 'material', got {color_by!r}")
    fig, ax = plt.subplots(figsize=(size_in, size_in))
    patches = [Circle((x, y), r) for x, y, r in zip(snap.x, snap.y, snap.r, strict=True)]
    pc = PatchCollection(patches, cmap="viridis", linewidths=0.2, edgecolors="k")
    v = np.nan_to_num(vals, nan=0.5)
    pc.set_array(v)
    ax.add_collection(pc)
    act = np.asarray(snap.wall_active, dtype=bool)
    if act.any():
        segs = np.stack([snap.wall_p0[act], snap.wall_p1[act]], axis=1)
        ax.add_collection(LineCollection(segs, colors="k", linewidths=1.5))
        xs = np.concatenate([snap.x - snap.r, snap.x + snap.r, segs[:, :, 0].ravel()])
        ys = np.concatenate([snap.y - snap.r, snap.y + snap.r, segs[:, :, 1].ravel()])
    else:
        xs = np.concatenate([snap.x - snap.r, snap.x + snap.r])
        ys = np.concatenate([snap.y - snap.r, snap.y + snap.r])
    if xs.size:
        pad = 0.02 * max(xs.max() - xs.min(), ys.max() - ys.min(), 1e-12)
        ax.set_xlim(xs.min() - pad, xs.max() + pad)
        ax.set_ylim(ys.min() - pad, ys.max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"step {snap.step}, t = {snap.time:.4g} s")
    d = os.path.dirname(str(path))
    if d:
        os.makedirs(d, exist_ok=True)
    tmp = str(path) + ".tmp.png"
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    os.replace(tmp, path)
    return str(path)
