"""An exactly known analytic 'physics' for the statistical machinery (no DEM).

angle = 22 + 10 atan(mu) * (1 + 0.05 (bpc - 1))          sliding friction and shape
        + 9 mu_r / (mu_r + 0.15) / bpc                   rolling resistance (round grains)
        - 5 exp(-mu_b / 0.2)                             base plate (mu_b = 0.5 when absent)
        + 2 gamma / d50                                  cohesion (fine grains)
        + seed scatter                                   common to every parameter value

The seed scatter depends on the seed and the row's conditions only, so common random
numbers cancel it exactly in differences (the DEM only approximately does this).
:func:`toy_predictor` with ``chaotic`` draws it afresh whenever a parameter value moves
as well, as the DEM's pours do (a chaotic flow: the seed means of one drum configuration
moved by 0.85 deg sd between frictions 0.40-0.56, benchmarks/README.md, session 28).
"""

import math
import zlib

import numpy as np

SCATTER_DEG = 0.3


def toy_angle(cfg: dict, seed: int, chaotic: bool = False,
              scatter_deg: float = SCATTER_DEG) -> float:
    mu = cfg.get("friction", 0.5)
    bpc = cfg.get("balls_per_clump", 4)
    d50 = cfg.get("d50_mm", 0.8)
    mu_r = cfg.get("effects.rolling_resistance.mu_r", 0.0)
    mu_b = cfg.get("effects.base_friction.mu", 0.5)
    gamma = cfg.get("effects.cohesion.gamma", 0.0)
    extra = cfg.get("effects.user_drag.k", 0.0) * cfg.get("drop_height_mm", 200) / 100.0
    a = (22 + 10 * math.atan(mu) * (1 + 0.05 * (bpc - 1))
         + 9 * mu_r / (mu_r + 0.15) / bpc
         - 5 * math.exp(-mu_b / 0.2) + 2 * gamma / d50 + extra)
    key = f"{seed}|{bpc}|{d50}|{cfg.get('base_material', '')}|{cfg.get('drop_height_mm', 0)}"
    if chaotic:
        key += "|" + "|".join(f"{k}={cfg[k]!r}" for k in sorted(cfg)
                              if k == "friction" or k.startswith("effects."))
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    return a + scatter_deg * rng.standard_normal()


def toy_predict(configs, seeds):
    return np.array([[toy_angle(c, s) for s in seeds] for c in configs])


def toy_predictor(chaotic: bool = False, scatter_deg: float = SCATTER_DEG):
    """The toy's predictor with its seed scatter (deg) frozen across parameter values or
    drawn afresh when one moves (``chaotic``)."""
    def predict(configs, seeds):
        return np.array([[toy_angle(c, s, chaotic, scatter_deg) for s in seeds]
                         for c in configs])
    return predict


