"""Scene import: Mitsuba 3 XML and OBJ with MTL become scenes; export then import is the identity."""

import math

import numpy as np
import pytest

from radiosity.cli import main
from radiosity.scene.files import SceneError
from radiosity.scene.format import builtin_scenes, load_scene, parse_scene
from radiosity.scene.importer import import_scene, mesh_loops
from radiosity.scene.mitsuba_scene import export_xml


@pytest.mark.parametrize("name", builtin_scenes(large=False) + [pytest.param(n, marks=pytest.mark.slow)
                                  for n in builtin_scenes() if n not in builtin_scenes(large=False)])
def test_export_then_import_gives_the_same_scene_hash(tmp_path, name):
    """Every built-in scene, written as Mitsuba XML (PLY per surface) and read back, has the same
    scene hash: names, materials, contours (vertex order and holes) and camera exact."""
    s = load_scene(name)
    xml = export_xml(s, tmp_path / f"{name}.xml", spp=4)
    data, _ = import_scene(xml)
    assert parse_scene(data, xml).digest == s.digest
    # and through the command, which writes a TOML scene file
    out = tmp_path / f"{name}.toml"
    assert main(["import", str(xml), "--out", str(out)]) == 0
    assert load_scene(out).digest == s.digest


XML = """<?xml version="1.0"?>
<scene version="3.0.0">
  <default name="res" value="40"/>
  <integrator type="path"/>
  <bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.5, 0.4, 0.3"/></bsdf>
  <bsdf type="twosided" id="cardboard"><bsdf type="diffuse"><float name="reflectance" value="0.6"/></bsdf></bsdf>
  <sensor type="perspective">
    <float name="fov" value="30"/>
    <string name="fov_axis" value="y"/>
    <transform name="to_world"><lookat origin="0, 1, -6" target="0, 1, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="20"/></film>
  </sensor>
  <shape type="rectangle" id="floor">
    <transform name="to_world">
      <scale x="3" y="2"/><rotate x="1" angle="-90"/><translate y="0"/>
    </transform>
    <ref id="grey"/>
  </shape>
  <shape type="cube" id="block">
    <transform name="to_world">
      <scale value="0.25"/><rotate y="1" angle="30"/><translate value="0.5 0.25 0.5"/>
    </transform>
    <ref id="grey"/>
  </shape>
  <shape type="rectangle" id="card">
    <transform name="to_world"><scale value="0.3"/><translate x="-1" y="0.8"/></transform>
    <ref id="cardboard"/>
  </shape>
  <shape type="rectangle" id="lamp">
    <transform name="to_world"><scale value="0.2"/><rotate x="1" angle="90"/><translate y="2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7"/></bsdf>
    <emitter type="area"><rgb name="radiance" value="10, 9, 8"/></emitter>
  </shape>
</scene>
"""


def test_a_mitsuba_scene_imports_with_its_transforms_materials_and_camera(tmp_path):
    """Transforms (scale, rotate, translate, composed in order), a two-sided BSDF (a back-facing
    twin), an area emitter and a y-axis field of view give the polygons, normals, areas and camera
    they must (to 1e-12)."""
    f = tmp_path / "s.xml"
    f.write_text(XML)
    data, notes = import_scene(f)
    s = parse_scene(data, f)
    by = {x.name: x for x in s.surfaces}
    # the floor: a 6 x 4 rectangle rotated to face +y
    assert by["floor"].area == pytest.approx(24.0, rel=1e-12)
    np.testing.assert_allclose(by["floor"].normal, [0, 1, 0], atol=1e-12)
    # the cube: six faces of 0.5 x 0.5, outward, centred on (0.5, 0.25, 0.5)
    faces = [x for x in s.surfaces if x.name.startswith("block.")]
    assert len(faces) == 6
    assert sum(x.area for x in faces) == pytest.approx(6 * 0.25, rel=1e-12)
    for x in faces:
        assert (x.outer.mean(axis=0) - [0.5, 0.25, 0.5]) @ x.normal == pytest.approx(0.25, rel=1e-12)
    # two-sided: the card and its twin facing the other way, of the same material and no light
    assert by["card.back"].normal @ by["card"].normal == pytest.approx(-1.0, abs=1e-12)
    assert by["card"].material == by["card.back"].material == "cardboard"
    assert s.materials["cardboard"].reflectance.tolist() == [0.6, 0.6, 0.6]
    # the lamp: emits downwards, radiance as given
    assert s.surface_index("lamp") in s.emitters
    np.testing.assert_allclose(by["lamp"].normal, [0, -1, 0], atol=1e-12)
    assert s.material_of(by["lamp"]).radiance.tolist() == [10, 9, 8]
    # the camera: fov along y converted to the horizontal one, resolution with the default substituted
    assert s.camera.resolution == (40, 20)
    assert s.camera.fov == pytest.approx(math.degrees(2 * math.atan(math.tan(math.radians(15)) * 2)), rel=1e-12)
    np.testing.assert_allclose(s.camera.target, [0, 1, 0])
    assert any("integrator" in n for n in notes)


