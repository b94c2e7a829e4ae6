"""Full discontinuity meshing (``exact-dm``) and exact direct illumination.

* the triangle occluder's discontinuity segments on the floor, derived by hand: the shadow
  module's penumbra and umbra outlines and the inner discontinuities, with their degrees;
* two overlapping occluders: a segment hidden by the nearer one is clipped at the hand-computed point;
* completeness: the visible part of an emitter changes its structure only across segments;
* wedges through the corner edges of a room are hidden (no blue-light lines on the Vega room's
  back wall);
* exact direct illumination against the unoccluded closed form and a high-ray-count estimate;
* every built-in scene meshes (constraints honoured, surfaces tiled) and solves with ``exact-dm``.
"""

import functools
import math

import numpy as np
import pytest

from radiosity import geometry as geo
from radiosity.display import display_mesh
from radiosity.exact_dm import (critical_segments, direct_irradiance, surface_segments_2d, visible_part,
                                visible_parts)
from radiosity.meshing import build_mesh
from radiosity.scene import builtin_scenes, load_scene, parse_scene
from radiosity.shadows import shadow
from radiosity.solver import SolveOptions, solve


@functools.lru_cache(maxsize=None)
def _scene(name):
    return load_scene(name)


def _dist_to_segments(points, a, b):
    """Distance of each point to the nearest segment ``a[k]-b[k]``, ``(n, d) -> (n,)``."""
    d = b - a
    ll = np.maximum((d * d).sum(1), 1e-300)
    out = []
    for s0 in range(0, len(points), 64):
        p = points[s0:s0 + 64]
        t = np.clip(((p[:, None, :] - a[None]) * d[None]).sum(-1) / ll[None], 0.0, 1.0)
        out.append(np.linalg.norm(p[:, None, :] - (a[None] + t[..., None] * d[None]), axis=-1).min(axis=1))
    return np.concatenate(out)


def _floor_segments_xz(scene):
    """Merged segments on the floor as (x, z) end points, with degrees."""
    f = scene.surface_index("floor")
    a, b, deg = surface_segments_2d(scene, critical_segments(scene), f)
    fr = scene.surfaces[f].frame
    return geo.to_3d(a, fr)[:, [0, 2]], geo.to_3d(b, fr)[:, [0, 2]], deg


# ----------------------------------------------------------------------------
# 1. The triangle occluder, by hand
# ----------------------------------------------------------------------------

# (x0, z0, x1, z1, degree)
TRIANGLE_D1 = [(73, 86, 503, 86), (73, 191, 503, 191), (73, 86, 73, 491), (203, 86, 203, 491)]
TRIANGLE_D2 = [(73, 491, 203, 491), (73, 386, 203, 386), (503, 86, 503, 191), (373, 86, 373, 191),
               (203, 491, 503, 191), (73, 491, 373, 191), (203, 386, 503, 86), (73, 386, 373, 86)]


