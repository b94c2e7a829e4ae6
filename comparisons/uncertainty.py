"""The uncertainty of a comparison's headline figures, and the verdicts it allows.

A variant's error against the reference (:func:`comparisons.metrics.relmse_unbiased` over a mask)
is uncertain for two reasons this module measures on one image of each variant:

* **the pixels**: the error is a mean over the mask's pixels, and another view of the same kind of
  shadow would hold other pixels. A block bootstrap over :data:`BLOCK` x ``BLOCK`` pixel blocks
  (errors of neighbouring pixels are correlated, those of distant blocks much less) resamples the
  blocks with replacement :data:`REPLICATES` times. It is **paired**: every variant is scored on
  the same resampled blocks, because all variants share one reference and one mask, so the
  difference between two variants is much surer than either error alone.
* **the reference's noise**: the noise-corrected error subtracts the reference's variance, but the
  reference's actual noise still moves it. Per pixel ``d = (t - r)^2 - var(r)`` changes by
  ``-2 (t - r) dr`` for a noise ``dr`` of variance ``var(r)``, so the error's standard error is
  ``sqrt(sum 4 (t - r)^2 var(r) w^2) / n`` (``w = 1 / (r^2 + 0.01)``), and that of the difference of
  two variants ``sqrt(sum 4 (t1 - t2)^2 var(r) w^2) / n``.

The two are independent and are added in quadrature; an interval is the bootstrap's percentile
interval widened by the reference's standard error. A third source, the seeds of the solve and
the display render, is the spread over the seeds the comparison runs (the harness's). Two
variants are **tied** when the interval of their paired difference holds 0, or when the better
one is not better at every seed: then the report names no winner.
"""

from __future__ import annotations

import math

import numpy as np

#: side of the bootstrap's pixel blocks
BLOCK = 16
#: bootstrap replicates
REPLICATES = 1000
#: the intervals' coverage
LEVEL = 0.95
#: the relMSE's stabiliser of the reference's square (comparisons.metrics)
EPS = 0.01


def pixel_terms(reference, variance, image, mask):
    """Per-pixel noise-corrected relative errors over ``mask``, and their block ids.

    Parameters
    ----------
    reference, variance, image : (h, w, 3) float
    mask : (h, w) bool

    Returns
    -------
    terms : (n,) float
        ``mean_c(((x - r)^2 - var) / (r^2 + 0.01))`` of each masked pixel.
    blocks : (n,) int
        The :data:`BLOCK` x ``BLOCK`` block of each.
    """
    r = np.asarray(reference, np.float64)
    t = np.asarray(image, np.float64)
    v = np.asarray(variance, np.float64)
    e = (((t - r) ** 2 - v) / (r * r + EPS)).mean(axis=-1)
    h, w = mask.shape
    bid = (np.arange(h)[:, None] // BLOCK) * (-(-w // BLOCK)) + np.arange(w)[None, :] // BLOCK
    return e[mask], bid[mask]


def reference_se(reference, variance, image, mask, other=None):
    """Standard error that the reference's noise gives a variant's noise-corrected relMSE over
    ``mask`` (``other`` given: the difference ``image - other``'s), see the module docstring."""
    r = np.asarray(reference, np.float64)
    v = np.asarray(variance, np.float64)
    d = np.asarray(image, np.float64) - (r if other is None else np.asarray(other, np.float64))
    wgt = 1.0 / (r * r + EPS)
    # per pixel the mean over channels: its variance is the sum over channels / 9
    s = (4 * d * d * v * wgt * wgt).sum(axis=-1) / 9.0
    n = int(mask.sum())
    return float(math.sqrt(s[mask].sum()) / n) if n else float("nan")


def _trimmed_means(terms, idx, trim):
    """Trimmed means (the largest ``trim`` fraction dropped, as the metric does) of ``terms`` over
    each row of pixel indices ``idx`` ``(B, n)``, ``-> (B,)``."""
    x = terms[idx]
    keep = x.shape[1] - int(math.floor(trim * x.shape[1]))
    if keep < x.shape[1]:
        x = np.partition(x, keep - 1, axis=1)[:, :keep]
    return x.mean(axis=1)


def paired_bootstrap(terms, blocks, *, replicates=REPLICATES, seed=0, trim=0.001):
    """Replicates of every variant's error on the same resampled blocks.

    Parameters
    ----------
    terms : dict of name -> (n,) float
        :func:`pixel_terms` of each variant (one mask: the same pixels, the same ``blocks``).
    blocks : (n,) int

    Returns
    -------
    dict of name -> (replicates,) float
    """
    names = list(terms)
    if not names:
        return {}
    ub, inv = np.unique(blocks, return_inverse=True)
    members = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[members], np.arange(len(ub)))
    sizes = np.bincount(inv, minlength=len(ub))
    rng = np.random.default_rng(seed)
    out = {k: np.empty(replicates) for k in names}
    for b in range(replicates):
        pick = rng.integers(0, len(ub), len(ub))
        idx = np.concatenate([members[starts[k]:starts[k] + sizes[k]] for k in pick])
        for k in names:
            out[k][b] = _trimmed_means(terms[k], idx[None, :], trim)[0]
    return out


def interval(value, replicates, se_ref, level=LEVEL):
    """``[lo, hi]`` around ``value``: the bootstrap's percentile interval of ``replicates`` (shifted
    to be centred on ``value``) widened in quadrature by the reference's standard error ``se_ref``."""
    a = (1 - level) / 2
    lo, hi = np.quantile(replicates, [a, 1 - a])
    mid = float(np.median(replicates))
    z = 1.959963984540054 if abs(level - 0.95) < 1e-12 else _z(level)
    half_lo = math.hypot(mid - lo, z * se_ref)
    half_hi = math.hypot(hi - mid, z * se_ref)
    return [float(value - half_lo), float(value + half_hi)]


