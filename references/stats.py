"""Statistical comparison of a render against a reference with a variance image.

After Mitsuba 3's own render tests: every pixel block is a Welch t-test of the
two means, and the whole image passes when no block's p-value falls below the
Sidak-corrected significance level ``1 - (1 - alpha)^(1 / n_blocks)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

HALF_TINY = 2.0 ** -24  # smallest positive half-precision number


@dataclass
class TestResult:
    passed: bool
    min_p: float
    threshold: float
    worst_block: tuple  #: (row, col, channel) of the smallest p-value
    blocks: int


def welch_test(ref, ref_var, ref_dof, test, test_var, test_dof, *, block=8, alpha=0.01):
    """Per-block Welch t-test of ``test`` against ``ref`` with Sidak correction.

    Parameters
    ----------
    ref, test : (h, w, 3) float
        Mean images.
    ref_var, test_var : (h, w, 3) float
        Variances of those means, per pixel.
    ref_dof, test_dof : int
        Degrees of freedom of the variance estimates (passes - 1).
    block : int
        Pixels are averaged over ``block x block`` blocks first (their means
        are independent, so block variances are the pixel variances' mean
        divided by ``block^2``).
    """
    if ref.shape != test.shape or ref_var.shape != ref.shape or test_var.shape != ref.shape:
        raise ValueError(f"shapes differ: {ref.shape}, {ref_var.shape}, {test.shape}, {test_var.shape}")
    h, w, c = ref.shape
    hb, wb = h // block, w // block

    def pool(x):
        x = np.asarray(x, dtype=np.float64)[: hb * block, : wb * block]
        return x.reshape(hb, block, wb, block, c).mean(axis=(1, 3))

    n = block * block
    m1, m2 = pool(ref), pool(test)
    # the stored variance layer is half precision: below its smallest step (6e-8) a variance
    # reads as zero, so no pixel's variance is taken as smaller than that
    v1 = pool(np.maximum(ref_var, HALF_TINY)) / n
    v2 = pool(np.maximum(test_var, HALF_TINY)) / n
    var = v1 + v2
    t = (m1 - m2) / np.sqrt(var)
    dof = var ** 2 / (v1 ** 2 / max(ref_dof * n, 1) + v2 ** 2 / max(test_dof * n, 1) + 1e-300)
    p = 2.0 * stats.t.sf(np.abs(t), np.maximum(dof, 1.0))
    blocks = p.size
    threshold = 1.0 - (1.0 - alpha) ** (1.0 / blocks)
    k = int(np.argmin(p))
    return TestResult(bool(p.min() >= threshold), float(p.min()), float(threshold), np.unravel_index(k, p.shape),
                      blocks)


#: Mitsuba's render tests: a test passes when this fraction of its pixels accepts
PIXEL_ACCEPT = 0.9975
#: the smallest variance a pixel's is taken to be (a pixel with no variance in either image, a black
#: background, accepts any difference below this scale's noise); Mitsuba's tests use 1e-4 on values
#: of about 1
VARIANCE_FLOOR = 1e-6


@dataclass
class PixelTestResult:
    passed: bool
    accepted_fraction: float
    threshold: float  #: the Sidak-corrected significance level of one pixel
    required: float  #: the fraction of pixels that must accept
    worst_pixel: tuple  #: (row, col) of the smallest p-value
    pixels: int


def pixel_z_test(ref, ref_var, test, test_var, *, ref_spp=None, test_spp=None, alpha=0.01, accept=PIXEL_ACCEPT,
                 floor=VARIANCE_FLOOR):
    """Per-pixel Z-test of ``test`` against ``ref``, as Mitsuba 3's render tests do: per pixel and
    channel ``z = |test - ref| / sqrt(var(test) + var(ref))`` (each the variance of its mean, at
    least ``floor``), its two-sided p-value, the Sidak-corrected level ``1 - (1 - alpha)^(1 /
    pixels)``; a pixel accepts when all its channels' p-values reach it, and the image passes when
    at least ``accept`` of its pixels do. It finds a reference that is wrong in places (a corrupted
    block, another scene's image); a bias of a few percent spread over the image is the per-block
    :func:`welch_test`'s to find.

    A pixel lit only by rare paths shows no light in most low-spp passes, so the test's own variance
    there is near zero where the reference's is not. Mitsuba's tests take the test image's variance
    from the reference's per-sample variance; with ``ref_spp`` and ``test_spp`` given the test's
    variance is at least the reference's times ``ref_spp / test_spp`` (per-sample variance over
    the test's samples; a stratified reference's understates it, never by zero).

    Parameters
    ----------
    ref, test : (h, w, 3) float
    ref_var, test_var : (h, w, 3) float
    """
    ref, test = np.asarray(ref, np.float64), np.asarray(test, np.float64)
    if ref.shape != test.shape or np.shape(ref_var) != ref.shape or np.shape(test_var) != ref.shape:
        raise ValueError(f"shapes differ: {ref.shape}, {np.shape(ref_var)}, {test.shape}, {np.shape(test_var)}")
    test_var = np.asarray(test_var, np.float64)
    if ref_spp and test_spp:
        test_var = np.maximum(test_var, np.asarray(ref_var, np.float64) * (ref_spp / test_spp))
    var = np.maximum(np.asarray(ref_var, np.float64) + test_var, floor)
    z = np.abs(test - ref) / np.sqrt(var)
    p = 2.0 * stats.norm.sf(z)
    n = ref.shape[0] * ref.shape[1]
    threshold = 1.0 - (1.0 - alpha) ** (1.0 / n)
    ok = (p >= threshold).all(axis=-1)
    k = np.unravel_index(int(np.argmin(p.min(axis=-1))), ok.shape)
    frac = float(ok.mean())
    return PixelTestResult(frac >= accept, frac, float(threshold), float(accept), (int(k[0]), int(k[1])), int(n))
