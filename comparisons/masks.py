"""Image masks of each emitter's umbra and penumbra, rendered through the scene camera.

The masks are geometric, not taken from any solution, so every variant is scored
on the same pixels. Two constructions, both a label per face rendered through the
camera:

* ``exact`` (default): the faces of the full discontinuity mesh (:mod:`radiosity.meshers.exact_dm`,
  without quality refinement), each labelled by the exactly visible fraction of each
  emitter at its centroid (backprojection); no face straddles a discontinuity of the
  shadow structure (edge-edge-edge events aside), so the labels are those of the real
  umbra and penumbra.
  Past :data:`MESH_MASKS_MAX_POLYGONS` polygons the same labels are taken at one point per
  pixel instead (the point each pixel sees; the full mesh of a large scene takes hours).
* ``polygons``: the approximate shadow polygons of :mod:`radiosity.visibility.shadows`, as the
  approximate meshers use them (union of the umbras over occluders, which leaves a
  false penumbra where two occluders meet, like the Vega room's ceiling and window
  wall seen from the blue light).

Emitters are grouped as :func:`radiosity.visibility.shadows.cluster_emitters` groups them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.geometry.tolerances import tol
from radiosity.runtime import backend
from radiosity.scene.mitsuba_scene import emissive_scene, lifted_triangles, render
from radiosity.visibility.backprojection import FRACTION_TOL, visible_fractions
from radiosity.visibility.shadows import cluster_emitters, shadow

#: the scored umbra of a cluster is the part within this many pixels of its penumbra (see ShadowMasks)
NEAR_PX = 16


@dataclass
class ShadowMasks:
    """Per emitter cluster: ``umbra`` and ``penumbra`` (partly lit, umbra excluded) masks, ``(h, w) bool``.

    An umbra can cover most of a scene (the Vega room's blue light is hidden from everything
    but the floor patch under the window), and there it is only a region lit by the other
    emitters. The umbra that shadow fidelity is about is the part near its boundary, where
    light leaks and misplaced shadow edges show: :meth:`near_umbra` keeps the umbra pixels
    within :data:`NEAR_PX` pixels of the cluster's own penumbra.
    """

    clusters: list  #: list of tuple of emitter names
    umbra: list  #: one (h, w) bool per cluster: all of the cluster hidden
    penumbra: list  #: one (h, w) bool per cluster: part of it hidden (its umbra excluded)
    method: str = "polygons"  #: how they were made: "exact" or "polygons"
    note: str = ""  #: why the exact construction was not used, when it failed

    def near_umbra(self, k):
        """Cluster ``k``'s umbra within :data:`NEAR_PX` pixels of its penumbra, ``(h, w) bool``."""
        from scipy.ndimage import binary_dilation

        p = self.penumbra[k]
        if not p.any():
            return self.umbra[k] & False
        return self.umbra[k] & binary_dilation(p, iterations=NEAR_PX)

    @property
    def any_penumbra(self):
        """Pixels in the penumbra of some cluster (partly lit by it): ``union_c (penumbra_c)``."""
        if not self.penumbra:
            return None
        return np.logical_or.reduce(self.penumbra)

    @property
    def any_umbra(self):
        """Pixels in some cluster's near umbra (:meth:`near_umbra`) and in no cluster's penumbra."""
        if not self.umbra:
            return None
        return np.logical_or.reduce([self.near_umbra(k) for k in range(len(self.umbra))]) & ~self.any_penumbra

    def summary(self):
        return [{"emitters": list(c), "umbra_pixels": int(u.sum()), "near_umbra_pixels": int(self.near_umbra(k).sum()),
                 "penumbra_pixels": int(p.sum())}
                for k, (c, u, p) in enumerate(zip(self.clusters, self.umbra, self.penumbra))]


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
    for r, _surf in enumerate(scene.surfaces):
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


def _exact_masks(scene, spp, variant):
    from radiosity.display.reconstruct import constant_mesh
    from radiosity.meshers import build_mesh

    mi = backend.mitsuba(variant)
    mesh = build_mesh(scene, "exact-dm", quality=False)
    h = mesh.hierarchy
    leaves = h.leaves
    X, N, R = h.centroid[leaves], h.normal[leaves], h.surface[leaves]
    # the faces: a fan per leaf (as the constant display makes them), lifted off its surface
    verts, faces, owner = constant_mesh(h, leaves, np.arange(len(leaves)))
    verts = verts + tol.ray_offset * scene.diagonal * np.repeat(h.normal[leaves], h.verts.shape[1], axis=0)
    clusters = cluster_emitters(scene)
    umbras, penumbras = [], []
    for cluster in clusters:
        pen, umb = _states(scene, cluster, X, N, R)
        vals = np.zeros((len(faces), 3))
        vals[umb[owner], 0] = 1.0
        vals[pen[owner], 1] = 1.0
        ms = emissive_scene(mi, scene.camera, verts, faces, face_radiance=vals, spp=spp)
        img = render(mi, ms, seed=0, spp=spp)
        umbras.append(img[..., 0] > 0.5)
        penumbras.append((img[..., 1] > 0.5) & ~umbras[-1])
    names = [tuple(scene.surfaces[k].name for k in c) for c in clusters]
    return ShadowMasks(names, umbras, penumbras, method="exact")


