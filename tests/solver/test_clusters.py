"""Volume clustering: the tree's invariants, cluster links against a brute-force sum, and the small
scenes' answers with and without clustering."""

import math

import numpy as np
import pytest

from radiosity.elements.hierarchy import Hierarchy
from radiosity.solver.clusters import ClusterLinks, Clusters, build_tree, endpoint


def squares(centres, normals, size):
    """Hierarchy of squares of side ``size`` at ``centres`` ``(n, 3)`` facing ``normals`` ``(n, 3)``."""
    h = Hierarchy()
    polys = []
    for c, n in zip(centres, normals):
        n = n / np.linalg.norm(n)
        t = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        t /= np.linalg.norm(t)
        b = np.cross(n, t)
        s = 0.5 * size
        polys.append([c - s * t - s * b, c + s * t - s * b, c + s * t + s * b, c - s * t + s * b])
    h.add(np.array(polys), np.arange(len(polys)))
    return h


def test_tree_partitions_the_roots_and_encloses_them():
    """Every root is a member of the root cluster exactly once; each cluster's children split its
    run of members in two; every member's vertices lie within its clusters' radii."""
    rng = np.random.default_rng(3)
    h = squares(rng.uniform(-5, 5, (203, 3)), rng.normal(size=(203, 3)), 0.3)
    t = build_tree(h, np.arange(h.n), leaf_size=4)
    assert sorted(t.members.tolist()) == list(range(203))
    assert (t.start[0], t.end[0]) == (0, 203)
    inner = t.left >= 0
    assert (t.end[t.left[inner]] == t.start[t.right[inner]]).all()
    assert (t.start[t.left[inner]] == t.start[inner]).all() and (t.end[t.right[inner]] == t.end[inner]).all()
    assert ((t.end - t.start)[~inner] <= 4).all()
    for k in range(len(t)):
        v = h.verts[t.members[t.start[k]:t.end[k]]].reshape(-1, 3)
        assert np.linalg.norm(v - t.center[k], axis=1).max() <= t.radius[k] * (1 + 1e-12)
        np.testing.assert_allclose(t.area[k], h.area[t.members[t.start[k]:t.end[k]]].sum(), rtol=1e-12)


def _two_groups(distance, rng):
    """Two groups of 12 small squares of random orientation (facing roughly each other), each within
    a ball of radius about 1, their centres ``distance`` apart along x."""
    n = 12
    a = rng.uniform(-0.6, 0.6, (n, 3))
    b = rng.uniform(-0.6, 0.6, (n, 3)) + [distance, 0, 0]
    na = rng.normal(size=(n, 3)) * 0.5 + [1, 0, 0]
    nb = rng.normal(size=(n, 3)) * 0.5 + [-1, 0, 0]
    return squares(np.concatenate([a, b]), np.concatenate([na, nb]), 0.2)


def _cluster_vs_brute(distance):
    rng = np.random.default_rng(7)
    h = _two_groups(distance, rng)
    cl = Clusters(h, np.arange(h.n))
    t = cl.tree
    # the two groups are the root cluster's children (a median split along x)
    X, Y = t.left[0], t.right[0]
    assert set(t.members[t.start[X]:t.end[X]]) == set(range(12))
    cl.links = ClusterLinks(a=np.array([endpoint(X)]), b=np.array([endpoint(Y)]), vis=np.ones(1))
    B = rng.uniform(0.5, 2.0, (h.n, 3))
    apply, _ = cl.operator(np.ones(h.n))
    H = apply(B)
    # brute force: every source square to every receiver square, point to point between centroids
    c, n, A = h.centroid, h.normal, h.area
    ref = np.zeros((h.n, 3))
    for r in range(h.n):
        srcs = range(12, 24) if r < 12 else range(12)
        for s in srcs:
            d = c[r] - c[s]
            r2 = d @ d
            u = d / math.sqrt(r2)
            ref[r] += B[s] * A[s] * max(0.0, n[s] @ u) * max(0.0, -(n[r] @ u)) / (math.pi * r2)
    tot = ref.sum()
    return np.abs(H - ref).sum() / tot, float(H.sum() / tot - 1), (t.radius[X] + t.radius[Y]) / distance