@pytest.mark.parametrize("change, match", [
    (('<shape type="cube" id="block">', '<shape type="sphere" id="block">'), "shape 'sphere' is not supported"),
    (('<bsdf type="diffuse" id="grey">', '<bsdf type="conductor" id="grey">'),
     r"1 BSDF\(s\) the solver cannot represent.*'grey' \(conductor\).*--approximate-materials"),
    (('<integrator type="path"/>', '<emitter type="point"/>'), "emitter 'point' is not supported"),
    (('<ref id="grey"/>\n  </shape>\n  <shape type="cube"', '<ref id="nothing"/>\n  </shape>\n  <shape type="cube"'),
     r"<shape type='rectangle' id='floor'> \(line 13, col 4\): unresolved reference to \"nothing\"\. Make"),
    (('<float name="fov" value="30"/>', '<float name="fov" value="30"/><float name="aperture" value="1"/>'),
     "sensor property 'aperture'"),
    (('value="$res"', 'value="$width"'), r"<integer name='width'> \(line 11, col 27\): undefined parameter: \$width"),
    # Mitsuba refuses an id given twice, even to a BSDF and a shape
    (('<shape type="rectangle" id="card">', '<shape type="rectangle" id="grey">'),
     r"<shape type='rectangle' id='grey'> \(line 25, col 4\): duplicate ID: \"grey\""),
    (('<film type="hdrfilm">', '<film type="hdrfilm"><integer name="crop_width" value="4"/>'), "crop_width"),
])
def test_what_a_mitsuba_scene_holds_that_cannot_be_kept_is_an_error_naming_it(tmp_path, change, match):
    f = tmp_path / "s.xml"
    f.write_text(XML.replace(*change, 1))
    with pytest.raises(SceneError, match=match) as e:
        load_scene(f)
    assert str(f) in str(e.value)


OBJ = """# two quads and a triangle
mtllib room.mtl
v 0 0 0
v 2 0 0
v 2 0 2
v 0 0 2
v 0.5 1.5 0.5
v 1.5 1.5 0.5
v 1.5 1.5 1.5
v 0.5 1.5 1.5
vn 0 1 0
vt 0 0
o floor
usemtl white
f 1//1 4//1 3//1 2//1
o light
usemtl lamp
f 5 6 7 8
o shard
usemtl white
f -8 -7 -3
"""
MTL = """newmtl white
Kd 0.8 0.7 0.6
Ks 0.5 0.5 0.5
Ns 10
newmtl lamp
Kd 0.5 0.5 0.5
Ke 4 4 4
"""


