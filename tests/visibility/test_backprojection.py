"""Exact direct illumination (radiosity.visibility.backprojection) against the unoccluded closed form and a
high-ray-count estimate."""

import math

import numpy as np
import pytest

from radiosity.geometry import polygons as geo
from radiosity.visibility.backprojection import direct_irradiance, visible_part


def _corner_ff(a, b):
    """Form factor from a point to the rectangle ``[0, a] x [0, b]`` in a parallel plane at unit
    height, the point under the corner ``(0, 0)`` (signed: odd in ``a`` and ``b``)."""
    sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
    return (a / sa * math.atan(b / sa) + b / sb * math.atan(a / sb)) / (2 * math.pi)


def _rect_ff(px, pz, x0, x1, z0, z1, h):
    return (_corner_ff((x1 - px) / h, (z1 - pz) / h) - _corner_ff((x0 - px) / h, (z1 - pz) / h)
            - _corner_ff((x1 - px) / h, (z0 - pz) / h) + _corner_ff((x0 - px) / h, (z0 - pz) / h))


def test_exact_direct_unoccluded_closed_form(scene):
    """Floor points of the triangle-occluder scene outside the penumbra see the whole light:
    ``H = pi L F`` with ``F`` the parallel-rectangle closed form (corner formula by superposition),
    within 1e-12 relative; a point in the umbra gets exactly 0."""
    s = scene("triangle-occluder")
    f = s.surface_index("floor")
    L = s.material_of(s.surfaces[s.emitters[0]]).radiance
    pts = np.array([[450.0, 0, 450.0], [100.0, 0, 520.0], [500.0, 0, 40.0], [30.0, 0, 30.0], [215.0, 0, 200.0]])
    n = np.tile([0.0, 1.0, 0.0], (len(pts), 1))
    h = direct_irradiance(s, pts, n, np.full(len(pts), f))
    for p, hp in zip(pts[:4], h[:4]):
        F = _rect_ff(p[0], p[2], 213.0, 343.0, 227.0, 332.0, 548.3)
        np.testing.assert_allclose(hp, math.pi * L * F, rtol=1e-12)
    assert np.all(h[4] == 0.0)


def _mc_direct(scene, x, n, receiver, k=256, seed=0):
    """Direct irradiance at ``x`` by ``k x k`` stratified samples per emitter and shadow rays against
    every triangle of the other surfaces (Möller-Trumbore in numpy).

    Returns the estimate and the unoccluded estimate, ``(3,)`` each.
    """
    rng = np.random.default_rng(seed)
    tris = []
    for j, s in enumerate(scene.surfaces):
        if j == receiver or j in scene.emitters:
            continue
        v, f = s.triangles()
        tris.append(v[f])
    tris = np.concatenate(tris)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    out, free = np.zeros(3), np.zeros(3)
    for e in scene.emitters:
        es = scene.surfaces[e]
        L = scene.material_of(es).radiance
        g = (np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="ij"), -1).reshape(-1, 2)
             + rng.random((k * k, 2))) / k
        verts, _ = geo.pad_polygons(es.convex_pieces())
        areas = np.linalg.norm(geo.polygon_area_vectors(verts), axis=1)
        for piece, area in zip(verts, areas):
            y = geo.sample_polygons(piece[None], g[None])[0]
            d = y - x
            r2 = (d * d).sum(1)
            cx = d @ n / np.sqrt(r2)
            cy = -(d @ es.normal) / np.sqrt(r2)
            w = np.where((cx > 0) & (cy > 0), cx * cy / (math.pi * r2), 0.0) * area / len(y)
            hit = np.zeros(len(y), bool)
            for s0 in range(0, len(y), 4096):
                dd = d[s0:s0 + 4096, None, :]
                p = np.cross(dd, e2[None])
                det = (p * e1[None]).sum(-1)
                ok = np.abs(det) > 1e-300
                inv = np.where(ok, 1 / np.where(ok, det, 1), 0)
                sv = x - v0
                u = (sv[None] * p).sum(-1) * inv
                q = np.cross(sv, e1)
                vv = (dd * q[None]).sum(-1) * inv
                t = (q[None] * e2[None]).sum(-1) * inv
                hit[s0:s0 + 4096] = (ok & (u >= 0) & (vv >= 0) & (u + vv <= 1) & (t > 1e-9) & (t < 1 - 1e-9)).any(-1)
            out += math.pi * L * (w * ~hit).sum()
            free += math.pi * L * w.sum()
    return out, free


