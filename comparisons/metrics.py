"""Image metrics with the signature ``(reference, test, *, options)``; shapes are checked first.

Every image is ``(h, w, 3)`` linear RGB radiance; a ``mask`` is ``(h, w)`` bool
and restricts a metric to its pixels.

Formulas (also written into every report)
-----------------------------------------
- RMSE: ``sqrt(mean((x - r)^2))`` over pixels and channels.
- relMSE: per pixel ``mean_c((x - r)^2 / (r^2 + 0.01))``; the largest 0.1 % of these
  pixel errors are dropped (fireflies), then the mean is taken.
- bias-corrected relMSE: the same with ``(x - r)^2 - var(r)`` in the numerator.
- MAPE: ``mean(|x - r| / (|r| + 0.01))`` over pixels and channels.
- bias-corrected MSE: ``mean((x - r)^2 - var(r))`` where ``var(r)`` is the
  reference's variance of its mean (the reference's own noise, which a perfect
  test image would still show as error).

Images must be finite: a NaN or infinite pixel is an error (it would otherwise be
trimmed as a firefly by one metric and poison another).
- HDR-FLIP (``flip-evaluator``): mean of the FLIP error map; the exposure range
  is computed from the reference once (:func:`flip_parameters`) and shared by
  every test image scored against it.
- SSIM: on tone-mapped sRGB images in [0, 1] (``data_range=1``), per channel,
  from scikit-image; SSIM of raw HDR scores noisy images near 1.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_dilation, binary_erosion, distance_transform_edt

#: formulas, for reports
FORMULAS = {
    "rmse": "sqrt(mean((x - r)^2)) over pixels and channels",
    "relmse": "mean over pixels of mean_c((x - r)^2 / (r^2 + 0.01)), the largest 0.1% of these pixel errors "
              "trimmed",
    "relmse_unbiased": "relMSE with (x - r)^2 - var(r) in the numerator (the reference's own noise removed), "
                       "trimmed the same way",
    "mape": "mean(|x - r| / (|r| + 0.01)) over pixels and channels",
    "mse_unbiased": "mean((x - r)^2 - var(r)), var(r) the reference's variance of its mean",
    "flip": "mean HDR-FLIP error (flip-evaluator), exposure range from the reference, shared by all variants",
    "ssim": "SSIM (scikit-image) of the tone-mapped sRGB images, data_range = 1",
    "chamfer_px": "mean of the two directed mean distances (pixels) from each shadow-boundary pixel of one image "
                  "to the nearest of the other's",
    "hd95_px": "95th-percentile Hausdorff distance: the larger of the two directed 95th percentiles (reference to "
               "test: missed boundaries; test to reference: spurious ones); the image diagonal when one image has "
               "no boundary pixel",
}


def _check(reference, test, mask=None):
    r = np.asarray(reference, dtype=np.float64)
    t = np.asarray(test, dtype=np.float64)
    if r.shape != t.shape:
        raise ValueError(f"reference and test shapes differ: {r.shape} vs {t.shape}")
    if r.ndim != 3 or r.shape[2] != 3:
        raise ValueError(f"expected (h, w, 3) images, got shape {r.shape}")
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != r.shape[:2]:
            raise ValueError(f"mask shape {mask.shape} does not match the image's {r.shape[:2]}")
    for name, x in (("reference", r), ("test", t)):
        bad = ~np.isfinite(x).all(axis=-1)
        if bad.any():
            raise ValueError(f"the {name} image has {int(bad.sum())} non-finite pixel(s)")
    return r, t, mask


def _select(per_pixel, mask):
    """``(h, w, ...) -> (n, ...)``: the masked pixels (all when ``mask`` is None)."""
    return per_pixel.reshape(-1, *per_pixel.shape[2:]) if mask is None else per_pixel[mask]


def _empty(x):
    return x.size == 0


def rmse(reference, test, *, mask=None):
    """Root-mean-square error over all channels (of the masked pixels); NaN for an empty mask."""
    r, t, mask = _check(reference, test, mask)
    d = _select((t - r) ** 2, mask)
    return float("nan") if _empty(d) else float(np.sqrt(d.mean()))


def relmse(reference, test, *, mask=None, trim=0.001, eps=0.01):
    """Relative MSE ``mean((x - r)^2 / (r^2 + eps))``, the top ``trim`` fraction of pixel errors dropped."""
    r, t, mask = _check(reference, test, mask)
    e = _select(((t - r) ** 2 / (r * r + eps)).mean(axis=-1), mask)
    if _empty(e):
        return float("nan")
    e = np.sort(e.ravel())
    keep = len(e) - int(np.floor(trim * len(e)))
    return float(e[:keep].mean())


def relmse_unbiased(reference, test, *, variance, mask=None, trim=0.001, eps=0.01):
    """relMSE with the reference's variance of the mean removed, ``mean(((x - r)^2 - var) / (r^2 + eps))``,
    the largest ``trim`` fraction of pixel errors dropped."""
    r, t, mask = _check(reference, test, mask)
    v = np.asarray(variance, dtype=np.float64)
    if v.shape != r.shape:
        raise ValueError(f"variance shape {v.shape} does not match the image's {r.shape}")
    e = _select((((t - r) ** 2 - v) / (r * r + eps)).mean(axis=-1), mask)
    if _empty(e):
        return float("nan")
    e = np.sort(e.ravel())
    keep = len(e) - int(np.floor(trim * len(e)))
    return float(e[:keep].mean())


def reference_relvar(reference, variance, *, mask=None, eps=0.01):
    """The reference's own noise in relMSE units, ``mean(var / (r^2 + eps))``: what an exact image
    scores against it (the floor of every relMSE)."""
    r = np.asarray(reference, dtype=np.float64)
    v = np.asarray(variance, dtype=np.float64)
    e = _select((v / (r * r + eps)).mean(axis=-1), mask)
    return float("nan") if _empty(e) else float(e.mean())


def mape(reference, test, *, mask=None, eps=0.01):
    """Mean absolute percentage error ``mean(|x - r| / (|r| + eps))``."""
    r, t, mask = _check(reference, test, mask)
    e = _select(np.abs(t - r) / (np.abs(r) + eps), mask)
    return float("nan") if _empty(e) else float(e.mean())


def mse_unbiased(reference, test, *, variance, mask=None):
    """MSE minus the reference's own variance of the mean, ``variance``: ``(h, w, 3)``."""
    r, t, mask = _check(reference, test, mask)
    v = np.asarray(variance, dtype=np.float64)
    if v.shape != r.shape:
        raise ValueError(f"variance shape {v.shape} does not match the image's {r.shape}")
    d = _select((t - r) ** 2 - v, mask)
    return float("nan") if _empty(d) else float(d.mean())


