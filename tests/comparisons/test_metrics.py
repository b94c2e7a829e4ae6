"""Image metrics on cases with known answers: identical images, constant offsets, shifted edges."""

import math

import numpy as np
import pytest

from radiosity.comparisons import metrics as M


def _img(h=64, w=80, value=0.5, seed=0):
    rng = np.random.default_rng(seed)
    return (value * (0.5 + rng.random((h, w, 3)))).astype(np.float64)


def test_identical_images_score_perfectly():
    r = _img()
    assert M.rmse(r, r) == 0.0
    assert M.relmse(r, r) == 0.0
    assert M.mape(r, r) == 0.0
    assert M.ssim(r, r) == pytest.approx(1.0, abs=1e-12)
    assert M.flip(r, r) == pytest.approx(0.0, abs=1e-6)


def test_constant_offset_has_closed_forms():
    """x = r + c: RMSE = c; relMSE = mean(c^2 / (r^2 + 0.01)); MAPE = mean(c / (r + 0.01));
    with the reference's variance v, MSE - v = c^2 - v."""
    r = _img()
    c = 0.05
    t = r + c
    assert M.rmse(r, t) == pytest.approx(c, rel=1e-12)
    expect = np.sort((c * c / (r * r + 0.01)).mean(axis=-1).ravel())
    keep = expect.size - int(np.floor(0.001 * expect.size))
    assert M.relmse(r, t) == pytest.approx(expect[:keep].mean(), rel=1e-12)
    assert M.relmse(r, t, trim=0.0) == pytest.approx((c * c / (r * r + 0.01)).mean(), rel=1e-12)
    assert M.mape(r, t) == pytest.approx((c / (r + 0.01)).mean(), rel=1e-12)
    v = np.full_like(r, 1e-4)
    assert M.mse_unbiased(r, t, variance=v) == pytest.approx(c * c - 1e-4, rel=1e-9)


def test_relmse_trims_the_largest_errors():
    """One firefly among 10 000 pixels is dropped by the 0.1 % trim, so the score stays 0."""
    r = np.full((100, 100, 3), 0.5)
    t = r.copy()
    t[3, 7] = 1e4
    assert M.relmse(r, t) == 0.0
    assert M.relmse(r, t, trim=0.0) > 1e3


def test_masked_metrics_see_only_the_mask():
    r = np.full((40, 40, 3), 1.0)
    t = r.copy()
    t[:, 20:] += 0.5
    left = np.zeros((40, 40), bool)
    left[:, :20] = True
    assert M.rmse(r, t, mask=left) == 0.0
    assert M.rmse(r, t, mask=~left) == pytest.approx(0.5)
    assert M.relmse(r, t, mask=~left, trim=0) == pytest.approx(0.25 / 1.01)
    assert math.isnan(M.rmse(r, t, mask=np.zeros((40, 40), bool)))
    far = np.zeros((40, 40), bool)
    far[:, :8] = True  # FLIP's spatial filters see the change a few pixels away from it
    m = M.image_metrics(r, t, mask=far)
    assert m["pixels"] == 320 and m["rmse"] == 0.0 and m["flip"] == pytest.approx(0.0, abs=1e-6)


def test_shapes_are_checked_first():
    with pytest.raises(ValueError, match="shapes differ"):
        M.rmse(np.zeros((4, 4, 3)), np.zeros((4, 5, 3)))
    with pytest.raises(ValueError, match=r"\(h, w, 3\)"):
        M.relmse(np.zeros((4, 4)), np.zeros((4, 4)))
    with pytest.raises(ValueError, match="mask shape"):
        M.mape(np.zeros((4, 4, 3)), np.zeros((4, 4, 3)), mask=np.ones((3, 4), bool))
    with pytest.raises(ValueError, match="variance shape"):
        M.mse_unbiased(np.zeros((4, 4, 3)), np.zeros((4, 4, 3)), variance=np.zeros((4, 4)))


def test_flip_grows_with_the_error_and_shares_its_exposure_range():
    r = _img(value=1.0)
    p = M.flip_parameters(r)
    assert p["startExposure"] <= p["stopExposure"] and p["numExposures"] >= 2
    small = M.flip(r, r * 1.05, parameters=p)
    large = M.flip(r, r * 1.5, parameters=p)
    assert 0 < small < large <= 1
    emap, colours = M.flip_map(r, r * 1.5, parameters=p)
    assert emap.shape == r.shape[:2] and colours.shape == r.shape and colours.dtype == np.uint8
    # the exposure range passed is the one used: a narrower range scores the same pair otherwise
    narrow = dict(p, startExposure=p["stopExposure"] - 0.5, numExposures=2)
    assert M.flip(r, r * 1.5, parameters=narrow) != pytest.approx(large, rel=1e-3)


def test_ssim_is_computed_on_tone_mapped_images():
    """SSIM compares what a display shows: two images that differ only above 1.0 (both clip to
    white when tone-mapped) score 1, and noise of 20 % on a dim image scores well below 1."""
    rng = np.random.default_rng(1)
    bright = np.full((64, 64, 3), 2.0)
    assert M.ssim(bright, bright * (1.5 + 0.5 * rng.random(bright.shape))) == pytest.approx(1.0, abs=1e-9)
    r = np.full((64, 64, 3), 0.2)
    r[:, :8] = 50.0  # a bright emitter, which would set a raw HDR data range
    t = r * (1 + 0.2 * rng.standard_normal(r.shape))
    assert M.ssim(r, t) < 0.9


