"""Element trees (radiosity.meshers.tree): splits that keep area, and trees that become hierarchies."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import polygon_area_2d
from radiosity.geometry import polygons as geo
from radiosity.meshers.tree import Tree, hierarchy_from_trees, split_convex


@st.composite
def convex_polygons(draw):
    """A convex polygon: sorted angles on an ellipse of random axes, with a random centre."""
    n = draw(st.integers(3, 9))
    angles = sorted(draw(st.lists(st.floats(0, 2 * math.pi, exclude_max=True), min_size=n, max_size=n,
                                  unique=True)))
    a, b = draw(st.floats(0.1, 10)), draw(st.floats(0.1, 10))
    c = np.array([draw(st.floats(-100, 100)), draw(st.floats(-100, 100))])
    p = c + np.stack([a * np.cos(angles), b * np.sin(angles)], axis=1)
    return p


@settings(max_examples=300, deadline=None)
@given(convex_polygons(), st.floats(0, 1), st.floats(0, 2 * math.pi))
def test_a_split_keeps_the_area_and_convexity(poly, t, angle):
    """Split by a line through a point of the polygon: either no split (the line misses the
    interior, or a part would be negligible) or two convex counter-clockwise parts, one on each side
    of the line, whose areas sum to the polygon's within 1e-9 relative, or within the sliver that
    the split's snap allows (vertices within 1e-6 of the polygon's size of the line are on it)."""
    area = polygon_area_2d(poly)
    if area <= 1e-6 * np.ptp(poly, axis=0).max() ** 2:
        return
    a = poly[0] + t * (poly[len(poly) // 2] - poly[0])
    d = np.array([math.cos(angle), math.sin(angle)])
    res = split_convex(poly, a, a + d)
    if res is None:
        return
    left, right = res
    for part in (left, right):
        e = np.roll(part, -1, axis=0) - part
        assert (e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]).min() > -1e-9 * area
    # vertices within the split's snap (1e-6 of the size) of the line count as on it: both parts
    # keep them, so the parts may overlap by a sliver that thin
    size = np.ptp(poly, axis=0).max()
    snap = 1e-6 * size
    assert polygon_area_2d(left) + polygon_area_2d(right) == pytest.approx(area, rel=1e-9, abs=2 * snap * size)
    side = [(p[:, 0] - a[0]) * d[1] - (p[:, 1] - a[1]) * d[0] for p in (left, right)]
    assert (side[0] <= snap).all() and (side[1] >= -snap).all()


def test_a_tree_becomes_a_hierarchy_with_its_levels(scene):
    """A surface split twice: the hierarchy has the piece as root, its halves, then the quarters,
    children covering their parent exactly (strict mode checks it on every add)."""
    s = scene("triangle-occluder")
    floor = s.surface_index("floor")
    trees = []
    for k, surf in enumerate(s.surfaces):
        t = Tree(k)
        for p in surf.convex_pieces():
            t.add(geo.to_2d(p, surf.frame))
        if k == floor:
            lo, hi = t.polys[0].min(0), t.polys[0].max(0)
            mid = 0.5 * (lo + hi)
            halves = split_convex(t.polys[0], mid, mid + [0.0, 1.0])
            t.alive[0] = False
            for half in halves:
                h = t.add(half, 0)
                quarters = split_convex(half, mid, mid + [1.0, 0.0])
                t.alive[h] = False
                for q in quarters:
                    t.add(q, h)
        trees.append(t)
    h = hierarchy_from_trees(s, trees)
    mine = np.nonzero(h.surface[: h.n] == floor)[0]
    assert sorted(np.bincount(h.level[mine]).tolist()) == [1, 2, 4]
    assert h.area[h.leaves[h.surface[h.leaves] == floor]].sum() == pytest.approx(s.surfaces[floor].area, rel=1e-12)
    flat = hierarchy_from_trees(s, trees, flat=True)
    assert (flat.level[: flat.n] == 0).all() and flat.n == len(h.leaves)