def flip_parameters(reference):
    """HDR-FLIP's exposure range for ``reference``, to share with every image scored against it."""
    import flip_evaluator as flip

    r = np.ascontiguousarray(np.asarray(reference, dtype=np.float32))
    _check_flip_reference(r)
    _, _, params = flip.evaluate(r, r, "HDR")
    return {k: params[k] for k in ("startExposure", "stopExposure", "numExposures") if k in params}


def _check_flip_reference(r):
    """HDR-FLIP's exposure range comes from the reference's luminance: the library aborts the process on
    an image with no positive finite pixel, so refuse one here."""
    if not np.isfinite(r).all():
        raise ValueError("the reference has non-finite pixels")
    if not (r > 0).any():
        raise ValueError("the reference is black (no positive pixel): HDR-FLIP needs a lit reference")


def flip_map(reference, test, *, parameters=None):
    """HDR-FLIP error map ``(h, w)`` in [0, 1] and its magma false-colour image ``(h, w, 3)`` uint8."""
    import flip_evaluator as flip

    r, t, _ = _check(reference, test)
    params = dict(parameters) if parameters is not None else flip_parameters(r)
    r32 = np.ascontiguousarray(np.maximum(r, 0), dtype=np.float32)
    _check_flip_reference(r32)
    t32 = np.ascontiguousarray(np.maximum(t, 0), dtype=np.float32)
    emap, _, _ = flip.evaluate(r32, t32, "HDR", applyMagma=False, parameters=params)
    emap = np.asarray(emap, dtype=np.float64)
    if emap.ndim == 3:
        emap = emap[..., 0]
    return emap, magma(emap)


def magma(values):
    """``(h, w)`` values in [0, 1] -> ``(h, w, 3)`` uint8 magma colours (FLIP's error map colours)."""
    from matplotlib import colormaps

    return (colormaps["magma"](np.clip(values, 0, 1))[..., :3] * 255 + 0.5).astype(np.uint8)


def flip(reference, test, *, parameters=None, mask=None):
    """Mean HDR-FLIP error (of the masked pixels)."""
    _, _, mask = _check(reference, test, mask)
    emap, _ = flip_map(reference, test, parameters=parameters)
    e = _select(emap, mask)
    return float("nan") if _empty(e) else float(e.mean())


def ssim_map(reference, test):
    """SSIM map ``(h, w)`` of the tone-mapped images (channels averaged), ``data_range=1``."""
    from skimage.metrics import structural_similarity

    from radiosity.io.files import tonemap

    r, t, _ = _check(reference, test)
    a = tonemap(r).astype(np.float64) / 255.0
    b = tonemap(t).astype(np.float64) / 255.0
    _, smap = structural_similarity(a, b, data_range=1.0, channel_axis=-1, full=True)
    return smap.mean(axis=-1)


