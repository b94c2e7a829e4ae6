"""Property-based tests (hypothesis): generated scene documents to the parser (half of them built
valid, which it must accept with the surfaces and areas built; half fuzzed, which give a valid scene
or the project's scene error, never another exception; ``hypothesis.event`` records each outcome,
``--hypothesis-show-statistics``, and at least a third must be valid), generated polygons to the polygon algebra and to
the meshers (no exception, area invariants). The default run draws about 1,000 cases in all; the
``slow`` run ten times as many. Runs are derandomised: the same cases every time."""

import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from helpers import polygon_area_2d
from radiosity.geometry import polygons as geo
from radiosity.meshers import build_mesh
from radiosity.meshers.tree import split_convex
from radiosity.scene.files import SceneError
from radiosity.scene.format import BOX_FACES, parse_scene

#: examples per test in the default run (990 in all); the slow run takes SLOW times as many (10,890)
N_SCENES, N_POLYGONS, N_MESHES = 500, 400, 90
SLOW = 11


def _settings(n, *suppress):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, *suppress])


# -- scene documents ---------------------------------------------------------------------------------------------

finite = st.floats(-10, 10, allow_nan=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True)
scalar = st.one_of(st.integers(-5, 5), anyfloat, finite, st.booleans(), st.text(max_size=6))
value = st.recursive(scalar, lambda c: st.one_of(st.lists(c, max_size=5), st.dictionaries(st.text(max_size=6), c,
                                                                                          max_size=4)), max_leaves=12)
point = st.one_of(st.lists(finite, min_size=3, max_size=3), value)
polygon_doc = st.fixed_dictionaries(
    {"name": st.one_of(st.sampled_from(["a", "b", "a.1", "a_1", ""]), value),
     "material": st.one_of(st.sampled_from(["w", "l", "x"]), value),
     "vertices": st.one_of(st.lists(point, min_size=0, max_size=7), value)},
    optional={"holes": st.lists(st.lists(point, max_size=5), max_size=2), "bogus": value})
box_doc = st.fixed_dictionaries(
    {"name": st.sampled_from(["bx", "a"]), "material": st.sampled_from(["w", "l"]),
     "center": point, "size": st.one_of(st.lists(st.floats(-1, 2), min_size=3, max_size=3), value)},
    optional={"rotate_y": st.one_of(finite, value), "faces": st.one_of(st.lists(
        st.sampled_from(["top", "bottom", "left", "right", "front", "back", "side"]), max_size=7), value)})
camera_doc = st.fixed_dictionaries(
    {"origin": point, "target": point, "up": point, "fov": st.one_of(st.floats(-10, 200), value),
     "resolution": st.one_of(st.lists(st.integers(-2, 64), min_size=2, max_size=2), value)},
    optional={"near": value})
material_doc = st.fixed_dictionaries(
    {"reflectance": st.one_of(st.lists(st.floats(-0.5, 1.5), min_size=3, max_size=3), value)},
    optional={"radiance": st.one_of(st.lists(st.floats(-1, 5), min_size=3, max_size=3), value), "gloss": value})
scene_doc = st.fixed_dictionaries(
    {"camera": st.one_of(camera_doc, value)},
    optional={"materials": st.one_of(st.dictionaries(st.sampled_from(["w", "l", "m"]), material_doc, max_size=3),
                                     value),
              "polygon": st.one_of(st.lists(polygon_doc, max_size=4), value),
              "box": st.one_of(st.lists(box_doc, max_size=2), value),
              "description": value, "extra": value})



def _in_plane_y(c, cx, cz, scale, y):
    """A 2D contour as 3D points in the plane ``y``: (a, b) -> (cx + scale a, y, cz - scale b), so a
    contour counter-clockwise in (a, b) faces +y."""
    return [[cx + scale * float(a), y, cz - scale * float(b)] for a, b in c]