def test_an_obj_with_its_mtl_imports_as_polygons_with_kd_and_ke(tmp_path):
    """n-gons stay whole, usemtl picks the MTL material (Kd reflectance, Ke radiance), negative
    indices count back; what is not read (Ks, Ns, vn, vt) is noted, never silent."""
    (tmp_path / "room.obj").write_text(OBJ)
    (tmp_path / "room.mtl").write_text(MTL)
    data, notes = import_scene(tmp_path / "room.obj")
    s = parse_scene(data, tmp_path / "room.obj")
    by = {x.name: x for x in s.surfaces}
    assert sorted(by) == ["floor.0", "light.0", "shard.0"]
    assert by["floor.0"].area == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose(by["floor.0"].normal, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(by["light.0"].normal, [0, -1, 0], atol=1e-12)
    assert by["shard.0"].area == pytest.approx(math.sqrt(10) / 2, rel=1e-12)  # half |(2,0,0) x (1.5,1.5,0.5)|
    assert s.materials["white"].reflectance.tolist() == [0.8, 0.7, 0.6]
    assert s.material_of(by["light.0"]).radiance.tolist() == [4, 4, 4]
    joined = " ".join(notes)
    for word in ("Ks", "Ns", "'vn'", "'vt'", "camera"):
        assert word in joined
    # the scene's camera sees all of it
    assert s.camera.target[2] == pytest.approx(1.0)


def _box_obj(open_front):
    """A Cornell-like box of side 2 (walls facing in), a light under its ceiling; open at +z or not."""
    v = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1), (-1, 2, -1), (1, 2, -1), (1, 2, 1), (-1, 2, 1),
         (-0.3, 1.99, -0.3), (0.3, 1.99, -0.3), (0.3, 1.99, 0.3), (-0.3, 1.99, 0.3)]
    faces = {"floor": (1, 2, 3, 4), "ceiling": (5, 6, 7, 8), "back": (1, 2, 6, 5), "left": (1, 5, 8, 4),
             "right": (2, 3, 7, 6), "light": (9, 10, 11, 12)}
    if not open_front:
        faces["front"] = (4, 8, 7, 3)
    lines = ["mtllib box.mtl"] + [f"v {x} {y} {z}" for x, y, z in v]
    for name, f in faces.items():
        p = np.array([v[k - 1] for k in f], float)
        if np.cross(p[1] - p[0], p[2] - p[0]) @ ([0, 1, 0] - p.mean(0)) < 0:  # wind it to face the middle
            f = f[::-1]
        lines += [f"o {name}", f"usemtl {'lamp' if name == 'light' else 'white'}", "f " + " ".join(map(str, f))]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("open_front", [True, False])
def test_an_obj_gets_a_camera_that_sees_its_inside(tmp_path, open_front):
    """An OBJ has no camera: the one placed sees the inside of a box open at its front from in front
    of it (not from behind its back wall, where the image is black), and a closed box from inside.
    The walls face in (a box's inside), which the path-traced image shows lit."""
    from radiosity.references.render import render_passes

    (tmp_path / "box.obj").write_text(_box_obj(open_front))
    (tmp_path / "box.mtl").write_text("newmtl white\nKd 0.7 0.7 0.7\nnewmtl lamp\nKd 0.5 0.5 0.5\nKe 10 10 10\n")
    data, _ = import_scene(tmp_path / "box.obj")
    s = parse_scene(data, tmp_path / "box.obj")
    for srf in s.surfaces:  # every wall faces the middle of the box
        assert float(srf.normal @ (np.array([0, 1.0, 0]) - srf.outer.mean(axis=0))) > 0, srf.name
    o = np.asarray(s.camera.origin)
    if open_front:
        assert o[2] > 0.5 and s.camera.target[2] < o[2]  # at the opening or before it, looking in
    else:
        assert np.all(np.abs(o - [0, 1, 0]) < 1)  # inside
    img, _, _, _ = render_passes(s, spp=8, passes=2, resolution=(32, 32), progress=False, sampler="independent")
    lit = img.mean(axis=-1) > 0.02
    assert lit.mean() > 0.5  # mostly lit walls, not the black back of one


