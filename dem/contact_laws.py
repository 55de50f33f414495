"""Normal and tangential contact laws (thesis eqs. 6.6-6.11), as small pure Numba functions.

Each normal law has the same signature so that the step kernel picks one at build time::

    fn_el, kn_t, k_damp, ks = law(ov, reff, kcoef, scoef)

``ov`` overlap (m), ``reff`` effective radius R* (m), ``kcoef``/``scoef`` the pair's stiffness
coefficients (linear: kn, ks in N/m; Hertz: E*, G* in Pa). Returned: elastic normal force (N),
tangent normal stiffness dFn/d(ov) (N/m), the stiffness the viscous damping is scaled with
(``c_n = D sqrt(m* k_damp)``) and the tangential stiffness (N/m).

References
----------
Tsuji, Tanaka & Ishida (1992), Powder Technol. 71, 239-250, doi:10.1016/0032-5910(92)88030-L.
Itasca PFC2D manual, contact-stiffness models (thesis Chapter 6).
"""

import math
from functools import lru_cache

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def normal_linear(ov, reff, kcoef, scoef):
    """Linear spring: ``Fn = kn ov`` (eq. 6.6 with a constant secant stiffness).

    >>> normal_linear(1e-4, 1e-3, 1e5, 5e4)
    (10.0, 100000.0, 100000.0, 50000.0)
    """
    return kcoef * ov, kcoef, kcoef, scoef


@njit(cache=True, error_model="numpy")
def normal_hertz(ov, reff, kcoef, scoef):
    """Hertz-Mindlin: ``Fn = 4/3 E* sqrt(R* ov) ov``, ``ks = 8 G* sqrt(R* ov)``.

    For two balls of one material this is PFC's Hertz model
    ``Kn = 2 G sqrt(2 R~) / (3 (1 - nu)) sqrt(ov)`` with ``R~ = 2 R*`` and ``E* = G / (1 - nu)``.

    >>> fn, kn, kd, ks = normal_hertz(1e-6, 1e-3, 1e7, 4e6)
    >>> round(fn, 12)  # 4/3 * 1e7 * sqrt(1e-9) * 1e-6
    0.000421637021
    """
    a = math.sqrt(reff * ov)
    return (4.0 / 3.0) * kcoef * a * ov, 2.0 * kcoef * a, (4.0 / 3.0) * kcoef * a, 8.0 * scoef * a


def zeta_from_restitution(e):
    """Damping ratio of a linear spring-dashpot giving restitution ``e``.

    ``zeta = -ln e / sqrt(pi^2 + ln^2 e)``; the pair's damping factor is ``D = 2 zeta`` so that
    ``c_n = 2 zeta sqrt(m* kn)``.

    >>> round(zeta_from_restitution(0.5), 6)
    0.215454
    """
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le * le)


def restitution_from_hertz_alpha(alpha):
    """Restitution of a Hertz contact with damping ``c_n = alpha sqrt(m* 4/3 E* sqrt(R* ov))``.

    The dimensionless impact ``x'' = -x^1.5 - alpha x^0.25 x'`` (x in units of the overlap
    scale, unit approach speed) depends on alpha only, so e does not depend on the impact
    speed. Integrated until the overlap returns to zero (tension from the dashpot allowed).

    >>> round(restitution_from_hertz_alpha(0.0), 6)
    1.0
    """
    if alpha <= 0.0:
        return 1.0
    from scipy.integrate import solve_ivp

    def rhs(t, s):
        x = max(s[0], 0.0)
        return [s[1], -(x**1.5) - alpha * x**0.25 * s[1]]

    def leave(t, s):
        return s[0]

    leave.terminal = True
    leave.direction = -1
    sol = solve_ivp(rhs, [0.0, 100.0], [1e-12, 1.0], events=leave, rtol=1e-10, atol=1e-14,
                    max_step=0.02)
    if not sol.t_events[0].size:
        return 0.0
    return float(-sol.y_events[0][0][1])


@lru_cache(maxsize=256)
def hertz_alpha(e):
    """Damping factor alpha giving restitution ``e`` for the Hertz law (exact inversion).

    Solves ``restitution_from_hertz_alpha(alpha) = e``; used by ``Simulation.set_pair``.
    The Tsuji et al. (1992) polynomial (:func:`tsuji_alpha`) is an approximation of it that
    is poor at moderate e: tsuji_alpha(0.5) = 0.341 gives e = 0.616 (the exact value,
    0.482, is sqrt(2) times the polynomial, as the LAMMPS documentation of 2026 notes).

    >>> round(hertz_alpha(0.5), 3)
    0.482
    """
    if e >= 1.0:
        return 0.0
    from scipy.optimize import brentq

    return float(brentq(lambda a: restitution_from_hertz_alpha(a) - e, 0.0, 50.0, xtol=1e-10))


def tsuji_alpha(e):
    """Tsuji et al. (1992) polynomial for the Hertz damping factor (LAMMPS ``damping tsuji``).

    LAMMPS (2021) reads the value after ``hertz/material E`` as a restitution e and converts it
    with this polynomial: alpha(0.5) = 0.3407.

    >>> round(tsuji_alpha(0.5), 4)
    0.3407
    """
    if e >= 1.0:
        return 0.0
    c = np.array([1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218])
    return float(sum(c[k] * e**k for k in range(7)))


@njit(cache=True, error_model="numpy")
def sign(v):
    """-1, 0 or 1 (PFC local damping uses sign(v) with sign(0) = 0).

    >>> sign(-2.0), sign(0.0), sign(3.0)
    (-1.0, 0.0, 1.0)
    """
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
