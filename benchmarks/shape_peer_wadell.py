"""Side by side with a public port of Zheng & Hryciw (2015), wadell_rs
(github.com/PaPieta/wadell_rs, MIT), on the same binary masks: the 24 coins of
``skimage.data.coins()`` (clean masks by scikit-image's coins tutorial method, see
``labkit.shape.reference.coin_masks``) at native size and upscaled 3x (nearest neighbour, so
both sizes are the same binary shape), and rough-rimmed synthetic grains (analytic truth).

    PYTHONPATH=. taskset -c 1 python benchmarks/shape_peer_wadell.py --wadell-rs DIR

``DIR`` is a checkout of wadell_rs (its package folder inside it); it is imported, not
copied. Its README's parameters are used (max_dev_thresh 0.3 px, circle_fit_thresh 0.98,
energy smoothing alpha_ratio 0.5, beta_ratio 0.001). It needs ``edt`` (the distance
transform; scipy's is given instead) and imports scikit-learn for its LOESS smoothing only
(not used here; stubbed when absent).
"""

from __future__ import annotations

import argparse
import sys
import time
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _import_wadell(path):
    try:
        import sklearn  # noqa: F401
    except ImportError:
        # wadell_rs.util imports these for LOESS only; the energy smoothing never calls them
        sk = types.ModuleType("sklearn")
        lm = types.ModuleType("sklearn.linear_model")
        pp = types.ModuleType("sklearn.preprocessing")
        lm.LinearRegression = pp.PolynomialFeatures = None
        sys.modules.update({"sklearn": sk, "sklearn.linear_model": lm,
                            "sklearn.preprocessing": pp})
    sys.path.insert(0, str(path))
    from wadell_rs import common, roundness

    return common, roundness


def peer_roundness(common, roundness, mask):
    from scipy import ndimage
    from skimage.measure import label

    lab = label(mask)
    objs = common.characterize_objects(lab, ndimage.distance_transform_edt(mask))
    return float(roundness.calculate_roundness(objs[0], 0.3, 0.98, smoothing_method="energy",
                                               alpha_ratio=0.5, beta_ratio=0.001))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--wadell-rs", required=True, help="checkout of github.com/PaPieta/wadell_rs")
    args = ap.parse_args()
    import warnings

    from labkit.shape.measure import measure_mask
    from labkit.shape.reference import coin_masks
    from labkit.shape.synth import render_photo, rounded_rectangle

    # wadell_rs reads regionprops names deprecated in scikit-image 0.26
    warnings.filterwarnings("ignore", category=FutureWarning)
    common, roundness = _import_wadell(args.wadell_rs)
    rows = {}
    for f in (1, 3):
        ours, peer, t_o, t_p = [], [], 0.0, 0.0
        for m in coin_masks():
            mm = np.kron(m, np.ones((f, f), bool)) if f > 1 else m
            mm = np.pad(mm, 5)
            t0 = time.perf_counter()
            ours.append(measure_mask(mm, 2.5 * f)[0].roundness)
            t1 = time.perf_counter()
            peer.append(peer_roundness(common, roundness, mm))
            t_o, t_p = t_o + t1 - t0, t_p + time.perf_counter() - t1
        rows[f] = (np.array(ours), np.array(peer))
        print(f"coins x{f} (binary masks, 24): labkit R mean {np.mean(ours):.3f} min "
              f"{np.min(ours):.3f} ({t_o / 24 * 1000:.0f} ms/grain) | wadell_rs R mean "
              f"{np.mean(peer):.3f} min {np.min(peer):.3f} ({t_p / 24 * 1000:.0f} ms/grain)")
    for k, name in ((0, "labkit"), (1, "wadell_rs")):
        d = np.abs(rows[3][k] - rows[1][k])
        print(f"  {name}: per coin |R(3x) - R(1x)| mean {d.mean():.3f}, max {d.max():.3f}")
    # rough rims: binary masks of rounded rectangles (R 0.5) roughened by 1 px RMS
    eo, ep = [], []
    for seed in range(6):
        g = rounded_rectangle(1.5, 1.0, 0.5).scaled(70.0)
        p = render_photo([g], [(200, 200)], (400, 420), angles=[0.3 + seed], rim_roughness=1.0,
                         seed=seed, blur_px=0, noise=0, light_gradient=0)
        mask = p.image < 0.8 * 255 - 0.55 * 255 / 2
        eo.append(measure_mask(mask, 10.0)[0].roundness - 0.5)
        ep.append(peer_roundness(common, roundness, mask) - 0.5)
    print(f"rough rim 1 px RMS, rounded rectangle R 0.5 at 70 px, 6 binary masks: labkit "
          f"mean |R err| {np.mean(np.abs(eo)):.3f} | wadell_rs {np.mean(np.abs(ep)):.3f}")
    print("rerun: PYTHONPATH=. taskset -c 1 python benchmarks/shape_peer_wadell.py "
          "--wadell-rs DIR")


if __name__ == "__main__":
    main()
