"""Rendering through the scene camera: a reconstructed solution, and the label of each pixel.

Mitsuba renders a :class:`~radiosity.reconstruct.Reconstruction` as an emissive mesh whose
radiance is ``B / pi`` per vertex or per face, seen by the same sensor and film as the
reference (:mod:`radiosity.mitsuba_scene`).
"""

from __future__ import annotations

import math

import numpy as np

from . import backend
from .mitsuba_scene import emissive_scene, render
from .reconstruct import reconstruct

#: the display render is split into this many passes of spp / PASSES samples (see render_reconstruction)
PASSES = 4


def render_reconstruction(scene, recon, *, spp=16, seed=0, resolution=None, variant=None):
    """Render a :class:`~radiosity.reconstruct.Reconstruction` through the scene's camera.

    Mitsuba returns NaN for a sample that hits a very thin triangle of an interpolated mesh
    attribute (seen on Delaunay slivers a fraction of a millimetre wide along a wall's edge),
    and one such sample spoils its pixel. The render is split into :data:`PASSES` passes with
    their own seeds, and each pixel averages its finite passes, so a NaN sample costs that
    pixel a pass rather than its value.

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
    passes = PASSES if spp >= PASSES and spp % PASSES == 0 else 1
    per = spp // passes
    ms = emissive_scene(mi, scene.camera, recon.vertices, recon.faces, spp=per, resolution=resolution, **kw)
    total, count = None, None
    for k in range(passes):
        img = render(mi, ms, seed=seed * passes + k, spp=per).astype(np.float64)
        ok = np.isfinite(img).all(axis=-1)
        img[~ok] = 0.0
        total = img if total is None else total + img
        count = ok.astype(np.int64) if count is None else count + ok
    bad = count == 0
    out = (total / np.maximum(count, 1)[..., None]).astype(np.float32)
    return out, int(bad.sum())


def render_solution(solution, display="gouraud", *, spp=16, seed=0, resolution=None, variant=None):
    """Reconstruct a solution for ``display`` and render it, ``-> (h, w, 3) float32``."""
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
    verts, faces, vals = [], [], []
    base = 0
    for k, s in enumerate(scene.surfaces):
        v, f = s.triangles()
        verts.append(v)
        faces.append(f + base)
        vals.append(np.tile([k + 1.0, (k + 1.0) ** 2, 1.0], (len(f), 1)))
        base += len(v)
    ms = emissive_scene(mi, scene.camera, np.concatenate(verts), np.concatenate(faces),
                        face_radiance=np.concatenate(vals), spp=spp)
    img = render(mi, ms, seed=0, spp=spp).astype(np.float64)
    k = np.rint(img[..., 0])
    pure = (np.abs(img[..., 0] - k) < 1e-4) & (np.abs(img[..., 1] - k * k) < 1e-3 * np.maximum(k * k, 1)) \
        & (np.abs(img[..., 2] - 1.0) < 1e-5) & (k >= 1)
    return np.where(pure, k - 1, -1).astype(np.int64)