def test_cluster_link_matches_the_brute_force_sum():
    """Two groups of 12 randomly oriented squares, linked as two clusters: the irradiance the link
    gives every member against the sum over all 144 pairs of squares. The error falls as radius
    over distance: under 1.2 % of the transported light (summed over the members' absolute errors)
    with the centres 5.6 times the summed radius apart (measured 0.75 %; the total transported is
    off by 0.54 %), half that at twice the distance (measured 0.37 %)."""
    e1, tot1, q1 = _cluster_vs_brute(12.0)
    e2, tot2, q2 = _cluster_vs_brute(24.0)
    assert 0.17 < q1 < 0.19
    assert e1 < 0.012 and abs(tot1) < 0.008
    assert 1.7 < e1 / e2 < 2.4
    assert abs(tot2) < abs(tot1)


def test_self_link_children_cover_every_pair_once():
    """The pairs a cluster's self-link splits into, recursively to the members, are every unordered
    pair of distinct members exactly once."""
    rng = np.random.default_rng(5)
    h = squares(rng.uniform(-5, 5, (37, 3)), rng.normal(size=(37, 3)), 0.3)
    cl = Clusters(h, np.arange(h.n))
    a = b = np.array([endpoint(0)])
    pairs = []
    while len(a):
        el = (a >= 0) & (b >= 0)
        pairs += list(zip(np.minimum(a[el], b[el]), np.maximum(a[el], b[el])))
        a, b = a[~el], b[~el]
        if len(a):
            a, b = cl.split(a, b, lambda x: np.zeros(len(x), bool))
    assert len(pairs) == len(set(pairs)) == 37 * 36 // 2


def _surfaces(scene, clustering, seed=0):
    from radiosity.meshers import build_mesh
    from radiosity.solver.hierarchical import solve
    from radiosity.solver.options import SolveOptions

    sol = solve(scene, build_mesh(scene), SolveOptions(clustering=clustering, seed=seed), progress=False)
    return sol, {k: np.array(s.radiosity) for k, s in sol.stats.surfaces.items()}


def test_clustering_leaves_the_cornell_box_as_it_was(cornell):
    """The Cornell box solved from the root cluster's self-link: every surface's radiosity as the
    solve without clustering gives it, to rounding (its pieces are too near each other for any
    cluster link: the refinement ends in the same element pairs, in the same order)."""
    box = cornell[0]
    on, s_on = _surfaces(box, "on")
    _, s_off = _surfaces(box, "off")
    assert on.stats.clusters > 0
    for k in s_off:
        np.testing.assert_allclose(s_on[k], s_off[k], rtol=1e-9, err_msg=k)


def test_clustering_leaves_the_vega_room_as_it_was(scene):
    """The Vega room with clustering (two cluster links, between table legs and the window's
    mullions): every surface of at least 1 % of the room's area within 1 % of the solve without
    clustering (measured 0.5 % at most); the small ones (the table's legs, the lamp's back) move by
    no more than twice what a change of seed moves the flat solve's surfaces (measured: 3.1 % at
    most with clustering, 4.5 % from seed 0 to seed 1: two fewer element pairs shift every later
    pair's shadow rays, as a new seed does)."""
    vega = scene("vega-room")
    on, s_on = _surfaces(vega, "on")
    _, s_off = _surfaces(vega, "off")
    _, s_seed = _surfaces(vega, "off", seed=1)
    assert on.stats.cluster_links > 0
    area = {s.name: s.area for s in vega.surfaces}
    total = sum(area.values())
    spread = max(np.abs(s_seed[k] / s_off[k] - 1).max() for k in s_off)
    for k in s_off:
        d = np.abs(s_on[k] / s_off[k] - 1).max()
        if area[k] >= 0.01 * total:
            assert d < 0.01, k
        assert d < 2 * spread, k


def _far_cluster_over_a_large_receiver(depth):
    """Eight small squares (a cluster) 6 apart from one square of side 4 facing them, subdivided
    ``depth`` times: ``(hierarchy, clusters with the one link, the receiver's leaves)``."""
    from radiosity.elements.hierarchy import Hierarchy

    rng = np.random.default_rng(5)
    small = squares(rng.uniform(-0.3, 0.3, (8, 3)), rng.normal(size=(8, 3)) * 0.3 + [1, 0, 0], 0.2)
    big = squares(np.array([[6.0, 0, 0]]), np.array([[-1.0, 0.2, 0]]), 4.0)
    h = Hierarchy()
    h.add(np.concatenate([small.verts[:8, :4], big.verts[:1, :4]]), np.arange(9))
    cl = Clusters(h, np.arange(8))
    level = np.array([8])
    for _ in range(depth):
        h.subdivide(level)
        _, level = h.children(level)
    cl.links = ClusterLinks(a=np.array([endpoint(0)]), b=np.array([8]), vis=np.ones(1))
    return h, cl, level