def test_an_objs_materials_that_are_not_diffuse_are_refused_or_approximated_never_black(tmp_path):
    """A specular material with a black Kd (McGuire's Cornell boxes: Kd 0 0 0, Ks 0.725 ...) and a
    textured one are refused, all in one error naming each and the option; with the option the
    first takes Ks as its albedo and the second Kd times its texture's mean linear colour, each
    with a note. A plastic (Kd and Ks) imports as its Kd, noted first among the Ks it ignores."""
    import imageio.v3 as iio

    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
                                    "usemtl box\nf 1 2 3\nusemtl tex\nf 1 3 4\nusemtl plastic\nf 1 2 6\n"
                                    "usemtl light\nf 1 6 5\n")
    (tmp_path / "m.mtl").write_text("newmtl box\nKd 0 0 0\nKs 0.725 0.71 0.68\nillum 2\nNs 200\n"
                                    "newmtl tex\nKd 1 1 1\nmap_Kd t.png\n"
                                    "newmtl plastic\nKd 0.5 0.5 0.5\nKs 0.04 0.04 0.04\nillum 2\n"
                                    "newmtl dull\nKd 0.5 0.5 0.5\nKs 0.01 0.01 0.01\nillum 2\n"
                                    "newmtl light\nKd 0.5 0.5 0.5\nKe 5 5 5\n")
    iio.imwrite(tmp_path / "t.png", np.full((4, 4, 3), 188, np.uint8))  # sRGB 188: linear 0.5029
    with pytest.raises(SceneError, match=r"2 material\(s\) the solver cannot represent.*'box'.*'tex'.*"
                                         r"--approximate-materials"):
        import_scene(tmp_path / "m.obj")
    data, notes = import_scene(tmp_path / "m.obj", approximate_materials=True)
    mats = data["materials"]
    assert mats["box"]["reflectance"] == [0.725, 0.71, 0.68]
    np.testing.assert_allclose(mats["tex"]["reflectance"], [0.5029] * 3, atol=1e-4)
    assert mats["plastic"]["reflectance"] == [0.5, 0.5, 0.5]
    joined = " ".join(notes)
    assert "'box' approximated as diffuse" in joined and "'tex' approximated as diffuse" in joined
    ks = next(n for n in notes if "'Ks' ignored" in n)
    assert ks.index("box") < ks.index("plastic") < ks.index("dull")  # the most specular first, none left out
    # the command: a named error without the option, a scene file with it
    assert main(["import", str(tmp_path / "m.obj"), "--out", str(tmp_path / "a.toml")]) == 2
    assert not (tmp_path / "a.toml").exists()
    assert main(["import", str(tmp_path / "m.obj"), "--out", str(tmp_path / "b.toml"), "--approximate-materials"]) == 0
    assert load_scene(tmp_path / "b.toml").materials["box"].reflectance.tolist() == [0.725, 0.71, 0.68]


