"""Tests of the scene format (radiosity.scene).

Every test asserts a fact with a stated tolerance. Scenes are built from a
minimal valid scene dictionary (``minimal_scene``) that each test changes in one
place, and are parsed with ``parse_scene`` or written as TOML files into
``tmp_path`` and read with ``load_scene``.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from helpers import assert_convex_ccw_3d, newell
from radiosity.geometry import polygons as geo
from radiosity.geometry.tolerances import tol
from radiosity.scene.files import SceneError
from radiosity.scene.format import builtin_scenes, load_scene, parse_scene

#: Relative tolerance on area sums, as asked of the decomposition.
AREA_RTOL = 1e-9
#: Path used in error messages of scenes parsed from dictionaries.
FAKE_PATH = "/nonexistent/dir/test-scene.toml"


# ----------------------------------------------------------------------------
# Helpers
# ----------------------------------------------------------------------------

def minimal_scene():
    """A small valid scene dictionary: a white floor and an emitting ceiling."""
    return {
        "description": "two facing unit squares",
        "camera": {
            "origin": [0.5, 0.5, -3.0],
            "target": [0.5, 0.5, 0.0],
            "up": [0.0, 1.0, 0.0],
            "fov": 40.0,
            "resolution": [16, 16],
        },
        "materials": {
            "white": {"reflectance": [0.5, 0.5, 0.5]},
            "lamp": {"reflectance": [0.5, 0.5, 0.5], "radiance": [1.0, 1.0, 1.0]},
        },
        "polygon": [
            {"name": "floor", "material": "white",
             "vertices": [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]]},
            {"name": "light", "material": "lamp",
             "vertices": [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]},
        ],
    }


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


def to_toml(data):
    """Serialise a scene dictionary (the subset of TOML that scenes use)."""
    lines = []
    for k, v in data.items():
        if not isinstance(v, (dict, list)) or (isinstance(v, list) and not (v and isinstance(v[0], dict))):
            lines.append(f"{k} = {_toml_value(v)}")
    if "camera" in data:
        lines.append("\n[camera]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in data["camera"].items()]
    for name, m in data.get("materials", {}).items():
        lines.append(f"\n[materials.{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in m.items()]
    for key in ("polygon", "box", "mesh"):
        for t in data.get(key, []):
            lines.append(f"\n[[{key}]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"


def write_scene(tmp_path, data, name="scene.toml"):
    path = tmp_path / name
    path.write_text(to_toml(data))
    return path


def scene_error(data, path=FAKE_PATH):
    """Parse ``data`` and return the SceneError it must raise."""
    with pytest.raises(SceneError) as info:
        parse_scene(data, path)
    return str(info.value)


def assert_message(msg, path, *words):
    """The message names the file and contains every word (case-insensitive)."""
    assert str(path) in msg, msg
    for w in words:
        assert w.lower() in msg.lower(), f"{w!r} not in {msg!r}"


def unit_cube_obj():
    """A unit cube [0, 1]^3 as OBJ text: 8 vertices, 12 outward-wound triangles."""
    verts = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]  # index = 4x + 2y + z
    quads = [  # counter-clockwise seen from outside
        (0, 1, 3, 2),  # x = 0
        (4, 6, 7, 5),  # x = 1
        (0, 4, 5, 1),  # y = 0
        (2, 3, 7, 6),  # y = 1
        (0, 2, 6, 4),  # z = 0
        (1, 5, 7, 3),  # z = 1
    ]
    lines = [f"v {x} {y} {z}" for x, y, z in verts]
    for a, b, c, d in quads:
        lines += [f"f {a + 1} {b + 1} {c + 1}", f"f {a + 1} {c + 1} {d + 1}"]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------
# 1. Built-in scenes
# ----------------------------------------------------------------------------

BUILTIN = builtin_scenes()


def test_there_are_builtin_scenes():
    """builtin_scenes() lists the scene files shipped in scenes/ (at least the Cornell box)."""
    assert "cornell-box" in BUILTIN
    assert BUILTIN == sorted(BUILTIN)


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_scene_loads_with_an_emitter(name, scene):
    """Each built-in scene loads, has surfaces of positive area and at least
    one surface whose material has positive radiance."""
    sc = scene(name)  # loaded once per session
    assert sc.surfaces
    assert all(s.area > 0 for s in sc.surfaces)
    assert len(sc.emitters) >= 1
    for i in sc.emitters:
        assert np.any(sc.material_of(sc.surfaces[i]).radiance > 0)


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_scene_convex_pieces_are_convex_and_ccw(name, scene):
    """Every convex piece of every surface is convex, and counter-clockwise
    seen from the front: its Newell normal points along the surface normal."""
    sc = scene(name)  # loaded once per session
    for s in sc.surfaces:
        for piece in s.convex_pieces():
            assert_convex_ccw_3d(piece, s.normal)


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_scene_convex_pieces_sum_to_area(name, scene):
    """For every surface, the areas of its convex pieces add up to
    Surface.area within 1e-9 relative."""
    sc = scene(name)  # loaded once per session
    for s in sc.surfaces:
        total = sum(float(np.linalg.norm(newell(p))) for p in s.convex_pieces())
        assert total == pytest.approx(s.area, rel=AREA_RTOL, abs=0), s.name


# ----------------------------------------------------------------------------
# 2. Validation errors
# ----------------------------------------------------------------------------

def test_minimal_scene_is_valid(tmp_path):
    """The helper scene is valid both as a dictionary and as a TOML file
    (so that each error below comes from the one change made to it)."""
    scene = parse_scene(minimal_scene(), FAKE_PATH)
    assert [s.name for s in scene.surfaces] == ["floor", "light"]
    assert scene.emitters == [1]
    from_file = load_scene(write_scene(tmp_path, minimal_scene()))
    assert from_file.digest == scene.digest


def test_error_non_planar_polygon():
    """A quad with one vertex 0.01 off the plane of the others (far above
    tol.planarity x diameter) is rejected; the message states the tolerance."""
    data = minimal_scene()
    data["polygon"][0]["vertices"][2] = [1.0, 0.01, 1.0]
    msg = scene_error(data)
    assert_message(msg, FAKE_PATH, "'floor'", "non-planar", "tolerance", f"{tol.planarity:g}")


def test_error_fewer_than_three_vertices():
    """A polygon with 2 vertices is rejected."""
    data = minimal_scene()
    data["polygon"][0]["vertices"] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    assert_message(scene_error(data), FAKE_PATH, "'floor'", "fewer than 3 vertices")


@pytest.mark.parametrize("third", [[2.0, 0.0, 0.0], [2.0, 0.0, 1e-12]], ids=["zero", "near-zero"])
def test_error_zero_area(third):
    """A triangle with collinear vertices, or one whose area is 1e-12 of its
    squared diameter (below tol.area = 1e-8), is rejected."""
    data = minimal_scene()
    data["polygon"][0]["vertices"] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], third]
    assert_message(scene_error(data), FAKE_PATH, "'floor'", "zero or near-zero area")


def test_error_self_intersecting_bow_tie():
    """A bow-tie quad (edges 0 and 2 cross; lobes of unequal area so its net
    area is not zero) is rejected as self-intersecting."""
    data = minimal_scene()
    data["polygon"][0]["vertices"] = [[0.0, 0.0, 0.0], [3.0, 0.0, 2.0], [3.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    assert_message(scene_error(data), FAKE_PATH, "'floor'", "self-intersecting")


def test_error_hole_outside_polygon():
    """A hole lying entirely outside its polygon is rejected."""
    data = minimal_scene()
    data["polygon"][0]["holes"] = [[[2.0, 0.0, 2.0], [3.0, 0.0, 2.0], [3.0, 0.0, 3.0]]]
    assert_message(scene_error(data), FAKE_PATH, "'floor'", "hole 0", "not strictly inside")


@pytest.mark.parametrize("literal", ["nan", "inf", "-inf"])
def test_error_non_finite_coordinate(tmp_path, literal):
    """A TOML nan / inf / -inf literal in a vertex is rejected as not finite."""
    data = minimal_scene()
    data["polygon"][0]["vertices"][1] = [1.0, float(literal), 0.0]
    path = write_scene(tmp_path, data)
    assert literal in path.read_text()  # the TOML file really holds the literal
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert_message(str(info.value), path, "'floor'", "vertices", "not finite", literal)


@pytest.mark.parametrize("value", [1.0, -0.1])
def test_error_reflectance_out_of_range(value):
    """A reflectance component of 1.0 or of -0.1 is outside [0, 1) and rejected."""
    data = minimal_scene()
    data["materials"]["white"]["reflectance"] = [0.5, value, 0.5]
    assert_message(scene_error(data), FAKE_PATH, "material 'white'", "reflectance", "outside [0, 1)")


def test_error_negative_radiance():
    """A negative radiance component is rejected."""
    data = minimal_scene()
    data["materials"]["lamp"]["radiance"] = [1.0, -0.5, 1.0]
    assert_message(scene_error(data), FAKE_PATH, "material 'lamp'", "negative radiance")


def test_error_unknown_key_top_level():
    """An unknown key at the top level is rejected (and named)."""
    data = minimal_scene()
    data["lights"] = 3
    assert_message(scene_error(data), FAKE_PATH, "unknown key 'lights'")


def test_error_unknown_key_camera():
    """An unknown key in [camera] is rejected (and named)."""
    data = minimal_scene()
    data["camera"]["aperture"] = 2.8
    assert_message(scene_error(data), FAKE_PATH, "camera", "unknown key 'aperture'")


def test_error_unknown_key_material():
    """An unknown key in a [materials.x] table is rejected (and named)."""
    data = minimal_scene()
    data["materials"]["white"]["roughness"] = 0.3
    assert_message(scene_error(data), FAKE_PATH, "material 'white'", "unknown key 'roughness'")


def test_error_unknown_key_polygon():
    """An unknown key in a [[polygon]] is rejected (and named)."""
    data = minimal_scene()
    data["polygon"][0]["colour"] = "red"
    assert_message(scene_error(data), FAKE_PATH, "polygon 'floor'", "unknown key 'colour'")


def test_error_unknown_key_box():
    """An unknown key in a [[box]] is rejected (and named)."""
    data = minimal_scene()
    data["box"] = [{"name": "crate", "material": "white", "center": [0.5, 0.3, 0.5],
                    "size": [0.2, 0.2, 0.2], "rotate_x": 10.0}]
    assert_message(scene_error(data), FAKE_PATH, "box 'crate'", "unknown key 'rotate_x'")


def test_error_unknown_material():
    """A polygon referring to an undefined material is rejected."""
    data = minimal_scene()
    data["polygon"][0]["material"] = "marble"
    assert_message(scene_error(data), FAKE_PATH, "polygon 'floor'", "unknown material 'marble'")


def test_error_missing_mesh_file(tmp_path):
    """A [[mesh]] whose file does not exist is rejected; the message names the
    scene file, the mesh and the missing file (resolved next to the scene)."""
    data = minimal_scene()
    data["mesh"] = [{"name": "bunny", "material": "white", "file": "bunny.obj"}]
    path = write_scene(tmp_path, data)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    msg = str(info.value)
    assert_message(msg, path, "mesh 'bunny'", "not found", str(tmp_path / "bunny.obj"))


def test_error_duplicate_polygon_names():
    """Two polygons with the same name are rejected."""
    data = minimal_scene()
    data["polygon"][1]["name"] = "floor"
    assert_message(scene_error(data), FAKE_PATH, "'floor'", "duplicate name")


def test_error_box_face_name_clashes_with_polygon():
    """A box named "t" makes a face "t.top", which clashes with a polygon named "t.top"."""
    data = minimal_scene()
    data["polygon"][0]["name"] = "t.top"
    data["box"] = [{"name": "t", "material": "white", "center": [5.0, 0.5, 0.5], "size": [1.0, 1.0, 1.0]}]
    assert_message(scene_error(data), FAKE_PATH, "'t.top'", "duplicate name")


def test_error_no_emitter():
    """A scene in which no material has positive radiance is rejected."""
    data = minimal_scene()
    data["polygon"][1]["material"] = "white"
    assert_message(scene_error(data), FAKE_PATH, "no emitter")


# ----------------------------------------------------------------------------
# 3. Content hash
# ----------------------------------------------------------------------------

def test_hash_identical_for_two_loads(tmp_path):
    """Loading the same file twice gives the same 16-hex-digit digest."""
    path = write_scene(tmp_path, minimal_scene())
    a, b = load_scene(path), load_scene(path)
    assert a.digest == b.digest
    assert len(a.digest) == 16 and int(a.digest, 16) >= 0


def test_hash_ignores_description():
    """Changing only the description leaves the digest unchanged."""
    data = minimal_scene()
    other = copy.deepcopy(data)
    other["description"] = "something else entirely"
    assert parse_scene(data, FAKE_PATH).digest == parse_scene(other, FAKE_PATH).digest


def test_hash_changes_with_vertex():
    """Moving one vertex by 0.1 changes the digest."""
    data = minimal_scene()
    other = copy.deepcopy(data)
    other["polygon"][0]["vertices"][2] = [1.1, 0.0, 1.0]
    assert parse_scene(data, FAKE_PATH).digest != parse_scene(other, FAKE_PATH).digest


def test_hash_changes_with_reflectance():
    """Changing one reflectance component changes the digest."""
    data = minimal_scene()
    other = copy.deepcopy(data)
    other["materials"]["white"]["reflectance"] = [0.5, 0.6, 0.5]
    assert parse_scene(data, FAKE_PATH).digest != parse_scene(other, FAKE_PATH).digest


# ----------------------------------------------------------------------------
# 4. Boxes
# ----------------------------------------------------------------------------

BOX_CENTER = np.array([2.0, 1.5, -1.0])
BOX_SIZE = np.array([1.0, 2.0, 3.0])


def _box_scene(**extra):
    data = minimal_scene()
    data["box"] = [dict(name="crate", material="white", center=BOX_CENTER.tolist(),
                        size=BOX_SIZE.tolist(), **extra)]
    return parse_scene(data, FAKE_PATH)


def test_rotated_box_faces():
    """A box with rotate_y = 30 expands to the 6 faces "crate.top" etc., each
    a planar polygon whose unit normal points away from the box centre, and
    whose areas add up to 2(ab + bc + ca) within 1e-9 relative."""
    scene = _box_scene(rotate_y=30.0)
    faces = [s for s in scene.surfaces if s.origin_kind == "box"]
    assert sorted(s.name for s in faces) == sorted(
        f"crate.{f}" for f in ("top", "bottom", "left", "right", "front", "back"))
    for s in faces:
        assert np.linalg.norm(s.normal) == pytest.approx(1.0, abs=1e-12)
        centroid = s.outer.mean(axis=0)
        assert (centroid - BOX_CENTER) @ s.normal > 0, s.name
        assert s.material == "white"
    a, b, c = BOX_SIZE
    assert sum(s.area for s in faces) == pytest.approx(2 * (a * b + b * c + c * a), rel=1e-9)
    # the rotation is about y: top/bottom stay horizontal, the sides turn by 30 degrees
    by = {s.name.split(".")[1]: s for s in faces}
    assert by["top"].normal == pytest.approx([0, 1, 0], abs=1e-12)
    assert by["bottom"].normal == pytest.approx([0, -1, 0], abs=1e-12)
    assert abs(by["left"].normal @ [-1, 0, 0]) == pytest.approx(math.cos(math.radians(30)), abs=1e-12)
    assert abs(by["front"].normal @ [0, 0, -1]) == pytest.approx(math.cos(math.radians(30)), abs=1e-12)


def test_box_face_subset():
    """faces = ["left", "right"] gives exactly those two faces, of area b*c each."""
    scene = _box_scene(faces=["left", "right"])
    faces = [s for s in scene.surfaces if s.origin_kind == "box"]
    assert sorted(s.name for s in faces) == ["crate.left", "crate.right"]
    for s in faces:
        assert s.area == pytest.approx(BOX_SIZE[1] * BOX_SIZE[2], rel=1e-9)


# ----------------------------------------------------------------------------
# 5. Meshes
# ----------------------------------------------------------------------------

def _cube_scene(tmp_path, **extra):
    (tmp_path / "cube.obj").write_text(unit_cube_obj())
    data = minimal_scene()
    data["mesh"] = [dict(name="cube", material="white", file="cube.obj", **extra)]
    scene = load_scene(write_scene(tmp_path, data))
    return [s for s in scene.surfaces if s.origin_kind == "mesh"]


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_mesh_cube(tmp_path, scale):
    """A unit cube OBJ (12 triangles) loads as exactly 6 polygons (coplanar
    triangle pairs merged), each of area scale^2 within 1e-9 relative, with
    normals along the six axis directions pointing away from the cube centre.
    The mesh file is found relative to the scene file."""
    translate = np.array([3.0, 0.0, 0.0])
    faces = _cube_scene(tmp_path, scale=scale, translate=translate.tolist())
    assert len(faces) == 6
    assert sorted(s.name for s in faces) == [f"cube.{k}" for k in range(6)]
    centre = translate + 0.5 * scale
    normals = []
    for s in faces:
        assert s.area == pytest.approx(scale ** 2, rel=1e-9), s.name
        assert (s.outer.mean(axis=0) - centre) @ s.normal > 0, s.name
        normals.append(np.round(s.normal, 9))
    axes = {tuple(float(x) for x in sgn * np.eye(3)[i]) for i in range(3) for sgn in (1, -1)}
    assert {tuple(float(x) + 0.0 for x in n) for n in normals} == axes


# ----------------------------------------------------------------------------
# 6. Polygon with a hole
# ----------------------------------------------------------------------------

def test_polygon_with_hole():
    """A 10x10 square (normal +y) with a 2x2 square hole given counter-clockwise
    (the "wrong" way) loads with area 96, its hole stored clockwise seen from
    the front, and convex pieces whose areas add up to 96 (1e-9 relative)."""
    data = minimal_scene()
    data["polygon"][0]["vertices"] = [[0.0, 0.0, 0.0], [0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 0.0, 0.0]]
    hole = [[4.0, 0.0, 4.0], [4.0, 0.0, 6.0], [6.0, 0.0, 6.0], [6.0, 0.0, 4.0]]
    data["polygon"][0]["holes"] = [hole]
    assert newell(hole) @ [0, 1, 0] > 0  # the input hole is counter-clockwise seen from the front

    s = parse_scene(data, FAKE_PATH).surfaces[0]
    assert s.normal == pytest.approx([0, 1, 0], abs=1e-12)
    assert s.area == pytest.approx(96.0, rel=1e-9)
    assert len(s.holes) == 1
    assert newell(s.holes[0]) @ s.normal == pytest.approx(-4.0, rel=1e-12)  # now clockwise
    assert geo.signed_area_2d(s.holes_2d()[0]) < 0
    assert geo.signed_area_2d(s.outer_2d()) > 0
    pieces = s.convex_pieces()
    for p in pieces:
        assert_convex_ccw_3d(p, s.normal)
    total = sum(float(np.linalg.norm(newell(p))) for p in pieces)
    assert total == pytest.approx(96.0, rel=AREA_RTOL)


# ----------------------------------------------------------------------------
# 7. Property: convex decomposition of random simple polygons
# ----------------------------------------------------------------------------


# ----------------------------------------------------------------------------
# Regression: slab cuts go through the polygon's vertices
# ----------------------------------------------------------------------------

