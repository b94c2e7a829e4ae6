"""Point collocation (radiosity.solver.points): radiosity at the display's own points."""

import math

import numpy as np
import pytest

from radiosity.display.reconstruct import point_mesh
from radiosity.elements.formfactor import pair_point_form_factors, point_to_polygons
from radiosity.meshers import build_mesh
from radiosity.scene.format import parse_scene
from radiosity.solver import linksplit, points
from radiosity.solver.gather import expand_sources, kernel_gradient, moment_operator, node_radii
from radiosity.solver.hierarchical import solve
from radiosity.solver.linksplit import fit_samples, quadratic_basis
from radiosity.solver.options import SolveOptions
from radiosity.solver.points import PointValues, remeasured, solution_values

CAMERA = {"origin": [0.5, 0.5, -3.0], "target": [0.5, 0.5, 0.0], "up": [0.0, 1.0, 0.0], "fov": 40.0,
          "resolution": [16, 16]}


def _corner_ff(a, b):
    """Form factor from a point to the rectangle ``[0, a] x [0, b]`` in a parallel plane at unit
    height, the point under the corner ``(0, 0)`` (odd in ``a`` and ``b``)."""
    sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
    return (a / sa * math.atan(b / sa) + b / sb * math.atan(a / sb)) / (2 * math.pi)


def _rect_ff(px, pz, x0, x1, z0, z1, h):
    return (_corner_ff((x1 - px) / h, (z1 - pz) / h) - _corner_ff((x0 - px) / h, (z1 - pz) / h)
            - _corner_ff((x1 - px) / h, (z0 - pz) / h) + _corner_ff((x0 - px) / h, (z0 - pz) / h))


def _floor_and_lamp(rho_lamp=0.0):
    """A 4 x 4 floor (y = 0, facing up) under a 1 x 1 emitter at height 1 (facing down)."""
    doc = {"camera": CAMERA,
           "materials": {"white": {"reflectance": [0.6, 0.6, 0.6]},
                         "lamp": {"reflectance": [rho_lamp] * 3, "radiance": [2.0, 2.0, 2.0]}},
           "polygon": [{"name": "floor", "material": "white",
                        "vertices": [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]},
                       {"name": "lamp", "material": "lamp",
                        "vertices": [[-0.5, 1, -0.5], [0.5, 1, -0.5], [0.5, 1, 0.5], [-0.5, 1, 0.5]]}]}
    return parse_scene(doc, "floor-and-lamp.toml")


@pytest.mark.parametrize("exact_direct", [True, False])
def test_a_point_facing_an_unoccluded_square_emitter_gets_exactly_E_F(exact_direct):
    """Nothing occludes the lamp and the floor sees nothing else: at any floor point the
    collocated radiosity is rho * pi L * F(x -> lamp), the parallel-rectangle closed form, within
    1e-9 relative, whether the direct light comes by backprojection or through the links (the
    point form factors of the links' sources add up to the lamp's exactly, and every ray is
    unoccluded), and with no noise: two seeds give the same values."""
    s = _floor_and_lamp()
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(-1.9, 1.9, 40), np.zeros(40), rng.uniform(-1.9, 1.9, 40)]
    expect = np.array([0.6 * math.pi * 2.0 * _rect_ff(p[0], p[2], -0.5, 0.5, -0.5, 0.5, 1.0) for p in pts])
    for seed in (0, 1):
        sol = solve(s, build_mesh(s), SolveOptions(seed=seed), progress=False)
        h = sol.hierarchy
        floor = h.leaves[h.surface[h.leaves] == 0]
        # each point's leaf: the floor leaf that holds it
        owner = np.array([next(e for e in floor if _inside(h, e, p)) for p in pts])
        pv = solution_values(sol, exact_direct=exact_direct)
        got = pv.values(pts, owner)
        np.testing.assert_allclose(got[:, 0], expect, rtol=1e-9)
        assert np.all(got[:, 0] == got[:, 1])


def _inside(h, e, p):
    poly = h.verts[e, : h.nverts[e]][:, [0, 2]]
    q = np.roll(poly, -1, axis=0)
    cross = (q[:, 0] - poly[:, 0]) * (p[2] - poly[:, 1]) - (q[:, 1] - poly[:, 1]) * (p[0] - poly[:, 0])
    return bool((cross >= -1e-12).all() or (cross <= 1e-12).all())