def test_an_xml_files_bsdfs_that_are_not_diffuse_are_refused_or_approximated_never_black(tmp_path):
    """Mitsuba BSDFs the solver cannot represent (a conductor, a plastic, a principled, a diffuse
    with a bitmap texture) are refused, all in one error naming each with its type and the option;
    with the option each becomes diffuse with a note: the conductor its specular_reflectance times
    its Fresnel reflectance at normal incidence, the plastic its diffuse_reflectance, the principled
    its base_color, the texture its image's mean linear colour. A dielectric has no diffuse
    counterpart (an opaque surface would block what it lets through) and a missing texture is
    named: both stay errors with the option."""
    import imageio.v3 as iio

    iio.imwrite(tmp_path / "t.png", np.full((4, 4, 3), 188, np.uint8))  # sRGB 188: linear 0.5029
    bsdfs = ('<bsdf type="conductor" id="metal"><rgb name="eta" value="0.2, 0.9, 1.1"/>'
             '<rgb name="k" value="3.9, 2.4, 1.8"/><rgb name="specular_reflectance" value="0.9"/></bsdf>'
             '<bsdf type="roughplastic" id="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.2, 0.3"/>'
             '<float name="alpha" value="0.2"/></bsdf>'
             '<bsdf type="principled" id="paint"><rgb name="base_color" value="0.6, 0.5, 0.4"/>'
             '<float name="roughness" value="0.4"/></bsdf>'
             '<bsdf type="diffuse" id="tex"><texture name="reflectance" type="bitmap">'
             '<string name="filename" value="t.png"/></texture></bsdf>')
    xml = XML.replace('<bsdf type="diffuse" id="grey">', bsdfs + '<bsdf type="diffuse" id="grey">')
    for shape, mat in (("floor", "metal"), ("block", "plastic"), ("lamp", "paint")):
        xml = xml.replace(f'<shape type="{"cube" if shape == "block" else "rectangle"}" id="{shape}">',
                          f'<shape type="{"cube" if shape == "block" else "rectangle"}" id="{shape}">'
                          f'<ref id="{mat}"/>', 1)
    xml = xml.replace('<ref id="grey"/>', "").replace('<bsdf type="diffuse"><rgb name="reflectance" value="0.7"/>'
                                                      '</bsdf>', "")
    xml = xml.replace('<ref id="cardboard"/>', '<bsdf type="twosided"><ref id="tex"/></bsdf>')
    f = tmp_path / "s.xml"
    f.write_text(xml)
    with pytest.raises(SceneError, match=r"4 BSDF\(s\) the solver cannot represent.*'metal' \(conductor\).*"
                                         r"'plastic' \(roughplastic\).*'paint' \(principled\).*'tex' \(diffuse\): "
                                         r"a textured diffuse.*--approximate-materials") as e:
        import_scene(f)
    assert str(f) in str(e.value)
    data, notes = import_scene(f, approximate_materials=True)
    mats = data["materials"]
    f0 = [((n - 1) ** 2 + k ** 2) / ((n + 1) ** 2 + k ** 2) for n, k in ((0.2, 3.9), (0.9, 2.4), (1.1, 1.8))]
    np.testing.assert_allclose(mats["metal"]["reflectance"], [0.9 * x for x in f0], rtol=1e-15)
    assert mats["plastic"]["reflectance"] == [0.1, 0.2, 0.3]
    assert mats["paint"]["reflectance"] == [0.6, 0.5, 0.4]
    np.testing.assert_allclose(mats["tex"]["reflectance"], [0.5029] * 3, atol=1e-4)
    joined = " ".join(notes)
    for name in ("metal", "plastic", "paint", "tex"):
        assert f"BSDF {name!r}" in joined and "approximated as diffuse" in joined
    assert "'alpha' ignored" in joined and "'roughness' ignored" in joined and "t.png" in joined
    s = parse_scene(data, f)
    assert all(max(m.reflectance) > 0 for m in s.materials.values())  # never black
    # the command: a named error without the option, a scene file with it
    assert main(["import", str(f), "--out", str(tmp_path / "a.toml")]) == 2
    assert not (tmp_path / "a.toml").exists()
    assert main(["import", str(f), "--out", str(tmp_path / "b.toml"), "--approximate-materials"]) == 0
    assert load_scene(tmp_path / "b.toml").materials["plastic"].reflectance.tolist() == [0.1, 0.2, 0.3]
    # a dielectric, and a texture whose file is missing: errors even with the option
    f.write_text(xml.replace('<bsdf type="conductor" id="metal">', '<bsdf type="dielectric" id="glass"/>'
                             '<bsdf type="conductor" id="metal">'))
    with pytest.raises(SceneError, match=r"'glass' \(dielectric\): it transmits light"):
        import_scene(f, approximate_materials=True)
    f.write_text(xml.replace('value="t.png"', 'value="gone.png"'))
    with pytest.raises(SceneError, match=r"gone\.png.*not found"):
        import_scene(f, approximate_materials=True)


def test_an_obj_statement_it_cannot_read_is_an_error_with_its_line(tmp_path):
    (tmp_path / "a.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 0 1\ncurv 0 1 1 2\nf 1 2 3\n")
    with pytest.raises(SceneError, match=r"line 4.*'curv'"):
        import_scene(tmp_path / "a.obj")


def test_mesh_loops_recovers_a_polygon_with_a_hole_from_its_triangles():
    """The contours of a triangulated square with a square hole: one outer loop, one hole, exact
    vertices, the outer counter-clockwise and the hole clockwise seen from the front."""
    from radiosity.scene.model import Surface

    outer = np.array([[0.0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]])
    hole = np.array([[1.0, 1, 0], [1, 3, 0], [3, 3, 0], [3, 1, 0]])
    s = Surface("x", "m", outer, [hole], "polygon")
    v, f = s.loop_triangles()
    assert len(v) == 8
    (o, hs), = mesh_loops(v, f, s.normal)
    np.testing.assert_array_equal(o, outer)
    np.testing.assert_array_equal(hs[0], hole)