@st.composite
def valid_scene_docs(draw):
    """A scene document the parser must accept, and the area it must give each surface:
    ``(doc, {surface name: area})``. Each polygon is a star polygon (:func:`star_gaps`: simple, its
    origin in its kernel), maybe with a small square hole about that origin, in a plane y = const of
    its own (so no two are coplanar), facing up or down, somewhere in [-6, 6] x [-6, 6] in x and z;
    the lamp is a rectangle at y = 10, at least 0.5 on a side (float32 rays need a scene of 0.7
    across or more there); boxes (random sizes, turns and face lists) stand
    5 apart from x = 20 on, away from the polygons (so no surfaces overlap)."""
    f = st.floats
    n_poly, n_box = draw(st.integers(0, 3)), draw(st.integers(0, 2))
    names = draw(st.lists(st.text(st.characters(categories=["L", "N"]), min_size=1, max_size=6),
                          min_size=n_poly + n_box + 1, max_size=n_poly + n_box + 1, unique=True))
    mats = {"l": {"reflectance": draw(st.lists(f(0, 0.99), min_size=3, max_size=3)),
                  "radiance": draw(st.lists(f(0.1, 5), min_size=3, max_size=3))},
            "w": {"reflectance": draw(st.lists(f(0, 0.99), min_size=3, max_size=3))}}
    if draw(st.booleans()):
        mats["w"]["radiance"] = draw(st.lists(f(0, 5), min_size=3, max_size=3))
    ox, oy, tx, ty, tz = (draw(f(-5, 5)) for _ in range(5))
    doc = {"camera": {"origin": [ox, oy, -20.0], "target": [tx, ty, tz], "up": [0.0, draw(f(0.1, 10)), 0.0],
                      "fov": draw(f(1, 170)), "resolution": draw(st.lists(st.integers(1, 64), min_size=2,
                                                                          max_size=2))},
           "materials": mats}
    if draw(st.booleans()):
        doc["description"] = draw(st.text(max_size=20))
    lx, lz, lw, ld = draw(f(-3, 3)), draw(f(-3, 3)), draw(f(0.5, 2)), draw(f(0.5, 2))
    polygons = [{"name": names[0], "material": "l",
                 "vertices": [[lx, 10.0, lz], [lx + lw, 10.0, lz], [lx + lw, 10.0, lz + ld], [lx, 10.0, lz + ld]]}]
    expected = {names[0]: lw * ld}
    for k in range(n_poly):
        nv = draw(st.integers(3, 12))
        ang = np.cumsum(star_gaps(draw(st.lists(f(0.05, 1.0), min_size=nv, max_size=nv)))) * 2 * math.pi
        r = np.array(draw(st.lists(f(0.3, 1.0), min_size=nv, max_size=nv)))
        c2 = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)  # counter-clockwise in (x, y)
        cx, cz, scale, y = draw(f(-3, 3)), draw(f(-3, 3)), draw(f(0.1, 3)), 0.5 * k
        up = draw(st.booleans())
        t = {"name": names[1 + k], "material": draw(st.sampled_from(["w", "l"])),
             "vertices": _in_plane_y(c2 if up else c2[::-1], cx, cz, scale, y)}
        area = abs(polygon_area_2d(c2)) * scale ** 2
        if draw(st.booleans()):  # a square of half-side 0.05 r_min: the edges pass >= 0.156 r_min from the origin
            h = 0.05 * float(r.min())
            sq = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
            t["holes"] = [_in_plane_y(sq if draw(st.booleans()) else sq[::-1], cx, cz, scale, y)]
            area -= (2 * h * scale) ** 2
        polygons.append(t)
        expected[t["name"]] = area
    doc["polygon"] = polygons
    boxes = []
    for j in range(n_box):
        size = draw(st.lists(f(0.1, 2), min_size=3, max_size=3))
        b = {"name": names[1 + n_poly + j], "material": "w",
             "center": [20.0 + 5 * j, draw(f(-2, 2)), draw(f(-2, 2))], "size": size}
        if draw(st.booleans()):
            b["rotate_y"] = draw(f(-360, 360))
        faces = list(BOX_FACES)
        if draw(st.booleans()):
            faces = draw(st.lists(st.sampled_from(BOX_FACES), min_size=1, unique=True))
            b["faces"] = faces
        sx, sy, sz = size
        face_area = {"top": sx * sz, "bottom": sx * sz, "left": sy * sz, "right": sy * sz,
                     "front": sx * sy, "back": sx * sy}
        expected.update({f"{b['name']}.{fc}": face_area[fc] for fc in faces})
        boxes.append(b)
    if boxes:
        doc["box"] = boxes
    return doc, expected