def test_bias_corrected_errors_remove_the_reference_noise():
    """x = r + c against a reference with variance v of its mean: MSE - v = c^2 - v, and the
    bias-corrected relMSE is mean((c^2 - v) / (r^2 + 0.01)); the reference's relative variance
    is mean(v / (r^2 + 0.01))."""
    r = _img()
    v = np.full_like(r, 4e-4)
    t = r + 0.05
    expect = ((0.05 ** 2 - 4e-4) / (r * r + 0.01)).mean()
    assert M.relmse_unbiased(r, t, variance=v, trim=0.0) == pytest.approx(expect, rel=1e-12)
    assert M.reference_relvar(r, v) == pytest.approx((4e-4 / (r * r + 0.01)).mean(), rel=1e-12)
    assert M.relmse(r, t, trim=0.0) - M.reference_relvar(r, v) == pytest.approx(expect, rel=1e-9)


def test_non_finite_pixels_are_an_error():
    r = _img()
    t = r.copy()
    t[2, 3, 1] = np.nan
    for f in (M.rmse, M.relmse, M.mape, M.ssim, M.flip):
        with pytest.raises(ValueError, match="test image has 1 non-finite pixel"):
            f(r, t)


def _edge_image(col, h=96, w=128, lo=0.05, hi=1.0):
    img = np.full((h, w, 3), hi)
    img[:, :col] = lo
    return img


def test_boundary_of_a_shifted_edge_is_that_many_pixels_away():
    """A vertical shadow edge moved by 3 pixels: every edge pixel is 3 pixels from the other's,
    so Chamfer and HD95 are 3 within a pixel (Canny places a step edge on one side of it)."""
    region = np.ones((96, 128), bool)
    a = M.shadow_edges(_edge_image(50), region)
    b = M.shadow_edges(_edge_image(53), region)
    assert a.sum() >= 90 and b.sum() >= 90  # one edge pixel per row
    d = M.boundary_distances(a, b)
    assert d["chamfer_px"] == pytest.approx(3.0, abs=0.5)
    assert d["hd95_px"] == pytest.approx(3.0, abs=1.0)
    assert d["missed_hd95_px"] == pytest.approx(3.0, abs=1.0) and d["spurious_hd95_px"] == pytest.approx(3.0, abs=1.0)
    same = M.boundary_distances(a, a)
    assert same["chamfer_px"] == 0.0 and same["hd95_px"] == 0.0


def test_boundary_ignores_pixels_outside_the_region_and_geometric_edges():
    img = _edge_image(50)
    region = np.zeros((96, 128), bool)
    region[:, 60:] = True
    assert not M.shadow_edges(img, region).any()
    labels = np.zeros((96, 128), np.int64)
    labels[:, 50:] = 1  # the edge is where two surfaces meet: not a shadow boundary
    assert not M.shadow_edges(img, np.ones((96, 128), bool), exclude=M.geometric_edges(labels)).any()
    d = M.boundary_distances(np.zeros((3, 4), bool), np.ones((3, 4), bool))
    # no boundary in one image: the worst distance, the image diagonal
    assert d["empty"] and d["chamfer_px"] == d["hd95_px"] == 5.0 and d["reference_pixels"] == 0


def test_noise_does_not_make_shadow_edges():
    """Reference-like noise (2 % per pixel, more than the committed references' 1.4 % median)
    on a smooth fall-off (a factor 3 over the image, 0.009 per pixel in log) gives no boundary
    pixels."""
    rng = np.random.default_rng(2)
    x = np.linspace(1 / 3, 1.0, 128)
    img = np.broadcast_to(x[None, :, None], (96, 128, 3)) * (1 + 0.02 * rng.standard_normal((96, 128, 3)))
    assert M.shadow_edges(img, np.ones((96, 128), bool)).sum() == 0


def test_bias_figures_find_a_scaled_surface_and_the_worst_block():
    """A test image 2 % brighter on one surface and 10 % brighter in one 32-pixel block elsewhere:
    the image mean, that surface's mean and that block come out with those ratios (to rounding)."""
    h, w = 96, 128
    r = _img(h, w)
    labels = np.zeros((h, w), int)
    labels[:, 64:] = 1  # two surfaces, half the image each
    t = r.copy()
    t[:, :64] *= 1.02
    t[64:96, 96:128] *= 1.10  # one block on surface 1
    b = M.bias_figures(r, t, labels)
    lum = M.luminance
    expect = lum(t).mean() / lum(r).mean() - 1
    assert b["image_mean"] == pytest.approx(expect, rel=1e-12)
    s = {x["surface"]: x["bias"] for x in b["surfaces"]}
    assert s[0] == pytest.approx(0.02, abs=1e-12)
    assert b["worst_block"] == pytest.approx(0.10, abs=1e-12) and b["worst_block_at"] == [96, 64]
    # the block inside the penumbra is left out: the worst is then the 2 % of surface 0
    pen = np.zeros((h, w), bool)
    pen[64:96, 96:128] = True
    b = M.bias_figures(r, t, labels, penumbra=pen)
    assert b["worst_block"] == pytest.approx(0.02, abs=1e-12)
