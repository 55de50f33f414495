"""Reference photographs with an answer known without drawing, shipped with a dependency.

``skimage.data.coins()`` (scikit-image's own test photo: 24 round coins, front lit, uneven
light) needs no download. A coin's outline is close to a circle, so roundness should read
near-round at any scale; :func:`coin_masks` gives clean masks of the coins, so that what
``measure_mask`` reads on them is the corner detection's answer, not the segmentation's.
"""

from __future__ import annotations

import numpy as np

__all__ = ["coin_masks"]


def coin_masks() -> list[np.ndarray]:
    """Boolean masks of the 24 coins of ``skimage.data.coins()``.

    By the method of scikit-image's coins tutorial: a watershed of the Sobel gradient from
    markers below 30 (background) and above 150 (coins), holes filled, opened twice.

    Examples
    --------
    >>> len(coin_masks())
    24
    """
    from scipy import ndimage
    from skimage import data, filters, segmentation

    img = data.coins()
    markers = np.zeros(img.shape, int)
    markers[img < 30] = 1
    markers[img > 150] = 2
    seg = segmentation.watershed(filters.sobel(img), markers) == 2
    seg = ndimage.binary_opening(ndimage.binary_fill_holes(seg), iterations=2)
    lab, n = ndimage.label(seg)
    return [lab == k for k in range(1, n + 1)]