#: |exact - estimate| <= MC_TOL x the unoccluded value: 256 x 256 stratified light samples leave
#: an error of the order of the fraction of strata a shadow edge crosses (~1/256 per edge, and
#: less since it cancels along the edge), measured at most 1.3e-3 here
MC_TOL = 5e-3


@pytest.mark.parametrize("scene_name, points", [
    ("triangle-occluder", [[150.0, 0, 150.0], [300.0, 0, 150.0], [200.0, 0, 300.0], [120.0, 0, 420.0],
                           [400.0, 0, 200.0], [240.0, 0, 220.0]]),
    ("vega-room", [[330.0, 0, 200.0], [380.0, 0, 280.0], [420.0, 0, 350.0], [360.0, 0, 240.0],
                   [200.0, 0, 300.0], [300.0, 0, 390.0]]),
])
def test_exact_direct_matches_rays(scene, scene_name, points):
    """Penumbra points (triangle occluder; the Vega room's floor under the table and in the window's
    blue image): exact direct illumination equals a 65536-ray-per-emitter estimate within MC_TOL of
    the unoccluded value."""
    s = scene(scene_name)
    f = s.surface_index("floor")
    pts = np.array(points)
    n = np.tile([0.0, 1.0, 0.0], (len(pts), 1))
    h = direct_irradiance(s, pts, n, np.full(len(pts), f))
    partial = 0
    for p, hp in zip(pts, h):
        est, free = _mc_direct(s, p, n[0], f)
        assert np.all(np.abs(hp - est) <= MC_TOL * free + 1e-12), (p, hp, est, free)
        partial += bool(np.any((est > 0.02 * free) & (est < 0.98 * free)))
    assert partial >= 3  # the points do probe penumbrae


def test_visible_part_is_the_light_less_the_shadow(scene):
    """From (150, 0, 150) on the triangle-occluder floor, the triangle's projection onto the light's
    plane is ``2 T - x`` (x, z): the hypotenuse there is ``x + z = 2 * 567 - 300 = 834`` and the legs
    ``x = 266``, ``z = 268``; it covers the light's part with x >= 266, z >= 268 and x + z <= 834, so
    the visible part has area ``130 * 105 - 77 * 64 = 8722`` mm^2 (the corner (343, 332) has
    x + z = 675 <= 834)."""
    s = scene("triangle-occluder")
    cs = visible_part(s, s.emitters[0], np.array([150.0, 0, 150.0]), np.array([0.0, 1.0, 0.0]),
                      receiver=s.surface_index("floor"))
    area = sum(float(np.dot(geo.area_vector(c), s.surfaces[s.emitters[0]].normal)) for c in cs)
    assert area == pytest.approx(130 * 105 - 77 * 64, rel=1e-7)