def _leg_scene():
    """A 0.2 x 1 x 0.2 leg (a box without its bottom face) standing on the floor under the lamp."""
    doc = {"camera": CAMERA,
           "materials": {"white": {"reflectance": [0.6, 0.6, 0.6]},
                         "lamp": {"reflectance": [0.0] * 3, "radiance": [2.0, 2.0, 2.0]}},
           "polygon": [{"name": "floor", "material": "white",
                        "vertices": [[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]},
                       {"name": "lamp", "material": "lamp",
                        "vertices": [[-0.5, 2, -0.5], [0.5, 2, -0.5], [0.5, 2, 0.5], [-0.5, 2, 0.5]]}],
           "box": [{"name": "leg", "material": "white", "center": [0.7, 0.5, 0.0], "size": [0.2, 1.0, 0.2],
                    "faces": ["top", "left", "right", "front", "back"]}]}
    return parse_scene(doc, "leg.toml")


@pytest.mark.parametrize("mesher, options, least", [("exact-dm", {}, 2),
                                                    ("approx-dm-quality", {"occluder_lines": "union"}, 2),
                                                    ("approx-dm-quality", {}, 1)])
def test_a_leg_on_the_floor_keeps_the_full_step_at_its_contact_line(mesher, options, least):
    """The leg's footprint edges are contact lines (D0): a display vertex on one is split into
    two (along its edges, with Triangle's Steiner points), the copy under the leg gets nothing
    (its point is inside the solid: no direct light, no links' part) and the copy outside the
    value of a floor point 2e-4 outside it (beyond the triangulation's snapping, 1e-5 of the
    floor's size; its leaf may be another), within 2 % of the largest value along the edges.
    At least ``least`` such vertices are checked (measured: 4 for approx-dm-quality on the
    union's contours, 1 with every occluder's lines, whose vertices on the footprint's edges
    mostly have a leaf on its open side only)."""
    s = _leg_scene()
    sol = solve(s, build_mesh(s, mesher, **options), SolveOptions(bf_eps=1e-3), progress=False)
    v, f, c, _ = point_mesh(sol)
    # vertices inside the footprint's edges (its corners have four sides)
    dx, dz = np.abs(v[:, 0] - 0.7), np.abs(v[:, 2])
    edge = ((np.abs(dx - 0.1) < 1e-4) & (dz < 0.1 - 1e-3)) | ((np.abs(dz - 0.1) < 1e-4) & (dx < 0.1 - 1e-3))
    on = (np.abs(v[:, 1]) < 1e-3) & edge
    assert on.sum() >= 4
    key = np.round(v[on][:, [0, 2]], 6)
    pos, inv = np.unique(key, axis=0, return_inverse=True)
    pv = solution_values(sol)
    h = sol.hierarchy
    floor = h.leaves[h.surface[h.leaves] == s.surface_index("floor")]
    checked = 0
    scale = c[on, 0].max()
    for k, (x, z) in enumerate(pos):
        vals = c[on][inv == k, 0]
        if len(vals) < 2:
            continue
        away = np.array([np.sign(x - 0.7) if abs(abs(x - 0.7) - 0.1) < 1e-4 else 0.0,
                         np.sign(z) if abs(abs(z) - 0.1) < 1e-4 else 0.0])
        assert np.abs(away).sum() == 1
        out = np.array([[x + 2e-4 * away[0], 0.0, z + 2e-4 * away[1]]])
        leaf = next(e for e in floor if _inside(h, e, out[0]))
        ref = pv.values(out, [leaf])[0, 0]
        assert vals.min() == 0.0
        assert vals.max() == pytest.approx(ref, abs=0.02 * scale)
        checked += 1
    assert checked >= least


def test_sources_are_pushed_down_while_large_seen_from_the_receiver():
    """expand_sources replaces a source by its children exactly while its radius exceeds tau
    times the distance, and only sources with children: the expanded pairs' sources are no
    larger than that, or leaves, and they cover the original sources' areas exactly."""
    s = _floor_and_lamp()
    h = build_mesh(s).hierarchy.copy()
    for _ in range(4):
        h.subdivide(h.leaves[h.surface[h.leaves] == 0])
    floor_root = int(h.roots[h.surface[h.roots] == 0][0])
    x = np.array([[0.0, 1.0, 0.0], [0.0, 50.0, 0.0]])
    pr, sc, v, expanded = expand_sources(h, x, np.zeros(2), np.array([0, 1]), np.array([floor_root] * 2),
                                         np.array([0.5, 0.5]), 0.25)
    R = np.linalg.norm(h.verts[sc] - h.centroid[sc][:, None], axis=2).max(axis=1)
    d = np.linalg.norm(x[pr] - h.centroid[sc], axis=1)
    assert np.all((R <= 0.25 * d) | (h.n_children[sc] == 0))
    for p in (0, 1):
        assert h.area[sc[pr == p]].sum() == pytest.approx(h.area[floor_root], rel=1e-12)
    assert (pr == 1).sum() == 1 and not expanded[pr == 1].any()  # far away: left whole
    assert (pr == 0).sum() > 16 and expanded[pr == 0].all() and np.all(v == 0.5)


def test_a_nodes_quadratic_fit_reproduces_any_quadratic_over_it():
    """The fit of LinkSplit: a quadratic of the plane's coordinates, sampled at a node's
    fit_samples (corners, edge midpoints, centroid) and fitted by least squares in
    quadratic_basis, is reproduced at any point of the node to 1e-9, on triangles and quads."""
    from radiosity.elements.hierarchy import Hierarchy

    h = Hierarchy()
    h.add(np.array([[[0.0, 0.0, 0.0], [2.0, 0.0, 0.3], [0.5, 1.5, 0.1], [0.5, 1.5, 0.1]],
                    [[1.0, 0.0, 1.0], [3.0, 0.0, 1.0], [3.0, 2.0, 1.0], [1.0, 2.0, 1.0]]]), np.array([0, 1]))
    ids = np.array([0, 1])
    radii = node_radii(h)
    rng = np.random.default_rng(3)
    pts, w = fit_samples(h, ids)
    assert pts.shape == (2, 9, 3) and w[0].sum() == 7 and w[1].sum() == 9
    coef = rng.normal(size=(2, 6))
    f = np.einsum("mqb,mb->mq", quadratic_basis(h, np.repeat(ids, 9), pts.reshape(-1, 3), radii).reshape(2, 9, 6),
                  coef)
    A = quadratic_basis(h, np.repeat(ids, 9), pts.reshape(-1, 3), radii).reshape(2, 9, 6)
    fit = np.linalg.pinv(A * w[..., None]) @ (f * w)[..., None]
    u = rng.random((50, 4))
    for k in ids:
        P = h.verts[k, :h.nverts[k]]
        bary = u[:, :len(P)] / u[:, :len(P)].sum(axis=1, keepdims=True)
        x = bary @ P
        phi = quadratic_basis(h, np.full(len(x), k), x, radii)
        assert np.allclose(phi @ fit[k, :, 0], phi @ coef[k], rtol=0, atol=1e-9)


def _point_values_without_pairs(scene, tau=0.3, visibility=False):
    """A Cornell box solution's PointValues through a LinkSplit (no leaf gather's pairs), and the
    display's points of its leaves (their vertices, moved inside)."""
    sol = solve(scene, build_mesh(scene, "uniform"), SolveOptions(leaf_gather=False), progress=False)
    h = sol.hierarchy
    pv = PointValues(sol.scene, h, sol.links, sol.B, tau=tau, visibility=sol.visibility if visibility else None,
                     exposure=sol.exposure)
    leaves = h.leaves
    x = 0.98 * h.verts[leaves, 0] + 0.02 * h.centroid[leaves]
    return sol, pv, x, leaves


def test_the_compiled_point_gather_sums_every_links_parts_pushed_down(scene, monkeypatch):
    """With no part fitted (FIT_RATIO 0) and no visibility measured again, each point's links'
    part equals the sum, built from the public pieces, over every link on its leaf and on the
    leaf's ancestors, its source pushed down from the point (expand_sources) and its form factor
    from the point (pair_point_form_factors), to 1e-12 relative."""
    monkeypatch.setattr(linksplit, "FIT_RATIO", 0.0)
    sol, pv, x, leaves = _point_values_without_pairs(scene("cornell-box"))
    h = sol.hierarchy
    got = pv.indirect(x, leaves)
    assert pv.split.fit_nodes == 0
    rows, anc = h.ancestors(leaves)
    links = sol.links
    recv, src = np.concatenate([links.i, links.j]), np.concatenate([links.j, links.i])
    vis = np.concatenate([links.vis, links.vis])
    order = np.argsort(recv, kind="stable")
    start = np.searchsorted(recv[order], np.arange(h.n + 1))
    cnt = start[anc + 1] - start[anc]
    pr = np.repeat(rows, cnt)
    k = order[np.concatenate([np.arange(start[a], start[a + 1]) for a in anc])]
    sc, v = src[k], np.clip(vis[k], 0.0, 1.0)
    pr, sc, v, _ = expand_sources(h, x, np.zeros(len(x)), pr, sc, v, 0.3)
    normals = np.array([s.normal for s in sol.scene.surfaces])[h.surface[leaves]]
    f = pair_point_form_factors(x[:, None, :], normals, pr, h.verts, sc)[:, 0]
    w = f * v * pv.exposure[sc]
    want = np.stack([np.bincount(pr, weights=w * pv.Bsrc[sc, c], minlength=len(x)) for c in range(3)], axis=1)
    assert np.allclose(got, want * (pv.exposure[leaves] > 0)[:, None], rtol=1e-12, atol=1e-14 * want.max())


def test_far_links_fitted_over_their_nodes_match_every_point_evaluated(scene, monkeypatch):
    """The links' part through LinkSplit's fits (parts on nodes of radius at most FIT_RATIO of
    their distance from the source, fitted by a quadratic over the node) agrees with every part
    evaluated at every point (FIT_RATIO 0) to 2e-4 of each point's links' part on the Cornell
    box (7.7e-5 measured), while fewer pairs are listed at the leaves."""
    sol, pv, x, leaves = _point_values_without_pairs(scene("cornell-box"))
    got = pv.indirect(x, leaves)
    fitted_pairs, listed = pv.split.fit_pairs, pv.split.leaf_pair_count
    monkeypatch.setattr(linksplit, "FIT_RATIO", 0.0)
    pv0 = PointValues(sol.scene, sol.hierarchy, sol.links, sol.B, tau=0.3, exposure=sol.exposure)
    want = pv0.indirect(x, leaves)
    assert pv.split.fit_nodes > 0 and listed < pv0.split.leaf_pair_count
    lum = np.array([0.2126, 0.7152, 0.0722])
    rel = np.abs((got - want) @ lum) / np.maximum(want @ lum, 1e-12)
    assert rel.max() <= 2e-4, (rel.max(), fitted_pairs)


def test_a_sources_first_moment_gathers_its_linear_variation():
    """A source whose radiosity varies linearly across it: its mean's form factor plus the
    kernel's gradient times its first moment (moment_operator, kernel_gradient) matches the sum
    over its 256 parts with their own radiosities and exact form factors far closer than the mean
    alone: measured 5.1 times closer at a point 1.2 source sizes from its centre (the kernel
    curves there), 29 and 22 times at 1.8 and 2.1 sizes; asserted 4, 20 and 15 times."""
    s = _floor_and_lamp()
    h = build_mesh(s).hierarchy.copy()
    lamp = int(h.roots[h.surface[h.roots] == 1][0])
    for _ in range(4):
        h.subdivide(h.leaves[h.surface[h.leaves] == 1])
    leaves = h.leaves
    parts = leaves[h.surface[leaves] == 1]
    B = np.zeros((h.n, 3))
    B[parts] = (1.0 + 0.8 * h.centroid[parts, 0] + 0.3 * h.centroid[parts, 2])[:, None] * [1.0, 0.5, 0.2]
    B[lamp] = (h.area[parts, None] * B[parts]).sum(axis=0) / h.area[parts].sum()
    m1 = np.asarray(moment_operator(h, leaves, h.area[leaves]) @ B).reshape(h.n, 3, 3)[lamp]
    for x, need in (([0.7, 0.0, 0.2], 4.0), ([-1.5, 0.0, 0.4], 20.0), ([0.0, 0.0, 1.8], 15.0)):
        x = np.array([x])
        n = np.array([[0.0, 1.0, 0.0]])
        exact = (point_to_polygons(np.repeat(x, len(parts), 0)[:, None], np.repeat(n, len(parts), 0),
                                   h.verts[parts])[:, 0, None] * B[parts]).sum(axis=0)
        mean = point_to_polygons(x[:, None], n, h.verts[[lamp]])[0, 0] * B[lamp]
        grad = kernel_gradient(x, n, h.centroid[[lamp]], h.normal[[lamp]])[0]
        with_moment = mean + grad @ m1
        gain = np.abs(mean - exact).max() / np.abs(with_moment - exact).max()
        assert gain > need, (x, exact, mean, with_moment)


def _cosine_directions(n, N, rng):
    """``N`` cosine-distributed unit directions about unit normal ``n``, ``(N, 3)``."""
    u1, u2 = rng.random(N), rng.random(N)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    t1 = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return (r * np.cos(phi))[:, None] * t1 + (r * np.sin(phi))[:, None] * t2 + np.sqrt(1 - u1)[:, None] * n


MC_RAYS = 8192


def test_point_values_on_the_triangle_occluders_floor_match_a_many_ray_estimate(scene):
    """At floor points of the triangle occluder (lit, in the penumbra, in the umbra), the
    collocated radiosity equals E + rho (exact direct + a cosine-weighted estimate of the light
    of what the point sees: 8192 rays, each taking the radiosity less emission of the leaf it
    hits) within 3 standard errors of that estimate plus 1 % of the indirect part (the sources'
    leaves are constant in both; the links' visibility is their pairs', the rays' their own)."""
    from scipy.spatial import cKDTree

    from radiosity.visibility.backprojection import direct_irradiance

    s = scene("triangle-occluder")
    sol = solve(s, build_mesh(s), progress=False)
    h = sol.hierarchy
    pv = solution_values(sol)
    mi = sol.visibility.mi
    floor = s.surface_index("floor")
    leaves = h.leaves
    B = sol.B
    E = np.array([math.pi * s.material_of(x).radiance for x in s.surfaces])
    trees = {k: (leaves[h.surface[leaves] == k], cKDTree(h.centroid[leaves[h.surface[leaves] == k]]))
             for k in range(len(s.surfaces))}
    normals = np.array([x.normal for x in s.surfaces])
    origins = np.array([x.outer[0] for x in s.surfaces])
    rng = np.random.default_rng(11)
    for p in ([450.0, 0, 450.0], [300.0, 0, 150.0], [240.0, 0, 220.0], [120.0, 0, 420.0]):
        x = np.array(p)
        fl, tr = trees[floor]
        leaf = fl[np.argmin([0 if _inside(h, e, x) else 1 for e in fl])]
        got = pv.values(x[None], [leaf])[0]
        d = _cosine_directions(normals[floor], MC_RAYS, rng)
        o = np.repeat((x + sol.visibility.offset * normals[floor])[None], MC_RAYS, axis=0).astype(np.float32)
        ray = mi.Ray3f(mi.Point3f(o[:, 0], o[:, 1], o[:, 2]), mi.Vector3f(*(d.astype(np.float32).T)))
        si = sol.visibility.mscene.ray_intersect(ray)
        hit = np.asarray(si.is_valid().numpy(), bool)
        y = np.asarray(si.p.numpy())
        y = y.T if y.shape[0] == 3 else y
        # the surface hit: in whose plane the point lies and whose front faces the ray (the
        # occluder is two polygons back to back: Embree may report either)
        dist = np.abs(np.einsum("nk,sk->ns", y, normals) - (origins * normals).sum(1)[None])
        facing = np.einsum("nk,sk->ns", d, normals) < 0
        surf = np.argmin(np.where(facing, dist, np.inf), axis=1)
        hit &= np.take_along_axis(dist, surf[:, None], 1)[:, 0] < 1e-3 * s.diagonal
        samples = np.zeros((MC_RAYS, 3))
        for k in np.unique(surf[hit]):
            sel = hit & (surf == k)
            lv, t = trees[k]
            src = lv[t.query(y[sel])[1]]
            samples[sel] = B[src] - E[k]
        H_mc = samples.mean(axis=0)
        err = samples.std(axis=0) / math.sqrt(MC_RAYS)
        H_dir = direct_irradiance(s, x[None], normals[floor][None], [floor])[0]
        rho = s.material_of(s.surfaces[floor]).reflectance
        want = E[floor] + rho * (H_dir + H_mc)
        assert np.all(np.abs(got - want) <= rho * (3 * err + 0.01 * H_mc)), (p, got, want, rho * err)


@pytest.mark.parametrize("mesher", ["approx-dm", "exact-dm"])
def test_no_point_value_exceeds_what_the_emitters_can_give(mesher):
    """Vega room: every display value (point collocation with the sources' first moments) is at most
    the largest emitted radiosity over (1 - the largest reflectance): H_i = sum_j F_ij B_j <= max B,
    so max B <= E_max / (1 - rho_max). The first-order expansion of the kernel about a source's
    centroid is applied only where the source is small against its distance from the point
    (radiosity.solver.gather.MOMENT_MAX_RATIO): applied at points next to a source, its gradient (1 / r^3) gave
    approx-dm display values up to 3.5e5 at default settings, 42 times the bound (8,250)."""
    from radiosity.pipeline import run
    from radiosity.scene.format import load_scene

    s = load_scene("vega-room")
    res = run(s, mesher, options=SolveOptions(bf_eps=3e-4), display="quadratic", spp=1)
    e_max = max(math.pi * float(s.material_of(x).radiance.max()) for x in s.surfaces)
    rho_max = max(float(m.reflectance.max()) for m in s.materials.values())
    bound = e_max / (1 - rho_max)
    assert float(res.reconstruction.values.max()) <= bound
    assert float(res.image.max()) <= bound / math.pi


def test_interpolation_refinement_subdivides_where_the_interpolant_misses():
    """With ``interp_eps`` the solve subdivides leaves after its link rounds (a round that gains
    leaves and no links: measured 833 -> 1,034 leaves at 1e-7), and the leaves still tile every
    surface (areas within 1e-9)."""
    from radiosity.meshers import build_mesh
    from radiosity.scene.format import load_scene
    from radiosity.solver.hierarchical import solve
    from radiosity.solver.options import SolveOptions

    s = load_scene("triangle-occluder")
    sol = solve(s, build_mesh(s), SolveOptions(interp_eps=1e-7, bf_eps=1e-3), progress=False)
    r = sol.stats.rounds
    assert r[-2].elements > r[-3].elements and r[-2].links == r[-3].links
    h = sol.hierarchy
    for k, surf in enumerate(s.surfaces):
        lv = h.leaves[h.surface[h.leaves] == k]
        assert h.area[lv].sum() == pytest.approx(surf.area, rel=1e-9)


def test_points_on_the_crease_and_in_the_corner_of_an_emitting_wall_get_its_closed_form():
    """A floor meeting an emitting wall at a right angle: at the crease a point sees the wall fill
    half of its hemisphere, cosine-weighted (F = 1/2), so B = rho pi L F, within 1e-4 relative. At
    the end of the crease, the wall's corner, the value is that of the limit along the direction the
    point is moved in: along the diagonal of the floor's corner the wall fills 135 of the 360
    degrees of azimuth (F = 3/8). A point exactly on the wall's edge would lose that edge from
    Lambert's contour sum (F = 0): the display's points are moved a hair's breadth into their own
    element first (``toward``)."""
    doc = {"camera": CAMERA,
           "materials": {"white": {"reflectance": [0.6, 0.6, 0.6]},
                         "lamp": {"reflectance": [0.0] * 3, "radiance": [2.0, 2.0, 2.0]}},
           "polygon": [{"name": "floor", "material": "white",
                        "vertices": [[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0]]},
                       {"name": "wall", "material": "lamp",
                        "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]}]}
    s = parse_scene(doc, "crease.toml")
    sol = solve(s, build_mesh(s), progress=False)
    h = sol.hierarchy
    floor = h.leaves[h.surface[h.leaves] == 0]
    pts = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.25, 0.0, 0.0]])
    owner = np.array([next(e for e in floor if _inside(h, e, p)) for p in pts])
    toward = pts + np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0]])  # across, and the diagonal
    for exact_direct in (True, False):
        pv = solution_values(sol, exact_direct=exact_direct)
        got = pv.values(pts, owner, toward=toward)[:, 0]
        np.testing.assert_allclose(got, 0.6 * math.pi * 2.0 * np.array([0.5, 0.375, 0.5]), rtol=1e-4)
    # the contour sum on the edge itself, and a hair's breadth inside it
    n = np.array([[0.0, 1.0, 0.0]])
    wall = np.array([s.surfaces[1].outer])
    assert point_to_polygons(np.array([[[0.5, 0.0, 0.0]]]), n, wall)[0, 0] == 0.0
    assert point_to_polygons(np.array([[[0.5, 0.0, 1e-9]]]), n, wall)[0, 0] == pytest.approx(0.5, rel=1e-6)