def test_a_pinched_coplanar_group_keeps_its_exact_float64_vertices():
    """A coplanar group whose boundary is not a set of simple loops (a triangular hole touching the
    outer corner) goes through the polygon union. Every vertex that comes out is one of the input's
    float64 vertices, bit for bit (a float32 round trip or the union's own rounding, about 1e-8,
    would move them), and the area is the group's."""
    from radiosity.geometry import polygons as geo
    from radiosity.scene.facets import triangle_polygons

    rng = np.random.default_rng(1)
    p2 = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 1], [1, 2]], dtype=float)
    p2[1:] += rng.normal(scale=0.05, size=(5, 2))
    # the square minus the triangle (0, 4, 5), as a fan from each corner
    T = np.array([[0, 1, 4], [1, 2, 4], [4, 2, 5], [5, 2, 3], [0, 5, 3]])
    assert all(geo.signed_area_2d(p2[t]) > 0 for t in T)
    frame = np.linalg.qr(rng.normal(size=(3, 3)))[0][:2]
    V = rng.normal(size=3) + p2 @ frame + 1e-3 / 3  # coordinates float32 cannot hold
    out = triangle_polygons(V, T)
    assert len(out) == 1
    verts = {tuple(v) for v in V.tolist()}
    outer, holes = out[0]
    for P in [outer, *holes]:
        assert all(tuple(v) in verts for v in P.tolist())
    area = np.linalg.norm(geo.area_vector(outer)) - sum(np.linalg.norm(geo.area_vector(h)) for h in holes)
    expected = sum(geo.signed_area_2d(p2[t]) for t in T)
    assert area == pytest.approx(expected, rel=1e-12)