def ssim(reference, test, *, mask=None):
    """Mean SSIM of the tone-mapped images (of the masked pixels)."""
    _, _, mask = _check(reference, test, mask)
    s = _select(ssim_map(reference, test), mask)
    return float("nan") if _empty(s) else float(s.mean())


def luminance(image):
    """``(h, w, 3) -> (h, w)`` Rec. 709 luminance."""
    img = np.asarray(image, dtype=np.float64)
    return img @ np.array([0.2126, 0.7152, 0.0722])


def shadow_edges(image, region, *, exclude=None, sigma=3.0, low=0.01, high=0.025):
    """Shadow-boundary pixels: Canny edges of log-luminance inside ``region``.

    Parameters
    ----------
    image : (h, w, 3) float
    region : (h, w) bool
        Where boundaries are looked for (the penumbra and umbra masks, dilated).
    exclude : (h, w) bool, optional
        Pixels never counted (geometric edges between surfaces).
    sigma, low, high : float
        Canny's Gaussian width (pixels; at 3, a 256-spp path-traced Vega room scores a
        boundary HD95 of 2.9 pixels against the 2048-spp reference, at 2 it scores 4.5)
        and hysteresis thresholds on the gradient of
        natural-log luminance per pixel (a shadow edge that halves the light over 20
        pixels has a gradient of 0.035; 2 % pixel noise gives gradients under 0.005
        after the Gaussian, a room's smooth fall-off about 0.005).

    Returns
    -------
    (h, w) bool
    """
    from skimage.feature import canny

    lum = luminance(image)
    floor = max(float(np.percentile(lum[lum > 0], 1)) if (lum > 0).any() else 1e-6, 1e-6) * 0.1
    loglum = np.log(np.maximum(lum, floor))
    # skimage's Sobel magnitude is 8 times the gradient per pixel
    e = canny(loglum, sigma=sigma, low_threshold=8 * low, high_threshold=8 * high)
    e &= np.asarray(region, dtype=bool)
    if exclude is not None:
        e &= ~np.asarray(exclude, dtype=bool)
    return e


def boundary_distances(reference_edges, test_edges):
    """Nearest distances (pixels) between two edge sets, each way.

    Returns
    -------
    dict
        ``chamfer_px`` (mean of the two directed means), ``hd95_px`` (the larger directed
        95th percentile), ``hausdorff_px`` (max), ``missed_hd95_px`` (reference to test: reference
        boundaries the test lacks), ``spurious_hd95_px`` (test to reference: boundaries only the
        test has), ``reference_pixels``, ``test_pixels``, ``empty`` (True when either set is
        empty: then every distance is the image diagonal, the worst possible).
    """
    a = np.asarray(reference_edges, dtype=bool)
    b = np.asarray(test_edges, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"edge map shapes differ: {a.shape} vs {b.shape}")
    out = {"reference_pixels": int(a.sum()), "test_pixels": int(b.sum()), "empty": not (a.any() and b.any())}
    if out["empty"]:
        diag = float(np.hypot(*a.shape))
        out.update(chamfer_px=diag, hd95_px=diag, hausdorff_px=diag, missed_hd95_px=diag, spurious_hd95_px=diag)
        return out
    d_ab = distance_transform_edt(~b)[a]  # reference -> test
    d_ba = distance_transform_edt(~a)[b]  # test -> reference
    p_ab, p_ba = float(np.percentile(d_ab, 95)), float(np.percentile(d_ba, 95))
    out.update(chamfer_px=0.5 * float(d_ab.mean() + d_ba.mean()), hd95_px=max(p_ab, p_ba),
               hausdorff_px=float(max(d_ab.max(), d_ba.max())), missed_hd95_px=p_ab, spurious_hd95_px=p_ba)
    return out


def boundary_metrics(reference, test, region, *, exclude=None, **canny):
    """Shadow-boundary localisation of ``test`` against ``reference`` inside ``region``."""
    r, t, region = _check(reference, test, region)
    return boundary_distances(shadow_edges(r, region, exclude=exclude, **canny),
                              shadow_edges(t, region, exclude=exclude, **canny))


def geometric_edges(labels, width=3):
    """Pixels within ``width`` of a change of surface label (or of an unlabelled pixel), ``(h, w) bool``."""
    lab = np.asarray(labels)
    edge = np.zeros(lab.shape, dtype=bool)
    edge[:, 1:] |= lab[:, 1:] != lab[:, :-1]
    edge[1:, :] |= lab[1:, :] != lab[:-1, :]
    edge |= lab < 0
    return binary_dilation(edge, iterations=width)