def test_a_cluster_links_last_gather_is_bounded_by_its_geometry_not_the_receivers_refinement():
    """The last gather evaluates a far cluster's light at the receiver's descendants down to a
    radius of LEAF_FRACTION of their distance, then pushes it to the leaves: the link's evaluations
    stop growing once the receiver is refined past that (65,536 leaves take those of 4,096, plus the
    8 of the other direction), and each leaf's irradiance stays within 1.5 % of the point source
    evaluated at the leaf itself (measured at most 1.03 %, 0.27 % on average, 2.5e-5 in total over
    the receiver)."""
    rows = {}
    for depth in (7, 8):
        h, cl, leaves = _far_cluster_over_a_large_receiver(depth)
        apply, _ = cl.operator(np.ones(h.n))
        got = apply(np.ones((h.n, 3)))[np.searchsorted(h.leaves, leaves), 0]
        rows[depth] = cl.gather_rows(np.ones(h.n))
        S = sum(h.area[m] * h.normal[m] / math.pi for m in range(8)
                if h.normal[m] @ (h.centroid[8] - h.centroid[m]) > 0)
        u = h.centroid[leaves] - cl.tree.center[0]
        d2 = (u * u).sum(1)
        uu = u / np.sqrt(d2)[:, None]
        ref = np.maximum(0, uu @ S) * np.maximum(0, -(h.normal[leaves] * uu).sum(1)) / d2
        rel = np.abs(got / ref - 1)
        assert rel.max() < 0.015 and rel.mean() < 0.004, (depth, rel.max(), rel.mean())
        assert abs(got @ h.area[leaves] / (ref @ h.area[leaves]) - 1) < 1e-4
    assert rows[8] == rows[7] == 4096 + 8


def test_the_clustering_and_the_interpolation_refinement_run_on_the_solve_state_alone(scene, mesh):
    """The stages take a public :class:`radiosity.solver.state.SolverState`, not the solver: on a
    bare state of the table and chairs of the suite (117 roots), the clusters' refinement from the
    root cluster's self-link covers every facing pair of roots, by element pairs or by cluster links'
    member pairs, at most once over each part of their areas (the elements it subdivides counted
    by their share of their root's); on the Cornell box, the interpolation refinement (from the
    emission alone, no links yet) subdivides leaves and keeps the leaves' area equal to the
    surfaces' within 1e-9."""
    from radiosity.solver import clusters
    from radiosity.solver.interpolation import interp_refine
    from radiosity.solver.links import initial_pairs
    from radiosity.solver.options import SolveOptions
    from radiosity.solver.state import SolverState

    s = scene("suite-legs")
    h = mesh(s, "uniform").hierarchy.copy()
    st = SolverState(s, h, SolveOptions(clustering="on"))
    i, j = clusters.start(st)
    lk = st.clusters.links
    assert len(lk) > 0 and len(i) > 0
    def root(x):  # an element's root (the refinement may subdivide an element facing a cluster)
        x = np.asarray(x).copy()
        while (h.parent[x] >= 0).any():
            x = np.where(h.parent[x] >= 0, h.parent[x], x)
        return x

    def share(x):  # the fraction of its root's area
        return h.area[x] / h.area[root(x)]

    # each root pair's share of area that the element pairs and the cluster links' member pairs cover
    n = h.n
    cover = np.zeros((n, n))
    ri, rj = root(i), root(j)
    np.add.at(cover, (np.minimum(ri, rj), np.maximum(ri, rj)), share(i) * share(j))
    ra, na = st.clusters.members(lk.a)
    rb, nb = st.clusters.members(lk.b)
    for k in range(len(lk)):
        x, y = na[ra == k], nb[rb == k]
        p, q = np.meshgrid(root(x), root(y), indexing="ij")
        w = np.outer(share(x), share(y))
        np.add.at(cover, (np.minimum(p, q).ravel(), np.maximum(p, q).ravel()), w.ravel())
    fi, fj = initial_pairs(h)
    assert cover.max() <= 1 + 1e-9  # no exchange counted twice
    assert (cover[fi, fj] > 0).all()  # none lost
    st2 = SolverState(s, mesh(s, "uniform").hierarchy.copy(), SolveOptions())
    assert interp_refine(st2) > 0
    h2 = st2.h
    assert h2.area[h2.leaves].sum() == pytest.approx(s.total_area, rel=1e-9)
    assert st2.B.shape == (h2.n, 3)
