"""The report's original algorithm: union, simplify, constrained Delaunay triangulation.

Per emitter cluster, the union of all occluders' penumbras and of their umbras on each
surface (:func:`radiosity.shadows.shadow`), simplified (thin parts removed, close points
merged, nearly straight vertices dropped: :func:`radiosity.shadows.simplify`), then a
constrained Delaunay triangulation of each convex piece of the surface with those contours as
constraints (:func:`radiosity.meshers.cdt.cdt_piece`). ``approx-dm-quality`` adds Triangle's
quality refinement.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from ..options import Option
from ..shadows import check_shadow, cluster_emitters, shadow, simplify
from ..tolerances import tol
from .cdt import cdt_piece
from .registry import register
from .tree import Tree, hierarchy_from_trees


def _cs_unit(p2, rf):
    """A 2D polygon of a receiver frame as a CrossSection in the receiver's unit frame."""
    import manifold3d

    q = rf.to_unit(p2)
    if geo.signed_area_2d(q) < 0:
        q = q[::-1]
    return manifold3d.CrossSection([q], manifold3d.FillRule.Positive)


def _inside(points, contours):
    """Even-odd containment in a set of contours (outer and holes), ``(n, 2) -> (n,) bool``."""
    inside = np.zeros(len(points), dtype=bool)
    for c in contours:
        inside ^= geo.points_in_contour(points, c)
    return inside


def _approx_dm(scene, quality=False, min_angle=25.0, max_area=0.0, merge=0.01, angle_deg=10.0,
               hierarchy="tree", simplify_shadows=True):
    clusters = cluster_emitters(scene)
    labels = {}
    trees = []
    for r, s in enumerate(scene.surfaces):
        frame = s.frame
        shadows = []
        for cl in clusters:
            if r in cl:
                continue
            sh = shadow(scene, r, list(cl))
            if simplify_shadows:
                sh = simplify(sh, merge=merge, angle_deg=angle_deg, surface=s)
            if tol.strict:
                check_shadow(sh, s)
            shadows.append((cl, sh))
        scale = geo.diameter(s.outer_2d())
        t = Tree(r, scale=scale)
        # Triangulate each convex piece of the surface on its own (its outline and the shadow
        # contours inside it as constraints): the pieces are the roots of the tree, convex
        # groups of their triangles the next level, the triangles the leaves.
        for piece in s.convex_pieces():
            p2 = geo.to_2d(piece, frame)
            pcs = _cs_unit(p2, shadows[0][1].rf) if shadows else None
            contours = [p2]
            for _, sh in shadows:
                for w in ("penumbra", "umbra"):
                    part = getattr(sh, w) ^ pcs
                    contours += [sh.rf.from_unit(np.asarray(c)) for c in part.to_polygons()]
            segs = np.concatenate([np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in contours])

            def regions(cen, shadows=shadows):
                # region of each triangle: for every emitter cluster lit, penumbra or umbra
                codes = [[] for _ in range(len(cen))]
                for cl, sh in shadows:
                    u = _inside(cen, sh.contours("umbra", "2d"))
                    pin = _inside(cen, sh.contours("penumbra", "2d"))
                    state = np.where(u, "umbra", np.where(pin, "penumbra", "lit"))
                    name = "+".join(scene.surfaces[e].name for e in cl)
                    for k in range(len(cen)):
                        codes[k].append(f"{name}:{state[k]}")
                return [labels.setdefault("|".join(c) or "none", len(labels)) for c in codes]

            cdt_piece(t, p2, segs, scale=scale, area=s.area, quality=quality, min_angle=min_angle,
                      max_area=max_area, hierarchy=hierarchy, regions=regions)
        trees.append(t)
    h = hierarchy_from_trees(scene, trees, flat=(hierarchy == "flat"))
    names = {v: k for k, v in labels.items()}
    leaves = h.leaves
    per_region = {}
    for code in h.region[leaves]:
        per_region[names.get(int(code), "none")] = per_region.get(names.get(int(code), "none"), 0) + 1
    return h, {"hierarchy": hierarchy, "region_names": names, "elements_per_region": per_region,
               "clusters": [[scene.surfaces[e].name for e in cl] for cl in clusters]}


_DM_OPTIONS = (
    Option("merge", 0.01, "simplification: merge shadow points closer than this fraction of the receiver size",
           low=0.0, high=0.5),
    Option("angle_deg", 10.0, "simplification: drop shadow vertices turning by less than this (degrees)",
           low=0.0, high=90.0, high_open=True),
    Option("hierarchy", "tree", "tree: surfaces' convex pieces are roots over their triangles; flat: every triangle "
           "a root", choices=("flat", "tree")),
)


@register("approx-dm", "the report's original algorithm: union, simplify, constrained Delaunay triangulation",
          _DM_OPTIONS)
def approx_dm(scene, **kw):
    return _approx_dm(scene, quality=False, **kw)


@register("approx-dm-quality", "approx-dm with Triangle's quality refinement (minimum angle, optional maximum area)",
          _DM_OPTIONS + (
              Option("min_angle", 25.0, "minimum triangle angle, degrees (Triangle's limit: 34)", low=0.0, high=34.0),
              Option("max_area", 0.0, "maximum triangle area, as a fraction of its surface's area (0: none)",
                     low=0.0, high=1.0)))
def approx_dm_quality(scene, **kw):
    return _approx_dm(scene, quality=True, **kw)