def test_triangle_occluder_segments_by_hand():
    """Light ``L``: ``x in [213, 343]``, ``z in [227, 332]``, ``y = 548.3``, facing down. Triangle ``T``
    at ``y = 274.15`` (half the light's height), ``A = (208, 209)``, ``B = (208, 359)``,
    ``C = (358, 209)`` (x, z). From a light point ``l`` a point ``p`` of ``T`` lands on the floor at
    ``2 p - l``.

    VE (light vertex ``l``, triangle edge): the edge ``2 e - l``. Edge AC (z = 209) gives
    ``z = 418 - l_z``, ``x in [416 - l_x, 716 - l_x]``: on z = 191 (l_z = 227) and z = 86 (l_z = 332)
    the pieces [203, 503] (l_x = 213) and [73, 373] (l_x = 343). Edge AB likewise on x = 203 and
    x = 73, z in [191, 491] and [86, 386]. The hypotenuse BC (x + z = 567) gives
    ``x + z = 1134 - l_x - l_z`` from ``2B - l`` to ``2C - l``: (203, 491)-(503, 191),
    (73, 491)-(373, 191), (203, 386)-(503, 86), (73, 386)-(373, 86).

    EV (light edge, triangle vertex ``w``): ``2 w - l`` over the edge, a copy of the edge. The
    x-edges (z = 227, 332; x in [213, 343]) with A: z = 191 and 86, x in [73, 203]; with C: the same
    lines, x in [373, 503]; with B (718 - l_z): z = 491 and 386, x in [73, 203]. The z-edges (x = 213,
    343) with A: x = 203 and 73, z in [86, 191]; with B: the same lines, z in [386, 491]; with C:
    x = 503 and 373, z in [86, 191].

    Degree: D1 where the wedge's plane holds a light edge and a triangle edge (they are parallel:
    AC and AB with the light's edges; the EV wedges of A, C with the x-edges and of A, B with the
    z-edges), D2 otherwise. Merging collinear pieces: D1 z = 86 and z = 191 over x in [73, 503],
    x = 73 and x = 203 over z in [86, 491]; D2: z = 491 and z = 386 (x in [73, 203]), x = 503 and
    x = 373 (z in [86, 191]) and the four diagonals: 4 + 8 segments. Nothing between the floor and
    the light hides any of them. Checked within 1e-3 mm.

    The penumbra (73, 86), (503, 86), (503, 191), (203, 491), (73, 491) and the umbra (203, 191),
    (268, 191), (203, 256) of the shadow module lie on these segments; the rest are the inner
    discontinuities.
    """
    s = _scene("triangle-occluder")
    a, b, deg = _floor_segments_xz(s)
    for expected, d in ((TRIANGLE_D1, 1), (TRIANGLE_D2, 2)):
        got = np.concatenate([a[deg == d], b[deg == d]], axis=1)
        assert len(got) == len(expected), (d, got)
        for x0, z0, x1, z1 in expected:
            e = np.array([x0, z0, x1, z1], float)
            err = np.minimum(np.abs(got - e).max(axis=1), np.abs(got - e[[2, 3, 0, 1]]).max(axis=1))
            assert err.min() < 1e-3, (d, e, got)
    assert not (deg == 0).any()
    # the shadow module's outlines lie on the segments
    sh = shadow(s, s.surface_index("floor"), s.emitters)
    for which in ("penumbra", "umbra"):
        for c in sh.contours(which, "3d"):
            c = c[:, [0, 2]]
            t = np.linspace(0, 1, 21)[:, None, None]
            pts = (c[None] * (1 - t) + np.roll(c, -1, axis=0)[None] * t).reshape(-1, 2)
            assert _dist_to_segments(pts, a, b).max() < 1e-3, which
    # only the floor receives discontinuities (the walls meet along their outlines)
    segs = critical_segments(s)
    assert set(segs.receiver.tolist()) == {s.surface_index("floor")}


def test_rotated_triangle_has_only_d2():
    """Turned by 7 degrees, no triangle edge is parallel to a light edge: all 24 wedges give D2
    segments (none collinear with another)."""
    s = _scene("triangle-occluder-rotated")
    a, b, deg = _floor_segments_xz(s)
    assert len(deg) == 24 and np.all(deg == 2)


