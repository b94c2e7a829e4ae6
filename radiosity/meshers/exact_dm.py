"""``exact-dm``: full discontinuity meshing (Heckbert 1992; Lischinski, Tampieri and Greenberg 1992).

The critical segments of every emitter on every surface
(:func:`radiosity.visibility.discontinuities.critical_segments`: VE and EV wedges with their visibility
resolved, and contact lines) become, per surface and per convex piece of it, the constraints
of a constrained Delaunay triangulation (:func:`radiosity.meshers.cdt.cdt_piece`, with or
without Triangle's quality refinement) whose other constraints are the piece's outline;
collinear overlaps are merged first. The lines whose visible change is below ``cull`` of the
brightness there are left out first (:func:`radiosity.visibility.significance.cull_segments`).
"""

from __future__ import annotations

import time

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.segment_clip import clip_to_convex
from radiosity.geometry.tolerances import tol
from radiosity.meshers.cdt import cdt_piece
from radiosity.meshers.constraints import surface_segments_2d
from radiosity.meshers.registry import register
from radiosity.meshers.tree import Tree, hierarchy_from_trees
from radiosity.options import Option
from radiosity.visibility.discontinuities import critical_segments
from radiosity.visibility.significance import cull_segments

#: the default culling threshold: the relative change below which a discontinuity line is left out
CULL = 0.002


def exact_dm_mesh(scene, quality=True, min_angle=20.0, max_area=0.0, hierarchy="tree", cull=CULL):
    """The ``exact-dm`` mesher (see the module docstring); :func:`~radiosity.meshers.build_mesh`
    checks its options.

    ============  =======  ==============================================================
    option        default
    ============  =======  ==============================================================
    quality       True     Triangle's quality refinement
    min_angle     20       its minimum angle, degrees (in [0, 34]); the segments' own
                           crossings can be sharper and stay so
    max_area      0        its maximum triangle area, fraction of the surface's (0: none)
    hierarchy     tree     ``tree``: convex pieces > convex groups > triangles;
                           ``flat``: every triangle a root
    cull          0.002    leave out the lines whose visible change is below this fraction
                           of the brightness there (:mod:`radiosity.visibility.significance`; 0: keep all)
    ============  =======  ==============================================================

    Returns the hierarchy; its details: ``segments`` (merged counts per degree ``D0``, ``D1``,
    ``D2``, ``total``; ``raw`` segments before merging, ``wedges`` reaching a receiver,
    ``hidden_length_fraction`` of their length hidden by other polygons),
    ``segments_per_surface``, ``time_s_segments``; and the merged segments per surface.
    """
    t0 = time.perf_counter()
    wst = {}
    segs = critical_segments(scene, stats=wst)
    t_segs = time.perf_counter() - t0
    raw = len(segs)
    segs, culled, dropped = cull_segments(scene, segs, cull)
    culled["time_s"] = time.perf_counter() - t0 - t_segs
    trees, per_surface = [], {}
    counts = {0: 0, 1: 0, 2: 0}
    for r, s in enumerate(scene.surfaces):
        a, b, deg = surface_segments_2d(scene, segs, r)
        per_surface[r] = (a, b, deg)
        for k in counts:
            counts[k] += int((deg == k).sum())
        scale = geo.diameter(s.outer_2d())
        t = Tree(r, scale=scale)
        for piece in s.convex_pieces():
            p2 = geo.to_2d(piece, s.frame)
            cons = [np.stack([p2, np.roll(p2, -1, axis=0)], axis=1)]
            if len(a):
                lo, hi = clip_to_convex(a, b, p2)
                ok = (hi - lo) * np.linalg.norm(b - a, axis=1) > tol.pslg_min * scale
                if ok.any():
                    d = b[ok] - a[ok]
                    cons.append(np.stack([a[ok] + lo[ok, None] * d, a[ok] + hi[ok, None] * d], axis=1))
            cdt_piece(t, p2, np.concatenate(cons), scale=scale, area=s.area, quality=quality,
                      min_angle=min_angle, max_area=max_area, hierarchy=hierarchy)
        trees.append(t)
    h = hierarchy_from_trees(scene, trees, flat=(hierarchy == "flat"))
    stats = {
        "hierarchy": hierarchy,
        "segments": {"D0": counts[0], "D1": counts[1], "D2": counts[2], "total": sum(counts.values()),
                     "raw": int(raw), "after_culling": int(len(segs)), "wedges": wst.get("wedges", 0),
                     "hidden_length_fraction": wst.get("hidden_length_fraction", 0.0)},
        "segments_per_surface": {scene.surfaces[r].name: int(len(v[0])) for r, v in per_surface.items() if len(v[0])},
        "time_s_segments": t_segs,
        "culling": culled,
    }
    dropped_per_surface = {r: surface_segments_2d(scene, dropped, r) for r in range(len(scene.surfaces))}
    dropped_per_surface = {r: v for r, v in dropped_per_surface.items() if len(v[0])}
    return h, stats, per_surface, dropped_per_surface


register("exact-dm", "full discontinuity meshing: VE and EV critical surfaces of every emitter, visibility "
         "resolved, as constraints of a constrained Delaunay triangulation of every surface", (
             Option("quality", True, "Triangle's quality refinement (minimum angle, optional maximum area)"),
             Option("min_angle", 20.0, "minimum triangle angle with quality on, degrees (Triangle's limit: 34)",
                    low=0.0, high=34.0),
             Option("max_area", 0.0, "maximum triangle area with quality on, as a fraction of its surface's area "
                    "(0: none)", low=0.0, high=1.0),
             Option("hierarchy", "tree", "tree: surfaces' convex pieces are roots over their triangles; flat: every "
                    "triangle a root", choices=("flat", "tree")),
             Option("cull", CULL, "leave out the discontinuity lines whose visible change (the direct light sampled "
                    "across each) is below this fraction of the brightness there (0: keep every line)",
                    low=0.0, high=1.0)))(exact_dm_mesh)
