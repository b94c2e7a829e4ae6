"""Image masks of each emitter's umbra and penumbra, rendered through the scene camera.

The masks come from the geometric shadow polygons of :mod:`radiosity.shadows`
(one per emitter cluster, as the meshers use them), not from any solution, so
every variant is scored on the same pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity import backend
from radiosity.mitsuba_scene import emissive_scene, render
from radiosity.shadows import cluster_emitters, shadow
from radiosity.tolerances import tol


@dataclass
class ShadowMasks:
    """Per emitter cluster: ``umbra`` and ``penumbra`` (partly lit, umbra excluded) masks, ``(h, w) bool``."""

    clusters: list  #: list of tuple of emitter names
    umbra: list  #: one (h, w) bool per cluster: all of the cluster hidden
    penumbra: list  #: one (h, w) bool per cluster: part of it hidden (its umbra excluded)

    @property
    def any_penumbra(self):
        """Pixels in the penumbra of some cluster (partly lit by it): ``union_c (penumbra_c)``."""
        if not self.penumbra:
            return None
        return np.logical_or.reduce(self.penumbra)

    @property
    def any_umbra(self):
        """Pixels in the umbra of some cluster and in no cluster's penumbra."""
        if not self.umbra:
            return None
        return np.logical_or.reduce(self.umbra) & ~self.any_penumbra

    def summary(self):
        return [{"emitters": list(c), "umbra_pixels": int(u.sum()), "penumbra_pixels": int(p.sum())}
                for c, u, p in zip(self.clusters, self.umbra, self.penumbra)]


def _triangulate(cross_section, shadow_):
    """Triangles of a CrossSection (unit frame of ``shadow_``), ``-> (v (n, 3), f (m, 3))``."""
    import manifold3d

    polys = [np.asarray(c, dtype=float) for c in cross_section.to_polygons()]
    polys = [c for c in polys if len(c) >= 3]
    if not polys:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    f = np.asarray(manifold3d.triangulate(polys), dtype=np.int64).reshape(-1, 3)
    v = shadow_.rf.to_3d(np.concatenate(polys))
    return v, f


def shadow_regions(scene, cluster):
    """Umbra and penumbra-minus-umbra triangles of one emitter cluster on every receiver.

    Returns
    -------
    list of (receiver index, which ("umbra" | "penumbra"), vertices (n, 3), faces (m, 3))
    """
    out = []
    for r, surf in enumerate(scene.surfaces):
        if r in cluster:
            continue
        sh = shadow(scene, r, cluster)
        if sh.penumbra.is_empty():
            continue
        for which, cs in (("umbra", sh.umbra), ("penumbra", sh.penumbra - sh.umbra)):
            v, f = _triangulate(cs, sh)
            if len(f):
                out.append((r, which, v, f))
    return out


def shadow_masks(scene, *, spp=8, variant=None) -> ShadowMasks:
    """Render each emitter cluster's umbra and penumbra masks through the scene camera.

    Every surface is drawn black; each shadow region is drawn on its receiver,
    lifted off it by twice the ray offset, emitting ``(1, 0, 0)`` (umbra) or
    ``(0, 1, 0)`` (penumbra). A pixel belongs to a region when more than half of
    its samples see it, so occluders in front of a shadow hide it.
    """
    mi = backend.mitsuba(variant)
    base_v, base_f = [], []
    n = 0
    for s in scene.surfaces:
        v, f = s.triangles()
        base_v.append(v + tol.ray_offset * scene.diagonal * s.normal)
        base_f.append(f + n)
        n += len(v)
    names = [tuple(scene.surfaces[k].name for k in c) for c in cluster_emitters(scene)]
    umbras, penumbras = [], []
    lift = 2 * tol.ray_offset * scene.diagonal
    for cluster in cluster_emitters(scene):
        verts, faces, vals = list(base_v), list(base_f), [np.zeros((sum(len(f) for f in base_f), 3))]
        m = n
        for r, which, v, f in shadow_regions(scene, cluster):
            verts.append(v + lift * scene.surfaces[r].normal)
            faces.append(f + m)
            vals.append(np.tile([1.0, 0.0, 0.0] if which == "umbra" else [0.0, 1.0, 0.0], (len(f), 1)))
            m += len(v)
        ms = emissive_scene(mi, scene.camera, np.concatenate(verts), np.concatenate(faces),
                            face_radiance=np.concatenate(vals), spp=spp)
        img = render(mi, ms, seed=0, spp=spp)
        umbras.append(img[..., 0] > 0.5)
        penumbras.append((img[..., 1] > 0.5) & ~umbras[-1])
    return ShadowMasks(names, umbras, penumbras)