def test_the_display_without_the_leaf_gather_agrees_with_the_display_with_it(scene):
    """The quadratic display of a solve whose last gather goes through the push (a LinkSplit, its
    partly visible parts measured again from each point) gives the Cornell box the same mean
    display value per channel as the leaf gather's display, within 1 % (0.1 % measured), and no
    value above the emitters' bound E_max / (1 - rho_max)."""
    s = scene("cornell-box")
    m = build_mesh(s, "uniform")
    means = {}
    for leaf_gather in (False, True):
        sol = solve(s, m, SolveOptions(leaf_gather=leaf_gather), progress=False)
        _, _, values, _ = point_mesh(sol, quadratic=True)
        means[leaf_gather] = values.mean(axis=0)
        e_max = max(math.pi * float(s.material_of(x).radiance.max()) for x in s.surfaces)
        rho_max = max(float(mat.reflectance.max()) for mat in s.materials.values())
        assert float(values.max()) <= e_max / (1 - rho_max)
    assert np.allclose(means[False], means[True], rtol=0.01, atol=0)


def test_the_parts_left_at_their_links_visibility_add_up_to_at_most_the_tail():
    """remeasured: per point, the parts not measured again are its smallest (by unoccluded part),
    and they add up to at most ``tail`` times the point's links' part (the listed parts at their
    links' visibility included), so keeping their links' visibility moves the point's value by at
    most that fraction; with ``tail`` 0 every part is measured again."""
    rng = np.random.default_rng(7)
    m = 50
    rows = np.sort(rng.integers(0, m, 4000))
    a = rng.pareto(1.5, len(rows)) * 1e-3  # heavy-tailed, as the parts near a point
    v = rng.random(len(rows))
    total = rng.random((m, 3)) * 0.1
    for tail in (0.003, 0.01, 0.1):
        again = remeasured(total, rows, a, v, tail)
        for p in range(m):
            at = rows == p
            if not at.any():
                continue
            left = at & ~again
            budget = tail * (total[p].mean() + (a[at] * v[at]).sum())
            assert a[left].sum() <= budget * (1 + 1e-12)
            if left.any() and (at & again).any():
                assert a[left].max() <= a[at & again].min()
            # greedy: one more part left would exceed the budget
            if (at & again).any():
                assert a[left].sum() + a[at & again].min() > budget
        assert 0 < again.mean() < 1
    assert remeasured(total, rows, a, v, 0.0).all()
    with pytest.raises(ValueError, match="non-decreasing"):
        remeasured(total, rows[::-1], a, v, 0.01)