#: half the documents built valid, half fuzzed (almost all of which the parser refuses)
scene_documents = st.one_of(valid_scene_docs(), scene_doc.map(lambda d: (d, None)))
#: the least fraction of the drawn documents the parser must accept
MIN_VALID = 1 / 3


def _check_scene_doc(doc, expected, outcomes):
    """A built-valid document (``expected`` its surfaces' areas) parses, with exactly those surfaces
    and areas within 1e-9 relative; a fuzzed one parses to a scene with surfaces and an emitter or
    is refused by a SceneError naming the file and the problem. ``outcomes`` counts each."""
    try:
        s = parse_scene(doc, "generated.toml")
    except SceneError as e:
        assert expected is None, f"a valid document was refused: {e}"
        assert str(e).startswith("generated.toml: ") and e.problem
        event("refused")
        outcomes["refused"] += 1
        return
    event("valid")
    outcomes["valid"] += 1
    assert s.surfaces and s.emitters
    for x in s.surfaces:
        assert x.area > 0 and np.isfinite(x.outer).all()
    if expected is not None:
        got = {x.name: x.area for x in s.surfaces}
        assert got.keys() == expected.keys()
        for name, a in expected.items():
            assert got[name] == pytest.approx(a, rel=1e-9), name


@pytest.fixture
def outcomes():
    """Valid and refused documents over one whole hypothesis run; at its end, at least MIN_VALID
    of them valid (so the parser's accepting branch is exercised, not only its refusals)."""
    counts = Counter()
    yield counts
    n = sum(counts.values())
    assert n > 0
    assert counts["valid"] >= MIN_VALID * n, f"only {counts['valid']} of {n} generated documents were valid"


# the counter is shared by all examples of a run on purpose: hence function_scoped_fixture
@_settings(N_SCENES, HealthCheck.function_scoped_fixture)
@given(scene_documents)
def test_generated_scene_documents_parse_or_raise_a_scene_error(outcomes, doc_expected):
    _check_scene_doc(*doc_expected, outcomes)


@pytest.mark.slow
@_settings(N_SCENES * SLOW, HealthCheck.function_scoped_fixture)
@given(scene_documents)
def test_generated_scene_documents_parse_or_raise_a_scene_error_slow(outcomes, doc_expected):
    _check_scene_doc(*doc_expected, outcomes)


# -- polygons ------------------------------------------------------------------------------------------------------

#: the largest angle between two consecutive vertices of a star polygon, as a fraction of a turn
MAX_GAP = 0.45


def star_gaps(gaps):
    """The angles between consecutive vertices, as fractions of a turn adding up to 1, each at most
    :data:`MAX_GAP`: ``gaps`` normalised, mixed with equal gaps where one is larger (by the least
    weight that brings it down to MAX_GAP; the order and the other gaps' proportions are kept)."""
    w = np.asarray(gaps, dtype=float) / np.sum(gaps)
    n, top = len(w), float(w.max())
    if top > MAX_GAP:
        lam = (top - MAX_GAP) / (top - 1.0 / n)
        w = (1.0 - lam) * w + lam / n
    return w


@st.composite
def star_polygons(draw, max_vertices=24, hole=None, scales=(1e-3, 1.0, 1e3)):
    """A simple polygon (star-shaped about the origin, counter-clockwise) and maybe a hole inside its
    kernel: ``(outer (n, 2), holes list of (k, 2))``.

    Simple by construction: the vertices go once round the origin, at radii in [0.3, 1], and no two
    consecutive ones are half a turn or more apart (:func:`star_gaps`), so the origin lies strictly
    inside the kernel and every ray from it crosses the contour once."""
    n = draw(st.integers(3, max_vertices))
    gaps = draw(st.lists(st.floats(0.05, 1.0), min_size=n, max_size=n))
    ang = np.cumsum(star_gaps(gaps)) * 2 * math.pi
    r = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    outer = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    scale = draw(st.sampled_from(list(scales)))
    holes = []
    with_hole = draw(st.booleans()) if hole is None else hole
    if with_hole:  # a small square around the origin, when it lies strictly inside
        k = 0.05 * r.min()
        sq = np.array([[-k, -k], [-k, k], [k, k], [k, -k]])
        if geo.points_in_contour(sq, outer).all() and not geo.contours_intersect(outer, sq):
            holes = [sq]
    return outer * scale, [h * scale for h in holes]


