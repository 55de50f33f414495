"""The documented state record of a simulation (``Simulation.snapshot()``)."""

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Snapshot:
    """State of a simulation at one step (SI units).

    Attributes
    ----------
    step, time, seed : int, float (s), int
    x, y, r, vx, vy, omega, theta : (n,) ball centre (m), radius (m), velocity (m/s),
        angular velocity (rad/s, counter-clockwise), rotation (rad)
    material, clump : (n,) int material id, clump id (-1 for a free ball)
    clump_x, clump_y, clump_angle, clump_vx, clump_vy, clump_omega : (nc,) clump centroid etc.
    wall_p0, wall_p1 : (nw, 2) end points (m); wall_active : (nw,) bool
    contact_i, contact_j : (m,) int ball ids; ``contact_j = -1 - wall_id`` for ball-wall
    contact_fn, contact_fs : (m,) normal (repulsive > 0) and shear force (N)
    contact_x, contact_y : (m,) contact point (m)
    """

    step: int
    time: float
    seed: int
    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    omega: np.ndarray
    theta: np.ndarray
    material: np.ndarray
    clump: np.ndarray
    clump_x: np.ndarray
    clump_y: np.ndarray
    clump_angle: np.ndarray
    clump_vx: np.ndarray
    clump_vy: np.ndarray
    clump_omega: np.ndarray
    wall_p0: np.ndarray
    wall_p1: np.ndarray
    wall_active: np.ndarray
    contact_i: np.ndarray
    contact_j: np.ndarray
    contact_fn: np.ndarray
    contact_fs: np.ndarray
    contact_x: np.ndarray
    contact_y: np.ndarray

    def to_npz(self, path):
        """Write every field to a ``.npz`` file."""
        np.savez(path, **{f.name: np.asarray(getattr(self, f.name))
                          for f in dataclasses.fields(self)})

    @classmethod
    def from_npz(cls, path):
        """Read a snapshot written by :meth:`to_npz`."""
        with np.load(path) as z:
            kw = {f.name: z[f.name] for f in dataclasses.fields(cls)}
        kw["step"] = int(kw["step"])
        kw["time"] = float(kw["time"])
        kw["seed"] = int(kw["seed"])
        return cls(**kw)
