"""The report's original algorithm: union, simplify, constrained Delaunay triangulation.

Per emitter cluster, the union of all occluders' penumbras and of their umbras on each
surface (:func:`radiosity.visibility.shadows.shadow`), simplified (thin parts removed, close points
merged, nearly straight vertices dropped: :func:`radiosity.visibility.shadows.simplify`), then a
constrained Delaunay triangulation of each convex piece of the surface with those contours as
constraints (:func:`radiosity.meshers.cdt.cdt_piece`). ``approx-dm-quality`` adds Triangle's
quality refinement. By default (``occluder_lines="vertex"``) each occluder's own penumbra
contours and, for an occluder without umbra, its shadows from the emitter's vertices are
constraints too, where partly lit (:meth:`radiosity.visibility.shadows.Shadow.occluder_regions`): the
lines the union hides.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.contacts import contact_segments
from radiosity.geometry.segment_clip import clip_to_convex
from radiosity.geometry.tolerances import tol
from radiosity.meshers.cdt import cdt_piece
from radiosity.meshers.registry import register
from radiosity.meshers.tree import Tree, hierarchy_from_trees
from radiosity.options import Option
from radiosity.visibility.shadows import check_shadow, cluster_emitters, shadow, simplify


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


#: penumbra regions are tested at up to this many points each
PRUNE_SAMPLES = 32


def prune_penumbra(scene, sh):
    """Keep a region of the penumbra only where some point of it is partly lit.

    The union of the umbras of several occluders misses the points hidden partly by one and
    partly by another (the Vega room's blue light behind the corner of the ceiling and the window
    wall): they come out as penumbra strips. Each connected region of penumbra less umbra is
    tested at the centroids of its triangles (at most :data:`PRUNE_SAMPLES`) by the exactly visible
    fraction of each emitter of the cluster (:func:`radiosity.visibility.backprojection.visible_fractions`): wholly
    hidden everywhere, it joins the umbra; wholly visible everywhere, it leaves the penumbra.

    Returns
    -------
    Shadow
    """
    import manifold3d

    from radiosity.visibility.backprojection import FRACTION_TOL, visible_fractions
    from radiosity.visibility.shadows import Shadow

    only = sh.penumbra - sh.umbra
    if only.is_empty():
        return sh
    pen, umb = sh.penumbra, sh.umbra
    receiver = scene.surfaces[sh.receiver]
    for comp in only.decompose():
        polys = [np.asarray(c, dtype=float) for c in comp.to_polygons() if len(c) >= 3]
        if not polys:
            continue
        tri = np.asarray(manifold3d.triangulate(polys), dtype=np.int64).reshape(-1, 3)
        v = np.concatenate(polys)
        if not len(tri):
            continue
        cen = v[tri].mean(axis=1)
        e1, e2 = v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]]
        area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        cen = cen[np.argsort(-area)[:PRUNE_SAMPLES]]
        X = sh.rf.to_3d(cen)
        N = np.tile(receiver.normal, (len(X), 1))
        R = np.full(len(X), sh.receiver)
        fr = np.stack([visible_fractions(scene, e, X, N, R) for e in sh.emitters])  # (emitters, points)
        fr = np.where(np.isnan(fr), 1.0, fr)  # an emitter behind the point's plane hides nothing of it
        hidden = (fr <= FRACTION_TOL).all()
        visible = (fr >= 1 - FRACTION_TOL).all()
        if hidden:
            umb = umb + comp
        elif visible:
            pen = pen - comp
    return Shadow(sh.receiver, sh.emitters, sh.rf, pen, umb ^ pen, sh.parts)


def _approx_dm(scene, quality=False, min_angle=25.0, max_area=0.0, merge=0.0, angle_deg=0.0,
               hierarchy="tree", contacts=True, prune=True, simplify_shadows=True,
               occluder_lines="vertex"):
    clusters = cluster_emitters(scene)
    labels = {}
    trees = []
    segments = {}
    for r, s in enumerate(scene.surfaces):
        frame = s.frame
        shadows = []
        for cl in clusters:
            if r in cl:
                continue
            sh = shadow(scene, r, list(cl))
            if prune:
                sh = prune_penumbra(scene, sh)
            if simplify_shadows:
                sh = simplify(sh, merge=merge, angle_deg=angle_deg, surface=s)
            if tol.strict:
                check_shadow(sh, s)
            # each occluder's own penumbra where partly lit, and its vertex shadows (their contours
            # are discontinuities the union hides: Shadow.occluder_regions)
            own = sh.occluder_regions(lines=occluder_lines == "vertex") if occluder_lines != "union" else []
            shadows.append((cl, sh, own))
        scale = geo.diameter(s.outer_2d())
        t = Tree(r, scale=scale)
        # the mesh's discontinuity edges: contact lines (D0) and the shadows' contours (-1:
        # approximate shadow boundaries)
        cs = contact_segments(scene, r) if contacts else np.zeros((0, 2, 3))
        c2 = geo.to_2d(cs.reshape(-1, 3), frame).reshape(-1, 2, 2)
        tagged = [(c2, 0)]
        for _, sh, own in shadows:
            cs2 = [sh.rf.from_unit(np.asarray(c, dtype=float)) for q in own for c in q.to_polygons()]
            for c in sh.contours("penumbra", "2d") + sh.contours("umbra", "2d") + cs2:
                tagged.append((np.stack([c, np.roll(c, -1, axis=0)], axis=1), -1))
        sa = np.concatenate([x for x, _ in tagged])
        segments[r] = (sa[:, 0], sa[:, 1], np.concatenate([np.full(len(x), d) for x, d in tagged]))
        # Triangulate each convex piece of the surface on its own (its outline and the shadow
        # contours inside it as constraints): the pieces are the roots of the tree, convex
        # groups of their triangles the next level, the triangles the leaves.
        for piece in s.convex_pieces():
            p2 = geo.to_2d(piece, frame)
            pcs = _cs_unit(p2, shadows[0][1].rf) if shadows else None
            contours = [p2]
            for _, sh, own in shadows:
                for region in [sh.penumbra, sh.umbra] + own:
                    part = region ^ pcs
                    contours += [sh.rf.from_unit(np.asarray(c)) for c in part.to_polygons()]
            segs = [np.stack([c, np.roll(c, -1, axis=0)], axis=1) for c in contours]
            if len(c2):
                lo, hi = clip_to_convex(c2[:, 0], c2[:, 1], p2)
                ok = (hi - lo) * np.linalg.norm(c2[:, 1] - c2[:, 0], axis=1) > tol.pslg_min * scale
                d = c2[ok, 1] - c2[ok, 0]
                segs.append(np.stack([c2[ok, 0] + lo[ok, None] * d, c2[ok, 0] + hi[ok, None] * d], axis=1))
            segs = np.concatenate(segs)

            def regions(cen, shadows=shadows):
                # region of each triangle: for every emitter cluster lit, penumbra or umbra
                codes = [[] for _ in range(len(cen))]
                for cl, sh, _ in shadows:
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
               "clusters": [[scene.surfaces[e].name for e in cl] for cl in clusters],
               "contact_segments": int(sum(int((v[2] == 0).sum()) for v in segments.values()))}, segments


_DM_OPTIONS = (
    Option("merge", 0.0, "simplification (the report's step 2; 0: none): merge shadow points closer than this "
           "fraction of the receiver size and remove parts thinner than it (0.01 removes the Vega room's mullion "
           "shadows, and the reconstruction then misses them)", low=0.0, high=0.5),
    Option("angle_deg", 0.0, "simplification: drop shadow vertices turning by less than this (degrees; 0: none)",
           low=0.0, high=90.0, high_open=True),
    Option("hierarchy", "tree", "tree: surfaces' convex pieces are roots over their triangles; flat: every triangle "
           "a root", choices=("flat", "tree")),
    Option("contacts", True, "contact lines (where an occluder touches a surface: D0) as constraints"),
    Option("prune", True, "keep a penumbra region only where some point of it is partly lit (exact visibility)"),
    Option("occluder_lines", "vertex", "constraint lines where partly lit: 'union', the contours of the union of "
           "the penumbras and of the umbras only (the report's); 'occluder', also each occluder's own penumbra "
           "contours (the union hides those inside another occluder's penumbra: mullion shadows across a "
           "window's); 'vertex', also, for each occluder that casts no umbra on the receiver, its shadow from every "
           "emitter vertex (the vertex-edge lines inside its penumbra)", choices=("union", "occluder", "vertex")),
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