#: the exact masks of a scene of more polygons than this are classified per pixel
#: (:func:`_pixel_masks`): the full discontinuity mesh of a 10,000-polygon office takes hours
MESH_MASKS_MAX_POLYGONS = 2000


def _states(scene, cluster, X, N, R):
    """Per point, whether some emitter of ``cluster`` lights it partly (or one hides it while another
    lights it) and whether all of them hide it: ``-> (penumbra, umbra)`` ``(n,) bool``, from each
    emitter's exactly visible fraction (backprojection)."""
    states = []
    for e in cluster:
        fr = visible_fractions(scene, e, X, N, R)
        states.append((fr <= FRACTION_TOL, (fr > FRACTION_TOL) & (fr < 1 - FRACTION_TOL), fr >= 1 - FRACTION_TOL))
    hidden = np.logical_or.reduce([st[0] for st in states])
    partial = np.logical_or.reduce([st[1] for st in states])
    visible = np.logical_or.reduce([st[2] for st in states])
    pen = partial | (hidden & visible)
    return pen, hidden & ~pen


def _pixel_masks(scene, variant):
    """The exact labels at one point per pixel: the surface and the point each pixel sees (two
    renders of the surfaces at one sample per pixel, the same sample: its surface's index, and
    its position interpolated from the triangles' vertices, which is exact on a plane), each point
    labelled by the exactly visible fraction of each emitter there (backprojection)."""
    from radiosity.display.image import surface_labels

    mi = backend.mitsuba(variant)
    verts, faces, _ = lifted_triangles(scene)
    lo = verts.min(axis=0) - 1.0  # radiances stay positive
    R = surface_labels(scene, spp=1, variant=variant)  # at one sample, every pixel's is pure
    pos = render(mi, emissive_scene(mi, scene.camera, verts, faces, vertex_radiance=verts - lo, spp=1), seed=0,
                 spp=1)  # the same sample as the labels' (the same sensor and seed)
    hit = R >= 0
    r = R[hit]
    normals = np.array([s.normal for s in scene.surfaces])
    origins = np.array([s.outer[0] for s in scene.surfaces])
    X = pos[hit].astype(np.float64) + lo
    N = normals[r]
    X -= np.einsum("ij,ij->i", X - origins[r], N)[:, None] * N  # onto its own surface's plane
    clusters = cluster_emitters(scene)
    umbras, penumbras = [], []
    for cluster in clusters:
        pen, umb = np.zeros(R.shape, bool), np.zeros(R.shape, bool)
        mine = ~np.isin(r, list(cluster))  # an emitter of the cluster is neither lit nor hidden by it
        p, u = _states(scene, cluster, X[mine], N[mine], r[mine])
        sel = np.flatnonzero(hit.reshape(-1))[mine]
        pen.reshape(-1)[sel], umb.reshape(-1)[sel] = p, u
        umbras.append(umb)
        penumbras.append(pen & ~umb)
    names = [tuple(scene.surfaces[k].name for k in c) for c in clusters]
    return ShadowMasks(names, umbras, penumbras, method="exact",
                       note=f"{len(scene.surfaces):,} polygons: labelled at one point per pixel")


def shadow_masks(scene, *, spp=8, variant=None, method="exact") -> ShadowMasks:
    """Each emitter cluster's umbra and penumbra masks through the scene camera.

    ``method``: ``"exact"`` (falls back to ``"polygons"`` when the full discontinuity mesh
    cannot be built, saying why in ``note``) or ``"polygons"`` (see the module docstring).
    """
    if method not in ("exact", "polygons"):
        raise ValueError(f"method must be 'exact' or 'polygons', not {method!r}")
    if method == "exact":
        if len(scene.surfaces) > MESH_MASKS_MAX_POLYGONS:
            return _pixel_masks(scene, variant)
        try:
            return _exact_masks(scene, spp, variant)
        except Exception as e:  # a scene the exact structure cannot handle still gets masks
            m = polygon_masks(scene, spp=spp, variant=variant)
            m.note = f"exact masks failed ({type(e).__name__}: {e}); approximate shadow polygons used"
            return m
    return polygon_masks(scene, spp=spp, variant=variant)


def polygon_masks(scene, *, spp=8, variant=None) -> ShadowMasks:
    """Render each emitter cluster's umbra and penumbra masks from the approximate shadow polygons.

    Every surface is drawn black; each shadow region is drawn on its receiver,
    lifted off it by twice the ray offset, emitting ``(1, 0, 0)`` (umbra) or
    ``(0, 1, 0)`` (penumbra). A pixel belongs to a region when more than half of
    its samples see it, so occluders in front of a shadow hide it.
    """
    mi = backend.mitsuba(variant)
    base_v, base_f, _ = lifted_triangles(scene)
    n = len(base_v)
    names = [tuple(scene.surfaces[k].name for k in c) for c in cluster_emitters(scene)]
    umbras, penumbras = [], []
    lift = 2 * tol.ray_offset * scene.diagonal
    for cluster in cluster_emitters(scene):
        verts, faces, vals = [base_v], [base_f], [np.zeros((len(base_f), 3))]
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
