"""The exact-dm mesher: every scene meshes with its segments as element edges; flat and plain variants."""


import numpy as np
import pytest

from helpers import dist_to_segments
from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.meshers import build_mesh
from radiosity.scene.format import builtin_scenes


@pytest.mark.parametrize("scene_name", builtin_scenes(large=False))
def test_every_scene_meshes(scene, scene_name):
    """exact-dm tiles every surface (leaf areas sum to the surface's within 1e-7) and every
    discontinuity segment runs along element edges (the triangulation's constraints): points along
    it lie within ``tol.pslg_snap`` (1e-5) of the surface's size of a leaf edge, the distance
    within which the triangulation takes a vertex to lie on a segment (two segments meeting at a
    hundredth of a radian, on the contact suite's floor, snap so)."""
    s = scene(scene_name)
    res = build_mesh(s, "exact-dm")
    h = res.hierarchy
    leaves = h.leaves
    st = res.stats.details["segments"]
    assert st["total"] == st["D0"] + st["D1"] + st["D2"] > 0
    for r, surf in enumerate(s.surfaces):
        mine = leaves[h.surface[leaves] == r]
        assert h.area[mine].sum() == pytest.approx(surf.area, rel=1e-7), surf.name
        a, b, _ = res.segments[r]
        if not len(a):
            continue
        polys = [geo.to_2d(h.verts[e, : h.nverts[e]], surf.frame) for e in mine]
        ea = np.concatenate(polys)
        eb = np.concatenate([np.roll(p, -1, axis=0) for p in polys])
        t = np.linspace(0.1, 0.9, 3)[:, None, None]
        pts = (a[None] * (1 - t) + b[None] * t).reshape(-1, 2)
        scale = geo.diameter(surf.outer_2d())
        assert dist_to_segments(pts, ea, eb).max() < tol.pslg_snap * scale, surf.name


def test_flat_hierarchy_and_quality_off(scene):
    """hierarchy=flat: every triangle a root, the same leaves as the tree; quality off gives fewer
    triangles than quality on, with the same segments."""
    s = scene("triangle-occluder")
    tree = build_mesh(s, "exact-dm")
    flat = build_mesh(s, "exact-dm", hierarchy="flat")
    plain = build_mesh(s, "exact-dm", quality=False)
    assert len(flat.hierarchy.roots) == len(flat.hierarchy.leaves) == len(tree.hierarchy.leaves)
    assert len(plain.hierarchy.leaves) < len(tree.hierarchy.leaves)
    assert plain.stats.details["segments"] == tree.stats.details["segments"]
    assert tree.stats.quality["min_angle"] > 20.0 - 0.5
    with pytest.raises(ValueError, match="hierarchy"):
        build_mesh(s, "exact-dm", hierarchy="bsp")
