"""Shaft culling: the hierarchy's query finds exactly the boxes a scan over all of them finds, and
the shaft of a receiver and an emitter holds what stands between them and nothing behind either."""

import numpy as np

from radiosity.geometry.bvh import SurfaceBVH
from radiosity.geometry.shafts import hull_planes, shaft_surfaces
from radiosity.scene.format import load_scene


def test_the_hierarchy_query_finds_what_a_scan_finds():
    """2,000 random boxes against the hull of two random squares: the query's surfaces are those
    whose boxes are outside none of the hull's planes (the box's support along each plane)."""
    rng = np.random.default_rng(3)
    c = rng.random((2000, 3)) * 10
    h = rng.random((2000, 3)) * 0.3
    bvh = SurfaceBVH.build(c - h, c + h)
    for _ in range(20):
        a = rng.random(3) * 10 + np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
        b = rng.random(3) * 10 + np.array([[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]])
        planes = hull_planes(np.concatenate([a, b]))
        inside = ~np.any(c @ planes[:, :3].T - h @ np.abs(planes[:, :3]).T > planes[:, 3], axis=1)
        assert np.array_equal(bvh.query(planes), np.flatnonzero(inside))
        assert 0 < inside.sum() < 2000


def test_the_shaft_holds_the_occluders_between_and_not_those_behind():
    """On the Vega room the floor's shaft to the window holds the table (between them) and not the
    ceiling lamp's back faces or walls behind the window's plane; every surface left out casts no
    shadow of the window on the floor."""
    from radiosity.visibility.shadows import shadow

    s = load_scene("vega-room")
    floor, names = s.surface_index("floor"), [x.name for x in s.surfaces]
    window = [e for e in s.emitters if "window" in names[e]] or list(s.emitters)
    e = window[0]
    found = set(shaft_surfaces(s, floor, e).tolist())
    assert floor not in found and e not in found
    assert any("table" in names[k] for k in found)
    left_out = [k for k in range(len(s.surfaces)) if k not in found and k not in (floor, e)]
    assert left_out
    for k in left_out:
        assert shadow(s, floor, [e], occluders=[k]).penumbra.is_empty(), names[k]