def _z(level):
    from scipy.stats import norm

    return float(norm.ppf(0.5 + level / 2))


def compare_pair(a, b, value_a, value_b, reps_a, reps_b, se_diff, seeds_a=None, seeds_b=None, level=LEVEL):
    """Whether variant ``a`` beats ``b`` (lower error), with the evidence.

    Returns
    -------
    dict
        ``difference`` (``value_a - value_b``), its ``interval``, ``seeds_agree`` (whether ``a`` is
        better at every seed both ran), ``verdict`` (``"a"``, ``"b"`` or ``"tied"``), ``ratio``.
    """
    diff = float(value_a - value_b)
    ci = interval(diff, np.asarray(reps_a) - np.asarray(reps_b), se_diff, level)
    agree_a = agree_b = True
    if seeds_a and seeds_b:
        common = sorted(set(seeds_a) & set(seeds_b))
        agree_a = all(seeds_a[s] < seeds_b[s] for s in common)
        agree_b = all(seeds_b[s] < seeds_a[s] for s in common)
    if ci[1] < 0 and agree_a:
        verdict = a
    elif ci[0] > 0 and agree_b:
        verdict = b
    else:
        verdict = "tied"
    return {"a": a, "b": b, "difference": diff, "interval": ci, "seeds_agree": bool(agree_a or agree_b),
            "verdict": verdict, "ratio": float(value_a / value_b) if value_b else float("nan"), "level": level}


#: the regions whose noise-corrected relMSE gets an interval: (record key, mask attribute)
REGIONS = (("penumbra", "any_penumbra"), ("umbra", "any_umbra"), ("image", None))


def seed_value(rec, region):
    """``{seed: value}`` of a variant's noise-corrected relMSE over ``region`` at every seed it ran."""
    return {int(s): m.get(region) for s, m in (rec.get("seeds") or {}).items()
            if isinstance(m.get(region), (int, float)) and math.isfinite(m.get(region))}


def assess(ctx, records, images, *, replicates=REPLICATES, seed=0):
    """Intervals of every variant's noise-corrected relMSE (penumbra, umbra, image) and the
    verdicts between variants, from their images at the main seed.

    Parameters
    ----------
    ctx : comparisons.harness.Context
    records : list of dict
        The variants' records (``status``, ``name``, ``metrics``, ``seeds``); each ``ok`` one gets
        ``rec["uncertainty"][region]`` = {``value``, ``interval``, ``se_reference``, ``seeds``
        (min and max over the seeds)}.
    images : dict of name -> (h, w, 3) float

    Returns
    -------
    dict
        ``method`` (in words), ``level``, ``block_px``, ``replicates``, and per region the
        ``pairs``: every pair of variants' :func:`compare_pair`.
    """
    ref, var = ctx.reference.image, ctx.reference.variance
    ok = [r for r in records if r["status"] == "ok" and r["name"] in images]
    out = {"method": f"paired block bootstrap over {BLOCK} x {BLOCK} pixel blocks ({replicates} replicates), "
                     "widened in quadrature by the reference's noise (its variance layer); the seeds' spread "
                     "besides; two variants are tied when the interval of their difference holds 0 or the better "
                     "one is not better at every seed",
           "level": LEVEL, "block_px": BLOCK, "replicates": replicates, "regions": {}}
    for region, attr in REGIONS:
        mask = getattr(ctx.masks, attr) if attr else np.ones(ref.shape[:2], bool)
        if mask is None or not mask.any():
            continue
        terms, blocks = {}, None
        for r in ok:
            terms[r["name"]], blocks = pixel_terms(ref, var, images[r["name"]], mask)
        reps = paired_bootstrap(terms, blocks, replicates=replicates, seed=seed)
        values = {}
        for r in ok:
            m = (r["metrics"].get(region) or {}).get("relmse_unbiased")
            if m is None or not math.isfinite(m):
                continue
            values[r["name"]] = m
            se = reference_se(ref, var, images[r["name"]], mask)
            sv = seed_value(r, region)
            r.setdefault("uncertainty", {})[region] = {
                "value": m, "interval": interval(m, reps[r["name"]], se), "se_reference": se,
                "se_bootstrap": float(np.std(reps[r["name"]], ddof=1)),
                "seeds": [min(sv.values()), max(sv.values())] if sv else None}
        pairs = []
        names = [r["name"] for r in ok if r["name"] in values]
        by = {r["name"]: r for r in ok}
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                se = reference_se(ref, var, images[a], mask, other=images[b])
                pairs.append(compare_pair(a, b, values[a], values[b], reps[a], reps[b], se,
                                          seed_value(by[a], region), seed_value(by[b], region)))
        out["regions"][region] = {"values": values, "pairs": pairs}
    return out


def verdict(assessment, region, a, b):
    """The :func:`compare_pair` of variants ``a`` and ``b`` over ``region`` (either order), or None."""
    for p in (assessment.get("regions", {}).get(region) or {}).get("pairs", []):
        if {p["a"], p["b"]} == {a, b}:
            return p
    return None


def best(assessment, region, names):
    """The variant of lowest error among ``names`` over ``region``, and the variants it cannot be
    told from (tied with it): ``-> (name or None, [names])``."""
    values = (assessment.get("regions", {}).get(region) or {}).get("values", {})
    cands = [n for n in names if n in values]
    if not cands:
        return None, []
    top = min(cands, key=lambda n: values[n])
    tied = [n for n in cands if n != top and (verdict(assessment, region, top, n) or {}).get("verdict") == "tied"]
    return top, tied
