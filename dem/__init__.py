"""dem: a 2D discrete-element engine in Numba (balls, rigid clumps, walls; linear and
Hertz-Mindlin contacts; switchable physical effects), after the PFC2D formulation.

It never imports :mod:`labkit`.
"""

__version__ = "0.1.0"