def test_without_the_pairs_the_display_measures_again_only_the_parts_that_matter(scene, monkeypatch):
    """Through the LinkSplit (no leaf gather's pairs, visibility measured again), leaving the
    smallest parts at their links' visibility (REMEASURE_TAIL 0.01) traces fewer rays and moves
    the Cornell box's links' part at its leaves' points by at most the tail plus the rays' own
    noise: within 2 % at every point and 0.1 % in the mean of the points against every part
    measured again (measured: 45,406 rays against 97,024, 1.04 % at most, a mean ratio of
    0.99999; two seeds of rays with every part measured differ by 0.47 % at most)."""
    sol, _, x, leaves = _point_values_without_pairs(scene("cornell-box"), visibility=True)
    lum = np.array([0.2126, 0.7152, 0.0722])
    got = {}
    for tail in (0.0, 0.01):
        monkeypatch.setattr(points, "REMEASURE_TAIL", tail)
        pv = PointValues(sol.scene, sol.hierarchy, sol.links, sol.B, tau=0.3, visibility=sol.visibility,
                         exposure=sol.exposure)
        r0 = sol.visibility.rays
        got[tail] = (pv.indirect(x, leaves) @ lum, sol.visibility.rays - r0)
    (all_, rays_all), (cut, rays_cut) = got[0.0], got[0.01]
    assert rays_cut < 0.6 * rays_all
    rel = np.abs(cut - all_) / np.maximum(all_, 1e-12)
    assert rel.max() < 0.02 and abs(cut.mean() / all_.mean() - 1) < 1e-3