def test_direct_irradiance_rejects_bad_input(scene):
    s = scene("triangle-occluder")
    with pytest.raises(ValueError, match="shape"):
        direct_irradiance(s, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unit"):
        direct_irradiance(s, np.zeros((1, 3)), np.array([[0.0, 2.0, 0.0]]))
    with pytest.raises(ValueError, match="finite"):
        direct_irradiance(s, np.full((1, 3), np.nan), np.array([[0.0, 1.0, 0.0]]))


def _surface_points(scene, n, rng):
    """``n`` random points of a scene's convex pieces, drawn by area, with their normals and surfaces."""
    P, nv, owner, pn = scene.convex_piece_arrays()
    area = np.linalg.norm(geo.polygon_area_vectors(P), axis=1)
    k = rng.choice(len(P), n, p=area / area.sum())
    w = rng.random((n, P.shape[1])) * (np.arange(P.shape[1])[None] < nv[k][:, None])
    w /= w.sum(axis=1, keepdims=True)
    return np.einsum("nv,nvk->nk", w, P[k]), pn[k], owner[k]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_groups_hidden_by_one_wall_change_no_value(monkeypatch, seed):
    """On office floors drawn from four seeds (rooms closed by walls but for a doorway, several lamps
    each) the groups of points whose whole shaft to a lamp one wall covers are hidden at once,
    without their (point, piece) pairs: the direct light at 3,000 points of every surface is bit for
    bit what the per-point backprojection gives, and of the points in front of each of the first
    room's lamps at least 30 % are hidden that way (measured 32 % to 74 %; the fewest on seed 2,
    whose four rooms are the largest)."""
    from radiosity.scene.format import parse_scene
    from radiosity.scenes.office_floor import office_floor
    from radiosity.visibility import backprojection as bp

    scene = parse_scene(office_floor(1500, seed=seed), "office-floor.toml")
    x, n, r = _surface_points(scene, 3000, np.random.default_rng(0))
    fast = direct_irradiance(scene, x, n, r)
    with monkeypatch.context() as m:
        m.setattr(bp, "HIDE_BY_ONE_PIECE", [False])
        assert np.array_equal(direct_irradiance(scene, x, n, r), fast)
    first = [e for e in scene.emitters if scene.surfaces[e].name.startswith("b0a.r0.")]
    assert len(first) >= 2
    for e in first[:4]:
        b = bp._Backprojection(scene, e)
        hidden = b.projections(x, r)[3]
        front = ((x - b.oe) @ b.ne) > b.eps
        assert np.isin(np.nonzero(front)[0], hidden).mean() >= 0.3, scene.surfaces[e].name


@pytest.mark.parametrize("generator", ["office-floor", "rooms"])
def test_the_piece_tree_finds_the_pieces_the_scan_finds(monkeypatch, generator):
    """The pieces near a group's shaft, found by a descent of the tree over the scene's convex
    pieces (a node's ball holds its members' balls, so the test that skips it would skip each of
    them), are exactly those of a scan of every piece, for groups of every size and every lamp of
    a drawn office floor and a drawn room of boxes; and the direct light is the same bit for bit."""
    from radiosity.scene.format import parse_scene
    from radiosity.scenes.office_floor import office_floor
    from radiosity.scenes.rooms import boxes_room
    from radiosity.visibility import backprojection as bp

    data = office_floor(1500, seed=1) if generator == "office-floor" else boxes_room(120, seed=4)
    scene = parse_scene(data, f"{generator}.toml")
    monkeypatch.setattr(bp, "PIECE_TREE", [True])  # _near below queries the tree
    rng = np.random.default_rng(3)
    x, n, r = _surface_points(scene, 2000, rng)
    found = 0
    for e in scene.emitters[:6]:
        b = bp._Backprojection(scene, e)
        ec = 0.5 * (b.verts.min(axis=0) + b.verts.max(axis=0))
        er = float(np.linalg.norm(b.verts - ec, axis=1).max())
        for size in (1, 8, 128, 2000):
            idx = rng.choice(len(x), size, replace=False)
            lo, hi = np.minimum(x[idx].min(axis=0), b.verts.min(axis=0)), np.maximum(x[idx].max(axis=0),
                                                                                     b.verts.max(axis=0))
            gc = 0.5 * (x[idx].min(axis=0) + x[idx].max(axis=0))
            gr = float(np.linalg.norm(x[idx] - gc, axis=1).max())
            want = np.nonzero(bp._near_hull(b.pc, b.pr, b.plo, b.phi, gc, gr, ec, er, lo, hi, float(b.eps)))[0]
            assert np.array_equal(b._near(gc, gr, ec, er, lo, hi), want)
            found += len(want)
    assert found > 0
    fast = direct_irradiance(scene, x, n, r)
    monkeypatch.setattr(bp, "PIECE_TREE", [False])
    assert np.array_equal(direct_irradiance(scene, x, n, r), fast)