def test_star_gaps_stay_below_half_a_turn():
    """The generator's guarantee: gaps of 1, 0.05, 0.05 (0.91 of a turn) come down to MAX_GAP, the
    others keep their ratio and the sum stays 1; gaps that are already at most MAX_GAP are only
    normalised."""
    w = star_gaps([1.0, 0.05, 0.05])
    assert w.max() == pytest.approx(MAX_GAP, rel=1e-12) and w.sum() == pytest.approx(1.0, rel=1e-12)
    assert w[1] == pytest.approx(w[2], rel=1e-12) and w.argmax() == 0
    w = star_gaps([1.0] + [0.05] * 5)  # 0.8 of a turn
    assert w.max() == pytest.approx(MAX_GAP, rel=1e-12) and w.min() > 0
    # [0.25, 0.5, 0.25] mixed with weight 0.3 of [1/3] * 3
    assert star_gaps([1.0, 2.0, 1.0]) == pytest.approx([0.275, 0.45, 0.275], rel=1e-12)
    assert star_gaps([1.0, 1.0, 1.0, 1.0]) == pytest.approx([0.25] * 4, rel=1e-12)


def _area(outer, holes):
    return geo.signed_area_2d(outer) - sum(abs(geo.signed_area_2d(h)) for h in holes)


def _check_polygon_algebra(poly, data):
    outer, holes = poly
    # star_polygons draws simple polygons only: every case is checked (none skipped)
    assert not geo.contour_self_intersections(outer), outer
    a = _area(outer, holes)
    pieces = geo.convex_pieces_2d(outer, holes)
    assert sum(geo.signed_area_2d(p) for p in pieces) == pytest.approx(a, rel=1e-9)
    for p in pieces:
        assert geo.is_convex_2d(p) and geo.signed_area_2d(p) > 0
    # clipping and splitting a convex piece keep its area
    p = max(pieces, key=geo.signed_area_2d)
    size = geo.diameter(p)
    t = data.draw(st.floats(0, 2 * math.pi))
    c = p.mean(axis=0) + size * 0.3 * data.draw(st.floats(-1, 1)) * np.array([math.cos(t), math.sin(t)])
    nrm = np.array([math.cos(t), math.sin(t)])
    inside, outside = geo.clip_convex(p, c, nrm), geo.clip_convex(p, c, -nrm)
    parts = sum(geo.signed_area_2d(q) for q in (inside, outside) if len(q) >= 3)
    assert parts == pytest.approx(geo.signed_area_2d(p), rel=1e-9, abs=1e-12 * size * size)
    cut = split_convex(p, c, c + np.array([-nrm[1], nrm[0]]))
    if cut is not None:
        assert sum(geo.signed_area_2d(q) for q in cut) == pytest.approx(geo.signed_area_2d(p), rel=1e-9)


@_settings(N_POLYGONS)
@given(star_polygons(), st.data())
def test_generated_polygons_keep_their_area_through_the_polygon_algebra(poly, data):
    _check_polygon_algebra(poly, data)


@pytest.mark.slow
@_settings(N_POLYGONS * SLOW)
@given(star_polygons(max_vertices=60), st.data())
def test_generated_polygons_keep_their_area_through_the_polygon_algebra_slow(poly, data):
    _check_polygon_algebra(poly, data)


# -- meshers -------------------------------------------------------------------------------------------------------