@pytest.mark.parametrize("moments", [False, True])
def test_the_compiled_pair_gather_sums_each_leafs_pairs(scene, moments):
    """With the leaf gather's pairs and no visibility measured again, each point's links' part is
    the sum over its leaf's pairs of the form factor from the point times the pair's weight times
    the source's B' (plus, with ``moments``, the kernel's gradient at the source's centroid times
    its first moment, where moment_applies), built here from the public pieces: equal to 1e-12 of
    the largest value on the Cornell box (the compiled loop, _pair_gather)."""
    sol = solve(scene("cornell-box"), build_mesh(scene("cornell-box"), "uniform"), SolveOptions(), progress=False)
    h = sol.hierarchy
    assert sol.gather_pairs is not None
    pv = PointValues(sol.scene, h, sol.links, sol.B, exposure=sol.exposure, pairs=sol.gather_pairs, moments=moments)
    leaves = h.leaves
    x = 0.9 * h.verts[leaves, 0] + 0.1 * h.centroid[leaves]
    got = pv.indirect(x, leaves)
    pl, lr, sc, w = sol.gather_pairs
    row = np.full(h.n, -1)
    row[pl] = np.arange(len(pl))
    # each point's leaf's pairs: point index pi, pair index k (in pair order within each point)
    order = np.argsort(lr, kind="stable")
    ptr = np.searchsorted(lr[order], np.arange(len(pl) + 1))
    rr = row[leaves]
    start = np.where(rr >= 0, ptr[np.maximum(rr, 0)], 0)
    count = np.where(rr >= 0, ptr[np.maximum(rr, 0) + 1] - start, 0)
    pi = np.repeat(np.arange(len(x)), count)
    k = order[np.repeat(start - np.cumsum(count) + count, count) + np.arange(count.sum())]
    normals = np.array([s.normal for s in sol.scene.surfaces])[h.surface[leaves]]
    f = pair_point_form_factors(x[:, None, :], normals, pi, h.verts, sc[k])[:, 0] * w[k]
    want = np.stack([np.bincount(pi, weights=f * pv.Bsrc[sc[k], c], minlength=len(x)) for c in range(3)], axis=1)
    if moments:
        m1 = np.asarray(moment_operator(h, leaves, h.area[leaves] * pv.exposure[leaves]) @ pv.Bsrc).reshape(h.n, 3, 3)
        from radiosity.solver.gather import moment_applies

        kids = np.flatnonzero((h.n_children[sc[k]] > 0) & moment_applies(h, x[pi], sc[k], radii=node_radii(h)))
        v = w[k][kids] / np.maximum(pv.exposure[sc[k][kids]], 1e-300)
        g = kernel_gradient(x, normals, h.centroid, h.normal, rows=pi[kids], cols=sc[k][kids]) * v[:, None]
        corr = np.einsum("pa,pac->pc", g, m1[sc[k][kids]])
        want += np.stack([np.bincount(pi[kids], weights=corr[:, c], minlength=len(x)) for c in range(3)], axis=1)
        assert len(kids) > 0
    if pv.cluster_leaf is not None:
        want += pv.cluster_leaf[leaves]
    want *= (pv.exposure[leaves] > 0)[:, None]
    assert np.allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_remeasured_takes_parts_of_no_share_and_shares_that_underflow():
    """Parts whose share is 0, a denormal, or so small beside the point's largest that their ratio
    underflows to 0 (its logarithm is infinite: a conversion of it to a bin would be undefined):
    the selection neither fails nor takes them."""
    rows = np.array([0, 0, 0, 0, 1, 1])
    a = np.array([1e300, 0.0, 1e-30, 5e-324, 1.0, 1e-320])
    v = np.full(6, 0.5)
    again = remeasured(np.zeros((2, 3)), rows, a, v, 0.01)
    assert again.tolist() == [True, False, False, False, True, False]
