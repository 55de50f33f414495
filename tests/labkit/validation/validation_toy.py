"""An exactly known analytic 'physics' for the statistical machinery (no DEM).

angle = 22 + 10 atan(mu) * (1 + 0.05 (bpc - 1))          sliding friction and shape
        + 9 mu_r / (mu_r + 0.15) / bpc                   rolling resistance (round grains)
        - 5 exp(-mu_b / 0.2)                             base plate (mu_b = 0.5 when absent)
        + 2 gamma / d50                                  cohesion (fine grains)
        + seed scatter                                   common to every parameter value

The seed scatter depends on the seed and the row's conditions only, so common random
numbers cancel it exactly in differences (the DEM only approximately does this).
"""

import math
import zlib

import numpy as np

SCATTER_DEG = 0.3


def toy_angle(cfg: dict, seed: int) -> float:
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
    rng = np.random.default_rng(zlib.crc32(key.encode()))
    return a + SCATTER_DEG * rng.standard_normal()


def toy_predict(configs, seeds):
    return np.array([[toy_angle(c, s) for s in seeds] for c in configs])