def test_names_with_control_characters_are_refused():
    doc = {"camera": {"origin": [0, 0, -3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40, "resolution": [8, 8]},
           "materials": {"w": {"reflectance": [0.5, 0.5, 0.5], "radiance": [1, 1, 1]}},
           "polygon": [{"name": "a\u0001b", "material": "w", "vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0]]}]}
    with pytest.raises(SceneError, match="control characters"):
        parse_scene(doc, "x.toml")


@pytest.mark.parametrize("scale, normal", [('x="-1"', [0, 0, 1]), ('z="-1"', [0, 0, -1])])
def test_a_mirrored_rectangle_faces_where_mitsuba_says(tmp_path, scale, normal):
    """A rectangle under a mirroring scale keeps Mitsuba's front (its normal is transformed as a
    normal: a mirror in x leaves it +z, one in z turns it to -z); a mirrored cube is refused."""
    f = tmp_path / "s.xml"
    xml = XML.replace('<transform name="to_world"><scale value="0.3"/><translate x="-1" y="0.8"/></transform>',
                      f'<transform name="to_world"><scale value="0.3"/><scale {scale}/><translate x="-1" y="0.8"/>'
                      '</transform>')
    assert xml != XML
    f.write_text(xml)
    s = load_scene(f)
    np.testing.assert_allclose(s.surfaces[s.surface_index("card")].normal, normal, atol=1e-12)
    f.write_text(XML.replace('<scale value="0.25"/>', '<scale value="0.25"/><scale y="-1"/>'))
    with pytest.raises(SceneError, match="mirroring"):
        load_scene(f)


def test_what_mitsuba_renders_imports_unmodified(tmp_path):
    """An <include>, a sensor's focus_distance, a top-level area emitter referred to by a shape, a
    wavelength spectrum (the RGB Mitsuba itself gives the BSDF it loads), and an OBJ with a
    non-planar quad (split as Mitsuba splits it), a
    zero-area and a repeated face (dropped, counted) all import, each with a note; the split quad
    keeps its area (to 1e-12)."""
    (tmp_path / "lights.xml").write_text(
        '<scene version="3.0.0"><emitter type="area" id="lamp-light">'
        '<rgb name="radiance" value="10, 9, 8"/></emitter></scene>')
    (tmp_path / "wall.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 1 1 0.01\nv 0 1 0\nv 2 2 0\nv 3 3 0\nv 4 4 0\nv 5 0 0\nv 6 0 0\nv 5 1 0\n"
        "f 1 2 3 4\nf 5 6 7\nf 8 9 10\nf 8 9 10\n")
    xml = XML.replace('<integrator type="path"/>', '<integrator type="path"/><include filename="lights.xml"/>')
    xml = xml.replace('<float name="fov" value="30"/>', '<float name="fov" value="30"/>'
                      '<float name="focus_distance" value="6"/>')
    xml = xml.replace('<emitter type="area"><rgb name="radiance" value="10, 9, 8"/></emitter>',
                      '<ref id="lamp-light"/>')
    xml = xml.replace('<float name="reflectance" value="0.6"/>',
                      '<spectrum name="reflectance" value="400:0.6, 500:0.6, 600:0.6"/>')
    xml = xml.replace("</scene>", '<shape type="obj" id="wall"><string name="filename" value="wall.obj"/>'
                      '<ref id="grey"/></shape></scene>')
    f = tmp_path / "s.xml"
    f.write_text(xml)
    data, notes = import_scene(f)
    s = parse_scene(data, f)
    assert s.material_of(s.surfaces[s.surface_index("lamp")]).radiance.tolist() == [10, 9, 8]
    # the oracle: the BSDF Mitsuba itself loads from that spectrum (zero past 600 nm: red is dark;
    # float32, so to 1e-5)
    from radiosity.runtime.backend import mitsuba

    mi = mitsuba("scalar_rgb")
    bsdf = mi.load_string('<bsdf version="3.0.0" type="diffuse"><spectrum name="reflectance" '
                          'value="400:0.6, 500:0.6, 600:0.6"/></bsdf>')
    expected = [float(x) for x in mi.traverse(bsdf)["reflectance.value"]]
    assert expected[0] < 0.2
    np.testing.assert_allclose(s.materials["cardboard"].reflectance, expected, rtol=1e-5)
    assert "the spectrum 'reflectance' (3 wavelengths) read as RGB" in " ".join(notes)
    wall = [x for x in s.surfaces if x.name.startswith("wall")]
    quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.01], [0, 1, 0]], float)
    tri_area = 0.5 * (np.linalg.norm(np.cross(quad[1] - quad[0], quad[2] - quad[0]))
                      + np.linalg.norm(np.cross(quad[2] - quad[0], quad[3] - quad[0])))
    assert sum(x.area for x in wall) == pytest.approx(tri_area + 0.5, rel=1e-12)
    text = " ".join(notes)
    assert "include" in text and "focus_distance" in text
    assert "1 zero-area face(s) dropped" in text and "1 repeated face(s) dropped" in text
    assert "1 non-planar face(s) split" in text


def test_a_two_sided_box_on_a_two_sided_floor_imports(tmp_path):
    """The twins a two-sided BSDF gives never trip the importer's own overlap check: a cube
    standing on a floor, both two-sided (its bottom's twin faces up, on the floor)."""
    xml = XML.replace('<scale value="0.25"/><rotate y="1" angle="30"/><translate value="0.5 0.25 0.5"/>',
                      '<scale value="0.25"/><translate value="0.5 0.25 0.5"/>')
    xml = xml.replace('<shape type="rectangle" id="floor">',
                      '<shape type="rectangle" id="floor"><ref id="cardboard"/>')
    xml = xml.replace('<ref id="grey"/>\n  </shape>\n  <shape type="cube"', '\n  </shape>\n  <shape type="cube"')
    xml = xml.replace('<translate value="0.5 0.25 0.5"/>\n    </transform>\n    <ref id="grey"/>',
                      '<translate value="0.5 0.25 0.5"/>\n    </transform>\n    <ref id="cardboard"/>')
    f = tmp_path / "s.xml"
    f.write_text(xml)
    s = load_scene(f)
    assert "floor.back" in [x.name for x in s.surfaces]
    assert sum(1 for x in s.surfaces if x.name.startswith("block.") and x.name.endswith(".back")) == 6