def _crosses(p, q, a, b):
    """Whether segments ``p-q`` (m, 2) cross or touch any of ``a-b`` (k, 2), ``-> (m,) bool``."""
    def orient(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    o1, o2 = orient(p[:, None], q[:, None], a[None]), orient(p[:, None], q[:, None], b[None])
    o3, o4 = orient(a[None], b[None], p[:, None]), orient(a[None], b[None], q[:, None])
    return ((o1 * o2 <= 1e-9) & (o3 * o4 <= 1e-9)).any(axis=1)


@pytest.mark.parametrize("scene_name, emitter, allowed", [
    ("triangle-occluder-rotated", "light", 0), ("cornell-box", "light", 0), ("vega-room", "lamp", 0),
    ("vega-room", "blue_light", 0.01)])
def test_visible_structure_changes_only_across_segments(scene_name, emitter, allowed):
    """Completeness: on a 7.5 mm grid of floor points, wherever the combinatorial structure of the
    visible part of the emitter (the vertex counts of its contours) differs between two neighbouring
    points, a segment of that emitter (or a contact line) crosses the grid edge between them.

    The Vega room's blue light is allowed ``allowed`` (1 %) of unexplained changes: measured, 3 of
    about 370, one where the table's edge crosses the window's image (edge-edge-edge events, which
    the mesher leaves out) and two at the image of a mullion's end where it meets the window frame.
    """
    s = _scene(scene_name)
    f = s.surface_index("floor")
    e = s.surface_index(emitter)
    g = np.arange(3.75, 549.0, 7.5)
    xx, zz = np.meshgrid(g, g, indexing="ij")
    pts = np.stack([xx.ravel(), np.zeros(xx.size), zz.ravel()], axis=1)
    cs = visible_parts(s, e, pts, np.tile([0.0, 1.0, 0.0], (len(pts), 1)), np.full(len(pts), f))
    frame = s.surfaces[e].frame
    sig = np.array([hash(tuple(sorted(len(geo.remove_collinear_2d(geo.to_2d(c, frame))) for c in v)))
                    for v in cs]).reshape(xx.shape)
    segs = critical_segments(s).on(f)
    m = (segs.emitter == e) | (segs.degree == 0)
    a, b = segs.a[m][:, [0, 2]], segs.b[m][:, [0, 2]]
    p2 = pts[:, [0, 2]].reshape(xx.shape + (2,))
    changes, unexplained = 0, []
    for p, q, d in ((p2[:-1], p2[1:], sig[:-1] != sig[1:]), (p2[:, :-1], p2[:, 1:], sig[:, :-1] != sig[:, 1:])):
        changes += int(d.sum())
        ok = _crosses(p[d], q[d], a, b)
        unexplained += list(zip(p[d][~ok].tolist(), q[d][~ok].tolist()))
    assert changes > 100
    assert len(unexplained) <= allowed * changes, unexplained[:5]


# ----------------------------------------------------------------------------
# 2. Two overlapping occluders
# ----------------------------------------------------------------------------

CAMERA = dict(origin=[0.0, 600.0, -1200.0], target=[0.0, 0.0, 0.0], up=[0.0, 1.0, 0.0], fov=60.0,
              resolution=[16, 16])
MATERIALS = {"white": dict(reflectance=[0.5, 0.5, 0.5]),
             "lamp": dict(reflectance=[0.5, 0.5, 0.5], radiance=[1.0, 1.0, 1.0])}


def _rect_y(x0, x1, z0, z1, y, up):
    """A rectangle in the plane ``y``, facing up or down."""
    v = [[x0, y, z0], [x0, y, z1], [x1, y, z1], [x1, y, z0]]
    return v if up else v[::-1]


def _two_occluders():
    polys = [dict(name="floor", material="white", vertices=_rect_y(-400, 700, -500, 600, 0.0, True)),
             dict(name="light", material="lamp", vertices=_rect_y(0, 100, 0, 100, 400.0, False)),
             dict(name="lower", material="white", vertices=_rect_y(150, 250, -100, 200, 200.0, True)),
             dict(name="upper", material="white", vertices=_rect_y(50, 100, 25, 200, 300.0, True))]
    return parse_scene({"camera": CAMERA, "materials": MATERIALS, "polygon": polys}, "two-occluders.toml")


def test_segment_hidden_by_nearer_occluder_is_clipped():
    """Light ``[0, 100] x [0, 100]`` (x, z) at ``y = 400`` facing down; ``lower`` occluder
    ``[150, 250] x [-100, 200]`` at ``y = 200``; ``upper`` occluder ``[50, 100] x [25, 200]`` at
    ``y = 300``, nearer the light.

    VE wedge of the light vertex ``v = (0, 400, 0)`` and the lower occluder's edge ``x = 150``: a
    point ``p`` of the edge lands on the floor at ``2 p - v``: the segment ``x = 300``,
    ``z in [-200, 400]``. The line of sight from ``(300, 0, z)`` to ``v`` crosses ``y = 300`` at
    ``(75, 300, z / 4)``, inside the upper occluder for ``z / 4 in [25, 200]``: the segment is
    hidden for ``z > 100`` and clipped at ``(300, 0, 100)``.

    The same wedge plane holds the light's edge ``x = 0`` and the lower edge (parallel): D1, with
    the VE wedge of ``v' = (0, 400, 100)`` (floor ``z in [-300, 300]``, sight line at
    ``z / 4 + 75``: visible for ``z < -200``) and the EV wedges of the edge's end points
    ``(150, 200, -100)`` (``z = -200 - q_z in [-300, -200]``, sight line at ``-50 + q_z / 2``:
    visible) and ``(150, 200, 200)`` (``z = 400 - q_z``, sight line at ``100 + q_z / 2``: hidden).
    Merged, the D1 line ``x = 300`` runs over ``z in [-300, 100]``.

    Within 1e-4 mm at the clip point: the hiding chord is shortened by ``EPS`` x the scene diagonal
    (1.6e-5 mm) at its ends, which the projection from ``y = 300`` to the floor magnifies 4 times.
    """
    s = _two_occluders()
    floor = s.surface_index("floor")
    v = np.array([0.0, 400.0, 0.0])
    for resolve, z_end in ((False, 400.0), (True, 100.0)):
        segs = critical_segments(s, resolve=resolve).on(floor)
        m = (segs.kind == "VE") & np.all(np.abs(segs.apex - v) < 1e-9, axis=1) \
            & (np.abs(segs.a[:, 0] - 300) < 1e-6) & (np.abs(segs.b[:, 0] - 300) < 1e-6)
        assert m.sum() == 1, (resolve, segs.a[m], segs.b[m])
        z = np.sort([segs.a[m][0, 2], segs.b[m][0, 2]])
        np.testing.assert_allclose(z, [-200.0, z_end], atol=1e-4)
        assert segs.degree[m][0] == 1
    a, b, deg = _floor_segments_xz(s)
    line = (np.abs(a[:, 0] - 300) < 1e-6) & (np.abs(b[:, 0] - 300) < 1e-6) & (deg == 1)
    assert line.sum() == 1
    np.testing.assert_allclose(np.sort([a[line][0, 1], b[line][0, 1]]), [-300.0, 100.0], atol=1e-4)


def test_room_corner_hides_wedges():
    """Vega room: the blue light outside sees the back wall only past the corner edge where the
    ceiling meets the red wall (faces on both sides of every wedge through it), so the back wall gets
    no segment, and no direct blue light at sample points (exact backprojection)."""
    s = _scene("vega-room")
    back = s.surface_index("back_wall")
    segs = critical_segments(s)
    assert len(segs.on(back)) == 0
    rng = np.random.default_rng(5)
    p = np.stack([rng.uniform(10, 545, 50), rng.uniform(10, 540, 50), np.full(50, 559.2)], axis=1)
    n = np.tile(s.surfaces[back].normal, (50, 1))
    h = direct_irradiance(s, p, n, np.full(50, back), emitters=[s.surface_index("blue_light")])
    assert np.all(h == 0.0)


def test_vega_room_contact_lines():
    """D0: the 16 leg faces' bottom edges on the floor and their top edges on the table's underside."""
    s = _scene("vega-room")
    segs = critical_segments(s)
    for name in ("floor", "tabletop.bottom"):
        d0 = segs.on(s.surface_index(name))
        assert int((d0.degree == 0).sum()) == 16, name
    assert set(segs.kind[segs.degree == 0].tolist()) == {"D0"}


# ----------------------------------------------------------------------------
# 3. Exact direct illumination
# ----------------------------------------------------------------------------

def _corner_ff(a, b):
    """Form factor from a point to the rectangle ``[0, a] x [0, b]`` in a parallel plane at unit
    height, the point under the corner ``(0, 0)`` (signed: odd in ``a`` and ``b``)."""
    sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
    return (a / sa * math.atan(b / sa) + b / sb * math.atan(a / sb)) / (2 * math.pi)


def _rect_ff(px, pz, x0, x1, z0, z1, h):
    return (_corner_ff((x1 - px) / h, (z1 - pz) / h) - _corner_ff((x0 - px) / h, (z1 - pz) / h)
            - _corner_ff((x1 - px) / h, (z0 - pz) / h) + _corner_ff((x0 - px) / h, (z0 - pz) / h))


def test_exact_direct_unoccluded_closed_form():
    """Floor points of the triangle-occluder scene outside the penumbra see the whole light:
    ``H = pi L F`` with ``F`` the parallel-rectangle closed form (corner formula by superposition),
    within 1e-12 relative; a point in the umbra gets exactly 0."""
    s = _scene("triangle-occluder")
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
def test_exact_direct_matches_rays(scene_name, points):
    """Penumbra points (triangle occluder; the Vega room's floor under the table and in the window's
    blue image): exact direct illumination equals a 65536-ray-per-emitter estimate within MC_TOL of
    the unoccluded value."""
    s = _scene(scene_name)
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


def test_visible_part_is_the_light_less_the_shadow():
    """From (150, 0, 150) on the triangle-occluder floor, the triangle's projection onto the light's
    plane is ``2 T - x`` (x, z): the hypotenuse there is ``x + z = 2 * 567 - 300 = 834`` and the legs
    ``x = 266``, ``z = 268``; it covers the light's part with x >= 266, z >= 268 and x + z <= 834, so
    the visible part has area ``130 * 105 - 77 * 64 = 8722`` mm^2 (the corner (343, 332) has
    x + z = 675 <= 834)."""
    s = _scene("triangle-occluder")
    cs = visible_part(s, s.emitters[0], np.array([150.0, 0, 150.0]), np.array([0.0, 1.0, 0.0]),
                      receiver=s.surface_index("floor"))
    area = sum(float(np.dot(geo.area_vector(c), s.surfaces[s.emitters[0]].normal)) for c in cs)
    assert area == pytest.approx(130 * 105 - 77 * 64, rel=1e-7)


def test_direct_irradiance_rejects_bad_input():
    s = _scene("triangle-occluder")
    with pytest.raises(ValueError, match="shape"):
        direct_irradiance(s, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unit"):
        direct_irradiance(s, np.zeros((1, 3)), np.array([[0.0, 2.0, 0.0]]))
    with pytest.raises(ValueError, match="finite"):
        direct_irradiance(s, np.full((1, 3), np.nan), np.array([[0.0, 1.0, 0.0]]))


# ----------------------------------------------------------------------------
# 4. The mesher on every scene
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("scene_name", builtin_scenes())
def test_every_scene_meshes(scene_name):
    """exact-dm tiles every surface (leaf areas sum to the surface's within 1e-7) and every
    discontinuity segment runs along element edges (the triangulation's constraints): points along
    it lie within 1e-6 of the surface's size of a leaf edge."""
    s = _scene(scene_name)
    res = build_mesh(s, "exact-dm")
    h = res.hierarchy
    leaves = h.leaves
    st = res.stats["segments"]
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
        assert _dist_to_segments(pts, ea, eb).max() < 1e-6 * scale, surf.name


def test_flat_hierarchy_and_quality_off():
    """hierarchy=flat: every triangle a root, the same leaves as the tree; quality off gives fewer
    triangles than quality on, with the same segments."""
    s = _scene("triangle-occluder")
    tree = build_mesh(s, "exact-dm")
    flat = build_mesh(s, "exact-dm", hierarchy="flat")
    plain = build_mesh(s, "exact-dm", quality=False)
    assert len(flat.hierarchy.roots) == len(flat.hierarchy.leaves) == len(tree.hierarchy.leaves)
    assert len(plain.hierarchy.leaves) < len(tree.hierarchy.leaves)
    assert plain.stats["segments"] == tree.stats["segments"]
    assert tree.stats["quality"]["min_angle"] > 20.0 - 0.5
    with pytest.raises(ValueError, match="hierarchy"):
        build_mesh(s, "exact-dm", hierarchy="bsp")


def _solve_and_check(scene_name):
    s = _scene(scene_name)
    opts = SolveOptions(bf_eps=1e-3)
    plain = solve(s, "exact-dm", options=opts, progress=False)
    exact = solve(s, "exact-dm", options=SolveOptions(bf_eps=1e-3, exact_direct=True), progress=False)
    assert plain.stats["residual"] < 1e-6
    # the option changes the display only
    assert np.array_equal(plain.B, exact.B) and plain.H_direct is None
    for sol in (plain, exact):
        v, f, c, per_vertex = display_mesh(sol, "gouraud")
        assert per_vertex and np.all(np.isfinite(c)) and c.min() >= 0
    x = exact.cache["exact_direct_stats"]
    assert x["points"] > 0 and 0 < x["vertex_change"] < 0.2
    # the hierarchical direct part never exceeds the gathered total
    leaves = exact.hierarchy.leaves
    assert np.all(exact.H_direct[leaves] <= exact.H[leaves] * (1 + 1e-9) + 1e-12)
    return exact


def test_triangle_occluder_solves_with_exact_direct():
    """Solved with and without exact direct lighting: the same radiosities, finite displays (Gouraud
    and constant)."""
    sol = _solve_and_check("triangle-occluder")
    v, f, c, _ = display_mesh(sol, "constant")
    assert np.all(np.isfinite(c))


@pytest.mark.slow
@pytest.mark.parametrize("scene_name", [n for n in builtin_scenes() if n != "triangle-occluder"])
def test_every_scene_solves_with_exact_direct(scene_name):
    _solve_and_check(scene_name)


def test_solve_command_takes_exact_direct():
    from radiosity.cli import build_parser

    args = build_parser().parse_args(["solve", "triangle-occluder", "--mesher", "exact-dm", "--exact-direct"])
    assert args.exact_direct and args.mesher == "exact-dm"
    assert not build_parser().parse_args(["solve", "triangle-occluder"]).exact_direct