def image_metrics(reference, test, *, mask=None, variance=None, flip_params=None, flip_error=None, ssim_values=None):
    """Every whole-image metric of ``test`` against ``reference`` (of the masked pixels).

    ``flip_error`` and ``ssim_values`` are precomputed ``(h, w)`` maps (to score several
    masks from one evaluation).

    Returns
    -------
    dict
        ``rmse``, ``relmse``, ``mape``, ``flip``, ``ssim``, ``pixels``; with ``variance``
        also ``mse_unbiased``, ``relmse_unbiased`` and ``reference_relvar``.
    """
    r, t, mask = _check(reference, test, mask)
    if flip_error is None:
        flip_error, _ = flip_map(r, t, parameters=flip_params)
    if ssim_values is None:
        ssim_values = ssim_map(r, t)
    fe = _select(flip_error, mask)
    sv = _select(ssim_values, mask)
    out = {
        "pixels": int(r.shape[0] * r.shape[1] if mask is None else mask.sum()),
        "rmse": rmse(r, t, mask=mask),
        "relmse": relmse(r, t, mask=mask),
        "mape": mape(r, t, mask=mask),
        "flip": float("nan") if _empty(fe) else float(fe.mean()),
        "ssim": float("nan") if _empty(sv) else float(sv.mean()),
    }
    if variance is not None:
        out["mse_unbiased"] = mse_unbiased(r, t, variance=variance, mask=mask)
        out["relmse_unbiased"] = relmse_unbiased(r, t, variance=variance, mask=mask)
        out["reference_relvar"] = reference_relvar(r, variance, mask=mask)
    return out


def surface_means(image, labels, *, erode=2, min_pixels=200):
    """Mean RGB of each surface's interior pixels.

    Parameters
    ----------
    image : (h, w, 3) float
    labels : (h, w) int
        Surface index per pixel (``-1``: none), from
        :func:`radiosity.display.image.surface_labels`.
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


BIAS_BLOCK = 32  #: block side (pixels) of the block bias
LARGE_SURFACE = 0.02  #: a surface covering at least this fraction of the image is a large one


def bias_figures(reference, test, labels, *, penumbra=None, block=BIAS_BLOCK, large=LARGE_SURFACE):
    """Where ``test`` is too bright or too dark on average, the errors that noise-free metrics
    such as relMSE hide among the pixels: relative differences of luminance means.

    Parameters
    ----------
    reference, test : (h, w, 3) float
    labels : (h, w) int
        Surface index per pixel (``-1``: none), :func:`radiosity.display.image.surface_labels`.
    penumbra : (h, w) bool or None
        Pixels left out of the blocks (there the error is the meshing's, not a bias).
    block : int
        Side of the square blocks.
    large : float
        Smallest fraction of the image a surface covers to be listed.

    Returns
    -------
    dict
        ``image_mean`` (mean(test) / mean(reference) - 1 over every pixel), ``surfaces`` (one
        ``{"surface", "fraction", "bias"}`` per large surface, its interior pixels, see
        :func:`surface_means`), ``worst_surface`` (the largest ``|bias|`` of those, signed),
        ``worst_block`` (the largest ``|bias|`` of the blocks outside the penumbra, signed; a block
        counts when at least half its pixels are outside it and its reference mean is at least 5 %
        of the image mean) and ``worst_block_at`` (its top-left pixel, ``[x, y]``).
    """
    r = luminance(np.asarray(reference, np.float64))
    t = luminance(np.asarray(test, np.float64))
    h, w = r.shape
    out = {"image_mean": float(t.mean() / r.mean() - 1.0) if r.mean() > 0 else float("nan")}
    sm_r = surface_means(reference, labels, min_pixels=max(1, int(large * h * w)))
    sm_t = surface_means(test, labels, min_pixels=max(1, int(large * h * w)))
    surfaces = []
    for k, (mr, n) in sorted(sm_r.items()):
        lr, lt = float(luminance(mr[None, None])[0, 0]), float(luminance(sm_t[k][0][None, None])[0, 0])
        if lr > 0:
            surfaces.append({"surface": k, "fraction": n / (h * w), "bias": lt / lr - 1.0})
    out["surfaces"] = surfaces
    out["worst_surface"] = max((s["bias"] for s in surfaces), key=abs, default=float("nan"))
    keep = np.ones((h, w), bool) if penumbra is None else ~np.asarray(penumbra, bool)
    worst, at = float("nan"), None
    floor = 0.05 * r.mean()
    for y in range(0, h - block + 1, block):
        for x in range(0, w - block + 1, block):
            k = keep[y:y + block, x:x + block]
            if k.mean() < 0.5:
                continue
            mr = r[y:y + block, x:x + block][k].mean()
            if mr < floor:
                continue
            b = t[y:y + block, x:x + block][k].mean() / mr - 1.0
            if not abs(b) <= abs(worst):
                worst, at = float(b), [x, y]
    out["worst_block"], out["worst_block_at"] = worst, at
    return out