def _scene_with_floor(outer, holes, occ):
    """The generated polygon as a floor (y = 0, facing up) under a lamp, a triangle occluder between."""
    span = float(np.ptp(outer, axis=0).max())
    to3 = lambda c: [[float(x), 0.0, float(-y)] for x, y in c]  # noqa: E731  (x, y) -> (x, 0, -y): faces +y
    h = 0.6 * span
    lamp = [[-0.1 * span, h, -0.1 * span], [0.1 * span, h, -0.1 * span], [0.1 * span, h, 0.1 * span],
            [-0.1 * span, h, 0.1 * span]]
    tri = [[(occ[0] - 0.2) * span, occ[1] * h, -0.1 * span], [(occ[0] + 0.2) * span, occ[1] * h, -0.1 * span],
           [occ[0] * span, occ[1] * h, 0.2 * span]]
    doc = {"camera": {"origin": [0.0, 0.5 * span, -2.0 * span], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                      "fov": 60.0, "resolution": [16, 16]},
           "materials": {"w": {"reflectance": [0.5, 0.5, 0.5]},
                         "l": {"reflectance": [0.0, 0.0, 0.0], "radiance": [1.0, 1.0, 1.0]}},
           "polygon": [{"name": "floor", "material": "w", "vertices": to3(outer),
                        "holes": [to3(x) for x in holes]},
                       {"name": "occluder", "material": "w", "vertices": tri},
                       {"name": "occluder_back", "material": "w", "vertices": tri[::-1]},
                       {"name": "lamp", "material": "l", "vertices": lamp}]}
    return parse_scene(doc, "generated.toml")


def _check_mesher(poly, occ, mesher_and_options):
    mesher, options = mesher_and_options
    outer, holes = poly
    try:
        s = _scene_with_floor(outer, holes, occ)
    except SceneError:
        return  # a touching contour, refused by the parser
    m = build_mesh(s, mesher, **options)
    h = m.hierarchy
    leaves = h.leaves
    for k, surf in enumerate(s.surfaces):
        a = h.area[leaves[h.surface[leaves] == k]].sum()
        assert a == pytest.approx(surf.area, rel=1e-6), (mesher, surf.name)


MESHERS = [("uniform", {}), ("seed-split", {}), ("approx-dm", {}),
           ("approx-dm-quality", {}), ("exact-dm", {}), ("exact-dm", {"quality": False})]
MESHER_IDS = ["uniform", "seed-split", "approx-dm", "approx-dm-quality", "exact-dm", "exact-dm-plain"]
occluders = st.tuples(st.floats(-0.3, 0.3), st.floats(0.2, 0.8))
#: floors 1 and 1000 units across (at 1e-3 units the approximate meshers' shadow polygons leave
#: crumbs of 1e-24 and Triangle refuses some pieces: a known limit, see docs/meshers.md)
MESH_SCALES = (1.0, 1e3)


@pytest.mark.parametrize("mesher", MESHERS, ids=MESHER_IDS)
@_settings(N_MESHES // len(MESHERS))
@given(star_polygons(max_vertices=12, scales=MESH_SCALES), occluders)
def test_generated_floors_mesh_without_error_and_keep_their_area(mesher, poly, occ):
    _check_mesher(poly, occ, mesher)


@pytest.mark.slow
@pytest.mark.parametrize("mesher", MESHERS, ids=MESHER_IDS)
@_settings(N_MESHES * SLOW // len(MESHERS))
@given(star_polygons(max_vertices=16, scales=MESH_SCALES), occluders)
def test_generated_floors_mesh_without_error_and_keep_their_area_slow(mesher, poly, occ):
    _check_mesher(poly, occ, mesher)


def test_a_floor_triangle_gives_no_triangles_for_still_meshes_whole():
    """A floor the slow run found (exact-dm): Triangle returned no triangles for a piece with its
    constraints; the piece is then meshed by its outline, and the mesh keeps the floor's area."""
    poly = (np.array([[2.69047417e-01, 2.61224974e-01], [-2.02540157e-01, 2.21308574e-01],
                      [-7.42956794e-01, 6.69339378e-01], [-6.90963175e-01, -7.22889958e-01],
                      [7.02194015e-01, -7.11985649e-01], [8.25527502e-01, -5.64361890e-01],
                      [9.18313233e-01, -3.95854528e-01], [9.52129802e-01, -3.05694031e-01],
                      [9.73116818e-01, -2.30312091e-01], [9.88145545e-01, -1.53519975e-01],
                      [9.97031982e-01, -7.69884906e-02], [1.0, -2.44929360e-16]]), [])
    _check_mesher(poly, (0.0, 0.5), ("exact-dm", {}))
