"""The report's splitting meshers: surfaces split along each occluder's shadow segments.

"What I actually did" in the report on approximate discontinuity meshing: for each emitter,
for each occluder, every surface's pieces are split along the lines of that occluder's
penumbra and umbra edges (an edge that crosses a piece's interior splits it by its line).
``seed-split`` uses both, ``seed-split-umbra`` the umbra edges only (the report's last
implementation), ``seed-split-penumbra`` the penumbra edges only.
"""

from __future__ import annotations

import numpy as np

from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.meshers.registry import register
from radiosity.meshers.tree import Tree, hierarchy_from_trees, pregrid, segment_split
from radiosity.options import Option
from radiosity.visibility.shadows import shadow


def _seed_split(scene, which, split_order="given", pregrid_size=0.0, hierarchy="tree", seed=0):
    rng = np.random.default_rng(seed)
    trees = []
    for k, s in enumerate(scene.surfaces):
        t = Tree(k, scale=geo.diameter(s.outer_2d()))
        for p in s.convex_pieces():
            t.add(geo.to_2d(p, s.frame))
        if pregrid_size > 0:
            pregrid(t, pregrid_size)
        trees.append(t)
    counts = [sum(len(t.leaves()) for t in trees)]
    for em in scene.emitters:
        for occ in range(len(scene.surfaces)):
            if occ == em:
                continue
            for r, t in enumerate(trees):
                if r in (em, occ) or not _can_shadow(scene, em, occ, r):
                    continue
                sh = shadow(scene, r, [em], occluders=[occ])
                segs = []
                for w in which:
                    for c in sh.contours(w, "2d"):
                        segs.extend((c[i], c[(i + 1) % len(c)]) for i in range(len(c)))
                if not segs:
                    continue
                if split_order == "random":
                    segs = [segs[i] for i in rng.permutation(len(segs))]
                for a, b in segs:
                    for k in t.leaves_near(np.minimum(a, b), np.maximum(a, b)):
                        res = segment_split(t.polys[k], a, b, t.scale)
                        if res is not None:
                            left, right = res
                            t.alive[k] = False
                            t.add(left, k)
                            t.add(right, k)
        counts.append(sum(len(t.leaves()) for t in trees))
    h = hierarchy_from_trees(scene, trees, flat=(hierarchy == "flat"))
    return h, {"elements_after_each_emitter": counts, "hierarchy": hierarchy}


_SPLIT_OPTIONS = (
    Option("split_order", "given", "order of the splitting segments: given or random", choices=("given", "random")),
    Option("pregrid_size", 0.0, "first cut every surface by a grid of this spacing, in scene units (0: none)", low=0.0),
    Option("hierarchy", "flat", "flat: every piece a root (the report); tree: the splits form a BSP under each surface",
           choices=("flat", "tree")),
    Option("seed", 0, "seed of the random split order", low=0, high=2**32 - 1),
)


@register("seed-split", "the report's method: split surfaces along each occluder's penumbra and umbra segments",
          _SPLIT_OPTIONS)
def seed_split(scene, **kw):
    return _seed_split(scene, ("penumbra", "umbra"), **kw)


@register("seed-split-umbra", "the report's last implementation: split along umbra segments only", _SPLIT_OPTIONS)
def seed_split_umbra(scene, **kw):
    return _seed_split(scene, ("umbra",), **kw)


@register("seed-split-penumbra", "split along penumbra segments only", _SPLIT_OPTIONS)
def seed_split_penumbra(scene, **kw):
    return _seed_split(scene, ("penumbra",), **kw)


def _can_shadow(scene, em, occ, r):
    """Cheap test: some of the occluder lies in front of both the emitter and the receiver."""
    E, O, R = scene.surfaces[em], scene.surfaces[occ], scene.surfaces[r]
    if abs(abs(float(np.dot(O.normal, R.normal))) - 1) < 1e-12 and \
            abs(float(np.dot(O.outer[0] - R.outer[0], R.normal))) < tol.merge * scene.diagonal:
        return False  # coplanar with the receiver
    hr = (O.outer - R.outer[0]) @ R.normal
    he = (O.outer - E.outer[0]) @ E.normal
    er = (E.outer - R.outer[0]) @ R.normal
    return bool(hr.max() > 0 and he.max() > 0 and er.max() > 0)
