"""Image metrics with the signature ``(reference, test, *, options)``; shapes are checked first."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_erosion


def _check(reference, test):
    r = np.asarray(reference, dtype=np.float64)
    t = np.asarray(test, dtype=np.float64)
    if r.shape != t.shape:
        raise ValueError(f"reference and test shapes differ: {r.shape} vs {t.shape}")
    return r, t


def rmse(reference, test, *, mask=None):
    """Root-mean-square error over all channels (of the masked pixels)."""
    r, t = _check(reference, test)
    d = (t - r) ** 2
    if mask is not None:
        d = d[mask]
    return float(np.sqrt(d.mean()))


def relmse(reference, test, *, mask=None, trim=0.001, eps=0.01):
    """Relative MSE ``mean((x - r)^2 / (r^2 + eps))``, the top ``trim`` fraction of pixel errors dropped."""
    r, t = _check(reference, test)
    e = ((t - r) ** 2 / (r * r + eps)).mean(axis=-1)
    if mask is not None:
        e = e[mask]
    e = np.sort(e.ravel())
    keep = len(e) - int(np.floor(trim * len(e)))
    return float(e[:keep].mean())


def surface_means(image, labels, *, erode=2, min_pixels=200):
    """Mean RGB of each surface's interior pixels.

    Parameters
    ----------
    image : (h, w, 3) float
    labels : (h, w) int
        Surface index per pixel (``-1``: none), from
        :func:`radiosity.display.surface_labels`.
    erode : int
        Pixels removed from each region's border.

    Returns
    -------
    dict of surface index -> ((3,) float mean, pixel count)
    """
    out = {}
    for k in np.unique(labels[labels >= 0]):
        m = binary_erosion(labels == k, iterations=erode) if erode else labels == k
        n = int(m.sum())
        if n >= min_pixels:
            out[int(k)] = (np.asarray(image, dtype=np.float64)[m].mean(axis=0), n)
    return out
