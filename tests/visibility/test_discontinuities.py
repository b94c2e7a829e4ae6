"""Discontinuity geometry (radiosity.visibility.discontinuities): critical segments and contact lines.

* the triangle occluder's discontinuity segments on the floor, derived by hand: the shadow
  module's penumbra and umbra outlines and the inner discontinuities, with their degrees;
* two overlapping occluders: a segment hidden by the nearer one is clipped at the hand-computed point;
* completeness: the visible part of an emitter changes its structure only across segments;
* wedges through the corner edges of a room are hidden (no blue-light lines on the Vega room's
  back wall); the Vega room's contact lines."""


import numpy as np
import pytest

from helpers import dist_to_segments
from radiosity.geometry import polygons as geo
from radiosity.meshers.constraints import surface_segments_2d
from radiosity.scene.format import parse_scene
from radiosity.visibility.backprojection import direct_irradiance, visible_parts
from radiosity.visibility.discontinuities import critical_segments
from radiosity.visibility.shadows import shadow


def _floor_segments_xz(scene):
    """Merged segments on the floor as (x, z) end points, with degrees."""
    f = scene.surface_index("floor")
    a, b, deg = surface_segments_2d(scene, critical_segments(scene), f)
    fr = scene.surfaces[f].frame
    return geo.to_3d(a, fr)[:, [0, 2]], geo.to_3d(b, fr)[:, [0, 2]], deg


TRIANGLE_D1 = [(73, 86, 503, 86), (73, 191, 503, 191), (73, 86, 73, 491), (203, 86, 203, 491)]


TRIANGLE_D2 = [(73, 491, 203, 491), (73, 386, 203, 386), (503, 86, 503, 191), (373, 86, 373, 191),
               (203, 491, 503, 191), (73, 491, 373, 191), (203, 386, 503, 86), (73, 386, 373, 86)]


def test_triangle_occluder_segments_by_hand(scene):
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
    s = scene("triangle-occluder")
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
            assert dist_to_segments(pts, a, b).max() < 1e-3, which
    # only the floor receives discontinuities (the walls meet along their outlines)
    segs = critical_segments(s)
    assert set(segs.receiver.tolist()) == {s.surface_index("floor")}


def test_rotated_triangle_has_only_d2(scene):
    """Turned by 7 degrees, no triangle edge is parallel to a light edge: all 24 wedges give D2
    segments (none collinear with another)."""
    s = scene("triangle-occluder-rotated")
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
def test_visible_structure_changes_only_across_segments(scene, scene_name, emitter, allowed):
    """Completeness: on a 7.5 mm grid of floor points, wherever the combinatorial structure of the
    visible part of the emitter (the vertex counts of its contours) differs between two neighbouring
    points, a segment of that emitter (or a contact line) crosses the grid edge between them.

    The Vega room's blue light is allowed ``allowed`` (1 %) of unexplained changes: measured, 3 of
    about 370, one where the table's edge crosses the window's image (edge-edge-edge events, which
    the mesher leaves out) and two at the image of a mullion's end where it meets the window frame.
    """
    s = scene(scene_name)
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


def test_room_corner_hides_wedges(scene):
    """Vega room: the blue light outside sees the back wall only past the corner edge where the
    ceiling meets the red wall (faces on both sides of every wedge through it), so the back wall gets
    no segment, and no direct blue light at sample points (exact backprojection)."""
    s = scene("vega-room")
    back = s.surface_index("back_wall")
    segs = critical_segments(s)
    assert len(segs.on(back)) == 0
    rng = np.random.default_rng(5)
    p = np.stack([rng.uniform(10, 545, 50), rng.uniform(10, 540, 50), np.full(50, 559.2)], axis=1)
    n = np.tile(s.surfaces[back].normal, (50, 1))
    h = direct_irradiance(s, p, n, np.full(50, back), emitters=[s.surface_index("blue_light")])
    assert np.all(h == 0.0)


def test_vega_room_contact_lines(scene):
    """D0: the 16 leg faces' bottom edges on the floor and their top edges on the table's underside."""
    s = scene("vega-room")
    segs = critical_segments(s)
    for name in ("floor", "tabletop.bottom"):
        d0 = segs.on(s.surface_index(name))
        assert int((d0.degree == 0).sum()) == 16, name
    assert set(segs.kind[segs.degree == 0].tolist()) == {"D0"}
