"""Rendering through the scene camera: a reconstructed solution, and the label of each pixel.

Mitsuba renders a :class:`~radiosity.display.reconstruct.Reconstruction` as an emissive mesh whose
radiance is ``B / pi`` per vertex or per face, seen by the same sensor and film as the
reference (:mod:`radiosity.scene.mitsuba_scene`).
"""

from __future__ import annotations

import math

import numpy as np

from radiosity.display.reconstruct import reconstruct
from radiosity.runtime import backend
from radiosity.scene.mitsuba_scene import display_sampler, emissive_scene, lifted_triangles, load, render, sensor_dict

#: pixels left non-finite by the display render are rendered again in this many passes of
#: spp / PASSES samples (see render_reconstruction): a pass of fewer samples meets a sliver less
#: often, and a pixel needs only one finite pass
PASSES = 8
#: the window of those passes has sides of a multiple of this many pixels
CROP_STEP = 32


def _window(lo, hi, n):
    """``[lo, hi)`` widened to a multiple of :data:`CROP_STEP` inside ``[0, n)``."""
    size = min(n, -(-(hi - lo) // CROP_STEP) * CROP_STEP)
    a = min(max(0, lo - (size - (hi - lo)) // 2), n - size)
    return int(a), int(a + size)


def render_reconstruction(scene, recon, *, spp=16, seed=0, resolution=None, variant=None):
    """Render a :class:`~radiosity.display.reconstruct.Reconstruction` through the scene's camera.

    One pass of ``spp`` samples per pixel from :func:`~radiosity.scene.mitsuba_scene.display_sampler`
    (stratified samples: the render averages each pixel's radiance over its area, and its only
    error is that average's where an edge crosses the pixel).

    Mitsuba returns NaN for a sample that hits a very thin triangle of an interpolated mesh
    attribute (seen on Delaunay slivers a fraction of a millimetre wide along a wall's edge),
    and one such sample spoils its pixel. The pixels the pass leaves non-finite are rendered
    again in :data:`PASSES` passes with their own seeds (over a crop of the film around them),
    and each of them averages its finite passes, so a NaN sample costs that pixel a pass rather
    than its value.

    Returns
    -------
    image : (h, w, 3) float32
        Linear radiance.
    nonfinite : int
        Pixels with no finite pass (shown black).
    """
    mi = backend.mitsuba(variant)
    c = recon.values
    kw = {"vertex_radiance": c / math.pi} if recon.per_vertex else {"face_radiance": c / math.pi}
    ms = emissive_scene(mi, scene.camera, recon.vertices, recon.faces, spp=spp, resolution=resolution,
                        sampler=display_sampler(spp), **kw)
    out = render(mi, ms, seed=seed, spp=spp).astype(np.float64)
    bad = ~np.isfinite(out).all(axis=-1)
    if bad.any():
        # the passes cover the bad pixels' bounding box only (a crop of the same film), its sides
        # rounded up to a multiple of CROP_STEP pixels (Dr.Jit compiles a kernel per size)
        ys, xs = np.nonzero(bad)
        H, W = bad.shape
        (y0, y1), (x0, x1) = (_window(a.min(), a.max() + 1, n) for a, n in ((ys, H), (xs, W)))
        per = max(spp // PASSES, 1)
        sensor = load(mi, sensor_dict(mi, scene.camera, per, resolution, points=recon.vertices,
                                      sampler=display_sampler(per), crop=(x0, y0, x1 - x0, y1 - y0)))
        win = bad[y0:y1, x0:x1]
        total, count = np.zeros((*win.shape, 3)), np.zeros(win.shape, np.int64)
        for k in range(PASSES):
            img = render(mi, ms, seed=(seed + 1) * PASSES + k, spp=per, sensor=sensor).astype(np.float64)
            ok = np.isfinite(img).all(axis=-1)
            total[ok] += img[ok]
            count += ok
        sub = out[y0:y1, x0:x1]
        sub[win] = total[win] / np.maximum(count[win], 1)[:, None]
        left = win & (count == 0)
        sub[left] = 0.0
        bad[:] = False
        bad[y0:y1, x0:x1] = left
    return out.astype(np.float32), int(bad.sum())


def render_solution(solution, display=None, *, spp=16, seed=0, resolution=None, variant=None):
    """Reconstruct a solution for ``display`` (None: the default display) and render it,
    ``-> (h, w, 3) float32``."""
    img, _ = render_reconstruction(solution.scene, reconstruct(solution, display), spp=spp, seed=seed,
                                   resolution=resolution, variant=variant)
    return img


def surface_labels(scene, *, spp=16, variant=None):
    """Which surface each pixel sees entirely, ``-> (h, w) int`` (``-1``: background or an edge pixel).

    Rendered through the scene camera with the same film as every other image:
    each surface emits ``(k + 1, (k + 1)^2, 1)``; a pixel whose samples all hit
    surface ``k`` has exactly those values.
    """
    mi = backend.mitsuba(variant)
    verts, faces, owner = lifted_triangles(scene)
    k1 = owner + 1.0
    ms = emissive_scene(mi, scene.camera, verts, faces, face_radiance=np.stack([k1, k1 ** 2, np.ones_like(k1)], 1),
                        spp=spp)
    img = render(mi, ms, seed=0, spp=spp).astype(np.float64)
    k = np.rint(img[..., 0])
    pure = (np.abs(img[..., 0] - k) < 1e-4) & (np.abs(img[..., 1] - k * k) < 1e-3 * np.maximum(k * k, 1)) \
        & (np.abs(img[..., 2] - 1.0) < 1e-5) & (k >= 1)
    return np.where(pure, k - 1, -1).astype(np.int64)
